"""The paper's placing-strategy ILP (Section "Inference") with PuLP: exact and LP + rounding.

Over the admissible variables ``x_v in {0, 1}`` of a :class:`StrategyInstance`::

    max  sum_v score_v x_v
    s.t. sum_{v: obj=i} x_v = 1                                  for every object i (full coverage)
         sum_{v: on (r, t)} x_v <= sum_{v: obj=r, config=t} x_v  for every object state (r, t)
                                      (stacking consistency; with coverage it gives chain stacking:
                                       at most one object directly on r, and only if r is placed)
         sum_{v on area a at location k} x_v <= 1                for every area slot (a, k)
         x_v + x_w <= 1                                          for every conflict pair (non-overlap)

With ``pile_ok`` (the stacked object must belong on its pile's area), binary ``y_ia`` say that
object i's pile stands on area a, and ``X_ir`` is the sum of the variables stacking i on r::

         sum_a y_ia = 1                                          for every object i
         sum_{v: obj=i, area a} x_v <= y_ia                      (an object on an area: its pile's area)
         y_ia >= y_ra + X_ir - 1                                 for every stacked pair (i, r), area a
         X_ir + y_ra <= 1                                        for every a with pile_ok[i, a] False

Acyclicity is enforced by admissibility (the projected-area order), as in the paper.
``solve_ilp`` solves it exactly (CBC or HiGHS); ``solve_lp_round`` solves the LP relaxation,
rounds greedily by LP value and repairs (see its docstring). HiGHS prints a banner once per
process even with ``msg=False``; it is silenced by redirecting file descriptor 1 during solves.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
import warnings
from collections.abc import Iterator
from typing import Literal

import numpy as np
import pulp
from numpy.typing import NDArray

from placer_core.strategy.instance import Assignment, Placement, StrategyInstance, check_assignment, objective_of

__all__ = ["solve_ilp", "solve_lp_round", "build_model", "StrategyInfeasible", "Solver"]

Solver = Literal["cbc", "highs"]


class StrategyInfeasible(ValueError):
    """No placing strategy satisfies the constraints."""


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Redirect OS-level stdout to /dev/null (HiGHS writes its banner from C)."""
    sys.stdout.flush()
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        fd = 1
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def _solver(name: str, time_limit: float | None) -> pulp.LpSolver:
    if name == "cbc":
        # The bundled CBC binary (COIN_CMD would need a system cbc); its 4.0 deprecation is noise.
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="PULP_CBC_CMD is deprecated", category=DeprecationWarning)
            return pulp.PULP_CBC_CMD(msg=False, timeLimit=time_limit)
    if name == "highs":
        return pulp.HiGHS(msg=False, timeLimit=time_limit)
    raise ValueError(f"strategy: solver must be 'cbc' or 'highs', got {name!r}")


def build_model(inst: StrategyInstance, relax: bool = False) -> tuple[pulp.LpProblem, dict[int, pulp.LpVariable], int]:
    """The PuLP model over the admissible variables.

    Returns:
        (problem, variables by instance index, number of constraints).
    """
    adm = np.flatnonzero(inst.admissible())
    cat = pulp.LpContinuous if relax else pulp.LpBinary
    prob = pulp.LpProblem("placing_strategy", pulp.LpMaximize)
    x = {int(v): prob.add_variable(f"x{v}", lowBound=0, upBound=1, cat=cat) for v in adm}
    prob += pulp.lpSum(float(inst.score[v]) * x[v] for v in x)
    n_con = 0
    by_obj: dict[int, list[int]] = {}
    by_state: dict[tuple[int, int], list[int]] = {}
    on_state: dict[tuple[int, int], list[int]] = {}
    by_slot: dict[tuple[int, int], list[int]] = {}
    for v in x:
        by_obj.setdefault(int(inst.obj[v]), []).append(v)
        by_state.setdefault((int(inst.obj[v]), int(inst.config[v])), []).append(v)
        if inst.on_object[v]:
            on_state.setdefault((int(inst.base[v]), int(inst.base_config[v])), []).append(v)
        else:
            by_slot.setdefault((int(inst.base[v]), int(inst.location[v])), []).append(v)
    for i in range(inst.n_objects):
        prob += pulp.lpSum(x[v] for v in by_obj.get(i, [])) == 1, f"cover_{i}"
        n_con += 1
    for (r, t), tops in on_state.items():
        prob += pulp.lpSum(x[v] for v in tops) <= pulp.lpSum(x[v] for v in by_state.get((r, t), [])), f"stack_{r}_{t}"
        n_con += 1
    for (a, k), vs in by_slot.items():
        if len(vs) > 1:
            prob += pulp.lpSum(x[v] for v in vs) <= 1, f"slot_{a}_{k}"
            n_con += 1
    for n, (a, b) in enumerate(inst.conflicts):
        if int(a) in x and int(b) in x and inst.obj[a] != inst.obj[b]:
            prob += x[int(a)] + x[int(b)] <= 1, f"conf_{n}"
            n_con += 1
    if inst.pile_ok is not None and on_state:
        n_con += _pile_constraints(prob, inst, x, cat)
    return prob, x, n_con


