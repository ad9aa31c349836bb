"""Reachability-based base pose selection: where to stand so the arm reaches a point.

Candidates lie on rings around the target point (distances from the base centre), with the
base facing the target (plus small heading offsets).  Each is kept only if its footprint is
free in the :class:`~skills.navigation.footprint.FootprintMap`; the survivors are ranked by
travel from the current pose and closeness to the preferred distance, and tested in that
order with the caller's IK check (``reachable(world2base) -> bool``, the target expressed
in the candidate base frame by the caller) until one passes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, yaw_of
from skills.navigation.footprint import FloatsLike, FootprintMap
from skills.navigation.planner import wrap


class ReachConfig(BaseModel):
    """Candidate generation (metres, radians).

    Attributes:
        distances: base centre to target, m (the arm is mounted 0.17 m ahead of the centre).
        preferred: preferred distance.
        n_angles: candidates per ring.
        yaw_offsets: heading offsets from facing the target, rad.
        travel_weight: cost per metre of travel from the current pose.
        max_ik_checks: IK tests at most.
        extra_margin: extra footprint clearance required of candidates (the planner's), m.
    """

    model_config = ConfigDict(extra="forbid")
    distances: tuple[float, ...] = (0.55, 0.65, 0.75, 0.85)
    preferred: float = 0.65
    n_angles: int = 24
    yaw_offsets: tuple[float, ...] = (0.0, 0.3, -0.3)
    travel_weight: float = 0.5
    max_ik_checks: int = 40
    extra_margin: float = 0.015


def candidate_poses(target_xy: FloatsLike, fmap: FootprintMap, current: FloatsLike,
                    config: ReachConfig | None = None) -> FloatArray:
    """(K, 3) free candidate base poses (x, y, yaw) around ``target_xy``, best first."""
    cfg = config or ReachConfig()
    tx, ty = float(target_xy[0]), float(target_xy[1])
    rows: list[tuple[float, float, float, float]] = []
    for r in cfg.distances:
        for a in np.linspace(-np.pi, np.pi, cfg.n_angles, endpoint=False):
            x, y = tx + r * np.cos(a), ty + r * np.sin(a)
            face = float(np.arctan2(ty - y, tx - x))
            for off in cfg.yaw_offsets:
                pose = (x, y, float(wrap(face + off)))
                if not fmap.is_free(pose, cfg.extra_margin):
                    continue
                travel = float(np.hypot(x - current[0], y - current[1])) + 0.3 * abs(float(wrap(pose[2] - current[2])))
                cost = cfg.travel_weight * travel + abs(r - cfg.preferred) + 0.2 * abs(off)
                rows.append((cost, *pose))
    rows.sort()
    return np.array([r[1:] for r in rows]) if rows else np.zeros((0, 3))


def select_base_pose(target_xy: FloatsLike, fmap: FootprintMap, current: FloatsLike,
                     reachable: Callable[[FloatArray], bool], config: ReachConfig | None = None,
                     prefilter: Callable[[FloatArray], bool] | None = None,
                     prefer: Callable[[FloatArray], int] | None = None) -> tuple[FloatArray | None, int]:
    """The best free base pose from which ``reachable`` holds.

    Args:
        target_xy: (2,) world XY of the target.
        fmap: footprint map.
        current: (3,) current believed pose (x, y, yaw).
        reachable: ``world2base (4, 4) -> bool`` (e.g. an IK test of the grasp pose).
        config: parameters.
        prefilter: ``world2base (4, 4) -> bool``, a cheap necessary condition (e.g. the
            tabulated reach): candidates failing it are skipped and not counted as IK checks.
        prefer: ``world2base (4, 4) -> bool | int``, a cheap wish (e.g. the camera sees the
            target): the candidates meeting it (the higher its value) are tried first, each
            value's in their order, then the others.

    Returns:
        (pose (3,) or None when none passes, number of IK checks made).
    """
    cfg = config or ReachConfig()
    checks = 0
    poses = [p for p in candidate_poses(target_xy, fmap, current, cfg)
             if prefilter is None or prefilter(se2_matrix(p))]
    if prefer is not None:
        wished = [int(prefer(se2_matrix(p))) for p in poses]
        poses = [poses[i] for i in sorted(range(len(poses)), key=lambda i: -wished[i])]   # stable
    for pose in poses:
        if checks >= cfg.max_ik_checks:
            break
        checks += 1
        if reachable(se2_matrix(pose)):
            return pose, checks
    return None, checks


def near_no_path(poses: Sequence[FloatArray] | FloatArray,
                 radius: float) -> Callable[[Sequence[float] | FloatArray], bool]:
    """``(x, y, yaw) -> bool``: the base pose lies within ``radius`` (m, horizontal) of one of ``poses`` (K, 3).

    The base poses near one the planner found no path to (the navigation's pockets, and the
    strategy's memory of them) stand behind the same narrow way: they are ruled out together.
    """
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 3)

    def near(pose: Sequence[float] | FloatArray) -> bool:
        return bool(len(P)) and bool(np.any(np.hypot(P[:, 0] - float(pose[0]), P[:, 1] - float(pose[1])) < radius))

    return near


def se2_matrix(pose: FloatsLike) -> FloatArray:
    """(4, 4) world2base of an (x, y, yaw) pose."""
    x, y, yaw = (float(v) for v in pose)
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[0, 3], T[1, 3] = x, y
    return T


def se2_of(T: FloatArray) -> FloatArray:
    """(3,) x, y, yaw of a (4, 4) pose."""
    return np.array([T[0, 3], T[1, 3], yaw_of(T)])


__all__ = ["ReachConfig", "candidate_poses", "near_no_path", "se2_matrix", "se2_of", "select_base_pose"]
