import numpy as np
import pytest

from placer_core import shapes as s
from placer_core.candidates import CandidateSampler, SamplingBox
from placer_core.collision import CollisionScene, CollisionShape
from placer_core.geometry import transform_from

TABLE = s.Shape((s.box((1.0, 0.6, 0.04), at=(0, 0, 0.73)),))  # top at z = 0.75
MUG = s.Shape((s.cylinder(0.04, 0.1), s.box((0.03, 0.012, 0.06), at=(0.05, 0, 0))))
TOP_BOX = SamplingBox(transform_from(np.eye(3), [0, 0, 0.95]), (0.8, 0.4, 0.4))


def _lowest_z(shape, T):
    P = shape.mesh().vertices @ T[:3, :3].T + T[:3, 3]
    return P[:, 2].min()


def test_candidates_are_lowered_to_just_touch_and_are_collision_free():
    sampler = CandidateSampler(MUG, TABLE, np.eye(4), [TOP_BOX])
    c = sampler.sample(400, np.random.default_rng(0))
    assert len(c) > 300
    scene = CollisionScene([(TABLE, np.eye(4))])
    m = CollisionShape(MUG)
    gaps = []
    for T in c.world2obj:
        gaps.append(_lowest_z(MUG, T) - 0.75)
        m.set_pose(T)
        assert not scene.collides(m)
    gaps = np.array(gaps)
    # released just above the table: within the 2 mm release gap plus the height-map cell
    assert np.all(gaps > -1e-6) and np.all(gaps < 0.008)
    assert set(np.unique(c.kind)) == {0, 1, 2}


def test_candidates_are_reproducible_from_the_seed():
    sampler = CandidateSampler(MUG, TABLE, np.eye(4), [TOP_BOX])
    a = sampler.sample(50, np.random.default_rng(5))
    b = sampler.sample(50, np.random.default_rng(5))
    assert np.array_equal(a.world2obj, b.world2obj)


def test_obstacles_eliminate_colliding_candidates():
    block = s.Shape((s.box((0.4, 0.3, 0.3)),))
    at = transform_from(np.eye(3), [0.0, 0.0, 0.90])
    sampler = CandidateSampler(MUG, TABLE, np.eye(4), [TOP_BOX], obstacles=[(block, at)])
    c = sampler.sample(400, np.random.default_rng(1))
    scene = CollisionScene([(block, at)])
    m = CollisionShape(MUG)
    for T in c.world2obj:
        m.set_pose(T)
        assert not scene.collides(m)


def test_objects_drop_into_a_slot_between_tines():
    # two tines 3 cm apart on a base: a thin plate standing in the gap falls to the base
    base = s.box((0.3, 0.3, 0.02), at=(0, 0, 0.01))
    tines = tuple(s.cylinder(0.003, 0.08, at=(x, y, 0.06)) for x in (-0.015, 0.015) for y in (-0.1, 0.0, 0.1))
    rack = s.Shape((base, *tines))
    plate = s.Shape((s.box((0.008, 0.18, 0.18)),))
    box = SamplingBox(transform_from(np.eye(3), [0, 0, 0.2]), (0.004, 0.004, 0.3))
    sampler = CandidateSampler(plate, rack, np.eye(4), [box])
    c = sampler.sample(300, np.random.default_rng(2))
    upright = [T for T in c.world2obj if abs(T[0, 0]) > 0.99 and abs(T[2, 2]) > 0.99]
    assert upright, "some vertical plates fit the slot"
    for T in upright:
        assert _lowest_z(plate, T) < 0.03  # rests on the base, between the tines


def test_a_hanger_descends_onto_a_rod_with_its_garment_below_the_rod():
    rod = s.Shape((s.cylinder(0.01, 1.0, at=(0, 0, 1.5), R=np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]])),))
    hanger = s.Shape(
        (
            s.box((0.2, 0.08, 0.01), at=(0, 0, 0.095)),  # hook bar on top
            s.box((0.2, 0.01, 0.06), at=(0, 0.035, 0.06)),  # legs either side of the rod
            s.box((0.2, 0.01, 0.06), at=(0, -0.035, 0.06)),
            s.box((0.4, 0.02, 0.3), at=(0, 0, -0.15)),  # garment, hanging below
        )
    )
    box = SamplingBox(transform_from(np.eye(3), [0, 0, 1.44]), (0.6, 0.002, 0.06))
    sampler = CandidateSampler(hanger, rod, np.eye(4), [box])
    c = sampler.sample(600, np.random.default_rng(4))
    hung = [T for T in c.world2obj if np.allclose(T[:3, :3], np.eye(3), atol=1e-6)]
    assert hung
    for T in hung:
        # the bar's underside (0.09 above the origin) rests on the rod's top (1.51)
        assert T[2, 3] + 0.09 == pytest.approx(1.51, abs=0.008)
