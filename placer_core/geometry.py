"""Rigid transforms and rotations with explicit frames (pytransform3d naming).

A transform named ``A2B`` is a (4, 4) float64 homogeneous matrix: the pose of frame B
expressed in frame A, so it maps points given in B into A: ``p_A = A2B @ p_B``.  This is the
robotics "parent2child" reading the project uses everywhere (``world2base`` is the base pose
in the world, ``hand2obj`` the held object's pose in the hand).  Quaternions are (x, y, z, w),
pybullet's order, unless a name says otherwise.
"""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def check_points(points: ArrayLike, name: str = "points") -> FloatArray:
    """Return ``points`` as a finite (N, 3) float64 array or raise ValueError."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def check_transform(A2B: ArrayLike, name: str = "transform") -> FloatArray:
    """Return ``A2B`` as a valid (4, 4) rigid transform or raise ValueError.

    Args:
        A2B: homogeneous matrix, shape (4, 4).
        name: what to call it in the error message.
    """
    T = np.asarray(A2B, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"{name}: expected shape (4, 4), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: rotation part is not orthonormal with det +1")
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name}: last row must be [0, 0, 0, 1], got {T[3]}")
    return T


def transform_from(R: ArrayLike, p: ArrayLike) -> FloatArray:
    """Build a (4, 4) transform from rotation (3, 3) and translation (3,)."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=np.float64)
    T[:3, 3] = np.asarray(p, dtype=np.float64)
    return T


def invert_transform(A2B: ArrayLike) -> FloatArray:
    """Return B2A for a rigid transform A2B (the inverse pose)."""
    T = np.asarray(A2B, dtype=np.float64)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def transform_points(A2B: ArrayLike, points_B: ArrayLike) -> FloatArray:
    """Map (N, 3) points given in frame B into frame A (``p_A = A2B @ p_B``)."""
    T = np.asarray(A2B, dtype=np.float64)
    P = np.asarray(points_B, dtype=np.float64)
    return P @ T[:3, :3].T + T[:3, 3]


def quat_to_matrix(q_xyzw: ArrayLike) -> FloatArray:
    """Rotation matrix (3, 3) from a unit quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=np.float64) / np.linalg.norm(q_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (3, 3), w >= 0."""
    M = np.asarray(R, dtype=np.float64)
    tr = np.trace(M)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(M[2, 1] - M[1, 2]) / s, (M[0, 2] - M[2, 0]) / s, (M[1, 0] - M[0, 1]) / s, 0.25 * s]
    elif M[0, 0] > M[1, 1] and M[0, 0] > M[2, 2]:
        s = 2.0 * np.sqrt(1.0 + M[0, 0] - M[1, 1] - M[2, 2])
        q = [0.25 * s, (M[0, 1] + M[1, 0]) / s, (M[0, 2] + M[2, 0]) / s, (M[2, 1] - M[1, 2]) / s]
    elif M[1, 1] > M[2, 2]:
        s = 2.0 * np.sqrt(1.0 + M[1, 1] - M[0, 0] - M[2, 2])
        q = [(M[0, 1] + M[1, 0]) / s, 0.25 * s, (M[1, 2] + M[2, 1]) / s, (M[0, 2] - M[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + M[2, 2] - M[0, 0] - M[1, 1])
        q = [(M[0, 2] + M[2, 0]) / s, (M[1, 2] + M[2, 1]) / s, 0.25 * s, (M[1, 0] - M[0, 1]) / s]
    qa = np.asarray(q)
    qa /= np.linalg.norm(qa)
    return qa if qa[3] >= 0 else -qa


def rot_x(a: float) -> FloatArray:
    """Rotation about X by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(a: float) -> FloatArray:
    """Rotation about Y by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(a: float) -> FloatArray:
    """Rotation about Z by ``a`` radians."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def yaw_of(R: ArrayLike) -> float:
    """Heading in radians (-pi, pi] of a rotation about world z: the angle of its x axis in the XY plane.

    ``R`` is a (3, 3) rotation or a (4, 4) pose (its rotation is read). For a tilted rotation
    this is the heading of its x axis's projection, what a base pose or a resting object's
    turn means; undefined (0) when x points straight up or down.
    """
    A = np.asarray(R, dtype=np.float64)
    if A.shape not in ((3, 3), (4, 4)):
        raise ValueError(f"yaw_of: expected a (3, 3) rotation or (4, 4) pose, got shape {A.shape}")
    return float(np.arctan2(A[1, 0], A[0, 0]))


def rotation_angle(R_a: ArrayLike, R_b: ArrayLike) -> float:
    """Angle in radians of the relative rotation between two (3, 3) rotations."""
    Rr = np.asarray(R_a).T @ np.asarray(R_b)
    return float(np.arccos(np.clip((np.trace(Rr) - 1.0) / 2.0, -1.0, 1.0)))


@lru_cache(maxsize=1)
def axis_aligned_rotations() -> tuple[FloatArray, ...]:
    """The 24 proper rotations that map coordinate axes onto coordinate axes."""
    out: list[FloatArray] = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            R = np.zeros((3, 3))
            for i, (j, s) in enumerate(zip(perm, signs, strict=True)):
                R[i, j] = s
            if np.linalg.det(R) > 0:
                out.append(R)
    return tuple(out)


def random_rotation(rng: np.random.Generator) -> FloatArray:
    """A rotation drawn uniformly from SO(3) (Shoemake's method)."""
    u1, u2, u3 = rng.random(3)
    q = np.array(
        [
            np.sqrt(1 - u1) * np.sin(2 * np.pi * u2),
            np.sqrt(1 - u1) * np.cos(2 * np.pi * u2),
            np.sqrt(u1) * np.sin(2 * np.pi * u3),
            np.sqrt(u1) * np.cos(2 * np.pi * u3),
        ]
    )
    return quat_to_matrix(q)


def axis_angle_to_up(world2obj_R: ArrayLike, axis: str = "z") -> float:
    """Angle in degrees between an object axis (rotated into the world) and world +Z.

    Args:
        world2obj_R: (3, 3) rotation of the object frame in the world.
        axis: which canonical axis of the object, "x", "y" or "z".
    """
    idx = {"x": 0, "y": 1, "z": 2}[axis]
    v = np.asarray(world2obj_R, dtype=np.float64)[:, idx]
    return float(np.degrees(np.arccos(np.clip(v[2] / np.linalg.norm(v), -1.0, 1.0))))
