"""The paper's robotic experiment (Table "online_results"): trained scorers and aggregation (pure).

Scorers are trained on the single-object dataset as the offline study trains them
(:mod:`placer_core.evaluation.single`): SESO = a :class:`PlacementSVM` on the task pair's own
training split, kernel and C chosen by cross-validation within it (:func:`seso_metrics`);
NENO = the shared-sparsity SVM (the paper's learner for these experiments) on the training
splits of the pairs whose object AND area both differ (:func:`allowed`), at most
``max_train_per_task`` samples per pair in the pair's class ratio, hyperparameters and the
training target (the labels or stability alone) chosen by inner leave-one-pair-out CV over
training splits (:func:`select_params`) unless given.

Aggregation (:mod:`placer_core.evaluation.robot_summary`, apart so that the scorers' cache
key, hashed from this module, changes with the training only): per (task, scenario, models),
R0 = mean over trials of the rank of the first candidate that passed the simulated stability
check (with models; None without: the paper's "-"), P_s = share of trials whose executed
placement was stable (ground truth), P_p = share stable AND placed in the preferred orientation
(the labels' rule on the pose the hand released), P_p_settled = the same on the pose after the
2 s (where those differ, the object turned while settling, within the labels' 15 degrees);
failures = {reason: count} over the trials.  The average is the mean of the task figures per
(scenario, models).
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


__all__ = ["neno_params", "stack_training", "train_neno", "train_seso"]
