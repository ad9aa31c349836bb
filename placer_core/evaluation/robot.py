"""The paper's robotic experiment (Table "online_results"): trained scorers and aggregation (pure).

Scorers are trained on the single-object dataset as the offline study trains them
(:mod:`placer_core.evaluation.single`): SESO = a :class:`PlacementSVM` on the task pair's own
training split, kernel and C chosen by cross-validation within it (:func:`seso_metrics`);
NENO = the shared-sparsity SVM (the paper's learner for these experiments) on the training
splits of the pairs whose object AND area both differ (:func:`allowed`), at most
``max_train_per_task`` samples per pair in the pair's class ratio, hyperparameters and the
training target (the labels or stability alone) chosen by inner leave-one-pair-out CV over
training splits (:func:`select_params`) unless given.

Aggregation: per (task, scenario, models): R0 = mean over trials of the rank of the first
candidate that passed the simulated stability check (with models; None without: the paper's
"-"), P_s = share of trials whose executed placement was stable (ground truth), P_p = share
stable AND in the preferred orientation; failures = {reason: count} over the trials.  The
average is the mean of the task figures per (scenario, models).
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from placer_core.evaluation.single import (
    PairData,
    SingleEvalConfig,
    allowed,
    select_params,
    seso_metrics,
    split_target,
    stack_training,
)
from placer_core.learning import PlacementSVM, SharedSparsitySVM
from placer_core.parallel import Executor

#: The paper's Table "online_results": (models, scenario) -> metric -> 10 task values then the average.
PAPER: dict[tuple[str, str], dict[str, list[float | None]]] = {
    ("with", "SESO"): {"R0": [1.0] * 11, "P_s": [100, 100, 100, 100, 100, 100, 80, 100, 100, 100, 98],
                       "P_p": [100, 100, 100, 100, 100, 100, 80, 100, 100, 100, 98]},
    ("with", "NENO"): {"R0": [1.8, 2.2, 1.0, 2.4, 1.4, 1.0, 1.2, 3.4, 3.0, 1.8, 1.9],
                       "P_s": [100, 100, 100, 80, 100, 80, 100, 100, 100, 100, 96],
                       "P_p": [100, 100, 100, 60, 100, 80, 100, 80, 100, 100, 92]},
    ("without", "SESO"): {"R0": [None] * 11, "P_s": [100, 80, 100, 80, 100, 100, 80, 100, 100, 100, 94],
                          "P_p": [100, 80, 100, 80, 80, 100, 80, 100, 100, 100, 92]},
    ("without", "NENO"): {"R0": [None] * 11, "P_s": [80, 60, 100, 80, 80, 100, 70, 70, 100, 80, 82],
                          "P_p": [80, 60, 100, 60, 70, 80, 60, 50, 80, 80, 72]},
}


def _seed(*parts: object) -> int:
    return int.from_bytes(hashlib.sha1("/".join(map(str, parts)).encode()).digest()[:4], "little")


def train_seso(pair: PairData, cfg: SingleEvalConfig) -> tuple[PlacementSVM, dict[str, Any]]:
    """SESO scorer of one pair: params by CV on its training split, fitted on all of it."""
    _, params = seso_metrics(pair, cfg)
    params = params or {"kernel": "linear", "C": 0.1}
    est = PlacementSVM(class_weight=cfg.class_weight, random_state=_seed(cfg.seed, pair.key, "robot"), **params)
    return est.fit(pair.train.X, np.where(pair.train.y, 1, -1)), params


def neno_params(pairs: Sequence[PairData], cfg: SingleEvalConfig, executor: Executor | None = None) -> dict[str, Any]:
    """Shared-sparsity hyperparameters by inner leave-one-pair-out CV in NENO (training splits)."""
    return select_params("shared", "NENO", pairs, cfg, "robot", executor)[0]


def train_neno(test: tuple[str, str], pairs: Sequence[PairData], params: dict[str, Any], cfg: SingleEvalConfig
               ) -> SharedSparsitySVM:
    """NENO scorer of a task: shared-sparsity SVM on the pairs of another object AND area."""
    train = [p for p in pairs if allowed("NENO", test, (p.object, p.area))]
    if not train:
        raise ValueError(f"placer_core/evaluation/robot.py: no NENO training pair for {test}")
    target, kw = split_target(params)
    X, y, t = stack_training(train, cfg.max_train_per_task, cfg.seed, target)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        est = SharedSparsitySVM(class_weight=cfg.class_weight, tol=cfg.shared_tol, max_iter=cfg.shared_max_iter,
                                random_state=_seed(cfg.seed, *test, "neno"), **kw)
        return est.fit(X, y, t)


def summarise_trials(trials: Sequence[dict[str, Any]], tasks: Sequence[tuple[str, str]]) -> dict[str, Any]:
    """The robot.json contract from trial outcomes (module docstring).

    Returns:
        {"tasks": [{"object", "area", "scenario", "models", "trials", "R0", "P_s", "P_p",
        "failures", "executed_rank"}], "average": {"<models>/<scenario>": {"R0", "P_s", "P_p",
        "trials", "failures"}}}; percentages in 0..100.
    """
    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for t in trials:
        groups.setdefault((t["object"], t["area"], t["scenario"], t["models"]), []).append(t)
    conds = sorted({(k[3], k[2]) for k in groups}, key=lambda c: (c[0] != "with", c[1] != "SESO"))
    rows: list[dict[str, Any]] = []
    for models, scen in conds:
        for obj, area in tasks:
            ts = groups.get((obj, area, scen, models), [])
            if not ts:
                continue
            r0 = [t["R0"] for t in ts if t.get("R0") is not None]
            ex = [t["executed_rank"] for t in ts if t.get("executed_rank") is not None]
            fails: dict[str, int] = {}
            for t in ts:
                if t.get("failure"):
                    key = f"{t['stage']}:{t['failure']}"
                    fails[key] = fails.get(key, 0) + 1
                elif not t["stable"]:
                    fails[f"ground_truth:{t.get('stability_reason')}"] = fails.get(
                        f"ground_truth:{t.get('stability_reason')}", 0) + 1
                elif not t["preferred"]:
                    fails["ground_truth:not_preferred"] = fails.get("ground_truth:not_preferred", 0) + 1
            rows.append({"object": obj, "area": area, "scenario": scen, "models": models, "trials": len(ts),
                         "R0": float(np.mean(r0)) if (r0 and models == "with") else None,
                         "P_s": 100.0 * float(np.mean([t["stable"] for t in ts])),
                         "P_p": 100.0 * float(np.mean([t["preferred"] for t in ts])),
                         "executed_rank": float(np.mean(ex)) if ex else None,
                         "failures": dict(sorted(fails.items()))})
    average: dict[str, Any] = {}
    for models, scen in conds:
        sel = [r for r in rows if r["models"] == models and r["scenario"] == scen]
        r0 = [r["R0"] for r in sel if r["R0"] is not None]
        fails = {}
        for r in sel:
            for k, v in r["failures"].items():
                fails[k] = fails.get(k, 0) + v
        average[f"{models}/{scen}"] = {"models": models, "scenario": scen, "tasks": len(sel),
                                       "trials": int(sum(r["trials"] for r in sel)),
                                       "R0": float(np.mean(r0)) if r0 else None,
                                       "P_s": float(np.mean([r["P_s"] for r in sel])),
                                       "P_p": float(np.mean([r["P_p"] for r in sel])),
                                       "failures": dict(sorted(fails.items()))}
    return {"tasks": rows, "average": average}


__all__ = ["PAPER", "neno_params", "stack_training", "summarise_trials", "train_neno", "train_seso"]
