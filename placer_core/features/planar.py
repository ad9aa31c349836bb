"""Planar (XY) geometry used by the stability features: hulls, distances, frames.

All inputs are XY coordinates (K, 2) in the world frame unless stated.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

FloatArray = NDArray[np.float64]


def hull_polygon(xy: FloatArray) -> FloatArray | None:
    """Counter-clockwise vertices (V, 2) of the 2D convex hull of ``xy`` (K, 2), or None.

    None means the points span no area (fewer than 3, or collinear / coincident).
    """
    if len(xy) < 3:
        return None
    try:
        hull = ConvexHull(xy)
    except QhullError:
        return None
    if hull.volume <= 1e-14:
        return None
    return xy[hull.vertices]  # scipy gives 2D hull vertices counter-clockwise


def polygon_area(poly: FloatArray | None) -> float:
    """Area of a simple polygon (V, 2) given in order; 0 for None."""
    if poly is None:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _point_segments_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    """Smallest distance from point p (2,) to the segments a[i]-b[i] (S, 2)."""
    ab = b - a
    denom = np.einsum("ij,ij->i", ab, ab)
    t = np.where(denom > 0, np.einsum("ij,ij->i", p - a, ab) / np.where(denom > 0, denom, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(closest - p, axis=1)))


def signed_distance_to_hull(p: FloatArray, xy: FloatArray, poly: FloatArray | None = None) -> float:
    """Signed distance from ``p`` (2,) to the boundary of the convex hull of ``xy`` (K, 2).

    Positive inside the hull, negative outside.  A degenerate hull (a point or a segment)
    has no inside: the distance to it is returned negated.  ``xy`` must be non-empty.
    ``poly`` may pass ``hull_polygon(xy)`` if already computed.
    """
    if poly is None:
        poly = hull_polygon(xy)
    if poly is None:
        if len(xy) == 1:
            return -float(np.linalg.norm(xy[0] - p))
        # The hull is (numerically) a segment: between the extreme points of the main axis.
        c = xy.mean(axis=0)
        _, _, vt = np.linalg.svd(xy - c, full_matrices=False)
        s = (xy - c) @ vt[0]
        a, b = xy[np.argmin(s)], xy[np.argmax(s)]
        return -_point_segments_distance(p, a[None], b[None])
    a, b = poly, np.roll(poly, -1, axis=0)
    dist = _point_segments_distance(p, a, b)
    edge = b - a
    cross = edge[:, 0] * (p[1] - a[:, 1]) - edge[:, 1] * (p[0] - a[:, 0])
    inside = bool(np.all(cross >= 0.0))
    return dist if inside else -dist


def _major_axis(xy: FloatArray, isotropy_ratio: float) -> FloatArray | None:
    """Unit major principal axis (2,) of ``xy`` (K, 2), or None if near-isotropic."""
    if len(xy) < 2:
        return None
    d = xy - xy.mean(axis=0)
    w, v = np.linalg.eigh(d.T @ d / len(xy))
    if w[1] <= 1e-14 or w[0] / w[1] > isotropy_ratio:
        return None
    return v[:, 1]


def _skew_sign(xy: FloatArray, axis: FloatArray) -> float:
    """Sign (+1, -1, or 0 if negligible) of the third moment of ``xy`` (K, 2) along ``axis``."""
    if len(xy) < 3:
        return 0.0
    s = (xy - xy.mean(axis=0)) @ axis
    sd = float(np.sqrt(np.mean(s * s)))
    m3 = float(np.mean(s**3))
    if sd <= 1e-12 or abs(m3) <= 1e-6 * sd**3:
        return 0.0
    return 1.0 if m3 > 0 else -1.0


def horizontal_frame(obj_xy: FloatArray, area_xy: FloatArray, centre: FloatArray,
                     isotropy_ratio: float) -> tuple[FloatArray, FloatArray]:
    """Rotation-invariant horizontal directions e2, e3 (2,) each, for the caging zones.

    The paper's zones are aligned with the world axes, which is not invariant to a rotation
    about Z; we align them with the scene instead.  ``e2`` is the major principal axis of the
    object's XY projection; if that projection is near-isotropic (variance ratio above
    ``isotropy_ratio``: round objects), the major axis of the nearby area points' XY is used;
    if that is isotropic too, the direction from ``centre`` to the farthest area point; else the
    world X axis.  The sign of ``e2`` makes the object's third moment along it positive (or the
    area's if the object's is negligible).  ``e3 = Z x e2`` (right-handed about gravity).

    Args:
        obj_xy: object points (N, 2), world XY.
        area_xy: nearby area points (M, 2), world XY (may be empty).
        centre: the object's XY centroid (2,).
        isotropy_ratio: see above.

    Returns:
        e2, e3: orthonormal (2,) unit vectors in world XY.
    """
    axis = _major_axis(obj_xy, isotropy_ratio)
    if axis is None:
        axis = _major_axis(area_xy, isotropy_ratio)
    if axis is None and len(area_xy):
        off = area_xy - centre
        r = np.einsum("ij,ij->i", off, off)
        i = int(np.argmax(r))
        if r[i] > 1e-12:
            axis = off[i] / np.sqrt(r[i])
    if axis is None:
        axis = np.array([1.0, 0.0])
    sign = _skew_sign(obj_xy, axis) or _skew_sign(area_xy, axis) or 1.0
    e2 = sign * axis
    e3 = np.array([-e2[1], e2[0]])
    return e2, e3
