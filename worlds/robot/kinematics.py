"""Barrett WAM kinematics in numpy: standard DH forward kinematics, Jacobian, DLS inverse kinematics.

DH convention (Spong, "standard"): ``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i``. Parameters from the WAM User's Manual D1001 Table 5; limits from Table 6.
``fk`` returns ``shoulder2flange`` (DH frame 0 -> frame 7) unless a base and tool are given.
"""

from __future__ import annotations

import numpy as np

from worlds.robot.interface import FloatArray, IKResult

#: rows (a, alpha, d) for joints 1..7, metres / radians
WAM_DH: FloatArray = np.array([
    [0.0, -np.pi / 2, 0.0],
    [0.0, np.pi / 2, 0.0],
    [0.045, -np.pi / 2, 0.55],
    [-0.045, np.pi / 2, 0.0],
    [0.0, -np.pi / 2, 0.3],
    [0.0, np.pi / 2, 0.0],
    [0.0, 0.0, 0.06],
])
WAM_LOWER: FloatArray = np.array([-2.6, -2.0, -2.8, -0.9, -4.76, -1.6, -3.0])
WAM_UPPER: FloatArray = np.array([2.6, 2.0, 2.8, 3.1, 1.24, 1.6, 3.0])
#: joint speed limits used for time parameterisation, rad/s (conservative, not from the manual)
WAM_MAX_VELOCITY: FloatArray = np.array([1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0])


#: the farthest the wrist centre (joints 5-7's common point, DH frame 5's origin) gets from
#: the shoulder (frame 0's origin, where joints 1-2 meet): upper arm plus forearm, each with
#: its 4.5 cm elbow offset, m
WAM_WRIST_REACH: float = float(np.hypot(WAM_DH[2, 2], WAM_DH[2, 0]) + np.hypot(WAM_DH[4, 2], WAM_DH[3, 0]))


def wrist_centre(shoulder2tool: FloatArray, flange2tool: FloatArray | None = None) -> FloatArray:
    """(3,) wrist centre in DH frame 0 of a tool pose (4, 4, frame 0): ``d7`` back along the flange's z."""
    T = np.asarray(shoulder2tool, dtype=np.float64)
    F = T if flange2tool is None else T @ np.linalg.inv(np.asarray(flange2tool, dtype=np.float64))
    return np.asarray(F[:3, 3] - WAM_DH[6, 2] * F[:3, 2], dtype=np.float64)


