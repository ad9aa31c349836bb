"""The arm and hand in a view are recognised as the robot's own points."""

from __future__ import annotations

import numpy as np

from placer_core.geometry import transform_points
from skills.perception.self_filter import robot_points_mask
from worlds.robot.arm_model import ArmModel


def test_points_on_the_arm_and_hand_are_the_robot_and_points_away_from_it_are_not() -> None:
    model = ArmModel()
    q = np.array([0.3, 0.6, 0.0, 1.4, 0.0, 0.5, 0.0])
    world2base = np.eye(4)
    world2base[:3, 3] = (1.0, -0.5, 0.0)
    rng = np.random.default_rng(0)
    on = []
    for part, T in zip(model.moving_parts, model.moving_poses(q), strict=True):
        pts = part.shape.sample_surface(40, rng)[0]
        on.append(transform_points(world2base @ T, pts))
    on_arm = np.vstack(on)
    assert robot_points_mask(on_arm, world2base, q).mean() > 0.99
    # the floor in front of the base and a point 20 cm beside the palm are not the robot
    palm = (world2base @ model.moving_poses(q)[7])[:3, 3]
    above = palm + np.array([0.0, 0.0, 0.2])
    away = np.array([[1.8, -0.5, 0.0], [2.0, 0.0, 0.02], above])
    assert not robot_points_mask(away, world2base, q).any()
    # the same points with the arm elsewhere are not the robot
    assert robot_points_mask(on_arm, world2base, np.zeros(7)).mean() < 0.5
