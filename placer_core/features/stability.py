"""Stability features of a candidate placement: single-object (145) and multi-object (178).

Inputs are world-frame clouds (Z up): the object's cloud O' already at the candidate pose and
the placing area's (or base object's) cloud B.  The features are invariant to translations
and to rotations about Z (see ``planar.horizontal_frame`` for how the caging zones are
oriented).

Use ``StabilityFeaturizer`` for many candidates on the same area: it builds a 2D k-d tree on
the area once and crops the area to each candidate's neighbourhood.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from placer_core.features.caging import polar_height_features, zone_features
from placer_core.features.config import MULTI_CONFIG, SINGLE_CONFIG, StabilityConfig
from placer_core.features.contact import contact_features, select_contacts, vertical_columns
from placer_core.features.histogram import histogram_features as _histogram_features
from placer_core.features.histogram import histogram_radius
from placer_core.features.planar import horizontal_frame

FloatArray = NDArray[np.float64]

SINGLE_FAMILIES: dict[str, slice] = SINGLE_CONFIG.families()
"""Slices of the 145 single-object features: contact (12), caging (37), histogram (96)."""

MULTI_FAMILIES: dict[str, slice] = MULTI_CONFIG.families()
"""Slices of the 178 multi-object stability features: contact (12), caging (4), histogram (162)."""


def _check_cloud(points: ArrayLike, name: str, allow_empty: bool) -> FloatArray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        if allow_empty and arr.size == 0:
            return np.zeros((0, 3))
        raise ValueError(f"placer_core/features/stability.py: {name}: expected shape (N, 3), got {arr.shape}")
    if not allow_empty and len(arr) == 0:
        raise ValueError(f"placer_core/features/stability.py: {name}: empty point cloud")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"placer_core/features/stability.py: {name}: contains NaN or infinite values")
    return arr


class StabilityFeaturizer:
    """Stability features of many candidate placements on one placing area.

    Args:
        area_points: the area's cloud B (M, 3), world frame (may be empty).
        config: ``SINGLE_CONFIG`` (145 features, the default) or ``MULTI_CONFIG`` (178).
    """

    def __init__(self, area_points: ArrayLike, config: StabilityConfig = SINGLE_CONFIG) -> None:
        self.config = config
        self.area = _check_cloud(area_points, "area_points", allow_empty=True)
        self._tree = cKDTree(self.area[:, :2]) if len(self.area) else None
        self.families = config.families()
        self.n_features = config.n_features()

    def _ball(self, xy: FloatArray, radius: float) -> FloatArray:
        """Area points (K, 3) within ``radius`` of ``xy`` (2,) horizontally."""
        if self._tree is None:
            return np.zeros((0, 3))
        idx = self._tree.query_ball_point(xy, radius)
        return self.area[np.asarray(idx, dtype=np.intp)]

    def features(self, obj_points: ArrayLike) -> FloatArray:
        """Features (n_features,) of the object cloud O' (N, 3), world frame, at its candidate pose."""
        cfg = self.config
        obj = _check_cloud(obj_points, "obj_points", allow_empty=False)
        cxy = obj[:, :2].mean(axis=0)
        rho_max = float(np.max(np.linalg.norm(obj[:, :2] - cxy, axis=1)))
        # Crop once: the histogram cylinder and the scaled caging box both fit in this disc.
        crop_r = max(histogram_radius(obj, cfg), cfg.cage_scale * np.sqrt(2.0) * rho_max,
                     rho_max + cfg.column_radius) + 1e-9
        area = self._ball(cxy, crop_r)

        cols = vertical_columns(obj, area, cfg)
        contacts = select_contacts(cols.gap, cfg)
        f_contact = contact_features(obj, area, cols, contacts, cfg)

        if len(contacts):
            centre = area[contacts[np.argmin(area[contacts, 2])]]
        else:
            centre = obj[np.argmin(obj[:, 2])]
        h_obj = float(np.ptp(obj[:, 2]))
        cyl_r = float(np.max(np.linalg.norm(obj[:, :2] - centre[:2], axis=1))) + 1e-9
        cyl = self._ball(centre[:2], cyl_r)
        cyl = cyl[(cyl[:, 2] >= centre[2] - h_obj - 1e-9) & (cyl[:, 2] <= centre[2] + 2 * h_obj + 1e-9)]
        f_polar = polar_height_features(obj, cyl, centre, cfg.polar_nr, cfg.polar_ntheta)

        parts = [f_contact]
        if cfg.full_caging:
            z0, z1 = obj[:, 2].min(), obj[:, 2].max()
            zc, za = 0.5 * (z0 + z1), max(0.5 * (z1 - z0), cfg.min_half_extent)
            near = area[np.abs(area[:, 2] - zc) <= cfg.cage_scale * za]
            near = near[np.linalg.norm(near[:, :2] - cxy, axis=1) <= cfg.cage_scale * rho_max]
            e2, e3 = horizontal_frame(obj[:, :2], near[:, :2], cxy, cfg.isotropy_ratio)
            basis = np.array([[e2[0], e3[0], 0.0], [e2[1], e3[1], 0.0], [0.0, 0.0, 1.0]])
            parts.append(zone_features(obj @ basis, area @ basis, cfg))
        parts.append(f_polar)
        parts.append(_histogram_features(obj, area, cfg))
        out = np.concatenate(parts)
        return np.nan_to_num(out, nan=0.0, posinf=cfg.no_contact_distance, neginf=-cfg.no_contact_distance)

    def batch(self, obj_points_local: ArrayLike, world2obj: ArrayLike) -> FloatArray:
        """Features of one object at many candidate poses.

        Args:
            obj_points_local: the object's cloud (N, 3) in its own frame.
            world2obj: candidate poses (K, 4, 4), the object's pose in the world.

        Returns:
            (K, n_features) float64.
        """
        local = _check_cloud(obj_points_local, "obj_points_local", allow_empty=False)
        poses = np.asarray(world2obj, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise ValueError(f"placer_core/features/stability.py: world2obj: expected (K, 4, 4), got {poses.shape}")
        out = np.empty((len(poses), self.n_features))
        for i, T in enumerate(poses):
            out[i] = self.features(local @ T[:3, :3].T + T[:3, 3])
        return out

    def batch_clouds(self, obj_clouds: list[FloatArray]) -> FloatArray:
        """Features (K, n_features) of K object clouds (each (N_k, 3), world frame)."""
        out = np.empty((len(obj_clouds), self.n_features))
        for i, cloud in enumerate(obj_clouds):
            out[i] = self.features(cloud)
        return out


def single_features(obj_points: ArrayLike, area_points: ArrayLike) -> FloatArray:
    """The paper's 145 single-object stability features.

    Args:
        obj_points: the object's cloud O' (N, 3), world frame, at the candidate pose.
        area_points: the placing area's cloud B (M, 3), world frame.

    Returns:
        (145,) float64; ``SINGLE_FAMILIES`` gives the contact / caging / histogram slices.
    """
    return StabilityFeaturizer(area_points, SINGLE_CONFIG).features(obj_points)


def multi_stability_features(obj_points: ArrayLike, base_points: ArrayLike) -> FloatArray:
    """The paper's 178 multi-object stability features (contact 12, caging 4, histogram 162).

    Args:
        obj_points: the object's cloud O' (N, 3), world frame, at the candidate pose.
        base_points: the base's cloud (M, 3), world frame: an area or another object.

    Returns:
        (178,) float64; ``MULTI_FAMILIES`` gives the slices.
    """
    return StabilityFeaturizer(base_points, MULTI_CONFIG).features(obj_points)
