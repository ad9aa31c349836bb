"""OMPL behind one function: numpy in, numpy out; no OMPL type escapes this module.

``plan_joint_path`` plans in a box-bounded real vector space (the arm's joint space) with a
plain-callable validity checker, simplifies the path, densifies it and re-checks it at a fine
resolution. Planning happens inside the function and only numpy copies leave, so no OMPL
path outlives the call (that is what triggers nanobind's leak warnings at exit).

OMPL's state validity resolution is a fraction of the space's maximum extent; here
``resolution`` is given in radians (the largest joint step between two checked states) and
converted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from skills.result import FailureReason

FloatArray = NDArray[np.float64]

#: planners by name (those present in the installed OMPL build)
PLANNERS: tuple[str, ...] = ("RRTConnect", "RRTstar", "PRM", "BITstar", "KPIECE1")


@dataclass(frozen=True)
class PlanOutcome:
    """What :func:`plan_joint_path` returns.

    Attributes:
        path: (K, dof) joint waypoints from q0 to q1 (simplified; consecutive waypoints are
            joined by straight joint-space segments that passed the dense check), or None.
        reason: None on success, else PLANNING_TIMEOUT (no path within the time limit),
            PLANNING_FAILED (invalid goal, or the final path failed the dense check) or
            COLLISION (the start state is invalid).
        plan_s: planner wall time, s.
        simplify_s: simplification wall time, s.
        checks: validity-checker calls.
        status: OMPL's status text.
        length: joint-space path length (sum of Euclidean segment lengths), rad.
    """

    path: FloatArray | None
    reason: FailureReason | None
    plan_s: float = 0.0
    simplify_s: float = 0.0
    checks: int = 0
    status: str = ""
    length: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """A path was found and verified."""
        return self.reason is None


#: rad a measured start configuration may lie past a joint limit and still be planned from (at
#: the limit): past it by the controller's overshoot, or pushed there (measured in apt-1 seed 0
#: at 088057a: the wrist at 3.024 rad against its 3.0 limit after the arm was blocked in
#: transit, and every stow and put-back from there was "invalid start")
START_LIMIT_TOL = 0.1


def dense_path(path: FloatArray, resolution: float) -> FloatArray:
    """Linearly interpolate ``path`` (K, dof) so no joint moves more than ``resolution`` rad per step.

    Returns:
        (M, dof), M >= K, containing every original waypoint.
    """
    path = np.asarray(path, dtype=np.float64)
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / resolution)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.extend(a + t * (b - a))
    return np.asarray(out)


def path_is_valid(path: FloatArray, is_valid: Callable[[FloatArray], bool], resolution: float) -> bool:
    """Every state of ``path`` densified to ``resolution`` rad passes ``is_valid``."""
    return all(is_valid(q) for q in dense_path(path, resolution))


_SEEDED: list[int] = []


def seed_ompl_once(seed: int) -> None:
    """Seed OMPL's global RNG; OMPL allows this only before its first random number, so once per process.

    Every OMPL user in the project (arm and base planners) seeds through here. Later calls
    keep the first seed (OMPL would print an error and ignore it): runs are repeatable per
    process given the same sequence of queries.
    """
    from ompl import util as ou  # noqa: PLC0415

    if not _SEEDED:
        ou.RNG.setSeed(int(seed) + 1)  # OMPL rejects seed 0
        _SEEDED.append(int(seed))


def reseed_ompl(seed: int) -> None:
    """Restart OMPL's seed sequence from ``seed``, as in a fresh process seeded so.

    OMPL gives each RNG it makes (samplers, planners, the simplifier) the next seed of one
    global sequence. A run that calls this first, and makes its planners afterwards, draws the
    same numbers whatever ran before it in the process (measured at 2a98d74: tidy-mini seed 0
    placed 2 of 2 alone and fewer after other tests in the same pytest worker). OMPL logs an
    error when the sequence restarts after use ("changing seed now will not lead to
    deterministic sampling"); for RNGs made afterwards it does (tested), so that message is
    silenced here.
    """
    from ompl import util as ou  # noqa: PLC0415

    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) + 1)  # OMPL rejects seed 0
    finally:
        ou.setLogLevel(ou.LOG_WARN)
    _SEEDED[:] = [int(seed)]


def work_bounded(checks: list[int], max_checks: int | None, time_limit: float) -> Any:
    """An OMPL termination condition: ``max_checks`` validity checks made, or ``time_limit`` s passed.

    ``checks[0]`` is the validity checker's own count. A budget of checks is a fixed amount of
    work, so a seeded query gets the same answer on a fast or a loaded machine; the wall-clock
    limit is the backstop (None: the limit alone). Measured in office-1 at f29ae3f, with
    ``make test`` beside it: every base plan timed out at its 2 s, and the mission placed
    nothing. Keep the returned object alive for the solve (it holds the Python callable).
    """
    from ompl import base as ob  # noqa: PLC0415

    timed = ob.timedPlannerTerminationCondition(float(time_limit))
    if max_checks is None:
        return timed
    budget = int(max_checks)
    return ob.plannerOrTerminationCondition(ob.PlannerTerminationCondition(lambda: checks[0] >= budget), timed)


def _make_planner(name: str, si: Any) -> Any:
    from ompl import geometric as og  # noqa: PLC0415

    if name not in PLANNERS or not hasattr(og, name):
        raise ValueError(f"skills/motion/ompl_adapter.py: planner: unknown {name!r}, expected one of {PLANNERS}")
    planner = getattr(og, name)(si)
    if name == "RRTConnect":
        planner.setRange(0.0)
    return planner


def plan_joint_path(q0: FloatArray, q1: FloatArray, is_valid: Callable[[FloatArray], bool], lower: FloatArray,
                    upper: FloatArray, planner: str = "RRTConnect", time_limit: float = 5.0,
                    resolution: float = 0.05, check_resolution: float = 0.01, seed: int = 0,
                    simplify: bool = True, max_checks: int | None = None) -> PlanOutcome:
    """Plan a collision-free joint path from ``q0`` to ``q1``.

    Args:
        q0: (dof,) start.
        q1: (dof,) goal.
        is_valid: ``q (dof,) -> bool``, True when collision-free.
        lower: (dof,) lower joint bounds.
        upper: (dof,) upper joint bounds.
        planner: one of :data:`PLANNERS`.
        time_limit: planner time budget, s (the optimal planners use all of it); with
            ``max_checks`` the wall-clock backstop.
        resolution: largest joint step (rad) between states the planner checks on an edge.
        check_resolution: largest joint step (rad) of the final dense re-check.
        seed: OMPL's global RNG seed (set before the planner is made).
        simplify: shortcut and smooth the path (OMPL's simplifier, a fixed amount of work).
        max_checks: validity checks the planner may make, over all its solves (see
            :func:`work_bounded`: the same answer on any machine); None: the time limit alone.

    Returns:
        A :class:`PlanOutcome`; expected failures are reasons, not exceptions.

    Raises:
        ValueError: on bad shapes or an unknown planner.
    """
    from ompl import util as ou  # noqa: PLC0415

    q0, q1 = np.asarray(q0, dtype=np.float64), np.asarray(q1, dtype=np.float64)
    lower, upper = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    dof = len(lower)
    if q0.shape != (dof,) or q1.shape != (dof,) or upper.shape != (dof,):
        raise ValueError(f"skills/motion/ompl_adapter.py: q0/q1/upper: expected shape ({dof},), got "
                         f"{q0.shape}/{q1.shape}/{upper.shape}")
    if planner not in PLANNERS:
        raise ValueError(f"skills/motion/ompl_adapter.py: planner: unknown {planner!r}, expected one of {PLANNERS}")
    # a measured start a little past a limit (START_LIMIT_TOL) starts at the limit
    q0 = np.where((q0 < lower) & (q0 >= lower - START_LIMIT_TOL), lower,
                  np.where((q0 > upper) & (q0 <= upper + START_LIMIT_TOL), upper, q0))
    if np.any(q0 < lower - 1e-9) or np.any(q0 > upper + 1e-9) or not is_valid(q0):
        return PlanOutcome(None, FailureReason.COLLISION, status="invalid start")
    if np.any(q1 < lower - 1e-9) or np.any(q1 > upper + 1e-9) or not is_valid(q1):
        return PlanOutcome(None, FailureReason.PLANNING_FAILED, status="invalid goal")
    ou.setLogLevel(ou.LOG_WARN)
    seed_ompl_once(seed)
    checks = [0]

    def valid(state: Any) -> bool:
        checks[0] += 1
        return bool(is_valid(np.array([state[i] for i in range(dof)])))

    # direct connection first: many place motions need no planner at all
    direct = np.stack([q0, q1])
    if path_is_valid(direct, is_valid, resolution):
        if path_is_valid(direct, is_valid, check_resolution):
            return PlanOutcome(direct, None, checks=checks[0], status="direct", length=_length(direct))

    # a path whose shortcuts graze an obstacle between the planner's checks is re-planned
    # once at the fine resolution
    out = PlanOutcome(None, FailureReason.PLANNING_FAILED)
    t_start = time.perf_counter()
    for res in dict.fromkeys((float(resolution), float(min(resolution, check_resolution)))):
        left = float(time_limit) - (time.perf_counter() - t_start)
        if left <= 0.01:
            break
        ptc = work_bounded(checks, max_checks, left)
        out = _solve(q0, q1, valid, lower, upper, planner, ptc, res, check_resolution, simplify, is_valid)
        out = PlanOutcome(out.path, out.reason, out.plan_s, out.simplify_s, checks[0], out.status, out.length,
                          {"resolution": res})
        if out.reason is not FailureReason.PLANNING_FAILED or "dense" not in out.status:
            break
    return out


def _solve(q0: FloatArray, q1: FloatArray, valid: Callable[[Any], bool], lower: FloatArray, upper: FloatArray,
           planner: str, ptc: Any, resolution: float, check_resolution: float, simplify: bool,
           is_valid: Callable[[FloatArray], bool]) -> PlanOutcome:
    """One OMPL solve + simplify + dense check; every OMPL object dies with this frame."""
    from ompl import base as ob  # noqa: PLC0415
    from ompl import geometric as og  # noqa: PLC0415

    dof = len(q0)
    space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for i in range(dof):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(valid)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(float(resolution) / space.getMaximumExtent())
    start, goal = space.allocState(), space.allocState()
    for i in range(dof):
        start[i], goal[i] = float(q0[i]), float(q1[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(_make_planner(planner, si))
    t0 = time.perf_counter()
    status = ss.solve(ptc)
    plan_s = time.perf_counter() - t0
    text = str(status)
    if not ss.haveExactSolutionPath():
        timeout = any(w in text.lower() for w in ("timeout", "approximate", "no solution"))
        return PlanOutcome(None, FailureReason.PLANNING_TIMEOUT if timeout else FailureReason.PLANNING_FAILED,
                           plan_s, status=text)
    raw_obj = ss.getSolutionPath()
    raw = np.array([[s[i] for i in range(dof)] for s in raw_obj.getStates()])
    del raw_obj
    raw[0], raw[-1] = q0, q1
    t1 = time.perf_counter()
    path = raw
    if simplify:
        # no time limit: OMPL then runs simplifyMax, a fixed amount of work, so the path does not
        # depend on the machine's speed (a timed simplification made runs unrepeatable)
        ss.simplifySolution(0.0)
        path_obj = ss.getSolutionPath()
        path = np.array([[s[i] for i in range(dof)] for s in path_obj.getStates()])
        del path_obj
        path[0], path[-1] = q0, q1
    final: FloatArray | None = path
    if simplify and not path_is_valid(path, is_valid, check_resolution):
        # OMPL's shortcuts can graze an obstacle between its checks: fall back to the raw
        # path shortened by shortcuts that pass the fine check themselves
        final = shortcut(raw, is_valid, check_resolution, np.random.default_rng(len(raw))) \
            if path_is_valid(raw, is_valid, check_resolution) else None
        text += "; simplified path failed the dense check, raw path shortcut"
    simplify_s = time.perf_counter() - t1
    if final is None or not path_is_valid(final, is_valid, check_resolution):
        return PlanOutcome(None, FailureReason.PLANNING_FAILED, plan_s, simplify_s, 0, text + "; dense re-check failed")
    return PlanOutcome(final, None, plan_s, simplify_s, 0, text, _length(final))


def shortcut(path: FloatArray, is_valid: Callable[[FloatArray], bool], resolution: float,
             rng: np.random.Generator, tries: int = 40) -> FloatArray:
    """Random shortcutting: replace sub-paths by straight segments that pass the dense check.

    Args:
        path: (K, dof) valid path.
        is_valid: the validity checker.
        resolution: dense-check step, rad.
        rng: random generator.
        tries: shortcut attempts.

    Returns:
        (K', dof) path, K' <= K, from the same start to the same goal.
    """
    P = list(dense_path(np.asarray(path, dtype=np.float64), 0.25))
    for _ in range(tries):
        if len(P) < 3:
            break
        i, j = sorted(rng.choice(len(P), size=2, replace=False))
        if j - i < 2:
            continue
        if path_is_valid(np.stack([P[i], P[j]]), is_valid, resolution):
            P = P[: i + 1] + P[j:]
    return np.asarray(P)


def _length(path: FloatArray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


__all__ = ["PLANNERS", "PlanOutcome", "dense_path", "path_is_valid", "plan_joint_path", "reseed_ompl", "seed_ompl_once",
           "shortcut", "work_bounded"]
