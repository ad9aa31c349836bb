"""Offscreen pictures of a pybullet world (TinyRenderer, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from worlds.bullet.client import BulletClient


def render(client: BulletClient, eye: tuple[float, float, float], target: tuple[float, float, float],
           width: int = 1024, height: int = 768, fov_deg: float = 60.0) -> NDArray[np.uint8]:
    """RGB image (H, W, 3) from a virtual camera at ``eye`` looking at ``target`` (world frame)."""
    view = client.computeViewMatrix(list(eye), list(target), [0, 0, 1])
    proj = client.computeProjectionMatrixFOV(fov_deg, width / height, 0.05, 50.0)
    _, _, rgb, _, _ = client.getCameraImage(width, height, view, proj, renderer=client.ER_TINY_RENDERER,
                                            lightDirection=[1.0, -0.6, 2.0], shadow=0)
    return np.reshape(np.asarray(rgb, dtype=np.uint8), (height, width, 4))[..., :3].copy()


def overview(client: BulletClient, room_size: tuple[float, float], width: int = 1024,
             height: int = 768) -> NDArray[np.uint8]:
    """A picture of a whole room from above one corner (walls nearest the camera cut away by the view)."""
    sx, sy = room_size
    eye = (0.15 * sx, -0.95 * sy, 1.25 * max(sx, sy))
    return render(client, eye, (0.0, 0.05 * sy, 0.3), width, height, fov_deg=55.0)


def save_png(rgb: NDArray[np.uint8], path: Path) -> None:
    """Write an (H, W, 3) uint8 image to a PNG file."""
    import matplotlib.image as mpimg  # noqa: PLC0415

    path.parent.mkdir(parents=True, exist_ok=True)
    mpimg.imsave(path, rgb)
