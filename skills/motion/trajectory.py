"""Time parameterisation of joint paths within velocity and acceleration limits, and a set-point follower.

A path (K, 7) of joint waypoints joined by straight segments is timed so that on every
segment each joint stays within its speed limit and the path speed changes at most at the
acceleration limit (trapezoidal profiles; the speed at a waypoint is zero where the path
turns by more than ``corner_deg``, else the smaller of the two segments' limits), via a
forward-backward pass over the waypoints.  :class:`Trajectory` samples it at any time;
:class:`TrajectoryFollower` streams set-points to an arm, a bounded number of physics steps
per call; :class:`LagMonitor` tells an arm that follows its set-points late from one that is
stopped.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from placer_core.geometry import FloatArray
from worlds.robot import kinematics as kin

#: joint acceleration limits used for timing, rad/s^2 (conservative)
WAM_MAX_ACCELERATION: FloatArray = np.array([2.0, 2.0, 3.0, 3.0, 5.0, 5.0, 5.0])


@dataclass(frozen=True)
class Trajectory:
    """A timed joint path.

    Attributes:
        times: (K,) time at each waypoint, s, from 0.
        waypoints: (K, dof) joint waypoints.
        v_knots: (K,) path speed (rad/s along the Euclidean joint-space arc) at each waypoint.
        v_peak: (K-1,) path speed limit per segment.
        a_seg: (K-1,) path acceleration limit per segment.
    """

    times: FloatArray
    waypoints: FloatArray
    v_knots: FloatArray
    v_peak: FloatArray
    a_seg: FloatArray

    @property
    def duration(self) -> float:
        """Total time, s."""
        return float(self.times[-1])

    def sample(self, t: float) -> FloatArray:
        """(dof,) the set-point at time ``t`` (clamped to [0, duration])."""
        W = self.waypoints
        if len(W) == 1 or t <= 0:
            return W[0].copy()
        if t >= self.times[-1]:
            return W[-1].copy()
        k = int(np.searchsorted(self.times, t, side="right") - 1)
        k = min(k, len(W) - 2)
        L = float(np.linalg.norm(W[k + 1] - W[k]))
        if L < 1e-12:
            return W[k + 1].copy()
        s = _segment_s(t - self.times[k], L, self.v_knots[k], self.v_knots[k + 1], self.v_peak[k], self.a_seg[k])
        return W[k] + (W[k + 1] - W[k]) * min(1.0, s / L)


def _profile(L: float, v0: float, v1: float, vmax: float, a: float) -> tuple[float, float, float, float]:
    """Trapezoid on one segment: (peak speed, accel time, cruise time, decel time)."""
    vp = min(vmax, float(np.sqrt(max(0.0, (2 * a * L + v0 * v0 + v1 * v1) / 2))))
    vp = max(vp, v0, v1)
    ta, td = (vp - v0) / a, (vp - v1) / a
    la, ld = (vp * vp - v0 * v0) / (2 * a), (vp * vp - v1 * v1) / (2 * a)
    tc = max(0.0, L - la - ld) / vp if vp > 0 else 0.0
    return vp, ta, tc, td


def _segment_s(t: float, L: float, v0: float, v1: float, vmax: float, a: float) -> float:
    vp, ta, tc, td = _profile(L, v0, v1, vmax, a)
    if t < ta:
        return v0 * t + 0.5 * a * t * t
    la = v0 * ta + 0.5 * a * ta * ta
    if t < ta + tc:
        return la + vp * (t - ta)
    u = min(t - ta - tc, td)
    return la + vp * tc + vp * u - 0.5 * a * u * u


def time_parameterise(path: FloatArray, max_velocity: FloatArray = kin.WAM_MAX_VELOCITY,
                      max_acceleration: FloatArray = WAM_MAX_ACCELERATION, velocity_scale: float = 1.0,
                      corner_deg: float = 10.0) -> Trajectory:
    """Time a piecewise-linear joint path within per-joint velocity and acceleration limits.

    Args:
        path: (K, dof) waypoints.
        max_velocity: (dof,) joint speed limits, rad/s.
        max_acceleration: (dof,) joint acceleration limits, rad/s^2.
        velocity_scale: fraction (0, 1] of the limits to use.
        corner_deg: waypoints where the path turns by more than this are passed at rest.

    Returns:
        The :class:`Trajectory`.

    Raises:
        ValueError: on a bad path shape or scale.
    """
    W = np.asarray(path, dtype=np.float64)
    if W.ndim != 2 or len(W) < 1:
        raise ValueError(f"skills/motion/trajectory.py: path: expected (K, dof), got {W.shape}")
    if not 0 < velocity_scale <= 1:
        raise ValueError(f"skills/motion/trajectory.py: velocity_scale: expected (0, 1], got {velocity_scale}")
    # drop repeated waypoints
    keep = [0] + [i for i in range(1, len(W)) if np.linalg.norm(W[i] - W[i - 1]) > 1e-9]
    W = W[keep]
    K = len(W)
    if K == 1:
        return Trajectory(np.zeros(1), W, np.zeros(1), np.zeros(0), np.zeros(0))
    vmax_j = np.asarray(max_velocity, dtype=np.float64) * velocity_scale
    amax_j = np.asarray(max_acceleration, dtype=np.float64) * velocity_scale
    D = np.diff(W, axis=0)
    L = np.linalg.norm(D, axis=1)
    U = np.abs(D / L[:, None])
    with np.errstate(divide="ignore"):
        v_seg = np.min(np.where(U > 1e-12, vmax_j / U, np.inf), axis=1)
        a_seg = np.min(np.where(U > 1e-12, amax_j / U, np.inf), axis=1)
    v = np.zeros(K)
    for k in range(1, K - 1):
        c = float(np.dot(D[k - 1], D[k]) / (L[k - 1] * L[k]))
        if c > np.cos(np.radians(corner_deg)):
            v[k] = min(v_seg[k - 1], v_seg[k])
    for k in range(K - 1):                       # forward: reachable from the previous speed
        v[k + 1] = min(v[k + 1], np.sqrt(v[k] ** 2 + 2 * a_seg[k] * L[k]))
    for k in range(K - 2, -1, -1):               # backward: can still stop in time
        v[k] = min(v[k], np.sqrt(v[k + 1] ** 2 + 2 * a_seg[k] * L[k]))
    t = np.zeros(K)
    for k in range(K - 1):
        _, ta, tc, td = _profile(float(L[k]), float(v[k]), float(v[k + 1]), float(v_seg[k]), float(a_seg[k]))
        t[k + 1] = t[k] + ta + tc + td
    return Trajectory(t, W, v, v_seg, a_seg)


class TrajectoryFollower:
    """Streams a trajectory's set-points to a position-controlled arm.

    Args:
        trajectory: the timed path.
        set_targets: ``q (dof,) -> None`` (e.g. ``robot.arm.set_joint_targets``).
        sim_step: ``n -> None`` advancing the simulation ``n`` physics steps.
        dt: physics step, s.
        stride: physics steps between set-point updates.
    """

    def __init__(self, trajectory: Trajectory, set_targets: Callable[[FloatArray], None],
                 sim_step: Callable[[int], None], dt: float = 1.0 / 240.0, stride: int = 2) -> None:
        self.trajectory = trajectory
        self.set_targets = set_targets
        self.sim_step = sim_step
        self.dt = dt
        self.stride = max(1, int(stride))
        self.t = 0.0

    @property
    def done(self) -> bool:
        """Every set-point has been sent (the arm may still be settling)."""
        return self.t >= self.trajectory.duration

    def step(self, max_steps: int = 24) -> int:
        """Advance up to ``max_steps`` physics steps; returns the steps taken."""
        taken = 0
        while taken < max_steps:
            n = min(self.stride, max_steps - taken)
            self.t = min(self.t + n * self.dt, self.trajectory.duration + n * self.dt)
            self.set_targets(self.trajectory.sample(self.t))
            self.sim_step(n)
            taken += n
            if self.done:
                break
        return taken


def back_out_path(trajectory: Trajectory, t: float, q_now: FloatArray) -> FloatArray:
    """(K, dof) the way back to the start of ``trajectory`` for an arm stopped at ``q_now`` after ``t`` s of it.

    The arm came along the path, so the way back is the path reversed: from ``q_now`` to the
    waypoint that begins the segment (of those set-points passed by time ``t``, the last ending
    at ``sample(t)``) nearest to ``q_now``, then through the earlier waypoints to the first.
    An arm blocked part-way (a collision the robot did not know about) is left pressed on
    what it met; this takes it back to where it was valid (measured in apt-1 seed 0 at
    088057a: a place blocked in transit left the arm where no put-back, stow or set-down
    could start from, and the mission ended holding the object).

    Args:
        trajectory: the path being followed.
        t: how far along it the set-points went, s.
        q_now: (dof,) the measured joints.

    Returns:
        (K, dof) waypoints from ``q_now`` to ``trajectory.waypoints[0]``.
    """
    W = np.asarray(trajectory.waypoints, dtype=np.float64)
    q = np.asarray(q_now, dtype=np.float64)
    k = int(np.searchsorted(trajectory.times, t, side="right"))   # waypoints passed: W[:k]
    ends = np.vstack([W[1:k], trajectory.sample(t)[None, :]]) if k >= 1 else W[:1]
    starts = W[:max(k, 1)]
    best, dist = 0, np.inf
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        ab = b - a
        s = float(np.clip(np.dot(q - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
        d = float(np.linalg.norm(q - (a + s * ab)))
        if d < dist:
            best, dist = i, d
    return np.vstack([q[None, :], W[:best + 1][::-1]])


class LagMonitor:
    """How far a position-controlled arm is from the set-points it was sent lately.

    A joint follows a fast segment late (measured in a robot trial: the wrist 0.20 rad behind
    its latest set-point at 2.4 rad/s, moving at 1.95 rad/s, with nothing touching the arm), so
    the distance to the latest set-point alone reads as a collision.  The lag here is the
    distance to the nearest of the set-points sent in the last ``window_s``: small for an arm
    that follows late, growing for one that is stopped.

    Args:
        window_s: how late the arm may follow, s.
        dt: physics step, s.
        stride: physics steps between set-points (the follower's).
    """

    def __init__(self, window_s: float, dt: float, stride: int = 1) -> None:
        self._recent: deque[FloatArray] = deque(maxlen=max(1, int(round(window_s / (dt * max(1, stride))))))

    def sent(self, q: FloatArray) -> None:
        """Record a set-point (7,) as it is sent, rad."""
        self._recent.append(np.asarray(q, dtype=np.float64))

    def lag(self, q: FloatArray) -> float:
        """L-inf distance (rad) of the measured joints ``q`` (7,) from the nearest recent set-point (0 if none)."""
        if not self._recent:
            return 0.0
        q = np.asarray(q, dtype=np.float64)
        return min(float(np.max(np.abs(q - c))) for c in self._recent)


__all__ = ["LagMonitor", "Trajectory", "TrajectoryFollower", "WAM_MAX_ACCELERATION", "back_out_path",
           "time_parameterise"]
