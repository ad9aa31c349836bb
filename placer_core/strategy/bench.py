"""Synthetic strategy instances, candidate pruning and the solver benchmark.

Pruning (``prune_top_k``). Each object takes exactly one variable and the objective is a sum of
per-variable scores, so an object's low-scoring candidates can only enter the optimum when all
of its better candidates are blocked (slots taken, conflicts, stacking). Keeping each object's
``k`` best candidates therefore keeps the optimum unless more than ``k`` of them are blocked at
once, while the model shrinks from ``V`` to ``n_objects * k`` variables and the conflict pairs
(which also have to be computed with python-fcl) from ``O(V^2)`` to ``O((n k)^2)``. A full
apartment (51 objects x 13 areas x ~20 locations x 24 configurations plus stackings, about
3e5 variables) becomes ~1.5e3 variables at ``k = 30``. To keep a stack-free fallback the ``k``
include at least ``min_area`` direct area placements in distinct slots, and stacking variables
whose base state (object, configuration) lost all its variables are dropped (they could never
be chosen). ``pruning_bound`` reports, from the full instance, the sum of every object's best
score: an upper bound to compare the pruned optimum with.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from placer_core.strategy.instance import StrategyInstance
from placer_core.strategy.solve import build_model, solve_ilp, solve_lp_round

__all__ = ["random_instance", "add_neighbour_conflicts", "subset", "prune_top_k", "pruning_bound", "bench_strategy"]


def subset(inst: StrategyInstance, keep: NDArray[np.bool_]) -> StrategyInstance:
    """The instance restricted to variables ``keep`` (conflicts re-indexed)."""
    idx = np.full(inst.n_variables, -1, dtype=np.int64)
    idx[keep] = np.arange(int(keep.sum()))
    c = inst.conflicts
    c = idx[c[keep[c[:, 0]] & keep[c[:, 1]]]] if c.size else c
    return StrategyInstance(
        inst.n_objects,
        inst.n_areas,
        inst.obj[keep],
        inst.config[keep],
        inst.on_object[keep],
        inst.base[keep],
        inst.base_config[keep],
        inst.location[keep],
        inst.score[keep],
        inst.projected_area,
        c,
        inst.pile_ok,
    )


def random_instance(
    n_objects: int,
    n_areas: int,
    n_configs: int = 4,
    n_locations: int = 6,
    area_fraction: float = 0.5,
    stack_fraction: float = 0.3,
    conflict_prob: float = 0.2,
    seed: int = 0,
) -> StrategyInstance:
    """Random instance shaped like a scene's sampled variables.

    Each object gets an area variable for a random ``area_fraction`` of the (area, location,
    config) triples and a stacking variable (one location) for a random ``stack_fraction`` of
    the admissible (base object, base config, config) triples; scores ~ N(0, 1) plus an
    object-area affinity. Conflicts: see :func:`add_neighbour_conflicts`.
    """
    rng = np.random.default_rng(seed)
    area = rng.uniform(0.005, 0.1, size=(n_objects, n_configs))
    affinity = rng.normal(0.0, 1.0, size=(n_objects, n_areas))
    rows: list[tuple[int, int, bool, int, int, int, float]] = []
    for i in range(n_objects):
        for a in range(n_areas):
            for k in range(n_locations):
                for c in range(n_configs):
                    if rng.random() < area_fraction:
                        rows.append((i, c, False, a, -1, k, affinity[i, a] + rng.normal()))
        for r in range(n_objects):
            if r == i:
                continue
            for c in range(n_configs):
                for t in range(n_configs):
                    bigger = area[r, t] > area[i, c] or (area[r, t] == area[i, c] and r > i)
                    if bigger and rng.random() < stack_fraction:
                        rows.append((i, c, True, r, t, 0, rng.normal()))
    if not rows:
        raise ValueError("strategy: random_instance drew no variables; raise area_fraction")
    cols = list(zip(*rows, strict=True))
    inst = StrategyInstance(
        n_objects,
        n_areas,
        np.array(cols[0]),
        np.array(cols[1]),
        np.array(cols[2]),
        np.array(cols[3]),
        np.array(cols[4]),
        np.array(cols[5]),
        np.array(cols[6], dtype=np.float64),
        area,
    )
    return add_neighbour_conflicts(inst, conflict_prob, seed + 1) if conflict_prob > 0 else inst


def add_neighbour_conflicts(inst: StrategyInstance, prob: float, seed: int = 0) -> StrategyInstance:
    """Add conflicts between area variables of different objects at adjacent locations.

    Each pair (same area, ``|location difference| == 1``, different objects) conflicts with
    probability ``prob`` (a stand-in for python-fcl overlap tests of neighbouring poses).
    """
    rng = np.random.default_rng(seed)
    t = np.flatnonzero(~inst.on_object)
    pairs = [inst.conflicts]
    for a in np.unique(inst.base[t]):
        va = t[inst.base[t] == a]
        for k in np.unique(inst.location[va]):
            left = va[inst.location[va] == k]
            right = va[inst.location[va] == k + 1]
            if not left.size or not right.size:
                continue
            L, R = np.meshgrid(left, right, indexing="ij")
            m = (inst.obj[L] != inst.obj[R]) & (rng.random(L.shape) < prob)
            pairs.append(np.stack([L[m], R[m]], axis=1))
    c = np.concatenate(pairs).astype(np.int64) if len(pairs) > 1 else inst.conflicts
    return StrategyInstance(
        inst.n_objects,
        inst.n_areas,
        inst.obj,
        inst.config,
        inst.on_object,
        inst.base,
        inst.base_config,
        inst.location,
        inst.score,
        inst.projected_area,
        c,
    )


def prune_top_k(inst: StrategyInstance, k: int = 30, min_area: int = 3) -> StrategyInstance:
    """Keep each object's ``k`` best admissible variables (see module docstring).

    Args:
        inst: full instance.
        k: candidates kept per object.
        min_area: of those, at least this many direct area placements in distinct slots (when
            the object has them), taken by score.

    Returns:
        The pruned instance (variables re-indexed).
    """
    if k < 1 or min_area < 0:
        raise ValueError(f"strategy: prune_top_k needs k >= 1 and min_area >= 0, got {k}, {min_area}")
    adm = inst.admissible()
    keep = np.zeros(inst.n_variables, dtype=bool)
    order = np.argsort(-inst.score, kind="stable")
    for i in range(inst.n_objects):
        vi = order[(inst.obj[order] == i) & adm[order]]
        t = vi[~inst.on_object[vi]]
        _, first = np.unique(np.stack([inst.base[t], inst.location[t]], axis=1), axis=0, return_index=True)
        fallback = t[np.sort(first)][:min_area]
        keep[fallback] = True
        rest = vi[~keep[vi]][: max(0, k - fallback.size)]
        keep[rest] = True
    while True:  # drop stackings on base states that no longer exist
        states = set(zip(inst.obj[keep].tolist(), inst.config[keep].tolist(), strict=True))
        s = np.flatnonzero(keep & inst.on_object)
        dead = [v for v in s if (int(inst.base[v]), int(inst.base_config[v])) not in states]
        if not dead:
            break
        keep[dead] = False
    return subset(inst, keep)


def pruning_bound(inst: StrategyInstance) -> float:
    """Sum over objects of their best admissible score: an upper bound of any strategy."""
    adm = inst.admissible()
    best = np.full(inst.n_objects, -np.inf)
    np.maximum.at(best, inst.obj[adm], inst.score[adm])
    return float(best.sum())


def bench_strategy(
    inst: StrategyInstance, time_limit: float = 60.0, solvers: tuple[str, ...] = ("cbc", "highs")
) -> dict[str, Any]:
    """Time the LP relaxation (+ rounding) and the exact ILP with each solver.

    Returns:
        ``{"variables", "constraints", "conflicts", "build_seconds", "lp_seconds",
        "ilp_seconds": {solver: s}, "ilp_status": {solver: str}, "ilp_objective": {solver: f},
        "lp_bound", "rounded_objective", "rounded_feasible", "gap", "rounding_gap"}`` where
        ``gap = lp_bound - ilp optimum`` (the LP-ILP integrality gap, >= 0) and
        ``rounding_gap = ilp optimum - rounded objective`` (>= 0).
    """
    t0 = time.perf_counter()
    _, x, n_con = build_model(inst)
    build_s = time.perf_counter() - t0
    lp = solve_lp_round(inst, "highs", time_limit)
    out: dict[str, Any] = {
        "variables": len(x),
        "constraints": n_con,
        "conflicts": int(inst.conflicts.shape[0]),
        "build_seconds": build_s,
        "lp_seconds": lp.seconds,
        "ilp_seconds": {},
        "ilp_status": {},
        "ilp_objective": {},
        "lp_bound": lp.lp_bound,
        "rounded_objective": lp.objective,
        "rounded_feasible": lp.feasible,
    }
    best = -np.inf
    for s in solvers:
        a = solve_ilp(inst, s, time_limit)  # type: ignore[arg-type]
        out["ilp_seconds"][s] = a.seconds
        out["ilp_status"][s] = a.status
        out["ilp_objective"][s] = a.objective
        best = max(best, a.objective)
    out["gap"] = float(lp.lp_bound - best) if lp.lp_bound is not None and np.isfinite(best) else None
    out["rounding_gap"] = float(best - lp.objective) if np.isfinite(best) else None
    return out
