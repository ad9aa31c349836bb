"""Ranking metrics of the paper's evaluation (Section "Evaluation Metrics").

The learner scores the candidate placements of one task (one object in one area); the
candidates are ranked by decreasing score and the metrics below are computed on that ranking:

- ``R0``: the rank of the first valid (positive) placement, counted from 1, so ``R0 = 1`` is
  ideal (the paper: "R0 = 1 ideally"). Undefined (``nan``) when the task has no positive.
- ``P@5``: the fraction of positives among the top 5 candidates (among all candidates when
  there are fewer than 5).
- ``AUC``: ``sklearn.metrics.roc_auc_score`` over all candidates; ``nan`` when one class is
  absent (the ROC curve is undefined).

Ties are broken *pessimistically*: among candidates with equal score the negatives are ranked
first. A constant scorer therefore gets the worst ``R0`` and ``P@5`` instead of profiting from
the input order. Averages over tasks (the paper's tables average per-task numbers) use
``nanmean``, i.e. a task where a metric is undefined does not enter that metric's mean; the
number of tasks that entered each mean is returned beside it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.metrics import roc_auc_score

__all__ = ["ranking_order", "r0", "precision_at_k", "auc", "task_metrics", "evaluate_tasks", "mean_metrics"]


def _as_binary(y_true: ArrayLike, scores: ArrayLike) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    y = np.asarray(y_true).ravel()
    s = np.asarray(scores, dtype=np.float64).ravel()
    if y.shape != s.shape:
        raise ValueError(f"metrics: y_true has {y.size} entries but scores has {s.size}")
    if not np.all(np.isfinite(s)):
        raise ValueError("metrics: scores must be finite")
    uniq = np.unique(y)
    if not set(uniq.tolist()) <= {-1, 0, 1}:
        raise ValueError(f"metrics: y_true must be binary in {{-1, 0, 1}}, got {uniq[:5]}")
    return y > 0, s


def ranking_order(y_true: ArrayLike, scores: ArrayLike) -> NDArray[np.intp]:
    """Indices of the candidates by decreasing score, ties broken with negatives first.

    Args:
        y_true: (n,) labels, positive iff > 0.
        scores: (n,) scores, higher is better.

    Returns:
        (n,) permutation; element 0 is the top-ranked candidate.
    """
    pos, s = _as_binary(y_true, scores)
    # lexsort: last key is primary. Sort by -score, then positives after negatives.
    return np.lexsort((pos.astype(np.int8), -s))


def r0(y_true: ArrayLike, scores: ArrayLike) -> float:
    """Rank (from 1) of the first positive in the ranking; ``nan`` without positives."""
    pos, s = _as_binary(y_true, scores)
    if not pos.any():
        return float("nan")
    order = ranking_order(pos, s)
    return float(np.flatnonzero(pos[order])[0] + 1)


def precision_at_k(y_true: ArrayLike, scores: ArrayLike, k: int = 5) -> float:
    """Fraction of positives among the top ``min(k, n)`` candidates; ``nan`` if n == 0."""
    pos, s = _as_binary(y_true, scores)
    if pos.size == 0:
        return float("nan")
    if k < 1:
        raise ValueError(f"metrics: k must be >= 1, got {k}")
    order = ranking_order(pos, s)
    return float(pos[order[: min(k, pos.size)]].mean())


def auc(y_true: ArrayLike, scores: ArrayLike) -> float:
    """ROC AUC (ties count one half); ``nan`` when only one class is present."""
    pos, s = _as_binary(y_true, scores)
    if pos.all() or not pos.any():
        return float("nan")
    return float(roc_auc_score(pos, s))


def task_metrics(y_true: ArrayLike, scores: ArrayLike) -> dict[str, float]:
    """``{"R0", "P@5", "AUC"}`` of one task's candidate list."""
    return {"R0": r0(y_true, scores), "P@5": precision_at_k(y_true, scores, 5), "AUC": auc(y_true, scores)}


def mean_metrics(per_task: Mapping[Any, Mapping[str, float]]) -> dict[str, float]:
    """Nan-aware mean of per-task metrics, with ``n_<metric>`` = number of tasks averaged."""
    out: dict[str, float] = {}
    for name in ("R0", "P@5", "AUC"):
        vals = np.array([m[name] for m in per_task.values()], dtype=np.float64)
        ok = np.isfinite(vals)
        out[name] = float(vals[ok].mean()) if ok.any() else float("nan")
        out[f"n_{name}"] = float(ok.sum())
    return out


def evaluate_tasks(y_true: ArrayLike, scores: ArrayLike, tasks: ArrayLike) -> dict[str, Any]:
    """Per-task metrics (each task ranks only its own candidates) and their mean.

    Args:
        y_true: (n,) labels, positive iff > 0.
        scores: (n,) scores.
        tasks: (n,) hashable task id per candidate (e.g. an object-area pair index).

    Returns:
        ``{"per_task": {task: {"R0", "P@5", "AUC"}}, "mean": {...}}``.
    """
    y = np.asarray(y_true).ravel()
    s = np.asarray(scores, dtype=np.float64).ravel()
    t = np.asarray(tasks).ravel()
    if not (y.size == s.size == t.size):
        raise ValueError(f"metrics: y_true ({y.size}), scores ({s.size}) and tasks ({t.size}) differ in length")
    per_task: dict[Any, dict[str, float]] = {}
    for task in np.unique(t):
        m = t == task
        per_task[task.item() if hasattr(task, "item") else task] = task_metrics(y[m], s[m])
    return {"per_task": per_task, "mean": mean_metrics(per_task)}
