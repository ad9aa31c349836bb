"""Z-radial histogram features (paper section "Features", n_z x n_rho bins, object and area).

Frames: arrays in the world frame, Z up.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from placer_core.features.config import StabilityConfig

FloatArray = NDArray[np.float64]


def histogram_frame(obj: FloatArray, cfg: StabilityConfig) -> tuple[FloatArray, float, float, float]:
    """Centre and bin sizes of the z-radial histogram.

    The cylinder is centred horizontally at the object's centroid; it has radius
    rho_max * n_rho / (n_rho - 2) and height h_O * n_z / (n_z - 2) as in the paper.  Vertically it
    is centred on the middle of the object's Z extent (not the centroid's height), so that the
    object fills exactly the n_z - 2 middle rows, one margin row below and one above.

    Returns:
        centre (3,) [centroid x, centroid y, mid-height], radial bin width, z bin height, and the
        cylinder's bottom z.
    """
    cxy = obj[:, :2].mean(axis=0)
    rho_max = max(float(np.max(np.linalg.norm(obj[:, :2] - cxy, axis=1))), 1e-6)
    z0, z1 = float(obj[:, 2].min()), float(obj[:, 2].max())
    h = max(z1 - z0, 1e-6)
    dr = rho_max / (cfg.hist_nrho - 2)
    dz = h / (cfg.hist_nz - 2)
    return np.array([cxy[0], cxy[1], 0.5 * (z0 + z1)]), dr, dz, z0 - dz


def counts(points: FloatArray, centre: FloatArray, dr: float, dz: float, bottom: float,
           cfg: StabilityConfig) -> FloatArray:
    """Point counts (n_z * n_rho,) per cell, row-major with z (bottom up) then rho (inside out).

    Points outside the cylinder are not counted.  Bins are half-open [lo, hi), except that
    the object's outer radius and top height close the object's cells.
    """
    rho = np.linalg.norm(points[:, :2] - centre[:2], axis=1)
    ir = np.floor(rho / dr).astype(np.intp)
    iz = np.floor((points[:, 2] - bottom) / dz).astype(np.intp)
    # The object's own extent is closed: its boundary points stay in the object's cells even
    # with rounding (rho_max lands in the last object ring, the bottom and top in the object rows).
    eps = 1e-9
    inner_r = (rho <= dr * (cfg.hist_nrho - 2) * (1 + eps))
    ir[inner_r] = np.minimum(ir[inner_r], cfg.hist_nrho - 3)
    z0, z1 = bottom + dz, bottom + dz * (cfg.hist_nz - 1)
    in_z = (points[:, 2] >= z0 - eps * dz) & (points[:, 2] <= z1 + eps * dz)
    iz[in_z] = np.clip(iz[in_z], 1, cfg.hist_nz - 2)
    ok = (ir >= 0) & (ir < cfg.hist_nrho) & (iz >= 0) & (iz < cfg.hist_nz)
    return np.bincount(iz[ok] * cfg.hist_nrho + ir[ok], minlength=cfg.hist_nz * cfg.hist_nrho).astype(np.float64)


def histogram_features(obj: FloatArray, area: FloatArray, cfg: StabilityConfig) -> FloatArray:
    """Object histogram, area histogram, and (if ``cfg.hist_ratio``) their ratio.

    The ratio is (object count) / (area count) per cell, capped at ``hist_ratio_cap``; a cell
    with object points but no area point reports the cap, an empty cell 0.  With
    ``hist_normalise`` both count histograms are divided by the object's point count.

    Args:
        obj: object points (N, 3), world frame, N >= 1.
        area: area points (M, 3), world frame (should contain every point in the cylinder).
        cfg: parameters.

    Returns:
        (2 or 3) * n_z * n_rho float64.
    """
    centre, dr, dz, bottom = histogram_frame(obj, cfg)
    ho = counts(obj, centre, dr, dz, bottom, cfg)
    ha = counts(area, centre, dr, dz, bottom, cfg)
    parts = [ho, ha]
    if cfg.hist_ratio:
        cap = cfg.hist_ratio_cap
        ratio = np.where(ha > 0, np.minimum(ho / np.maximum(ha, 1.0), cap), np.where(ho > 0, cap, 0.0))
        parts.append(ratio)
    if cfg.hist_normalise:
        parts[0] = ho / len(obj)
        parts[1] = ha / len(obj)
    return np.concatenate(parts)


def histogram_radius(obj: FloatArray, cfg: StabilityConfig) -> float:
    """Radius (m) of the histogram cylinder around the object's XY centroid."""
    centre, dr, _, _ = histogram_frame(obj, cfg)
    return dr * cfg.hist_nrho
