"""Collision-aware inverse kinematics for the place motions (pre-place, place, retreat).

Wraps the numeric DLS solver of :mod:`worlds.robot.kinematics` (pure numpy): several seeded
restarts, solutions kept only when within the joint limits and collision-free (a caller's
``is_valid``), the one closest to the current configuration returned. Straight hand motions
(the descent along the approach, the retreat) are followed by chained IK seeded from the
previous waypoint, so the joint path stays continuous.

Frames: targets are ``base2hand`` (4, 4), the palm frame in the base frame; joint vectors (7,).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from placer_core.geometry import FloatArray, invert_transform
from worlds.robot import kinematics as kin
from worlds.robot.urdf import base2shoulder, flange2hand

#: hand z pointing at the floor, hand x along the base's x
TOP_DOWN: FloatArray = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])

#: joint-space distance weights (proximal joints move more mass)
JOINT_WEIGHTS: FloatArray = np.array([2.0, 2.0, 1.5, 1.5, 1.0, 1.0, 0.5])


@dataclass(frozen=True)
class IKSolutions:
    """Outcome of :func:`solve_ik`.

    Attributes:
        q: (7,) best solution (closest collision-free one to the reference), or None.
        solutions: (S, 7) every distinct collision-free solution, closest first.
        reachable: some restart met the pose tolerances (False: no IK at all).
        in_collision: IK solutions existed but every one collided.
        seconds: wall time.
        colliding: (7,) the first IK solution that collided (to say what it hit), or None.
    """

    q: FloatArray | None
    solutions: FloatArray
    reachable: bool
    in_collision: bool
    seconds: float
    colliding: FloatArray | None = None


def joint_distance(a: FloatArray, b: FloatArray) -> float:
    """Weighted Euclidean distance between two (7,) configurations."""
    return float(np.linalg.norm(JOINT_WEIGHTS * (np.asarray(a) - np.asarray(b))))


def solve_ik(base2hand: FloatArray, q_ref: FloatArray, is_valid: Callable[[FloatArray], bool] | None = None,
             lower: FloatArray = kin.WAM_LOWER, upper: FloatArray = kin.WAM_UPPER, restarts: int = 12,
             seed: int = 0, pos_tol: float = 2e-3, rot_tol: float = 1e-2, max_solutions: int = 6,
             seeds: list[FloatArray] | None = None) -> IKSolutions:
    """Collision-free IK solutions of a palm pose, closest to ``q_ref`` first.

    Args:
        base2hand: (4, 4) target palm pose in the base frame.
        q_ref: (7,) the configuration to stay close to (also the first seed).
        is_valid: collision checker, ``q -> bool``; None: no collision check.
        lower: (7,) joint lower limits.
        upper: (7,) joint upper limits.
        restarts: random seeds tried after ``q_ref`` (and ``seeds``).
        seed: random seed of the restarts.
        pos_tol: position tolerance, m.
        rot_tol: orientation tolerance, rad.
        max_solutions: stop after this many distinct valid solutions.
        seeds: extra (7,) seeds tried first.

    Returns:
        :class:`IKSolutions`.
    """
    import time  # noqa: PLC0415

    t0 = time.perf_counter()
    goal = invert_transform(base2shoulder()) @ np.asarray(base2hand, dtype=np.float64)
    f2h = flange2hand()
    rng = np.random.default_rng(seed)
    q_ref = np.asarray(q_ref, dtype=np.float64)
    starts = [q_ref, *(seeds or [])] + [rng.uniform(lower, upper) for _ in range(restarts)]
    found: list[FloatArray] = []
    reachable = False
    colliding: FloatArray | None = None
    for s in starts:
        r = kin.ik(goal, s, flange2tool=f2h, lower=lower, upper=upper, pos_tol=pos_tol, rot_tol=rot_tol,
                   max_iter=150, restarts=0)
        if not r.success:
            continue
        reachable = True
        if any(np.max(np.abs(r.q - f)) < 1e-2 for f in found):
            continue
        if is_valid is None or is_valid(r.q):
            found.append(r.q)
            if len(found) >= max_solutions:
                break
        elif colliding is None:
            colliding = r.q
    found.sort(key=lambda q: joint_distance(q, q_ref))
    sols = np.asarray(found).reshape(-1, 7)
    return IKSolutions(sols[0] if len(sols) else None, sols, reachable, reachable and not len(sols),
                       time.perf_counter() - t0, colliding)


def straight_line_ik(q_start: FloatArray, base2hand_start: FloatArray, direction: FloatArray, distance: float,
                     is_valid: Callable[[FloatArray], bool] | None = None, step: float = 0.01,
                     max_joint_step: float = 0.25, lower: FloatArray = kin.WAM_LOWER,
                     upper: FloatArray = kin.WAM_UPPER, partial: bool = False) -> FloatArray | None:
    """Joint waypoints that move the palm in a straight line, orientation fixed.

    Args:
        q_start: (7,) configuration at ``base2hand_start``.
        base2hand_start: (4, 4) palm pose at the start.
        direction: (3,) direction of motion in the base frame (normalised here).
        distance: travel, m.
        is_valid: collision checker applied to every waypoint; None: none.
        step: Cartesian step between waypoints, m.
        max_joint_step: largest joint change allowed between waypoints, rad (else: a flip).
        lower: (7,) joint lower limits.
        upper: (7,) joint upper limits.
        partial: return the waypoints up to the first that fails instead of None (None still
            when not even the first step succeeds).

    Returns:
        (N + 1, 7) waypoints from ``q_start`` (included) to the end pose, or None when a
        waypoint has no IK, jumps, or collides (see ``partial``).
    """
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    n = max(1, int(np.ceil(distance / step)))
    s2b = invert_transform(base2shoulder())
    f2h = flange2hand()
    out = [np.asarray(q_start, dtype=np.float64)]
    for k in range(1, n + 1):
        T = np.array(base2hand_start, dtype=np.float64)
        T[:3, 3] += d * distance * k / n
        r = kin.ik(s2b @ T, out[-1], flange2tool=f2h, lower=lower, upper=upper, pos_tol=1e-3, rot_tol=1e-2,
                   max_iter=100, restarts=0)
        if not r.success or np.max(np.abs(r.q - out[-1])) > max_joint_step or \
                (is_valid is not None and not is_valid(r.q)):
            return np.asarray(out) if partial and len(out) > 1 else None
        out.append(r.q)
    return np.asarray(out)


__all__ = ["IKSolutions", "JOINT_WEIGHTS", "TOP_DOWN", "joint_distance", "solve_ik", "straight_line_ik"]
