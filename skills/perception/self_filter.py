"""The robot's own arm and hand in its camera's views: which points they are.

The head looks down at an object before a grasp with the arm in view (after a failed grasp
the hand hovers above it): measured in office-1, the close-range re-detection took the hand's
points, 0.6-0.85 m above a floor object, for the object "moved since seen", and the next
grasps went there.  The arm's joint encoders and its geometry (:class:`ArmModel`) say where
every link and finger is, so those points are known to be the robot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from placer_core.geometry import FloatArray, check_points, invert_transform, transform_points
from worlds.robot.arm_model import ArmModel


def robot_points_mask(points: FloatArray, world2base: FloatArray, q: FloatArray,
                      finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0),
                      arm_model: ArmModel | None = None, margin: float = 0.03) -> NDArray[np.bool_]:
    """(N,) True for the points (N, 3, world) on the arm's links, palm or fingers (grown by ``margin``).

    Args:
        points: (N, 3) world-frame points.
        world2base: (4, 4) the base pose the points were computed with (the robot's belief).
        q: (7,) arm joint angles, rad.
        finger_angles: proximal finger angles, rad.
        arm_model: the geometry (default :class:`ArmModel`).
        margin: m outside the parts that still counts as the robot (sensor noise, link padding).
    """
    P = check_points(points, "robot_points_mask points")
    model = arm_model if arm_model is not None else ArmModel()
    P_base = transform_points(invert_transform(np.asarray(world2base, dtype=np.float64)), P)
    inside = np.zeros(len(P), dtype=bool)
    for part, base2part in zip(model.moving_parts, model.moving_poses(np.asarray(q, dtype=np.float64), finger_angles),
                               strict=True):
        local = transform_points(invert_transform(base2part), P_base)
        for cp in part.shape.parts:
            inside |= cp.contains(local, margin=-margin)
    return inside


__all__ = ["robot_points_mask"]
