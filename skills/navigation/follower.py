"""Holonomic pure pursuit: body-frame velocity commands that follow an SE(2) path.

The follower tracks a look-ahead point on the path from the *believed* base pose (odometry);
translation and heading are controlled independently (the base is holonomic), with speeds
limited and ramped down near the end.  It is a pure function of (path, pose) plus the index
of the furthest path point reached, so stepping it is cheap and deterministic.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray
from skills.navigation.footprint import FloatsLike
from skills.navigation.planner import densify, wrap


class FollowerConfig(BaseModel):
    """Path-following gains and limits.

    Attributes:
        lookahead: look-ahead distance along the path, m.
        max_speed: translational speed limit, m/s.
        max_yaw_rate: rad/s.
        k_yaw: heading gain, 1/s.
        k_end: position gain near the goal, 1/s.
        pos_tol: goal reached (believed) within this distance, m.
        yaw_tol: and this heading error, rad.
        step: path densification for the projection, m.
    """

    model_config = ConfigDict(extra="forbid")
    lookahead: float = 0.3
    max_speed: float = 0.4
    max_yaw_rate: float = 0.6
    k_yaw: float = 1.5
    k_end: float = 1.2
    pos_tol: float = 0.01
    yaw_tol: float = 0.01
    step: float = 0.02


class PathFollower:
    """Follows one path.

    Args:
        path: (K, 3) x, y, yaw waypoints (world frame), K >= 1.
        config: gains and limits.
    """

    def __init__(self, path: FloatArray, config: FollowerConfig | None = None) -> None:
        self.config = config or FollowerConfig()
        P = np.asarray(path, dtype=np.float64)
        if P.ndim != 2 or P.shape[1] != 3 or len(P) < 1:
            raise ValueError(f"follower.PathFollower: path: expected (K, 3), got shape {P.shape}")
        self.path = densify(P, self.config.step, 0.3) if len(P) > 1 else P
        seg = np.linalg.norm(np.diff(self.path[:, :2], axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])  # arc length of each dense point
        self.progress = 0  # index of the furthest dense point reached

    @property
    def goal(self) -> FloatArray:
        """(3,) the path's last pose."""
        return self.path[-1]

    def done(self, pose: FloatsLike) -> bool:
        """Believed pose within the goal tolerances."""
        x, y, yaw = pose
        g = self.goal
        return bool(np.hypot(g[0] - x, g[1] - y) <= self.config.pos_tol
                    and abs(float(wrap(g[2] - yaw))) <= self.config.yaw_tol)

    def command(self, pose: FloatsLike) -> tuple[float, float, float]:
        """Body-frame (vx, vy, wz) towards the look-ahead point from ``pose`` (x, y, yaw)."""
        cfg = self.config
        x, y, yaw = (float(v) for v in pose)
        window = self.path[self.progress: self.progress + 60]
        d = np.hypot(window[:, 0] - x, window[:, 1] - y)
        self.progress += int(np.argmin(d))
        s_goal = self.s[-1]
        s_look = min(s_goal, self.s[self.progress] + cfg.lookahead)
        k = int(np.searchsorted(self.s, s_look))
        k = min(k, len(self.path) - 1)
        tgt = self.path[k]
        dx, dy = tgt[0] - x, tgt[1] - y
        dist_goal = float(np.hypot(self.goal[0] - x, self.goal[1] - y))
        remaining = (s_goal - self.s[self.progress]) + dist_goal
        speed = min(cfg.max_speed, cfg.k_end * remaining)
        n = float(np.hypot(dx, dy))
        vw = np.zeros(2) if n < 1e-9 else np.array([dx, dy]) / n * min(speed, cfg.k_end * n if k == len(self.path) - 1
                                                                       else speed)
        yaw_ref = tgt[2] if k < len(self.path) - 1 else self.goal[2]
        wz = float(np.clip(cfg.k_yaw * float(wrap(yaw_ref - yaw)), -cfg.max_yaw_rate, cfg.max_yaw_rate))
        c, s = np.cos(yaw), np.sin(yaw)
        return float(c * vw[0] + s * vw[1]), float(-s * vw[0] + c * vw[1]), wz


__all__ = ["FollowerConfig", "PathFollower"]
