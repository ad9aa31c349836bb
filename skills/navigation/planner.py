"""SE(2) base planning with OMPL (holonomic base: ``ob.SE2StateSpace`` + RRTConnect).

The validity checker is the footprint test of :class:`~skills.navigation.footprint.FootprintMap`.
Planning happens inside one function that returns plain numpy (no OMPL object outlives the
call: avoids nanobind's shutdown leak warnings, see the notes, section 4).  The simplified
path is re-checked at ``check_step`` spacing before it is returned.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou
from pydantic import BaseModel, ConfigDict, Field

from placer_core.geometry import FloatArray
from skills.motion.ompl_adapter import seed_ompl_once, work_bounded
from skills.navigation.footprint import FootprintMap

ou.setLogLevel(ou.LOG_ERROR)


class PlannerConfig(BaseModel):
    """SE(2) planning parameters.

    Attributes:
        max_checks: footprint tests the planner may make (its work budget: a query's answer
            does not depend on the machine's speed or load); None: the time limit alone.
        time_limit_s: wall-clock backstop of the solve.
        resolution: state validity checking resolution (fraction of the space's extent).
        check_step: spacing (m, and 0.1 rad counted as 0.1 m) of the final dense re-check.
        seed: OMPL's RNG seed (OMPL accepts it once per process, before its first sample).
        plan_extra_margin: extra clearance the sampler requires (m), so the simplified path
            passes the dense final check at the plain margin.
        yaw_weight: m per rad when measuring path length.
        comfort_margin: clearance on top of ``plan_extra_margin`` that a path keeps where it
            can (m): a first plan requires it everywhere farther than ``comfort_exempt_m`` from
            the start and the goal (which may stand close to furniture: the arm reaches from
            there), within ``comfort_max_checks``; only when that finds none does the plain
            margin's plan follow. Why: a plan at the plain margin threads gaps with a centimetre
            to spare, and the base ends each drive several centimetres off its estimate
            (measured in office-3 seed 0 at 25fa02e: a path through the 0.92 m gap east of
            the coffee table held the base diagonally, 1 cm spare at the margin; the base
            struck the table, jammed there and every navigation after failed). 0 for none.
        comfort_exempt_m: see ``comfort_margin``, m.
        comfort_max_checks: footprint tests the comfortable plan may make.
    """

    model_config = ConfigDict(extra="forbid")
    # 20,000 checks: 3x the most a solved query took over 75 random goals in the five paper
    # scenes (median 164, 90th percentile 2,800, max 6,600), about 0.4 s here
    max_checks: int | None = 20_000
    time_limit_s: float = 10.0
    resolution: float = 0.004
    check_step: float = 0.02
    seed: int = 0
    plan_extra_margin: float = 0.015
    yaw_weight: float = 0.3
    comfort_margin: float = Field(default=0.08, ge=0.0)
    comfort_exempt_m: float = Field(default=0.35, ge=0.0)
    comfort_max_checks: int = Field(default=5000, ge=1)


@dataclass(frozen=True)
class PlanResult:
    """Outcome of one SE(2) plan.

    Attributes:
        path: (K, 3) waypoints (x, y, yaw), start first; empty when failed.
        status: "ok", "start_invalid", "goal_invalid", "timeout" or "invalid_path".
        seconds: wall time of planning + simplification.
        length_m: translational length of the path.
        comfortable: the path keeps the config's ``comfort_margin`` away from its ends.
    """

    path: FloatArray
    status: Literal["ok", "start_invalid", "goal_invalid", "timeout", "invalid_path"]
    seconds: float
    length_m: float
    comfortable: bool = False

    @property
    def ok(self) -> bool:
        """True when a checked path was found."""
        return self.status == "ok"


def wrap(a: float | FloatArray) -> float | FloatArray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi if isinstance(a, np.ndarray) else \
        float((a + np.pi) % (2 * np.pi) - np.pi)


def densify(path: FloatArray, step: float, yaw_weight: float = 1.0) -> FloatArray:
    """(M, 3) poses along the piecewise-linear SE(2) path (yaw interpolated the short way)."""
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        dyaw = float(wrap(b[2] - a[2]))
        n = max(1, int(np.ceil(max(np.hypot(*(b[:2] - a[:2])), yaw_weight * abs(dyaw)) / step)))
        for t in np.linspace(0, 1, n + 1)[1:]:
            out.append(np.array([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), wrap(a[2] + t * dyaw)]))
    return np.array(out)


def path_length(path: FloatArray) -> float:
    """Translational length (m) of an (K, 3) path."""
    return float(np.sum(np.linalg.norm(np.diff(path[:, :2], axis=0), axis=1))) if len(path) > 1 else 0.0


def path_valid(fmap: FootprintMap, path: FloatArray, step: float) -> bool:
    """Every pose along the path (densified at ``step``) has a free footprint."""
    return all(fmap.is_free(p) for p in densify(path, step, 1.0))


def plan_se2(fmap: FootprintMap, start: FloatArray, goal: FloatArray,
             config: PlannerConfig | None = None) -> PlanResult:
    """Plan a collision-free holonomic base path.

    Args:
        fmap: the footprint map.
        start: (3,) x, y, yaw (world).
        goal: (3,) x, y, yaw (world).
        config: parameters.
    """
    cfg = config or PlannerConfig()
    t0 = time.perf_counter()
    start, goal = np.asarray(start, dtype=np.float64), np.asarray(goal, dtype=np.float64)
    empty = np.zeros((0, 3))
    if not fmap.is_free(start, cfg.plan_extra_margin):
        return PlanResult(empty, "start_invalid", time.perf_counter() - t0, 0.0)
    if not fmap.is_free(goal, cfg.plan_extra_margin):
        return PlanResult(empty, "goal_invalid", time.perf_counter() - t0, 0.0)
    direct = np.array([start, goal])
    direct_ok = path_valid(fmap, direct, cfg.check_step)
    if cfg.comfort_margin > 0:
        roomy = _comfortable(fmap, start, goal, cfg)
        if direct_ok and all(roomy(p) for p in densify(direct, cfg.check_step, 1.0)):
            return PlanResult(direct, "ok", time.perf_counter() - t0, path_length(direct), True)
        path = _ompl_plan(fmap, start, goal, cfg, roomy, cfg.comfort_max_checks)
        if path is not None and path_valid(fmap, path, cfg.check_step):
            return PlanResult(path, "ok", time.perf_counter() - t0, path_length(path), True)
    if direct_ok:  # straight line: no sampling needed
        return PlanResult(direct, "ok", time.perf_counter() - t0, path_length(direct))
    extra = float(cfg.plan_extra_margin)
    path = _ompl_plan(fmap, start, goal, cfg, lambda q: fmap.is_free(q, extra), cfg.max_checks)
    secs = time.perf_counter() - t0
    if path is None:
        return PlanResult(empty, "timeout", secs, 0.0)
    if not path_valid(fmap, path, cfg.check_step):
        return PlanResult(empty, "invalid_path", secs, 0.0)
    return PlanResult(path, "ok", secs, path_length(path))


def _comfortable(fmap: FootprintMap, start: FloatArray, goal: FloatArray,
                 cfg: PlannerConfig) -> Callable[[tuple[float, float, float]], bool]:
    """``(x, y, yaw) -> bool``: free by the comfort margin, or by the plain one near an end."""
    plain, roomy = float(cfg.plan_extra_margin), float(cfg.plan_extra_margin + cfg.comfort_margin)
    (sx, sy), (gx, gy), r = start[:2], goal[:2], float(cfg.comfort_exempt_m)

    def test(q: tuple[float, float, float]) -> bool:
        if fmap.is_free(q, roomy):
            return True
        x, y = float(q[0]), float(q[1])
        near = math.hypot(x - sx, y - sy) <= r or math.hypot(x - gx, y - gy) <= r
        return near and fmap.is_free(q, plain)

    return test


def _ompl_plan(fmap: FootprintMap, start: FloatArray, goal: FloatArray, cfg: PlannerConfig,
               free: Callable[[tuple[float, float, float]], bool], max_checks: int | None) -> FloatArray | None:
    seed_ompl_once(cfg.seed)
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    lo, hi = fmap.bounds
    b.setLow(0, float(lo[0]))
    b.setHigh(0, float(hi[0]))
    b.setLow(1, float(lo[1]))
    b.setHigh(1, float(hi[1]))
    space.setBounds(b)
    ss = og.SimpleSetup(space)
    checks = [0]

    def valid(s: Any) -> bool:   # an SE2 state (OMPL type)
        checks[0] += 1
        return free((s.getX(), s.getY(), s.getYaw()))

    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(cfg.resolution)
    a, g = space.allocState(), space.allocState()
    a.setXY(float(start[0]), float(start[1]))
    a.setYaw(float(start[2]))
    g.setXY(float(goal[0]), float(goal[1]))
    g.setYaw(float(goal[2]))
    ss.setStartAndGoalStates(a, g)
    ss.setPlanner(og.RRTConnect(si))
    ptc = work_bounded(checks, max_checks, cfg.time_limit_s)
    solved = ss.solve(ptc)
    if not solved or "Exact" not in str(ss.getLastPlannerStatus()):
        return None
    # no time limit: OMPL then runs simplifyMax, a fixed amount of work (a timed simplification
    # made more shortcuts the faster the machine, and replays differed)
    ss.simplifySolution(0.0)
    p = ss.getSolutionPath()
    out = np.array([[s.getX(), s.getY(), s.getYaw()] for s in p.getStates()], dtype=np.float64)
    del p, ss
    return out


__all__ = ["PlanResult", "PlannerConfig", "densify", "path_length", "path_valid", "plan_se2", "wrap"]
