"""Partial object clouds like the robot's in-hand capture, from an object model (no simulator).

The robot without object models places the cloud it fused from its in-hand views
(:mod:`skills.perception.capture`): the object is seen from the head's side only, the palm and
fingers hide the grasped side, and the depth noise and the mixed pixels at edges stay in it. A
scorer trained on complete model clouds ranks such a cloud's placements upside down (measured
in the robotic experiment, bowl on the flat surface, seeds 0-2: the top 10 of the placer were
upside down for the perceived cloud and upright for the model's cloud at the same poses; the
perceived cloud covered 67 % of the bowl's surface, 44 % of its lowest fifth).

:func:`partial_cloud` renders that, in the object's frame: the points of a dense surface sample
visible (open3d's hidden point removal) from ``n_views`` viewpoints spread within
``spread_deg`` of a random viewing direction from above the object (its z component at least
``min_view_z``: the in-hand views look down at the grasped object, whose underside stays
unseen: the robot's fused cloud of the plate covered 10 % of its lowest fifth, of the bowl
44 %), the side facing away from it (where the hand holds the object) cut off by a plane,
Gaussian noise, and a few points displaced along the view (mixed pixels). Deterministic from its generator.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, rot_x, rot_z
from placer_core.shapes import Shape


class PartialConfig(BaseModel):
    """How a partial in-hand cloud is made (metres, degrees).

    Attributes:
        n_views: viewpoints fused (the perceive skill's 5).
        spread_deg: the viewpoints' angle from the mean viewing direction.
        distance: camera distance from the object's centre (the in-hand views' ~0.6 m).
        hidden_side: the share of the object's extent along the viewing direction cut off on
            the far side (the hand's side), 0 for none.
        noise: Gaussian depth noise (sigma), m.
        mixed_fraction: share of points displaced along the view by up to ``mixed_depth``.
        mixed_depth: how far a mixed pixel lands behind its surface point at most, m.
        dense_points: surface sample the views are taken from.
        min_view_z: the mean viewing direction's z component (object frame) is at least this
            (-1: any direction; above 0: the object is seen from above its canonical upright, as
            the in-hand views see a grasped object, its underside hidden).
    """

    model_config = ConfigDict(extra="forbid")
    n_views: int = 5
    spread_deg: float = 45.0
    distance: float = 0.6
    hidden_side: float = 0.15
    noise: float = 0.0015
    mixed_fraction: float = 0.05
    mixed_depth: float = 0.02
    dense_points: int = 6000
    min_view_z: float = 0.3


def _direction(rng: np.random.Generator, min_z: float) -> FloatArray:
    """A uniformly random unit vector with z >= ``min_z``."""
    z = float(rng.uniform(max(-1.0, min_z), 1.0))
    phi = float(rng.uniform(0.0, 2 * np.pi))
    r = np.sqrt(max(0.0, 1.0 - z * z))
    return np.array([r * np.cos(phi), r * np.sin(phi), z])


def partial_cloud(shape: Shape, n_points: int, rng: np.random.Generator, config: PartialConfig | None = None
                  ) -> FloatArray:
    """A partial, noisy cloud of ``shape`` (object frame) as an in-hand capture sees it.

    Args:
        shape: the object's model, in its own frame.
        n_points: points returned (drawn from the visible ones; fewer visible: all of them).
        rng: the generator (viewing direction, noise, subsampling).
        config: the view model.

    Returns:
        (n_points, 3) points, object frame.
    """
    cfg = config or PartialConfig()
    if n_points <= 0:
        raise ValueError(f"partial_cloud: n_points: expected > 0, got {n_points}")
    dense = shape.sample_surface(cfg.dense_points, rng)[0]
    centre = (dense.min(axis=0) + dense.max(axis=0)) / 2
    d = _direction(rng, cfg.min_view_z)
    # a frame whose z is the mean viewing direction (from the object towards the camera)
    a = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, d)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(d, x), d])
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(dense - centre))
    radius = cfg.distance * 100.0
    seen = np.zeros(len(dense), dtype=bool)
    cams = []
    for k in range(cfg.n_views):
        tilt = 0.0 if k == 0 else np.radians(cfg.spread_deg)
        az = 2 * np.pi * (k - 1) / max(1, cfg.n_views - 1) + float(rng.uniform(0, 2 * np.pi))
        v = R @ (rot_z(az) @ rot_x(tilt) @ np.array([0.0, 0.0, 1.0]))
        cam = v * cfg.distance
        cams.append(cam)
        _, vis = pcd.hidden_point_removal(cam, radius)
        seen[np.asarray(vis, dtype=np.intp)] = True
    P = dense - centre
    if cfg.hidden_side > 0:
        depth = P @ d
        seen &= depth > depth.min() + cfg.hidden_side * float(np.ptp(depth))
    idx: np.ndarray = np.flatnonzero(seen)
    if len(idx) == 0:
        idx = np.arange(len(P))
    pick = rng.choice(idx, size=min(n_points, len(idx)), replace=False)
    out = P[pick] + rng.normal(scale=cfg.noise, size=(len(pick), 3))
    mixed = rng.random(len(pick)) < cfg.mixed_fraction
    if mixed.any():
        cam = np.asarray(cams)[rng.integers(0, len(cams), int(mixed.sum()))]
        ray = out[mixed] - cam
        ray /= np.linalg.norm(ray, axis=1, keepdims=True)
        out[mixed] += ray * rng.uniform(0.0, cfg.mixed_depth, (int(mixed.sum()), 1))
    return np.asarray(out + centre, dtype=np.float64)


__all__ = ["PartialConfig", "partial_cloud"]
