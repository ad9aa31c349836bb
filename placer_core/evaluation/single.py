"""The paper's single-object study (Tables "offline_results" and "features"), pure numpy/sklearn.

Input: per object-area pair a training and a test split of candidate placements, each with
the 145 stability features ``X``, labels ``y`` (stable and preferred) and the baselines'
inputs (``up_angle``, ``flatness``, ``height``; see :mod:`placer_core.learning.baselines`).
Every method scores the *test* split of a pair; metrics R0, P@5 and AUC are per pair, then
averaged per object (over its areas), per area (over its objects) and over all pairs (the
tables' "Average").

Methods:
- baselines ``chance``, ``flat_up``, ``lowest`` (no training);
- ``seso``: a :class:`PlacementSVM` trained on the pair's own training split; kernel (linear or
  degree-2 poly) and C chosen by stratified k-fold cross-validation *within that training
  split* (mean AUC);
- ``neno_joint`` / ``neno_indep`` / ``neno_shared``: joint, independent (voting) and
  shared-sparsity SVMs trained on the training splits of the pairs whose object AND area both
  differ from the test pair's; ``seno_joint`` / ``neso_joint`` likewise for SENO and NESO;
- the feature ablation: ``seso`` with one family (contact, caging, histogram) or all.

Hyperparameters never see a test split. Cross-task learners choose theirs by inner
leave-one-pair-out cross-validation in the same scenario over *training splits* only: an
inner held-out pair is scored on its training split by models trained on the training splits
of the pairs the scenario allows. With ``nested=True`` this runs inside every outer fold on the
outer fold's training pairs only (no data of the test object or area at all); with
``nested=False`` (cheaper) it runs once per learner over all pairs' training splits, so a test
pair's *training* split may serve as one inner validation set (its test split never does).
Cross-task training sets keep at most ``max_train_per_task`` samples per pair, drawn per class
in the pair's own class ratio (seeded) to bound the solvers' cost. Every method is scored on
the labels (stable and preferred); the cross-task learners may be *trained* on either those
labels or on stability alone (``target`` in their grid, chosen by the inner cross-validation,
which always scores the labels). Why: the preferred orientations are conventions of an area
type (a mug opening down on a rack, up on a table), and NENO holds out the test area, so what
a model learns of preference from the other areas can rank the test area's stable
placements backwards, while stability transfers. Everything is seeded.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict
from sklearn.exceptions import ConvergenceWarning
from sklearn.model_selection import StratifiedKFold

from placer_core.learning import (
    IndependentSVMs,
    PlacementSVM,
    SharedSparsitySVM,
    chance_scores,
    flat_upright_scores,
    lowest_point_scores,
    mean_metrics,
    task_metrics,
)
from placer_core.parallel import Executor, SerialExecutor

F64 = NDArray[np.float64]
#: training labels of the cross-task learners: "y" (stable and preferred) or "stable"
Target = Literal["y", "stable"]
TARGETS: tuple[str, ...] = get_args(Target)

#: Feature families of the 145 single-object features (placer_core.features SINGLE_CONFIG).
FAMILIES: dict[str, slice] = {"contact": slice(0, 12), "caging": slice(12, 49), "histogram": slice(49, 145)}
BASELINES: tuple[str, ...] = ("chance", "flat_up", "lowest")
CONTRACT_METHODS: tuple[str, ...] = (*BASELINES, "seso", "neno_joint", "neno_indep", "neno_shared")
METRICS: tuple[str, ...] = ("R0", "P@5", "AUC")
#: The paper's column order of the area-wise table (library ids).
AREA_ORDER: tuple[str, ...] = ("rack1", "rack2", "rack3", "flat", "pen-holder", "hook", "stemware-holder")


@dataclass(frozen=True)
class Split:
    """Candidates of one pair and split (n of them).

    Attributes:
        X: (n, p) features.
        y: (n,) bool, positive = stable and preferred.
        up_angle: (n,) radians between the object's upright axis and world up.
        flatness: (n,) in [0, 1], flatness of the area under the candidate.
        height: (n,) m, height of the candidate's lowest point (z up).
        stable: (n,) bool, stable by the rigid-body test (a superset of ``y``), or None when
            only ``y`` is known (then the ``stable`` training target is unavailable).
    """

    X: F64
    y: NDArray[np.bool_]
    up_angle: F64
    flatness: F64
    height: F64
    stable: NDArray[np.bool_] | None = None

    def __post_init__(self) -> None:
        n = len(self.y)
        for name in ("X", "up_angle", "flatness", "height", "stable"):
            if getattr(self, name) is not None and len(getattr(self, name)) != n:
                raise ValueError(f"placer_core/evaluation/single.py: Split.{name} has {len(getattr(self, name))} "
                                 f"rows, y has {n}")


@dataclass(frozen=True)
class PairData:
    """One object-area pair with its training and test splits."""

    object: str
    area: str
    train: Split
    test: Split

    @property
    def key(self) -> str:
        """``"object/area"``."""
        return f"{self.object}/{self.area}"


class SingleEvalConfig(BaseModel):
    """What to run and the hyperparameter grids (defaults = the full study)."""

    model_config = ConfigDict(extra="forbid")
    seed: int = 0
    kernels: tuple[str, ...] = ("linear", "poly")
    c_linear: tuple[float, ...] = (0.01, 0.1, 1.0)
    c_poly: tuple[float, ...] = (0.1, 1.0, 10.0)
    class_weight: str | None = "balanced"
    cv_folds: int = 3
    # cross-task learners
    neno_kernels: tuple[str, ...] = ("linear", "poly")
    neno_c_linear: tuple[float, ...] = (0.001, 0.01, 0.1)
    neno_c_poly: tuple[float, ...] = (0.1, 1.0, 10.0)
    #: training labels the cross-task learners may use (:data:`Target`)
    targets: tuple[Target, ...] = ("y", "stable")
    shared_c: tuple[float, ...] = (0.1,)
    shared_lambda_s: tuple[float, ...] = (0.01, 0.1)
    shared_lambda_b: tuple[float, ...] = (0.5,)
    shared_tol: float = 1e-3
    shared_max_iter: int = 4000
    #: held-out pairs of the inner CV (None = every pair: with 8 of 27 the choice followed the draw)
    inner_pairs: int | None = None
    nested: bool = False
    max_train_per_task: int | None = 300
    extra_scenarios: bool = True
    ablation: bool = True
    kernel_report: bool = True


@dataclass
class SingleRun:
    """Raw outcome: per pair and method the metrics, and the chosen hyperparameters."""

    per_pair: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    features: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    kernels: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    chosen: dict[str, Any] = field(default_factory=dict)
    counts: dict[str, dict[str, int]] = field(default_factory=dict)


def _nan_metrics() -> dict[str, float]:
    return {m: float("nan") for m in METRICS}


def _metrics(y: NDArray[np.bool_], s: F64) -> dict[str, float]:
    return task_metrics(np.where(y, 1, -1), s) if len(y) else _nan_metrics()


def baseline_metrics(pair: PairData, seed: int) -> dict[str, dict[str, float]]:
    """Metrics of the three baselines on a pair's test split."""
    t = pair.test
    rs = _seed(seed, pair.key, "baseline")
    return {
        "chance": _metrics(t.y, chance_scores(len(t.y), rs)),
        "flat_up": _metrics(t.y, flat_upright_scores(t.up_angle, t.flatness, random_state=rs)),
        "lowest": _metrics(t.y, lowest_point_scores(t.height, random_state=rs)),
    }