def _pile_constraints(prob: pulp.LpProblem, inst: StrategyInstance, x: dict[int, pulp.LpVariable], cat: str) -> int:
    """The pile-area rows of the module docstring; returns how many were added."""
    assert inst.pile_ok is not None
    m = inst.n_areas
    y = {(i, a): prob.add_variable(f"y{i}_{a}", lowBound=0, upBound=1, cat=cat)
         for i in range(inst.n_objects) for a in range(m)}
    on_area: dict[tuple[int, int], list[int]] = {}
    stacked: dict[tuple[int, int], list[int]] = {}
    for v in x:
        key = (int(inst.obj[v]), int(inst.base[v]))
        (stacked if inst.on_object[v] else on_area).setdefault(key, []).append(v)
    n = 0
    for i in range(inst.n_objects):
        prob += pulp.lpSum(y[i, a] for a in range(m)) == 1, f"pile_{i}"
        n += 1
    for (i, a), vs in on_area.items():
        prob += pulp.lpSum(x[v] for v in vs) <= y[i, a], f"pile_on_{i}_{a}"
        n += 1
    for (i, r), vs in stacked.items():
        X = pulp.lpSum(x[v] for v in vs)
        for a in range(m):
            if inst.pile_ok[i, a]:
                prob += y[i, a] >= y[r, a] + X - 1, f"pile_up_{i}_{r}_{a}"
            else:
                prob += X + y[r, a] <= 1, f"pile_no_{i}_{r}_{a}"
            n += 1
    return n


def _assignment(
    inst: StrategyInstance,
    chosen: list[int],
    method: str,
    status: str,
    seconds: float,
    n_con: int,
    lp_bound: float | None = None,
) -> Assignment:
    per_obj: list[Placement | None] = [None] * inst.n_objects
    for v in chosen:
        i = int(inst.obj[v])
        per_obj[i] = Placement(
            object=i,
            variable=int(v),
            config=int(inst.config[v]),
            on_object=bool(inst.on_object[v]),
            base=int(inst.base[v]),
            base_config=int(inst.base_config[v]),
            location=int(inst.location[v]),
            score=float(inst.score[v]),
        )
    obj = objective_of(inst, chosen)
    feasible = not check_assignment(inst, chosen)
    gap = None if lp_bound is None else float(lp_bound - obj)
    n_var = int(inst.admissible().sum())
    return Assignment(tuple(per_obj), obj, feasible, method, status, seconds, n_var, n_con, lp_bound, gap)


def _solve(prob: pulp.LpProblem, solver: str, time_limit: float | None) -> str:
    s = _solver(solver, time_limit)
    if solver == "highs":
        with _quiet_stdout():
            prob.solve(s)
    else:
        prob.solve(s)
    return str(pulp.LpStatus[prob.status])


def solve_ilp(inst: StrategyInstance, solver: Solver = "highs", time_limit: float | None = 60.0) -> Assignment:
    """Exact ILP optimum (within the time limit; then the best incumbent, status says so).

    Raises:
        StrategyInfeasible: no feasible strategy exists.
    """
    t0 = time.perf_counter()
    prob, x, n_con = build_model(inst, relax=False)
    status = _solve(prob, solver, time_limit)
    seconds = time.perf_counter() - t0
    if status == "Infeasible":
        raise StrategyInfeasible(f"strategy: ILP is {status.lower()} ({len(x)} variables, {n_con} constraints)")
    chosen = [v for v, var in x.items() if (var.value() or 0.0) > 0.5]
    return _assignment(inst, chosen, f"ilp-{solver}", status, seconds, n_con)


def _greedy_round(inst: StrategyInstance, order: NDArray[np.intp], candidates: NDArray[np.bool_]) -> list[int]:
    """Accept variables in ``order`` while every constraint stays satisfied (see solve_lp_round)."""
    placed_state: dict[int, int] = {}  # object -> config
    bottom: dict[int, int] = {}  # object -> the area its pile stands on
    has_top: set[int] = set()
    used_slot: set[tuple[int, int]] = set()
    blocked = np.zeros(inst.n_variables, dtype=bool)
    nbrs: dict[int, list[int]] = {}
    for a, b in inst.conflicts:
        nbrs.setdefault(int(a), []).append(int(b))
        nbrs.setdefault(int(b), []).append(int(a))
    chosen: list[int] = []
    changed = True
    while changed:  # later passes pick up stackings whose base was accepted after them
        changed = False
        for v in order:
            v = int(v)
            i = int(inst.obj[v])
            if not candidates[v] or i in placed_state or blocked[v]:
                continue
            if inst.on_object[v]:
                r, t = int(inst.base[v]), int(inst.base_config[v])
                if placed_state.get(r) != t or r in has_top:
                    continue
                if inst.pile_ok is not None and not inst.pile_ok[i, bottom[r]]:
                    continue
            else:
                if (int(inst.base[v]), int(inst.location[v])) in used_slot:
                    continue
            chosen.append(v)
            placed_state[i] = int(inst.config[v])
            if inst.on_object[v]:
                has_top.add(int(inst.base[v]))
                bottom[i] = bottom[int(inst.base[v])]
            else:
                used_slot.add((int(inst.base[v]), int(inst.location[v])))
                bottom[i] = int(inst.base[v])
            for w in nbrs.get(v, []):
                blocked[w] = True
            changed = True
    return chosen