def dh_transform(a: float, alpha: float, d: float, theta: float) -> FloatArray:
    """(4, 4) standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def fk_frames(q: FloatArray, dh: FloatArray = WAM_DH) -> FloatArray:
    """All DH frames in frame 0.

    Args:
        q: (7,) joint angles.
        dh: (7, 3) rows (a, alpha, d).

    Returns:
        (8, 4, 4): frames 0 (identity) .. 7 (flange), each ``shoulder2frame_i``.
    """
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (len(dh),):
        raise ValueError(f"kinematics.fk: q: expected shape ({len(dh)},), got {q.shape}")
    out = np.empty((len(dh) + 1, 4, 4))
    out[0] = np.eye(4)
    for i, (a, alpha, d) in enumerate(dh):
        out[i + 1] = out[i] @ dh_transform(a, alpha, d, q[i])
    return out


def fk(q: FloatArray, base2shoulder: FloatArray | None = None, flange2tool: FloatArray | None = None) -> FloatArray:
    """(4, 4) ``base2tool`` = base2shoulder @ shoulder2flange(q) @ flange2tool (identity defaults)."""
    T = fk_frames(q)[-1]
    if base2shoulder is not None:
        T = base2shoulder @ T
    if flange2tool is not None:
        T = T @ flange2tool
    return T


def jacobian(q: FloatArray, flange2tool: FloatArray | None = None) -> tuple[FloatArray, FloatArray]:
    """Geometric Jacobian of the tool point in frame 0.

    Returns:
        (shoulder2tool (4, 4), J (6, 7)) with rows (linear velocity, angular velocity).
    """
    F = fk_frames(q)
    T = F[-1] if flange2tool is None else F[-1] @ flange2tool
    p = T[:3, 3]
    J = np.empty((6, 7))
    axes, origins = F[:7, :3, 2], F[:7, :3, 3]
    # one vectorised cross product for the 7 joints (7 calls of np.cross were a fifth of an IK)
    J[:3] = np.cross(axes, p - origins).T
    J[3:] = axes.T
    return T, J


def _rot_error(R_cur: FloatArray, R_goal: FloatArray) -> FloatArray:
    """(3,) axis-angle vector rotating R_cur onto R_goal, in the reference frame."""
    R = R_goal @ R_cur.T
    cos = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.linalg.norm(v)
    if angle < 1e-9:
        return 0.5 * v
    if s < 1e-9:  # angle ~ pi: axis from the symmetric part
        B = (R + np.eye(3)) / 2.0
        axis = B[:, int(np.argmax(np.diag(B)))]
        return angle * axis / np.linalg.norm(axis)
    return angle * v / s


def ik(shoulder2tool: FloatArray, q0: FloatArray | None = None, flange2tool: FloatArray | None = None,
       lower: FloatArray = WAM_LOWER, upper: FloatArray = WAM_UPPER, pos_tol: float = 1e-3,
       rot_tol: float = 1e-2, max_iter: int = 200, damping: float = 0.05, restarts: int = 8,
       rng: np.random.Generator | None = None, position_only: bool = False) -> IKResult:
    """Damped-least-squares IK with joint limits (clamped), random restarts on failure.

    Args:
        shoulder2tool: (4, 4) target pose of the tool in DH frame 0.
        q0: (7,) seed (default: mid-range).
        flange2tool: (4, 4) tool offset from the flange (e.g. the palm).
        lower: (7,) lower joint limits.
        upper: (7,) upper joint limits.
        pos_tol: position tolerance for success, m.
        rot_tol: orientation tolerance for success, rad.
        max_iter: iterations per attempt.
        damping: DLS lambda (adapted per step: grows near singularities).
        restarts: extra attempts from random seeds (seeded by ``rng``, default seed 0).
        rng: random generator for the restarts.
        position_only: ignore the orientation.

    Returns:
        The best :class:`IKResult` found.
    """
    goal = np.asarray(shoulder2tool, dtype=np.float64)
    rng = rng if rng is not None else np.random.default_rng(0)
    seed = np.clip(np.zeros(7) if q0 is None else np.asarray(q0, dtype=np.float64), lower, upper)
    if not position_only:
        # a wrist centre beyond the stretched arm has no solution: fail at once, not after
        # every restart has run out (9 x 200 iterations, about 2 s: the navigation's reach
        # tests of base poses around a placement were mostly such failures)
        beyond = float(np.linalg.norm(wrist_centre(goal, flange2tool))) - WAM_WRIST_REACH
        if beyond > pos_tol:
            return IKResult(seed, False, beyond, 0.0, 0)
    best: IKResult | None = None
    total = 0
    w_rot = 0.0 if position_only else 0.5  # metres per radian in the weighted error
    for attempt in range(restarts + 1):
        # the caller's seed, then a neutral elbow-bent seed (away from the limits a seed near a
        # previous solution often sits on), then random ones
        if attempt == 0:
            q = seed.copy()
        elif attempt == 1:
            q = np.clip(np.array([0.0, 0.3, 0.0, 1.6, 0.0, 0.8, 0.0]), lower, upper)
        else:
            q = rng.uniform(lower, upper)
        for _ in range(max_iter):
            total += 1
            T, J = jacobian(q, flange2tool)
            e_p = goal[:3, 3] - T[:3, 3]
            e_r = _rot_error(T[:3, :3], goal[:3, :3])
            pe, re = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
            if pe < pos_tol and (position_only or re < rot_tol):
                return IKResult(q, True, pe, re, total)
            if best is None or pe + w_rot * re < best.pos_err + w_rot * best.rot_err:
                best = IKResult(q.copy(), False, pe, re, total)
            if position_only:
                Jw, e = J[:3], e_p
            else:
                Jw, e = np.vstack([J[:3], w_rot * J[3:]]), np.concatenate([e_p, w_rot * e_r])
            # step length limit keeps the linearisation honest
            n = np.linalg.norm(e)
            if n > 0.2:
                e = e * (0.2 / n)
            # damping shrinks with the error: a fixed lambda stalls the last millimetres near
            # joint limits (measured: 4-8 mm left after 1800 iterations); it still grows far away
            lam = damping * float(np.clip(10.0 * n, 0.1, 2.0))
            dq = Jw.T @ np.linalg.solve(Jw @ Jw.T + lam**2 * np.eye(len(e)), e)
            q = np.clip(q + dq, lower, upper)
    assert best is not None
    return IKResult(best.q, False, best.pos_err, best.rot_err, total)
