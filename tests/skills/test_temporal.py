"""Averaging still depth frames (skills.perception.temporal)."""

from __future__ import annotations

import numpy as np
import pytest

from skills.perception.temporal import average_frames
from worlds.robot.interface import CameraFrame, CameraIntrinsics

INTR = CameraIntrinsics().scaled(0.125)   # 80 x 60


def _frame(depth: np.ndarray, world2camera: np.ndarray | None = None) -> CameraFrame:
    T = np.eye(4) if world2camera is None else world2camera
    valid = depth > 0
    idx, cam = INTR.unproject(depth, valid)
    rgb = np.zeros((*depth.shape, 3), np.uint8)
    z = np.zeros(depth.shape, np.int64)
    return CameraFrame(depth, rgb, cam @ T[:3, :3].T + T[:3, 3], np.zeros((len(idx), 3)), idx, T, np.eye(4), INTR,
                       0.0, z, z, T)


def test_the_mean_of_n_frames_has_a_sqrt_n_smaller_noise() -> None:
    rng = np.random.default_rng(0)
    shape = (INTR.height, INTR.width)
    frames = [_frame(1.5 + rng.normal(0, 0.003, shape)) for _ in range(4)]
    avg = average_frames(frames)
    assert np.std(frames[0].depth) == pytest.approx(0.003, rel=0.05)
    assert np.std(avg.depth) == pytest.approx(0.0015, rel=0.08)
    # the points are the averaged depth's: z in the camera frame, the pixel's ray through it
    assert len(avg.points) == shape[0] * shape[1]
    assert np.allclose(avg.points[:, 2], avg.depth.ravel()[avg.pixel_index])


def test_a_pixel_needs_a_return_in_half_the_frames() -> None:
    shape = (INTR.height, INTR.width)
    d = np.full(shape, 2.0)
    holes = d.copy()
    holes[:, :10] = 0.0        # columns 0-9: no return in these two frames
    holes2 = d.copy()
    holes2[:, :5] = 0.0        # columns 0-4: none in this one either (1 frame of 4 has them)
    avg = average_frames([_frame(d), _frame(holes), _frame(holes), _frame(holes2)])
    assert np.all(avg.depth[:, :5] == 0.0)                               # 1 of 4: dropped
    assert np.all(avg.depth[:, 5:10] == 2.0) and np.all(avg.depth[:, 10:] == 2.0)   # 2 of 4 and 4 of 4: kept
    assert len(avg.points) == shape[0] * (shape[1] - 5)


def test_frames_from_a_moving_camera_are_refused() -> None:
    d = np.full((INTR.height, INTR.width), 2.0)
    moved = np.eye(4)
    moved[0, 3] = 0.01
    with pytest.raises(ValueError, match="camera moved between frames 0 and 1"):
        average_frames([_frame(d), _frame(d, moved)])
    with pytest.raises(ValueError, match="at least one frame"):
        average_frames([])


def test_a_turn_under_a_pixel_is_still_one_view() -> None:
    d = np.full((INTR.height, INTR.width), 2.0)

    def turned(rad: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.array([[np.cos(rad), -np.sin(rad), 0], [np.sin(rad), np.cos(rad), 0], [0, 0, 1]])
        return T

    assert len(average_frames([_frame(d), _frame(d, turned(0.5 / INTR.fx))]).points) == d.size
    with pytest.raises(ValueError, match="camera moved"):
        average_frames([_frame(d), _frame(d, turned(2.0 / INTR.fx))])
