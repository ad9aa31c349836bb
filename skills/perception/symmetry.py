"""Rotational symmetries of a model cloud, for symmetry-aware rotation errors (scoring only).

A cylinder registered 40 degrees off about its axis, or a box flipped by 180 degrees, is a
correct registration: every point of the model lands on the model.  Scoring therefore takes
the rotation error modulo the model's own symmetries, detected here from its cloud: the 24
axis-aligned rotations of the canonical frame that map the model onto itself, and a
continuous symmetry axis (X, Y or Z) when rotations by arbitrary angles about it do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from placer_core.geometry import FloatArray, axis_aligned_rotations, check_points
from skills.perception.clouds import nearest_distances, voxel_down


@dataclass(frozen=True)
class Symmetry:
    """Symmetries of a model in its canonical frame.

    Attributes:
        discrete: (3, 3) rotations S (identity first) with ``S @ model == model``.
        axis: (3,) unit axis of a continuous rotational symmetry, or None.
    """

    discrete: tuple[FloatArray, ...]
    axis: FloatArray | None


def _maps_onto(P: FloatArray, R: FloatArray, tol: float) -> bool:
    return float(np.mean(nearest_distances(P @ R.T, P))) < tol


def _axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def detect_symmetry(points: ArrayLike, tol: float = 0.002, voxel: float = 0.003) -> Symmetry:
    """Detect the symmetries of a model cloud (M, 3) given in its canonical (bbox-centred) frame.

    Args:
        points: model surface points, canonical object frame.
        tol: mean nearest-neighbour distance (m) below which a rotation maps the model onto itself.
        voxel: downsampling before the test (m).
    """
    P, _ = voxel_down(check_points(points), None, voxel)
    P = P - (P.min(axis=0) + P.max(axis=0)) / 2
    discrete = [np.eye(3)] + [R for R in axis_aligned_rotations()
                              if not np.allclose(R, np.eye(3)) and _maps_onto(P, R, tol)]
    axis = None
    for a in np.eye(3):
        if all(_maps_onto(P, _axis_rotation(a, ang), tol) for ang in (0.55, 1.3, 2.3)):
            axis = a.copy()
            break
    return Symmetry(tuple(discrete), axis)


def rotation_error_deg(R_est: ArrayLike, R_gt: ArrayLike, symmetry: Symmetry | None = None) -> float:
    """Rotation error (deg) between an estimated and a true object rotation (3, 3), modulo symmetry.

    Both are rotations of the object frame in a common parent frame (e.g. ``hand2obj[:3, :3]``).
    """
    Re, Rg = np.asarray(R_est, dtype=np.float64), np.asarray(R_gt, dtype=np.float64)
    sym = symmetry or Symmetry((np.eye(3),), None)
    best = np.inf
    for S in sym.discrete:
        G = Rg @ S
        if sym.axis is None:
            c = (np.trace(Re.T @ G) - 1.0) / 2.0
        else:
            c = float(np.dot(Re @ sym.axis, G @ sym.axis))
        best = min(best, float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))))
    return best
