"""Caging features (paper section "Features": 9 max heights, 12 distances, n_r x n_theta polar).

Frames: arrays in the world frame, Z up.  The zones live in a horizontal frame (e2, e3) chosen
by ``planar.horizontal_frame`` so that the features are invariant to rotation about Z.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from placer_core.features.config import StabilityConfig

FloatArray = NDArray[np.float64]


def _zone_index(t: FloatArray, c: float, a: float, cfg: StabilityConfig) -> NDArray[np.intp]:
    """Zone 0 / 1 / 2 (low / centre / high side) of coordinates ``t`` along one axis; -1 outside."""
    edges = np.array([c - cfg.cage_scale * a, c - cfg.cage_centre_scale * a,
                      c + cfg.cage_centre_scale * a, c + cfg.cage_scale * a])
    idx = np.searchsorted(edges, t, side="right") - 1
    idx[(t < edges[0]) | (t > edges[3])] = -1
    idx[t == edges[3]] = 2
    return idx


def zone_features(obj_uvz: FloatArray, area_uvz: FloatArray, cfg: StabilityConfig) -> FloatArray:
    """The 9 region max heights and the 12 directional distances of the 3 x 3 x 3 zones.

    The space is the object's bounding box in the (e2, e3, Z) frame scaled by ``cage_scale``
    (1.6) about its centre, split so that the centre zone is the box scaled by
    ``cage_centre_scale`` (1.05).  Half extents are floored at ``min_half_extent``.

    Heights (9, regions j along e2 and k along e3, each in -, 0, + order, row-major j then k):
    the highest area point of the region (all three levels) minus the object's lowest point.
    An empty region reports the bottom of the space, ``-(cage_scale - 1) * a_z``.

    Distances (12, levels i bottom to top, each [d_i1, d_i2, d_i3, d_i4] as in the paper's
    equation): d_i1 = min_o e2.p_o - max_t e2.x_t over the -e2 slab of level i, d_i2 the mirror
    on the +e2 slab, d_i3 / d_i4 the same along e3.  An empty slab reports the outer edge of the
    space, ``(cage_scale - 1) * a``.

    Args:
        obj_uvz: object points (N, 3) as (e2.p, e3.p, z), N >= 1.
        area_uvz: area points (M, 3) in the same coordinates.
        cfg: parameters.

    Returns:
        (21,) float64: 9 heights then 12 distances.
    """
    lo, hi = obj_uvz.min(axis=0), obj_uvz.max(axis=0)
    c = 0.5 * (lo + hi)
    a = np.maximum(0.5 * (hi - lo), cfg.min_half_extent)
    lo, hi = c - a, c + a
    margin = (cfg.cage_scale - 1.0) * a
    f = np.empty(21)
    ju = _zone_index(area_uvz[:, 0], c[0], a[0], cfg)
    kv = _zone_index(area_uvz[:, 1], c[1], a[1], cfg)
    iz = _zone_index(area_uvz[:, 2], c[2], a[2], cfg)
    inside = (ju >= 0) & (kv >= 0) & (iz >= 0)
    ju, kv, iz, pts = ju[inside], kv[inside], iz[inside], area_uvz[inside]

    heights = np.full(9, -np.inf)
    np.maximum.at(heights, ju * 3 + kv, pts[:, 2])
    f[:9] = np.where(np.isfinite(heights), heights - lo[2], -margin[2])

    # max over each (level, slab) of the coordinate into the object, per side.
    for i in range(3):
        lev = iz == i
        for s, (axis_idx, zone, side) in enumerate(((0, 0, 1.0), (0, 2, -1.0), (1, 0, 1.0), (1, 2, -1.0))):
            zone_idx = ju if axis_idx == 0 else kv
            sel = lev & (zone_idx == zone)
            if not np.any(sel):
                f[9 + 4 * i + s] = margin[axis_idx]
                continue
            t = pts[sel, axis_idx]
            # side +1: e2.(p - x) minimised = lo - max x; side -1: -e2.(p - x) = min x - hi.
            f[9 + 4 * i + s] = lo[axis_idx] - t.max() if side > 0 else t.min() - hi[axis_idx]
    return f


def polar_height_features(obj: FloatArray, cyl_pts: FloatArray, centre: FloatArray, n_r: int,
                          n_theta: int) -> FloatArray:
    """The n_r x n_theta relative-height histogram around the lowest contact point.

    The cylinder is centred (XY) at ``centre`` with the radius that just covers the object's XY.
    Each cell reports the highest area point in it minus ``centre[2]``, over the object height.
    The azimuth origin is the highest area point in the cylinder (off its axis) and cells are
    centred on it, counter-clockwise about +Z, so the largest value is always in some h_{i,1};
    points on the axis itself go to the first azimuth cell.  Points are
    expected within [-1, 2] object heights of ``centre[2]`` (the caller crops); an empty cell
    reports -1 (the cylinder's floor).

    Args:
        obj: object points (N, 3), world frame.
        cyl_pts: area points (M, 3) near the cylinder, world frame (others are dropped here).
        centre: (3,) the lowest contact point (or the object's lowest point if none).
        n_r: radial divisions.
        n_theta: azimuthal divisions.

    Returns:
        (n_r * n_theta,) float64, radial-major: h_11..h_1T, ..., h_R1..h_RT.
    """
    h_obj = max(float(np.ptp(obj[:, 2])), 1e-6)
    radius = max(float(np.max(np.linalg.norm(obj[:, :2] - centre[:2], axis=1))), 1e-6)
    out = np.full(n_r * n_theta, -1.0)
    if len(cyl_pts) == 0:
        return out
    off = cyl_pts[:, :2] - centre[:2]
    rho = np.linalg.norm(off, axis=1)
    rel = (cyl_pts[:, 2] - centre[2]) / h_obj
    keep = (rho <= radius) & (rel >= -1.0) & (rel <= 2.0)
    if not np.any(keep):
        return out
    off, rho, rel = off[keep], rho[keep], rel[keep]
    # Points at the axis (rho ~ 0, e.g. the centre point itself) have no azimuth: cell 1.
    eps = 1e-9 * radius
    off_axis = rho > eps
    t_idx = np.zeros(len(rho), dtype=np.intp)
    if np.any(off_axis):
        top = int(np.flatnonzero(off_axis)[np.argmax(rel[off_axis])])
        theta0 = float(np.arctan2(off[top, 1], off[top, 0]))
        width = 2.0 * np.pi / n_theta
        theta = np.mod(np.arctan2(off[off_axis, 1], off[off_axis, 0]) - theta0 + 0.5 * width, 2.0 * np.pi)
        t_idx[off_axis] = np.minimum((theta / width).astype(np.intp), n_theta - 1)
    r_idx = np.minimum((rho / radius * n_r).astype(np.intp), n_r - 1)
    np.maximum.at(out, r_idx * n_theta + t_idx, rel)
    return out