def _seed(seed: int, *parts: str) -> int:
    import hashlib  # noqa: PLC0415

    return int.from_bytes(hashlib.sha1("/".join([str(seed), *parts]).encode()).digest()[:4], "little")


def _svm_grid(cfg: SingleEvalConfig, kernels: Sequence[str], cross_task: bool = False) -> list[dict[str, Any]]:
    grid: list[dict[str, Any]] = []
    for k in kernels:
        if cross_task:
            cs = cfg.neno_c_linear if k == "linear" else cfg.neno_c_poly
        else:
            cs = cfg.c_linear if k == "linear" else cfg.c_poly
        grid += [{"kernel": k, "C": c} for c in cs]
    return grid


def _labels(y: NDArray[np.bool_]) -> NDArray[np.int64]:
    return np.where(y, 1, -1).astype(np.int64)


def _cv_auc(X: F64, y: NDArray[np.bool_], params: dict[str, Any], cfg: SingleEvalConfig, seed: int) -> float:
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    k = min(cfg.cv_folds, n_pos, n_neg)
    if k < 2:
        return float("nan")
    aucs = []
    for tr, va in StratifiedKFold(k, shuffle=True, random_state=seed).split(X, y):
        if np.unique(y[tr]).size < 2:
            continue
        est = PlacementSVM(class_weight=cfg.class_weight, random_state=seed, **params).fit(X[tr], _labels(y[tr]))
        aucs.append(_metrics(y[va], est.decision_function(X[va]))["AUC"])
    return float(np.nanmean(aucs)) if aucs and np.isfinite(aucs).any() else float("nan")


