"""Supporting-contact features (paper section "Features", 12 values).

Frames: every array is in the world frame, Z up.  ``obj`` is the object's cloud O' already at
the candidate pose, ``area`` the (cropped) placing-area cloud B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from placer_core.features.config import StabilityConfig
from placer_core.features.planar import hull_polygon, polygon_area, signed_distance_to_hull

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

CONTACT_NAMES = (
    "falling_distance", "var_xy", "var_z", "eig1", "eig2", "eig3", "eig2_over_eig1", "eig3_over_eig2",
    "com_to_contact_hull", "contact_over_object_hull_area", "frac_obj_below_area", "frac_obj_above_area",
)


@dataclass(frozen=True)
class Columns:
    """Vertical relations between area and object points within a horizontal column radius.

    Attributes:
        gap: (M,) for each area point, the vertical distance c_t up to the lowest object point
            in its column (object points down to ``penetration_tol`` below it count; negative
            means interpenetration); +inf if no object point is above it.
        obj_above: (N,) object point has an area point in its column at or below it
            (within ``contact_tie_tol``): the object is above the area there.
        obj_below: (N,) object point has an area point in its column higher than it by more
            than ``contact_tie_tol``: the object is below the area there.
    """

    gap: FloatArray
    obj_above: BoolArray
    obj_below: BoolArray


def vertical_columns(obj: FloatArray, area: FloatArray, cfg: StabilityConfig,
                     obj_tree: cKDTree | None = None) -> Columns:
    """Pair area and object points whose horizontal distance is below ``cfg.column_radius``.

    Args:
        obj: object points (N, 3), world frame.
        area: area points (M, 3), world frame.
        cfg: parameters.
        obj_tree: optional prebuilt cKDTree on ``obj[:, :2]``.
    """
    n, m = len(obj), len(area)
    gap = np.full(m, np.inf)
    above = np.zeros(n, dtype=bool)
    below = np.zeros(n, dtype=bool)
    if n == 0 or m == 0:
        return Columns(gap, above, below)
    otree = obj_tree if obj_tree is not None else cKDTree(obj[:, :2])
    atree = cKDTree(area[:, :2])
    pairs = atree.sparse_distance_matrix(otree, cfg.column_radius, output_type="ndarray")
    if len(pairs) == 0:
        return Columns(gap, above, below)
    ti, oj = pairs["i"].astype(np.intp), pairs["j"].astype(np.intp)
    dz = obj[oj, 2] - area[ti, 2]
    ok = dz >= -cfg.penetration_tol
    np.minimum.at(gap, ti[ok], dz[ok])
    above[oj[dz >= -cfg.contact_tie_tol]] = True
    below[oj[dz < -cfg.contact_tie_tol]] = True
    return Columns(gap, above, below)


def select_contacts(gap: FloatArray, cfg: StabilityConfig) -> NDArray[np.intp]:
    """Indices of the supporting contacts among the area points.

    The ``contact_fraction`` (5%) of area points under the object with the smallest vertical
    gap (at least ``min_contacts``), plus every point tied with the falling distance within
    ``contact_tie_tol``.  Empty if no area point lies under the object.
    """
    under = np.flatnonzero(np.isfinite(gap))
    if len(under) == 0:
        return under
    g = gap[under]
    k = min(len(under), max(cfg.min_contacts, math.ceil(cfg.contact_fraction * len(under))))
    kth = np.partition(g, k - 1)[k - 1]
    keep = (g <= kth) | (g <= g.min() + cfg.contact_tie_tol)
    return under[keep]


def dilated_hull_area(xy: FloatArray, r: float) -> float:
    """Area of the XY convex hull of ``xy`` (N, 2) grown by ``r`` (Steiner: A + P r + pi r^2).

    Contacts are the area points within ``r`` (the column radius) of the object horizontally,
    so their hull is compared with the object's hull grown by the same ``r``; a flat support
    under the whole object then gives a ratio near 1, as the paper's S_con / S_obj intends.
    """
    poly = hull_polygon(xy)
    if poly is None:
        if len(xy) < 2:
            return float(np.pi * r * r)
        length = float(np.ptp((xy - xy.mean(axis=0)) @ np.linalg.svd(xy - xy.mean(axis=0))[2][0]))
        return 2.0 * r * length + float(np.pi * r * r)
    perimeter = float(np.sum(np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)))
    return polygon_area(poly) + perimeter * r + float(np.pi * r * r)


def _ratio(a: float, b: float) -> float:
    return a / b if b > 1e-15 else 0.0


def contact_features(obj: FloatArray, area: FloatArray, cols: Columns, contacts: NDArray[np.intp],
                     cfg: StabilityConfig) -> FloatArray:
    """The 12 supporting-contact features.

    Order (CONTACT_NAMES): falling distance min c_i; XY variance (1/k) sum |x'_i - mean|^2 (the
    two horizontal variances summed, so it is invariant to rotation about Z); Z variance; the
    covariance eigenvalues l1 >= l2 >= l3 of the contacts and l2/l1, l3/l2; the signed distance
    from the object's centroid (XY) to the boundary of the contacts' XY convex hull (positive
    inside, negative outside: the paper's distance with a side); the contact-hull / object-hull
    XY area ratio (object hull grown by the column radius, see ``dilated_hull_area``; capped at
    10); the fractions of object points below and above the area.

    With no contact: falling distance ``no_contact_distance``, COM distance its negative, the
    spread features and the area ratio 0.  Zero denominators give ratio 0.

    Args:
        obj: object points (N, 3), world frame.
        area: area points (M, 3), world frame.
        cols: ``vertical_columns(obj, area)``.
        contacts: ``select_contacts(cols.gap)`` (indices into ``area``).
        cfg: parameters.

    Returns:
        (12,) float64.
    """
    f = np.zeros(12)
    n = max(len(obj), 1)
    f[10] = cols.obj_below.sum() / n
    f[11] = cols.obj_above.sum() / n
    if len(contacts) == 0:
        f[0] = cfg.no_contact_distance
        f[8] = -cfg.no_contact_distance
        return f
    x = area[contacts]
    f[0] = float(cols.gap[contacts].min())
    d = x - x.mean(axis=0)
    f[1] = float(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2))
    f[2] = float(np.mean(d[:, 2] ** 2))
    lam = np.clip(np.linalg.eigvalsh(d.T @ d / len(x))[::-1], 0.0, None)
    f[3:6] = lam
    f[6] = _ratio(lam[1], lam[0])
    f[7] = _ratio(lam[2], lam[1])
    centroid_xy = obj[:, :2].mean(axis=0)
    poly = hull_polygon(x[:, :2])
    f[8] = signed_distance_to_hull(centroid_xy, x[:, :2], poly)
    s_con = polygon_area(poly)
    f[9] = min(_ratio(s_con, dilated_hull_area(obj[:, :2], cfg.column_radius)), 10.0)
    return f
