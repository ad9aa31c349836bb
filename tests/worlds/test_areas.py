"""The placing-area library: coverage, geometry, pybullet loading and the key placements' stability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from placer_core.geometry import rot_x, rot_y, rot_z, transform_from
from worlds.bullet.bodies import body_pose, create_body
from worlds.bullet.client import BulletClient
from worlds.bullet.stability import StabilityTester
from worlds.catalog import AREA_TYPES, SINGLE_AREAS
from worlds.library.areas import all_areas, get_area
from worlds.library.objects import get_object, hang_point


def test_library_covers_every_area_type_with_40_instances() -> None:
    areas = all_areas()
    assert len(areas) >= 40
    assert {a.type for a in areas.values()} == set(AREA_TYPES)
    singles = {a.single for a in areas.values() if a.single}
    assert singles == set(SINGLE_AREAS)
    assert {"rack1", "rack2", "rack3", "table-small", "flat", "stemware-holder", "pen-holder", "hook"} <= set(areas)
    assert get_area("rack2").type == "dish_rack"
    with pytest.raises(KeyError, match="rack9"):
        get_area("rack9")


def test_racks_are_distinct() -> None:
    sigs = set()
    for rid in ("rack1", "rack2", "rack3"):
        a = get_area(rid)
        assert a.single == "rack"
        sigs.add((len(a.shape.parts), tuple(np.round(a.shape.extents(), 3))))
    assert len(sigs) == 3


@pytest.mark.parametrize("area_id", sorted(all_areas()))
def test_area_geometry_is_realistic(area_id: str) -> None:
    a = get_area(area_id)
    b = a.shape.bounds()
    assert abs(b[0, 2]) < 1e-6, "area frame origin must be at its bottom"
    assert 0.004 < b[1, 2] < 2.3
    fp = a.xy_footprint()
    assert np.all(fp[1] - fp[0] > 0.05) and np.all(fp[1] - fp[0] < 2.5)
    assert a.regions
    for r in a.regions:
        c, h = r.area2region[:3, 3], np.asarray(r.size) / 2
        assert np.all(h > 0)
        assert np.all(c[:2] - h[:2] >= fp[0] - 1e-6) and np.all(c[:2] + h[:2] <= fp[1] + 1e-6)
        assert -1e-6 <= c[2] - h[2] <= b[1, 2] + 1e-6


def test_every_area_loads_in_pybullet() -> None:
    # Every convex part must become collision geometry.  NB pybullet's createCollisionShapeArray
    # keeps only the first 16 shapes of an array, so create_body must split bigger shapes.
    client = BulletClient()
    truncated = []
    try:
        for a in all_areas().values():
            body, _ = create_body(client, a.shape, 0.0, np.eye(4), visual=False)
            n = sum(len(client.getCollisionShapeData(body, link))
                    for link in range(-1, client.getNumJoints(body)))
            if n < len(a.shape.parts):
                truncated.append(f"{a.id}: {n}/{len(a.shape.parts)}")
            lo, hi = client.getAABB(body)
            assert np.allclose(lo, a.shape.bounds()[0], atol=0.02), a.id
    finally:
        client.close()
    assert not truncated, "collision parts lost: " + ", ".join(truncated)


@pytest.fixture(scope="module")
def tester():
    t = StabilityTester()
    yield t
    t.close()


def _plate_in_rack1_slot(slot_x: float, plate_id: str = "plate") -> np.ndarray:
    plate = get_object(plate_id)
    R = rot_y(math.pi / 2)  # face normal (canonical +Z) along the rack's X: standing in a slot
    radius = plate.shape.extents()[0] / 2
    # rim resting in the V cradle: two 20-degree slopes meeting on the mid-line at z = 15 mm
    a = math.radians(20.0)
    z = 0.015 + radius / math.cos(a) + 0.002
    return transform_from(R, (slot_x, 0.0, z))


def _settle_in_rack1(plate_id: str, slot_x: float) -> np.ndarray:
    """Drop the plate into the slot and let it come to rest (it leans on the tines)."""
    client = BulletClient()
    try:
        create_body(client, get_area("rack1").shape, 0.0, np.eye(4), visual=False)
        plate = get_object(plate_id)
        body, com = create_body(client, plate.shape, plate.mass, _plate_in_rack1_slot(slot_x, plate_id),
                                plate.friction, visual=False)
        for _ in range(360):
            client.stepSimulation()
        return body_pose(client, body, com)
    finally:
        client.close()


@pytest.mark.parametrize(("slot_x", "plate_id"), [(0.02, "plate"), (-0.10, "plate"), (0.06, "dishware-01"),
                                                 (-0.14, "dishware-03")])
def test_plate_stands_in_a_rack1_slot(tester: StabilityTester, slot_x: float, plate_id: str) -> None:
    rest = _settle_in_rack1(plate_id, slot_x)
    # it stays in its slot, standing: between the same two tines, face normal near horizontal
    assert abs(rest[0, 3] - slot_x) < 0.02
    assert 70 <= math.degrees(math.acos(abs(rest[2, 2]))) <= 90
    res = tester.test(get_object(plate_id), rest, get_area("rack1"))
    assert res.stable, res
    assert res.displacement < 0.02 and res.rotation_deg < 15


def test_plate_lying_across_the_tines_is_not_in_a_slot() -> None:
    # a plate centred on a tine cannot stand there: its pose interpenetrates the tine row
    client = BulletClient()
    try:
        rack, _ = create_body(client, get_area("rack1").shape, 0.0, np.eye(4), visual=False)
        plate = get_object("plate")
        body, _ = create_body(client, plate.shape, plate.mass, _plate_in_rack1_slot(0.0), visual=False)
        client.performCollisionDetection()
        depth = min((c[8] for c in client.getContactPoints(body, rack)), default=0.0)
        assert depth < -0.001
    finally:
        client.close()


@pytest.mark.parametrize("glass_id", ["martini_glass", "martini_glass-03"])
def test_martini_glass_hangs_upside_down_on_the_stemware_holder(tester: StabilityTester, glass_id: str) -> None:
    glass = get_object(glass_id)
    H = glass.shape.extents()[2]
    foot_t = 0.004
    flange_top = 0.34 - 0.02 - 0.03
    world2obj = transform_from(rot_x(math.pi), (0.0, 0.0, flange_top + foot_t - H / 2 + 0.001))
    res = tester.test(glass, world2obj, get_area("stemware-holder"))
    assert res.stable, res
    # still upside down: canonical +Z points down
    assert res.world2obj[2, 2] < -0.96


def test_martini_glass_upright_under_the_rails_falls_off(tester: StabilityTester) -> None:
    glass = get_object("martini_glass")
    H = glass.shape.extents()[2]
    # hanging in mid-air beside the rails (outside the slots): nothing holds it
    world2obj = transform_from(rot_x(math.pi), (0.0, -0.30, 0.30 - H / 2))
    res = tester.test(glass, world2obj, get_area("stemware-holder"))
    assert not res.stable


@pytest.mark.parametrize(("area_id", "rod_z"), [("clothes-rack", 1.5), ("closet", 1.7)])
def test_clothes_hanger_hangs_on_the_rod(tester: StabilityTester, area_id: str, rod_z: float) -> None:
    obj_id = "clothes-01"
    hp = hang_point(obj_id)
    assert hp is not None
    R = rot_z(-math.pi / 2)  # canonical Y (the rod direction of the hook) along the rod (world X)
    target = np.array([0.0, 0.0, rod_z + 0.013 + 0.001])
    world2obj = transform_from(R, target - R @ hp)
    res = tester.test(get_object(obj_id), world2obj, get_area(area_id))
    assert res.stable, res
    assert res.displacement < 0.02 and res.rotation_deg < 15