def solve_lp_round(inst: StrategyInstance, solver: Solver = "highs", time_limit: float | None = 60.0) -> Assignment:
    """LP relaxation, then greedy rounding by LP value and repair.

    1. Solve the LP relaxation (its optimum ``lp_bound`` bounds the ILP optimum from above).
    2. Rounding: visit admissible variables by decreasing LP value (ties: higher score first) and
       accept one when its object is unplaced, its slot is free, it conflicts with no accepted
       variable and, for a stacking, its base is already accepted in the right configuration
       with nothing on it (and, with ``pile_ok``, the base's pile stands on an area the object
       may be on); repeat passes until nothing changes.
    3. Repair: objects left unplaced (their LP mass went to options that rounding excluded) get
       the same greedy over *all* their admissible variables by decreasing score; if one is
       still unplaced, an accepted non-base placement that blocks one of its options is undone
       (that object is re-placed greedily) when both then fit. Objects that cannot be repaired
       stay unplaced and ``feasible`` is False.
    4. Local improvement (1-opt): each object in turn moves to its best-scoring variable that
       fits beside all other choices, while that raises the objective (at most 5 sweeps).

    Raises:
        StrategyInfeasible: the LP relaxation is infeasible (so is the ILP).
    """
    t0 = time.perf_counter()
    prob, x, n_con = build_model(inst, relax=True)
    status = _solve(prob, solver, time_limit)
    if status != "Optimal":
        raise StrategyInfeasible(f"strategy: LP relaxation is {status.lower()}")
    lp_bound = float(pulp.value(prob.objective) or 0.0)
    val = np.zeros(inst.n_variables)
    for v, var in x.items():
        val[v] = var.value() or 0.0
    adm = inst.admissible()
    order = np.lexsort((-inst.score, -val))
    chosen = _greedy_round(inst, order, adm & (val > 1e-9))
    unplaced = sorted(set(range(inst.n_objects)) - {int(inst.obj[v]) for v in chosen})
    if unplaced:
        by_score = np.argsort(-inst.score, kind="stable")
        cand = adm.copy()
        fixed = np.zeros(inst.n_variables, dtype=bool)
        fixed[chosen] = True
        # Keep the rounded choices first, then fill with everything else by score.
        chosen = _greedy_round(
            inst, np.concatenate([np.array(chosen, dtype=np.intp), by_score[~fixed[by_score]]]), cand
        )
        chosen = _repair_swaps(inst, chosen, by_score, adm)
    chosen = _one_opt(inst, chosen, adm)
    seconds = time.perf_counter() - t0
    return _assignment(inst, chosen, f"lp-round-{solver}", status, seconds, n_con, lp_bound)


def _repair_swaps(
    inst: StrategyInstance, chosen: list[int], by_score: NDArray[np.intp], adm: NDArray[np.bool_]
) -> list[int]:
    """Undo one blocking placement per still-unplaced object when that lets both be placed."""
    for _ in range(inst.n_objects):
        placed = {int(inst.obj[v]) for v in chosen}
        unplaced = [i for i in range(inst.n_objects) if i not in placed]
        if not unplaced:
            break
        improved = False
        bases = {int(inst.base[v]) for v in chosen if inst.on_object[v]}
        for i in unplaced:
            for w in chosen:
                k = int(inst.obj[w])
                if k in bases:
                    continue
                trial = [v for v in chosen if v != w]
                order = np.concatenate(
                    [
                        np.array(trial, dtype=np.intp),
                        by_score[inst.obj[by_score] == i],
                        by_score[inst.obj[by_score] == k],
                    ]
                )
                new = _greedy_round(inst, order, adm)
                if len({int(inst.obj[v]) for v in new}) > len(placed):
                    chosen, improved = new, True
                    break
            if improved:
                break
        if not improved:
            break
    return chosen


def _one_opt(inst: StrategyInstance, chosen: list[int], adm: NDArray[np.bool_], sweeps: int = 5) -> list[int]:
    """Move single objects to better variables while feasible and improving."""
    by_score = np.argsort(-inst.score, kind="stable")
    for _ in range(sweeps):
        improved = False
        for i in range(inst.n_objects):
            cur = [v for v in chosen if inst.obj[v] == i]
            others = [v for v in chosen if inst.obj[v] != i]
            cand = by_score[(inst.obj[by_score] == i) & adm[by_score]]
            if cur:
                cand = cand[inst.score[cand] > inst.score[cur[0]]]
            if not cand.size:
                continue
            new = _greedy_round(inst, np.concatenate([np.array(others, dtype=np.intp), cand]), adm)
            if len(new) >= len(chosen) and objective_of(inst, new) > objective_of(inst, chosen) + 1e-12:
                chosen, improved = new, True
        if not improved:
            break
    return chosen
