"""Average depth frames taken from one camera pose: less noise for small and thin objects.

The Kinect's axial noise grows with the square of the range (sigma = 1.425e-3 z^2: 3 mm at
1.5 m). From the head, a pen lying on the floor 0.65 m ahead is 8 mm tall and stands inside
the floor's noise (measured in office-1: the floor's heights above its fitted plane have a
2.6 mm spread and a 99th percentile of 7.4 mm), so no height cut separates it from the floor.
Each capture's noise is drawn afresh, so the mean depth of ``n`` frames taken while the head
is still has ``1 / sqrt(n)`` of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from worlds.robot.interface import CameraFrame


def check_same_view(frames: Sequence[CameraFrame], max_shift_m: float = 2e-3, max_turn_rad: float | None = None
                    ) -> None:
    """Raise a ValueError unless every frame was taken from the first one's camera pose and model.

    Args:
        frames: the captures, >= 1.
        max_shift_m: largest camera shift tolerated (the head settling), m.
        max_turn_rad: largest camera turn tolerated, rad; default one pixel (``1 / fx``): the
            head servo still creeps by a tenth of a degree a second after a turn (measured in
            ``polar bench grasp``: 0.12 deg between frames 1/30 s apart, 0.6 of a pixel).
    """
    if not frames:
        raise ValueError("average_frames: expected at least one frame, got none")
    T0, intr = frames[0].world2camera, frames[0].intrinsics
    max_turn_rad = 1.0 / intr.fx if max_turn_rad is None else max_turn_rad
    for k, f in enumerate(frames[1:], start=1):
        if f.intrinsics != intr or f.depth.shape != frames[0].depth.shape:
            raise ValueError(f"average_frames: frame {k} has another camera model than frame 0")
        shift = float(np.linalg.norm(f.world2camera[:3, 3] - T0[:3, 3]))
        cos = (np.trace(T0[:3, :3].T @ f.world2camera[:3, :3]) - 1.0) / 2.0
        turn = float(np.arccos(np.clip(cos, -1.0, 1.0)))
        if shift > max_shift_m or turn > max_turn_rad:
            raise ValueError(f"average_frames: the camera moved between frames 0 and {k} ({shift * 1000:.1f} mm, "
                             f"{np.degrees(turn):.2f} deg); expected one still view")


def average_frames(frames: Sequence[CameraFrame], min_valid: float = 0.5) -> CameraFrame:
    """One frame whose depth is the per-pixel mean of ``frames`` (taken from one camera pose).

    Args:
        frames: captures from one camera pose (:func:`check_same_view`).
        min_valid: a pixel is kept where at least this fraction of the frames has a return.

    Returns:
        A :class:`CameraFrame` like the first one, with the averaged depth and the points,
        colours and pixel indices of its kept pixels (world frame by the first frame's
        ``world2camera``).
    """
    check_same_view(frames)
    if len(frames) == 1:
        return frames[0]
    D = np.stack([f.depth for f in frames])                     # (n, H, W), 0 = no return
    hits = D > 0
    count = hits.sum(axis=0)
    valid = count >= max(1, int(np.ceil(min_valid * len(frames))))
    depth = np.where(valid, D.sum(axis=0) / np.maximum(count, 1), 0.0)
    f0 = frames[0]
    idx, cam = f0.intrinsics.unproject(depth, valid)
    T = f0.world2camera
    return replace(f0, depth=depth, points=cam @ T[:3, :3].T + T[:3, 3],
                   colors=f0.rgb.reshape(-1, 3)[idx].astype(np.float64) / 255.0, pixel_index=idx)
