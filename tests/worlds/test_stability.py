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