def _best(scores: list[float]) -> int:
    """Index of the best score (first on ties); 0 when none is finite."""
    a = np.array(scores, dtype=np.float64)
    return int(np.nanargmax(a)) if np.isfinite(a).any() else 0


def seso_metrics(pair: PairData, cfg: SingleEvalConfig, cols: slice | None = None,
                 kernels: Sequence[str] | None = None) -> tuple[dict[str, float], dict[str, Any] | None]:
    """SESO on one pair: CV on its training split picks kernel and C; scored on its test split.

    Returns:
        (metrics, chosen params or None when it could not train or the test split has no
        positive, in which case R0/AUC are undefined anyway).
    """
    tr, te = pair.train, pair.test
    if tr.y.sum() == 0 or tr.y.all() or not te.y.any():
        return _nan_metrics(), None
    sel = cols if cols is not None else slice(None)
    X, Xt = tr.X[:, sel], te.X[:, sel]
    seed = _seed(cfg.seed, pair.key, "seso")
    grid = _svm_grid(cfg, kernels or cfg.kernels)
    params = grid[_best([_cv_auc(X, tr.y, g, cfg, seed) for g in grid])] if len(grid) > 1 else grid[0]
    est = PlacementSVM(class_weight=cfg.class_weight, random_state=seed, **params).fit(X, _labels(tr.y))
    return _metrics(te.y, est.decision_function(Xt)), params


# Cross-task learning -----------------------------------------------------------------------

def allowed(scenario: str, test: tuple[str, str], other: tuple[str, str]) -> bool:
    """Whether pair ``other`` may train a model tested on pair ``test`` in ``scenario``."""
    so, sa = other[0] == test[0], other[1] == test[1]
    return {"SESO": so and sa, "NENO": not so and not sa, "SENO": not so and sa, "NESO": so and not sa}[scenario]


def _train_labels(split: Split, target: str) -> NDArray[np.bool_]:
    if target == "y":
        return split.y
    if target == "stable":
        if split.stable is None:
            raise ValueError("placer_core/evaluation/single.py: target 'stable' needs Split.stable")
        return split.stable
    raise ValueError(f"placer_core/evaluation/single.py: target must be one of {TARGETS}, got {target!r}")


def capped_indices(y: NDArray[np.bool_], cap: int | None, rng: np.random.Generator) -> NDArray[np.intp]:
    """At most ``cap`` indices of ``y``, drawn per class in ``y``'s own class ratio (sorted).

    A class that is present keeps at least one sample, so a pair never turns single-class.
    (Keeping every positive and filling up with negatives, as before, left pairs with more
    positives than ``cap`` without a single negative.)
    """
    n = len(y)
    if cap is None or n <= cap:
        return np.arange(n)
    pos, neg = np.flatnonzero(y), np.flatnonzero(~y)
    k = int(round(cap * pos.size / n))
    k = min(max(k, 1 if pos.size else 0), cap - (1 if neg.size else 0))
    return np.sort(np.concatenate([rng.permutation(pos)[:k], rng.permutation(neg)[: cap - k]]))


