import numpy as np
import pytest

from placer_core import shapes as s
from placer_core.geometry import random_rotation, rot_x, transform_from
from worlds.bullet.stability import StabilityConfig, StabilityTester
from worlds.catalog import AreaModel, ObjectModel

pytestmark = pytest.mark.sim

TABLE = AreaModel("t", "table", s.Shape((s.box((1.0, 0.6, 0.04), at=(0, 0, 0.73)),)), ())  # top 0.75
BOOK = ObjectModel("book", "book", s.Shape((s.box((0.2, 0.15, 0.04)),)), 0.5)
CAN = ObjectModel("can", "food", s.Shape((s.cylinder(0.033, 0.12),)), 0.35)


@pytest.fixture(scope="module")
def tester():
    t = StabilityTester()
    yield t
    t.close()


def _at(x, y, z, R=None):
    return transform_from(np.eye(3) if R is None else R, [x, y, z])


def test_resting_objects_are_stable(tester):
    r = tester.test(BOOK, _at(0.1, 0.0, 0.77), TABLE)
    assert r.stable and r.reason == "stable"
    assert r.displacement < 0.005 and r.rotation_deg < 1.0
    assert tester.test(CAN, _at(-0.2, 0.1, 0.75 + 0.06 + 0.002), TABLE).stable  # 2 mm above


def test_overhanging_or_tipping_objects_are_not(tester):
    r = tester.test(BOOK, _at(0.55, 0.0, 0.77), TABLE)  # centre 5 cm past the edge
    assert not r.stable and r.reason in ("moved", "rotated", "on_floor")
    tilted = tester.test(CAN, _at(0.0, 0.0, 0.83, rot_x(np.radians(35))), TABLE)
    assert not tilted.stable
    dropped = tester.test(BOOK, _at(0.0, 0.0, 0.85), TABLE)  # released 8 cm above: falls > 2 cm
    assert not dropped.stable and dropped.reason == "moved"


def test_object_left_on_the_floor_is_not_supported_by_the_area(tester):
    r = tester.test(BOOK, _at(1.5, 0.0, 0.02), TABLE)
    assert not r.stable and r.reason == "on_floor"
    assert tester.test(BOOK, _at(1.5, 0.0, 0.02), None).stable  # the floor itself as the area


def test_stacked_object_must_rest_on_the_one_below(tester):
    under = [(BOOK, _at(0.0, 0.0, 0.77))]
    assert tester.test(BOOK, _at(0.0, 0.0, 0.81), TABLE, under=under).stable
    off = tester.test(BOOK, _at(0.0, 0.2, 0.77), TABLE, under=under)  # beside it, on the table
    assert not off.stable and off.reason == "unsupported"


def test_early_exit_gives_the_full_two_second_verdict():
    rng = np.random.default_rng(0)
    fast = StabilityTester()
    full = StabilityTester(StabilityConfig(early_exit=False))
    agree = 0
    n = 60
    for _ in range(n):
        R = random_rotation(rng) if rng.random() < 0.5 else np.eye(3)
        T = _at(rng.uniform(-0.55, 0.55), rng.uniform(-0.35, 0.35), 0.75 + 0.1, R)
        # lower onto the table: lowest vertex at 0.752
        low = (CAN.shape.mesh().vertices @ R.T)[:, 2].min()
        T[2, 3] = 0.752 - low
        a, b = fast.test(CAN, T, TABLE), full.test(CAN, T, TABLE)
        agree += a.stable == b.stable
        assert a.steps <= b.steps
    fast.close()
    full.close()
    assert agree >= n - 1  # at most one borderline disagreement (Bullet noise)


@pytest.mark.parametrize(("obj", "area", "world2obj"), [
    # from the single-object test sets (bowl__rack3 #303, mug__rack2 #364), labelled stable
    ("bowl", "rack3", [[-1.0, 0.0, 0.0, -0.04671168023879488], [0.0, 1.0, 0.0, -0.06051227971592791],
                       [0.0, 0.0, -1.0, 0.13736383625450319], [0.0, 0.0, 0.0, 1.0]]),
    ("mug", "rack2", [[0.0, 0.0, -1.0, -0.08520492040097641], [0.0, 1.0, 0.0, 0.0007620432220246186],
                      [1.0, 0.0, 0.0, 0.22080455354698444], [0.0, 0.0, 0.0, 1.0]]),
])
def test_the_full_test_catches_a_placement_that_is_calm_early_and_goes_later(obj, area, world2obj):
    from worlds.bullet.stability import full_test_config
    from worlds.library.areas import get_area
    from worlds.library.objects import get_object
    o, a, W = get_object(obj), get_area(area), np.array(world2obj)
    fast, full = StabilityTester(), StabilityTester(full_test_config())
    early, whole = fast.test(o, W, a, np.eye(4)), full.test(o, W, a, np.eye(4))
    fast.close()
    full.close()
    assert early.stable and early.steps <= 48                 # calm after 0.1-0.2 s
    assert not whole.stable and whole.reason in ("moved", "rotated")
    assert whole.displacement > 0.015 or whole.rotation_deg > 15.0   # measured 16.8 mm / 62.6, 135 mm / 17.3
