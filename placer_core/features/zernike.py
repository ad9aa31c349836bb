"""Rotation-invariant 3D Zernike descriptors (Novotni & Klein 2003), from the definition.

The shape function f is the point-sampled (density-weighted) cloud, mapped into the unit ball
about its centroid.  The moments are

    Omega_nl^m = 3 / (4 pi) * sum_i w_i * conj(Z_nl^m(x_i)),   Z_nl^m(x) = R_nl(r) Y_l^m(theta, phi),

with density-evening weights w_i summing to 1 (``density_weights``), the radial polynomials of Novotni & Klein

    R_nl(r) = sum_{v=0}^{k} q_kl^v r^{2v+l},  k = (n - l) / 2,
    q_kl^v = (-1)^k / 2^{2k} sqrt((2l + 4k + 3) / 3) C(2k, k) (-1)^v C(k, v) C(2(k+l+v)+1, 2k) / C(k+l+v, k),

and the descriptors are the norms F_nl = ||Omega_nl|| = sqrt(sum_{m=-l}^{l} |Omega_nl^m|^2) for
0 <= l <= n <= n_max with n - l even; under a rotation the (2l+1) moments of one (n, l) mix by a
unitary Wigner matrix, so F_nl is invariant.

Counting: n_max = 10 gives sum_{n=0}^{10} (floor(n/2) + 1) = 36 invariants (n = 0 included).
The paper reports 37 values per cloud; we reach 37 by appending the scale that maps the cloud
into the unit ball (its largest distance from the centroid, metres), which the scale-normalised
moments otherwise discard.
"""

from __future__ import annotations

from functools import cache
from math import comb, pi, sqrt

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.special import sph_harm_y

FloatArray = NDArray[np.float64]


def zernike_indices(n_max: int) -> list[tuple[int, int]]:
    """The (n, l) pairs with 0 <= l <= n <= n_max and n - l even, in (n, l) order."""
    return [(n, l) for n in range(n_max + 1) for l in range(n % 2, n + 1, 2)]  # noqa: E741


@cache
def _radial_coefficients(n: int, l: int) -> tuple[tuple[int, float], ...]:  # noqa: E741
    """(power, coefficient) terms of R_nl(r)."""
    k = (n - l) // 2
    out = []
    for v in range(k + 1):
        q = ((-1) ** k / 2 ** (2 * k) * sqrt((2 * l + 4 * k + 3) / 3.0) * comb(2 * k, k) * (-1) ** v * comb(k, v)
             * comb(2 * (k + l + v) + 1, 2 * k) / comb(k + l + v, k))
        out.append((2 * v + l, q))
    return tuple(out)


def density_weights(points: FloatArray, radius_fraction: float | None) -> FloatArray:
    """Weights (N,) summing to 1 that even out sampling density, invariant to rigid motions.

    Each point is weighted by 1 / (number of points within ``radius_fraction`` * R of it), R the
    largest distance from the centroid, so a cloud denser in one part (a Kinect cloud near the
    camera) does not weigh that part more.  None gives uniform weights 1 / N.
    """
    n = len(points)
    if radius_fraction is None or n < 2:
        return np.full(n, 1.0 / max(n, 1))
    c = points.mean(axis=0)
    radius = radius_fraction * float(np.linalg.norm(points - c, axis=1).max())
    if radius <= 0:
        return np.full(n, 1.0 / n)
    counts = cKDTree(points).query_ball_point(points, radius, return_length=True).astype(np.float64)
    w = 1.0 / np.maximum(counts, 1.0)
    return w / w.sum()


def zernike_descriptors(points: FloatArray, n_max: int = 10, density_radius: float | None = 0.1,
                        append_scale: bool = True) -> FloatArray:
    """3D Zernike descriptors of a cloud.

    Args:
        points: (N, 3) in any frame (the result does not depend on it: invariant to rotation and
            translation, and to scale apart from the appended scale value).
        n_max: the largest order n (10 gives 36 invariants).
        density_radius: neighbourhood for the density weights, as a fraction of the unit-ball
            radius (see ``density_weights``); None weighs every point equally.
        append_scale: append the unit-ball radius (m), giving 37 values for n_max = 10.

    Returns:
        (len(zernike_indices(n_max)) + append_scale,) float64; zeros for an empty cloud.
    """
    idx = zernike_indices(n_max)
    out = np.zeros(len(idx) + int(append_scale))
    if len(points) == 0:
        return out
    p = np.asarray(points, dtype=np.float64)
    w = density_weights(p, density_radius)
    d = p - w @ p
    r = np.linalg.norm(d, axis=1)
    scale = float(r.max())
    if append_scale:
        out[-1] = scale
    if scale <= 1e-12:
        return out
    d, r = d / scale, r / scale
    theta = np.arccos(np.clip(np.divide(d[:, 2], r, out=np.ones_like(r), where=r > 0), -1.0, 1.0))
    phi = np.arctan2(d[:, 1], d[:, 0])
    powers = np.stack([r**j for j in range(n_max + 1)])  # (n_max + 1, K)
    harm: dict[tuple[int, int], NDArray[np.complex128]] = {}
    for i, (n, l) in enumerate(idx):  # noqa: E741
        radial = sum(q * powers[j] for j, q in _radial_coefficients(n, l))
        total = 0.0
        for m in range(l + 1):
            if (l, m) not in harm:
                harm[(l, m)] = np.conj(sph_harm_y(l, m, theta, phi))
            omega = 3.0 / (4.0 * pi) * np.sum(w * radial * harm[(l, m)])
            total += (1.0 if m == 0 else 2.0) * abs(omega) ** 2  # |Omega^{-m}| = |Omega^m| for real f
        out[i] = sqrt(total)
    return out