def stack_training(pairs: Sequence[PairData], cap: int | None, seed: int,
                   target: str = "y") -> tuple[F64, NDArray[np.int64], NDArray[np.int64]]:
    """Training splits of ``pairs`` stacked: X, labels in {-1, 1}, task index; each pair capped.

    Args:
        pairs: the training pairs (their ``train`` splits are used).
        cap: at most this many samples per pair (:func:`capped_indices`); None = all.
        seed: seed of the subsampling (per pair).
        target: ``"y"`` (stable and preferred) or ``"stable"``.
    """
    Xs, ys, ts = [], [], []
    for i, p in enumerate(pairs):
        y = _train_labels(p.train, target)
        idx = capped_indices(y, cap, np.random.default_rng(_seed(seed, p.key, "cap")))
        Xs.append(p.train.X[idx])
        ys.append(_labels(y[idx]))
        ts.append(np.full(len(idx), i))
    return np.vstack(Xs), np.concatenate(ys), np.concatenate(ts)


def split_target(params: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """``(target, learner params)`` of a cross-task grid entry (``target`` defaults to ``"y"``)."""
    rest = dict(params)
    return str(rest.pop("target", "y")), rest


def _make(learner: str, params: dict[str, Any], cfg: SingleEvalConfig, seed: int) -> Any:
    if learner == "joint":
        return PlacementSVM(class_weight=cfg.class_weight, random_state=seed, **params)
    if learner == "indep":
        return IndependentSVMs(class_weight=cfg.class_weight, random_state=seed, **params)
    if learner == "shared":
        return SharedSparsitySVM(class_weight=cfg.class_weight, tol=cfg.shared_tol, max_iter=cfg.shared_max_iter,
                                 random_state=seed, **params)
    raise ValueError(f"placer_core/evaluation/single.py: unknown learner {learner!r}")


def learner_grid(learner: str, cfg: SingleEvalConfig, has_stable: bool = True) -> list[dict[str, Any]]:
    """Hyperparameter candidates of a cross-task learner, each with its training ``target``.

    ``has_stable=False`` (some pair's data has no stability labels) drops the ``stable`` target.
    """
    if learner == "shared":
        base = [{"C": c, "lambda_s": s, "lambda_b": b} for c in cfg.shared_c for s in cfg.shared_lambda_s
                for b in cfg.shared_lambda_b]
    else:
        base = _svm_grid(cfg, cfg.neno_kernels, cross_task=True)
    targets = [t for t in cfg.targets if has_stable or t != "stable"] or ["y"]
    return [{**g, "target": t} for t in targets for g in base]


def _has_stable(pairs: Sequence[PairData]) -> bool:
    return all(p.train.stable is not None for p in pairs)


def fit_score(learner: str, params: dict[str, Any], train: Sequence[PairData], X_test: F64,
              cfg: SingleEvalConfig, seed: int) -> F64 | None:
    """Fit on the training splits of ``train`` (labels: ``params["target"]``) and score ``X_test``.

    Returns None if untrainable (a single class in the stacked labels).
    """
    target, kw = split_target(params)
    X, y, t = stack_training(train, cfg.max_train_per_task, seed, target)
    if np.unique(y).size < 2:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        est = _make(learner, kw, cfg, seed).fit(X, y, t)
    return np.asarray(est.decision_function(X_test), dtype=np.float64)


def _inner_job(job: tuple[str, dict[str, Any], list[PairData], PairData, SingleEvalConfig, int]) -> float:
    learner, params, train, q, cfg, seed = job
    s = fit_score(learner, params, train, q.train.X, cfg, seed)
    return _metrics(q.train.y, s)["AUC"] if s is not None else float("nan")


def select_params(learner: str, scenario: str, pool: Sequence[PairData], cfg: SingleEvalConfig,
                  tag: str, executor: Executor | None = None) -> tuple[dict[str, Any], list[float]]:
    """Inner leave-one-pair-out CV over training splits of ``pool`` (module docstring).

    Returns:
        (chosen params, mean inner AUC per grid entry).
    """
    grid = learner_grid(learner, cfg, _has_stable(pool))
    if len(grid) == 1:
        return grid[0], [float("nan")]
    rng = np.random.default_rng(_seed(cfg.seed, tag, learner, scenario, "inner"))
    cands = [q for q in pool if q.train.y.any() and not q.train.y.all()
             and any(allowed(scenario, (q.object, q.area), (p.object, p.area)) for p in pool)]
    held = [cands[i] for i in rng.permutation(len(cands))[: cfg.inner_pairs]]
    jobs = [(learner, g, [p for p in pool if allowed(scenario, (q.object, q.area), (p.object, p.area))], q, cfg,
             _seed(cfg.seed, tag, q.key)) for g in grid for q in held]
    aucs = np.array((executor or SerialExecutor()).map(_inner_job, jobs), dtype=np.float64).reshape(len(grid), -1)
    scores = [float(np.nanmean(a)) if np.isfinite(a).any() else float("nan") for a in aucs]
    return grid[_best(scores)], scores


def _outer_job(job: tuple[str, str, list[PairData], PairData, dict[str, Any] | None, SingleEvalConfig]
               ) -> tuple[dict[str, float], dict[str, Any] | None]:
    learner, scenario, train, p, params, cfg = job
    chosen = None
    if params is None:  # nested: choose on the outer fold's training pairs only
        params, inner = select_params(learner, scenario, train, cfg, p.key)
        chosen = {"params": params, "inner_auc": inner}
    s = fit_score(learner, params, train, p.test.X, cfg, _seed(cfg.seed, p.key, learner, scenario))
    return (_metrics(p.test.y, s) if s is not None else _nan_metrics()), chosen


def cross_task_metrics(learner: str, scenario: str, pairs: Sequence[PairData], cfg: SingleEvalConfig,
                       progress: Callable[[str], None] | None = None, executor: Executor | None = None
                       ) -> tuple[dict[str, dict[str, float]], dict[str, Any]]:
    """One learner in one cross-task scenario over every test pair.

    Returns:
        ({pair key: metrics}, {"params": ..., "inner_auc": ...} or per-pair choices when nested).
    """
    ex = executor or SerialExecutor()
    out: dict[str, dict[str, float]] = {}
    chosen: dict[str, Any] = {}
    params: dict[str, Any] | None = None
    if not cfg.nested:
        params, inner = select_params(learner, scenario, pairs, cfg, "global", ex)
        chosen = {"params": params, "inner_auc": inner, "grid": learner_grid(learner, cfg, _has_stable(pairs))}
    jobs = []
    for p in pairs:
        train = [q for q in pairs if allowed(scenario, (p.object, p.area), (q.object, q.area))]
        if not train or not p.test.y.any():
            out[p.key] = _nan_metrics()
        else:
            jobs.append((learner, scenario, train, p, params, cfg))
    for job, (m, c) in zip(jobs, ex.map(_outer_job, jobs), strict=True):
        out[job[3].key] = m
        if c is not None:
            chosen[job[3].key] = c
    if progress:
        progress(f"{scenario} {learner}")
    return {p.key: out[p.key] for p in pairs}, chosen


# The whole study ------------------------------------------------------------------------------

def _seso_job(job: tuple[PairData, SingleEvalConfig]) -> dict[str, Any]:
    p, cfg = job
    out: dict[str, Any] = {"row": baseline_metrics(p, cfg.seed), "features": {}, "kernels": {}}
    out["row"]["seso"], out["chosen"] = seso_metrics(p, cfg)
    if cfg.ablation:
        out["features"]["all"] = out["row"]["seso"]
        for fam, cols in FAMILIES.items():
            out["features"][fam] = seso_metrics(p, cfg, cols)[0]
    if cfg.kernel_report:
        for k in cfg.kernels:
            out["kernels"][f"seso_{k}"] = seso_metrics(p, cfg, kernels=[k])[0]
    return out


def run_single(pairs: Sequence[PairData], cfg: SingleEvalConfig | None = None,
               progress: Callable[[str], None] | None = None, executor: Executor | None = None) -> SingleRun:
    """Run every method of the study on ``pairs`` (work units through ``executor``, serial if None)."""
    cfg = cfg or SingleEvalConfig()
    ex = executor or SerialExecutor()
    if len({p.key for p in pairs}) != len(pairs):
        raise ValueError("placer_core/evaluation/single.py: pairs: duplicate object/area pair")
    run = SingleRun()
    run.chosen["seso"] = {}
    for p, r in zip(pairs, ex.map(_seso_job, [(p, cfg) for p in pairs]), strict=True):
        run.counts[p.key] = {"n_train": len(p.train.y), "pos_train": int(p.train.y.sum()),
                             "n_test": len(p.test.y), "pos_test": int(p.test.y.sum())}
        run.per_pair[p.key] = r["row"]
        run.chosen["seso"][p.key] = r["chosen"]
        for name, m in r["features"].items():
            run.features.setdefault(name, {})[p.key] = m
        for name, m in r["kernels"].items():
            run.kernels.setdefault(name, {})[p.key] = m
    if progress:
        progress("SESO, baselines, ablation")
    jobs = [("joint", "NENO"), ("indep", "NENO"), ("shared", "NENO")]
    if cfg.extra_scenarios:
        jobs += [("joint", "SENO"), ("joint", "NESO")]
    for learner, scen in jobs:
        res, chosen = cross_task_metrics(learner, scen, pairs, cfg, progress, ex)
        name = f"{scen.lower()}_{learner}"
        run.chosen[name] = chosen
        for key, m in res.items():
            run.per_pair[key][name] = m
    return run


def _mean(rows: Sequence[dict[str, float]]) -> dict[str, float]:
    return mean_metrics(dict(enumerate(rows)))


def summarise(run: SingleRun, pairs: Sequence[PairData]) -> dict[str, Any]:
    """The JSON of the study: per_object, per_area, average, features (issue 3's contract).

    Per object = mean over its areas' pair metrics, per area = mean over its objects', average
    = mean over all pairs (nan-aware: a pair without test positives has no R0/AUC). Every
    entry also carries ``n_<metric>`` = how many pairs entered that mean.
    """
    methods = list(next(iter(run.per_pair.values())).keys()) if run.per_pair else []
    objects = sorted({p.object for p in pairs}, key=[p.object for p in pairs].index)
    areas = sorted({p.area for p in pairs}, key=[p.area for p in pairs].index)

    areas.sort(key=lambda a: AREA_ORDER.index(a) if a in AREA_ORDER else len(AREA_ORDER))

    def group(obj: str | None = None, area: str | None = None,
              table: dict[str, dict[str, dict[str, float]]] | None = None) -> dict[str, dict[str, float]]:
        src = table if table is not None else {m: {k: r[m] for k, r in run.per_pair.items()} for m in methods}
        sel = [p for p in pairs if obj in (None, p.object) and area in (None, p.area)]
        return {m: _mean([src[m][p.key] for p in sel if p.key in src[m]]) for m in src}

    out: dict[str, Any] = {
        "per_object": {o: group(obj=o) for o in objects},
        "per_area": {a: group(area=a) for a in areas},
        "average": group(),
        "features": group(table=run.features) if run.features else {},
        "kernels": group(table=run.kernels) if run.kernels else {},
        "per_pair": run.per_pair,
        "counts": run.counts,
        "chosen": run.chosen,
    }
    if run.features:
        out["features"]["chance"] = out["average"]["chance"]
    return out
