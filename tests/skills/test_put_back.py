"""The put-back's geometry: where it may put the held object down (pure geometry, no simulator)."""

from __future__ import annotations

import numpy as np

from placer_core.collision import shapes_collide
from placer_core.shapes import Shape, box
from skills.put_back import clear_of_origin, resting_on_floor

BOX = Shape((box((0.12, 0.08, 0.06)),))
BOOK = Shape((box((0.20, 0.15, 0.02)),))


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def test_the_pick_pose_ignores_what_the_object_rested_on_but_keeps_its_neighbours() -> None:
    origin = _at(1.2, -0.3, 0.02 + 0.03)           # the box on a book on the floor
    under = (BOOK, _at(1.22, -0.28, 0.015))         # the book it rested on, believed 5 mm too high
    beside = (BOX, _at(1.2, -0.16, 0.03))          # a neighbour 6 cm away
    far = (BOX, _at(0.5, 0.5, 0.03))
    kept = clear_of_origin([under, beside, far], BOX, origin)
    assert [T[:3, 3].tolist() for _, T in kept] == [beside[1][:3, 3].tolist(), far[1][:3, 3].tolist()]
    assert shapes_collide(BOX, origin, *under) and not shapes_collide(BOX, origin, *beside)


def test_resting_on_floor_keeps_the_rotation_and_touches_z0() -> None:
    R = np.eye(4)
    R[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T = resting_on_floor(BOX, R, (0.4, -0.2), gap=0.004)
    np.testing.assert_allclose(T[:3, :3], R[:3, :3])
    np.testing.assert_allclose(T[:3, 3], [0.4, -0.2, 0.034], atol=1e-9)
