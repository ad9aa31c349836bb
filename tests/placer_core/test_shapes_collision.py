import numpy as np
import pytest

from placer_core import shapes as s
from placer_core.collision import CollisionScene, CollisionShape, shapes_collide
from placer_core.geometry import transform_from


def test_surface_samples_lie_on_the_outer_surface():
    cup = s.Shape((s.cylinder(0.04, 0.1), s.box((0.03, 0.02, 0.02), at=(0.04, 0, 0))))
    P, C = cup.sample_surface(3000, np.random.default_rng(0))
    assert P.shape == C.shape and len(P) > 2000
    # no sample is buried inside the other part
    assert not np.any(cup.parts[0].contains(P, margin=1e-3))
    assert not np.any(cup.parts[1].contains(P, margin=1e-3))
    r = np.hypot(P[:, 0], P[:, 1])
    assert np.all((r <= 0.04 + 1e-6) | (P[:, 0] >= 0.025 - 1e-6))


def test_sampling_is_seeded():
    b = s.Shape((s.box((0.1, 0.2, 0.3)),))
    a1, _ = b.sample_surface(100, np.random.default_rng(3))
    a2, _ = b.sample_surface(100, np.random.default_rng(3))
    assert np.array_equal(a1, a2)


def test_bad_part_sizes_are_rejected():
    with pytest.raises(ValueError, match="positive sizes"):
        s.box((0.1, -0.1, 0.1))
    with pytest.raises(ValueError, match="positive sizes"):
        s.cylinder(float("nan"), 0.1)


def test_fcl_collision_and_distance_match_geometry():
    table = s.Shape((s.box((1.0, 0.6, 0.04), at=(0, 0, 0.73)),))  # top at 0.75
    can = s.Shape((s.cylinder(0.03, 0.1),))
    scene = CollisionScene([(table, np.eye(4))])
    m = CollisionShape(can)
    m.set_pose(transform_from(np.eye(3), [0, 0, 0.85]))
    assert not scene.collides(m)
    assert scene.distance(m) == pytest.approx(0.05, abs=1e-6)
    m.set_pose(transform_from(np.eye(3), [0, 0, 0.79]))
    assert scene.collides(m)
    assert shapes_collide(can, transform_from(np.eye(3), [0.0, 0.0, 0.79]), table, np.eye(4))
    assert not shapes_collide(can, transform_from(np.eye(3), [0.6, 0.0, 0.79]), table, np.eye(4))


def test_convex_part_collides_like_its_hull():
    tetra = s.Shape((s.convex(np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])),))
    ball = s.Shape((s.sphere(0.01),))
    assert shapes_collide(ball, transform_from(np.eye(3), [0.02, 0.02, 0.02]), tetra, np.eye(4))
    assert not shapes_collide(ball, transform_from(np.eye(3), [0.1, 0.1, 0.1]), tetra, np.eye(4))
