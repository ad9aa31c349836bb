"""The head camera's line of sight past the robot's own arm: the model and pybullet's render agree."""

from __future__ import annotations

import numpy as np
import pytest

from skills.navigation.sight import SelfOcclusion
from worlds.robot.arm_model import ArmModel

#: the arm's start (and stowed-empty) configuration, as in worlds.bullet.polar.HOME_Q
HOME_Q = np.array([0.0, -1.9, 0.0, 2.9, 0.0, 0.6, 0.0])


def _floor(d: float, bearing_deg: float, z: float = 0.02) -> np.ndarray:
    a = np.radians(bearing_deg)
    return np.array([d * np.cos(a), -d * np.sin(a), z])


def test_the_shoulder_hides_the_floor_just_ahead_but_not_beside_or_farther() -> None:
    s = SelfOcclusion(ArmModel(), HOME_Q)
    assert not s.sees(_floor(0.65, 0.0))        # behind the pedestal and shoulder
    assert not s.sees(_floor(0.55, 9.0))
    assert s.sees(_floor(0.65, 26.0))           # past the shoulder's side
    assert s.sees(_floor(1.0, 0.0))             # over it
    assert s.sees(_floor(0.65, 0.0, z=0.75))    # a table top just ahead
    assert s.sees(np.array([0.1, 0.0, 2.5]))    # above the head: nothing of the robot in between
    # the same base point seen from a turned base pose, given in the world
    T = np.eye(4)
    T[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]       # the base faces world +y
    T[:2, 3] = (2.0, 1.0)
    assert not s.sees_from(T, np.array([2.0, 1.65, 0.02])) and s.sees_from(T, np.array([2.0, 2.0, 0.02]))


def test_a_wider_clearance_blocks_more_lines_of_sight() -> None:
    pts = [_floor(d, b) for d in (0.55, 0.65, 0.75) for b in (0.0, 9.0, 17.0, 26.0, 34.0, 43.0)]
    tight = sum(SelfOcclusion(ArmModel(), HOME_Q, clearance=0.0).sees(p) for p in pts)
    wide = sum(SelfOcclusion(ArmModel(), HOME_Q, clearance=0.05).sees(p) for p in pts)
    assert wide < tight


@pytest.mark.sim
def test_the_model_agrees_with_what_the_kinect_renders() -> None:
    from placer_core.shapes import Shape, box  # noqa: PLC0415
    from worlds.bullet.bodies import create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415

    grid = [(d, b) for d in (0.55, 0.65, 0.75) for b in (0.0, 17.0, 26.0, 43.0)]
    with BulletClient() as c:
        robot = PolarRobot(c, config=PolarConfig(kinect=KinectConfig(resolution_scale=0.5)))
        floor = np.eye(4)
        floor[2, 3] = -0.05
        create_body(c, Shape((box((4.0, 4.0, 0.1)),)), 0.0, floor)
        body, _ = create_body(c, Shape((box((0.08, 0.08, 0.04)),)), 0.0, np.eye(4))
        sight = SelfOcclusion(ArmModel(), robot.arm.joint_positions(), robot.hand.state().finger_angles)
        seen: list[int] = []
        for d, b in grid:
            p = _floor(d, b)
            c.resetBasePositionAndOrientation(body, tuple(p), (0.0, 0.0, 0.0, 1.0))
            robot.camera.look_at(p)
            robot.wait(2.0, arm=False, head=True)
            f = robot.camera.capture()   # scoring only: the render's segmentation counts the box's pixels
            seen.append(int(np.isin(f.pixel_index, np.flatnonzero(f.gt_segmentation.ravel() == body)).sum()))
    full = max(seen)
    assert full > 100
    predicted = [sight.sees(_floor(d, b)) for d, b in grid]
    assert any(predicted) and not all(predicted)
    for (d, b), ok, n in zip(grid, predicted, seen, strict=True):
        if ok:
            assert n >= 0.5 * full, (d, b, n, full)
        else:
            assert n <= 0.6 * full, (d, b, n, full)
