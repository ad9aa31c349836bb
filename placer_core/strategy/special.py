"""Polynomial special cases of the strategy ILP, the independent references of its solvers.

The paper: "if all objects have to stack in one pile, then it reduces to a dynamic programming
problem. Or if no stacking is allowed, then it becomes a maximum matching problem".
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from placer_core.strategy.instance import StrategyInstance

__all__ = ["matching_optimum", "one_pile_optimum"]


def matching_optimum(inst: StrategyInstance) -> tuple[float, list[int]]:
    """Optimum without stacking and without conflicts: a maximum-weight bipartite matching.

    Objects are matched to area slots ``(area, location)``; the weight of (object, slot) is the
    best score among the object's variables at that slot (over configurations).

    Args:
        inst: instance whose admissible variables are all area placements and with no conflicts.

    Returns:
        (optimal objective, chosen variable per object).

    Raises:
        ValueError: the instance has stacking variables or conflicts, or no perfect matching.
    """
    adm = inst.admissible()
    if (inst.on_object & adm).any() or inst.conflicts.size:
        raise ValueError("strategy: matching_optimum needs an instance without stacking and without conflicts")
    t = np.flatnonzero(adm)
    slots, slot_idx = np.unique(np.stack([inst.base[t], inst.location[t]], axis=1), axis=0, return_inverse=True)
    slot_idx = slot_idx.ravel()
    W = np.full((inst.n_objects, slots.shape[0]), -np.inf)
    best = np.full(W.shape, -1, dtype=np.int64)
    for v, s in zip(t, slot_idx, strict=True):
        i = inst.obj[v]
        if inst.score[v] > W[i, s]:
            W[i, s], best[i, s] = inst.score[v], v
    finite = np.isfinite(W)
    big = 1.0 + 2.0 * (np.abs(W[finite]).sum() if finite.any() else 0.0)
    rows, cols = linear_sum_assignment(np.where(finite, W, -big), maximize=True)
    if rows.size < inst.n_objects or not finite[rows, cols].all():
        raise ValueError("strategy: no matching places every object")
    chosen = [int(best[i, s]) for i, s in zip(rows, cols, strict=True)]
    return float(W[rows, cols].sum()), chosen


def one_pile_optimum(inst: StrategyInstance) -> tuple[float, list[int]]:
    """Optimum when all objects must form one pile on a single area slot: dynamic programming.

    With exactly one area slot, full coverage and chain stacking force one chain; the
    projected-area order fixes its object order when objects are *nested* (every configuration
    of a lower object is larger than every configuration of the next). The DP runs over that
    order with the current top's configuration as state:
    ``dp[k][c] = max_c' dp[k-1][c'] + best score of object k in config c on object k-1 in c'``.

    Args:
        inst: instance with one area slot, nested projected areas and no conflicts.

    Returns:
        (optimal objective, chosen variable per object in pile order, bottom first).

    Raises:
        ValueError: the instance is not of that form, or no pile exists.
    """
    adm = inst.admissible()
    t = np.flatnonzero(adm & ~inst.on_object)
    if inst.conflicts.size or np.unique(np.stack([inst.base[t], inst.location[t]], axis=1), axis=0).shape[0] != 1:
        raise ValueError("strategy: one_pile_optimum needs exactly one area slot and no conflicts")
    A = inst.projected_area
    order = np.argsort(-np.nanmax(A, axis=1), kind="stable")
    for lo, hi in zip(order[:-1], order[1:], strict=True):
        if not np.nanmin(A[lo]) > np.nanmax(A[hi]):
            raise ValueError("strategy: one_pile_optimum needs nested projected areas")
    n_cfg = A.shape[1]
    # best[v] per (object k, config c, base config c') for stacking on the previous object.
    dp = np.full(n_cfg, -np.inf)
    arg: list[np.ndarray] = []
    first = np.full(n_cfg, -1, dtype=np.int64)
    for v in t:
        if inst.obj[v] == order[0] and inst.score[v] > dp[inst.config[v]]:
            dp[inst.config[v]], first[inst.config[v]] = inst.score[v], v
    arg.append(first)
    for prev, k in zip(order[:-1], order[1:], strict=True):
        S = np.full((n_cfg, n_cfg), -np.inf)
        Vb = np.full((n_cfg, n_cfg), -1, dtype=np.int64)
        for v in np.flatnonzero(adm & inst.on_object & (inst.obj == k) & (inst.base == prev)):
            c, cp = inst.config[v], inst.base_config[v]
            if inst.score[v] > S[c, cp]:
                S[c, cp], Vb[c, cp] = inst.score[v], v
        tot = dp[None, :] + S
        best_prev = np.argmax(tot, axis=1)
        dp = tot[np.arange(n_cfg), best_prev]
        arg.append(np.stack([best_prev, Vb[np.arange(n_cfg), best_prev]], axis=1))
    if not np.isfinite(dp).any():
        raise ValueError("strategy: no single pile places every object")
    c = int(np.argmax(dp))
    value = float(dp[c])
    chosen: list[int] = []
    for step in reversed(arg[1:]):
        cp, v = step[c]
        chosen.append(int(v))
        c = int(cp)
    chosen.append(int(arg[0][c]))
    return value, chosen[::-1]
