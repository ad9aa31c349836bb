"""Offscreen pictures of a pybullet world (TinyRenderer, no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from placer_core.shapes import Shape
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


def render_shape(client: BulletClient, shape: Shape, size: int = 200) -> NDArray[np.uint8]:
    """A tile picture of one shape on a grey ground, seen from the front-left above (removed after)."""
    from worlds.bullet.bodies import create_body  # noqa: PLC0415

    lo, hi = shape.bounds()
    ext = float(np.max(hi - lo))
    T = np.eye(4)
    T[2, 3] = -lo[2]  # stand it on z = 0
    body, _ = create_body(client, shape, 0.0, T, visual=True)
    try:
        c = np.array([0.0, 0.0, (hi[2] - lo[2]) / 2])
        eye = c + ext * np.array([0.9, -1.5, 0.9])
        return render(client, tuple(eye), tuple(c), size, size, fov_deg=40.0)
    finally:
        client.removeBody(body)


def contact_sheet(tiles: list[NDArray[np.uint8]], labels: list[str], path: Path, cols: int = 10) -> None:
    """Write a grid of labelled tiles to a PNG (matplotlib, headless)."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    rows = int(np.ceil(len(tiles) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 1.6, rows * 1.75))
    for ax in np.asarray(axes).ravel():
        ax.axis("off")
    for ax, tile, label in zip(np.asarray(axes).ravel(), tiles, labels, strict=False):
        ax.imshow(tile)
        ax.set_title(label, fontsize=6, y=-0.22)  # caption under its own tile
    fig.tight_layout(pad=0.2)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
