"""Free-space test of a model hypothesis: whether the camera sees through where the model would be.

A registration (:mod:`skills.perception.registration`) scores how well the model explains the
observed points (fitness, rmse, coverage). On a view from above it cannot tell a 13 x 9 cm
drive from an 18 x 11 cm book: the book covers every observed point and its extra part lies
where nothing was observed. But the camera did observe there: it saw the floor *behind* the
book's surface. That is the free-space (visibility) test of model-based recognition: project
the model's surface at the hypothesised pose into the depth image and count the pixels where
the measured depth lies beyond the model's nearest surface (the ray passed through the model).

Measured on office-1's floor objects from the grasp's close view (the bench's navigate
approach, seed 0): the right model's pixels seen through were 1-9 %, wrong accepted models'
28-50 % (a mouse taken for toy-01: 30 %; a webcam for dishware-08: 50 %), the exception a
14 x 12.5 x 1 cm pad against book-02 (5 %, the pad 1 %).

The model's depth at a pixel is that of its surface along the pixel's centre ray (the caller
ray-casts its shape: :meth:`skills.perception.model_library.ModelLibrary.ray_depth`) or, with
no shape, the nearest of its surface points in the pixel; the latter lies nearer than the
centre ray's surface where the surface is seen at a slant, which made a book standing on its
edge 61 % "seen through" at its right fit (office-3 at 22c5e2e; 0.5 % by its centre rays).

:func:`depth_margin` is the same projection for single points: where the camera sees a point,
sees through it, or has something in front of it (verify's test of what a placed object
could show from here: a glass hanging in a stemware holder is behind the holder's ceiling).

Pure numpy; the frame's depth image and intrinsics come through the robot interface.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from placer_core.geometry import FloatArray, check_points, check_transform, invert_transform
from worlds.robot.interface import CameraIntrinsics


@dataclass(frozen=True)
class FreeSpace:
    """The free-space test of one hypothesis.

    Attributes:
        pixels: pixels inside the model's silhouette (its outline left out) where the depth
            image has a return.
        seen_through: of those, pixels whose measured depth lies more than the tolerance
            beyond the model's nearest surface.
    """

    pixels: int
    seen_through: int

    @property
    def fraction(self) -> float:
        """``seen_through / pixels`` (0 when the model covers no measured pixel)."""
        return self.seen_through / self.pixels if self.pixels else 0.0


def _check_depth(depth: FloatArray, intrinsics: CameraIntrinsics, who: str) -> FloatArray:
    D = np.asarray(depth, dtype=np.float64)
    if D.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(f"{who}: depth is {D.shape}, the intrinsics say ({intrinsics.height}, {intrinsics.width})")
    return D


def _pixels(intrinsics: CameraIntrinsics, world2camera: FloatArray, points_world: FloatArray,
            ) -> tuple[NDArray[np.int64], FloatArray]:
    """Flat pixel index (-1 outside the image or behind the camera) and optical-axis depth of (N, 3) world points."""
    T = invert_transform(check_transform(world2camera, "world2camera"))
    cam = points_world @ T[:3, :3].T + T[:3, 3]
    z = cam[:, 2]
    front = z > 1e-3
    zs = np.where(front, z, 1.0)
    u = np.round(intrinsics.fx * cam[:, 0] / zs + intrinsics.cx).astype(np.int64)
    v = np.round(intrinsics.fy * cam[:, 1] / zs + intrinsics.cy).astype(np.int64)
    inside = front & (u >= 0) & (u < intrinsics.width) & (v >= 0) & (v < intrinsics.height)
    return np.where(inside, v * intrinsics.width + u, -1), z


def depth_margin(depth: FloatArray, intrinsics: CameraIntrinsics, world2camera: FloatArray,
                 points_world: FloatArray) -> FloatArray:
    """How far beyond each world point the depth image's return at its pixel lies, m.

    Args:
        depth: (H, W) metres along the optical axis, 0 where no return.
        intrinsics: the camera model of ``depth``.
        world2camera: (4, 4) camera pose the depth image was taken from.
        points_world: (N, 3) points, world frame.

    Returns:
        (N,) measured depth minus the point's depth: about 0 where the camera sees the point,
        positive where it sees through it (to something behind), negative where something in
        front hides it; NaN where it says nothing (outside the image, behind the camera, no
        return at the pixel).
    """
    D = _check_depth(depth, intrinsics, "depth_margin")
    idx, z = _pixels(intrinsics, world2camera, check_points(points_world, "points_world"))
    measured = np.where(idx >= 0, D.ravel()[np.maximum(idx, 0)], 0.0)
    return np.where(measured > 0, measured - z, np.nan)


def free_space(depth: FloatArray, intrinsics: CameraIntrinsics, world2camera: FloatArray, surface_world: FloatArray,
               tol: float = 0.01, centre_depth: Callable[[FloatArray], FloatArray] | None = None) -> FreeSpace:
    """Project model surface points into a depth image and count the pixels seen through.

    Args:
        depth: (H, W) metres along the optical axis, 0 where no return.
        intrinsics: the camera model of ``depth``.
        world2camera: (4, 4) camera pose the depth image was taken from.
        surface_world: (N, 3) model surface samples at the hypothesised pose, world frame.
        tol: depth beyond the model's surface that still counts as on it, m (noise,
            mixed pixels at its silhouette, the pose's error).
        centre_depth: ``(K, 3) camera-frame ray directions (z = 1) -> (K,)`` the depth of the
            model's first surface along each pixel's centre ray (inf where it misses), e.g. a
            ray cast of its mesh; None: the nearest of the surface points in the pixel. The
            nearest point is nearer than the centre ray's surface where the surface is seen at
            a slant, by up to a pixel's width over the slant's tangent: a book standing on its
            edge seen from 1.6 m (6 mm a pixel) measured 1.5 cm beyond its right fit at the
            median, 61 % of its pixels "seen through" (office-3 at 22c5e2e).

    Returns:
        :class:`FreeSpace` over the pixels the model covers (per pixel, its nearest point),
        less its outline.
    """
    D = _check_depth(depth, intrinsics, "free_space")
    idx_all, z_all = _pixels(intrinsics, world2camera, check_points(surface_world, "surface_world"))
    inside = idx_all >= 0
    if not np.any(inside):
        return FreeSpace(0, 0)
    idx, z = idx_all[inside], z_all[inside]
    silhouette = np.zeros(intrinsics.width * intrinsics.height, dtype=bool)   # every pixel a point falls in
    silhouette[idx] = True
    covered = silhouette.reshape(intrinsics.height, intrinsics.width)
    # its silhouette's pixels do not count: a surface point there rounds to a pixel whose ray
    # may pass beside the object (the right box's own outline was 6 % of its pixels)
    inner = covered.copy()
    inner[1:, :] &= covered[:-1, :]
    inner[:-1, :] &= covered[1:, :]
    inner[:, 1:] &= covered[:, :-1]
    inner[:, :-1] &= covered[:, 1:]
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    px = np.flatnonzero(inner.ravel())
    if centre_depth is None:
        # a z-buffer: per pixel the model's nearest surface (its far side is behind what is seen)
        nearest = np.full(intrinsics.width * intrinsics.height, np.inf)
        np.minimum.at(nearest, idx, z)
        model_depth = nearest[px]
    else:
        rays = np.column_stack([(px % intrinsics.width - intrinsics.cx) / intrinsics.fx,
                                (px // intrinsics.width - intrinsics.cy) / intrinsics.fy, np.ones(len(px))])
        model_depth = np.asarray(centre_depth(rays), dtype=np.float64).reshape(-1)
        hit = np.isfinite(model_depth)   # a centre ray past the model's edge says nothing of it
        px, model_depth = px[hit], model_depth[hit]
    measured = D.ravel()[px]
    valid = measured > 0
    through = valid & (measured > model_depth + tol)
    return FreeSpace(int(valid.sum()), int(through.sum()))


__all__ = ["FreeSpace", "depth_margin", "free_space"]
