"""The paper's raw point-cloud stability experiment (Table "stability"), pure numpy/sklearn.

Input: per scene a list of tasks (one object in one area), each with the candidates' 178
multi-object stability features ``X``, labels ``y`` (stable and preferred) and the raw
object cloud's ``height`` and ``width`` at each candidate (for the heuristics).

Leave-one-object-out within a scene: for every object of the scene, learners are trained on
the tasks of the scene's *other* objects and score each task of the held-out object, so the
test object is always new.  Metrics R0, P@5 and AUC are computed per task, averaged per
scene, and the "average" is the mean of the four scene figures (as in the paper's table).

Methods (the paper's rows):
- ``chance``: random scores;
- ``vert``: random among the candidates where the object is vertical (height > width)
  first, then the others;
- ``hori``: the same with horizontal (not vertical) first;
- ``lin_<family>`` / ``poly_<family>``: :class:`PlacementSVM` (linear, degree-2 polynomial)
  on one feature family (contact, caging, hist) or all 178.  C is chosen per fold by inner
  leave-one-object-out cross-validation over the fold's training objects (mean AUC), so no
  hyperparameter ever sees the test object.
"""

from __future__ import annotations

import hashlib
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict
from sklearn.exceptions import ConvergenceWarning

from placer_core.features.stability import MULTI_FAMILIES
from placer_core.learning import PlacementSVM, chance_scores, mean_metrics, task_metrics

F64 = NDArray[np.float64]

#: Feature families of the 178 multi-object features, under the paper's row names.
FAMILIES: dict[str, slice] = {"contact": MULTI_FAMILIES["contact"], "caging": MULTI_FAMILIES["caging"],
                              "hist": MULTI_FAMILIES["histogram"], "all": slice(0, 178)}
BASELINES: tuple[str, ...] = ("chance", "vert", "hori")
METHODS: tuple[str, ...] = (*BASELINES, *(f"{k}_{f}" for k in ("lin", "poly") for f in FAMILIES))
SCENE_ORDER: tuple[str, ...] = ("dish-racks", "stemware-holder", "closet", "pen-holder")

#: The paper's Table "stability": method -> scene (and "average") -> (R0, P@5, AUC).
PAPER: dict[str, dict[str, tuple[float, float, float]]] = {}
_PAPER_ROWS = {
    "chance": "1.5 0.70 0.50 2.0 0.48 0.50 2.0 0.47 0.50 2.1 0.44 0.50 1.9 0.52 0.50",
    "vert": "1.3 0.79 0.74 2.0 0.70 0.77 2.5 0.63 0.71 1.0 1.00 1.00 1.7 0.78 0.80",
    "hori": "2.1 0.22 0.48 4.3 0.35 0.54 6.0 0.03 0.36 7.2 0.00 0.38 4.9 0.15 0.44",
    "lin_contact": "1.9 0.81 0.80 2.0 0.60 0.71 1.8 0.70 0.79 1.0 0.81 0.91 1.7 0.73 0.80",
    "lin_caging": "3.5 0.60 0.74 1.3 0.94 0.95 1.2 0.93 0.77 2.5 0.70 0.85 2.1 0.79 0.83",
    "lin_hist": "1.4 0.93 0.93 2.3 0.70 0.85 1.0 1.00 0.99 1.0 1.00 1.00 1.4 0.91 0.94",
    "lin_all": "1.2 0.91 0.91 2.0 0.80 0.86 1.0 1.00 1.00 1.0 1.00 1.00 1.3 0.93 0.94",
    "poly_contact": "1.2 0.95 0.88 1.0 0.80 0.85 1.2 0.93 0.93 1.2 0.91 0.88 1.1 0.90 0.89",
    "poly_caging": "2.1 0.81 0.87 2.0 0.60 0.79 1.0 0.97 0.94 2.2 0.70 0.88 1.8 0.77 0.87",
    "poly_hist": "1.2 0.94 0.91 3.0 0.30 0.67 1.0 1.00 1.00 1.0 1.00 1.00 1.6 0.81 0.90",
    "poly_all": "1.1 0.95 0.94 1.8 0.60 0.92 1.0 1.00 1.00 1.0 1.00 1.00 1.2 0.89 0.96",
}
for _m, _row in _PAPER_ROWS.items():
    _v = [float(x) for x in _row.split()]
    PAPER[_m] = {s: (_v[3 * i], _v[3 * i + 1], _v[3 * i + 2]) for i, s in enumerate((*SCENE_ORDER, "average"))}


@dataclass(frozen=True)
class RawTask:
    """The labelled candidates of one object in one area of a scene (n of them).

    Attributes:
        scene, object, area: names.
        X: (n, 178) features.
        y: (n,) bool, positive = stable and preferred.
        height, width: (n,) m, extents of the object's cloud at each candidate.
    """

    scene: str
    object: str
    area: str
    X: F64
    y: NDArray[np.bool_]
    height: F64
    width: F64

    def __post_init__(self) -> None:
        n = len(self.y)
        for name in ("X", "height", "width"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"placer_core/evaluation/stability_raw.py: RawTask.{name} has "
                                 f"{len(getattr(self, name))} rows, y has {n}")

    @property
    def key(self) -> str:
        """``"scene/object/area"``."""
        return f"{self.scene}/{self.object}/{self.area}"


class RawEvalConfig(BaseModel):
    """Hyperparameter grids and what to run."""

    model_config = ConfigDict(extra="forbid")
    seed: int = 0
    c_linear: tuple[float, ...] = (0.01, 0.1, 1.0)
    c_poly: tuple[float, ...] = (0.1, 1.0, 10.0)
    class_weight: str | None = "balanced"
    methods: tuple[str, ...] = METHODS


@dataclass
class RawRun:
    """Per task and method the metrics; per fold and learner the chosen C."""

    per_task: dict[str, dict[str, dict[str, float]]] = field(default_factory=dict)
    chosen: dict[str, dict[str, float]] = field(default_factory=dict)


def _seed(seed: int, *parts: str) -> int:
    return int.from_bytes(hashlib.sha1("/".join([str(seed), *parts]).encode()).digest()[:4], "little")


def _metrics(y: NDArray[np.bool_], s: F64) -> dict[str, float]:
    if len(y) == 0:
        return {"R0": float("nan"), "P@5": float("nan"), "AUC": float("nan")}
    return task_metrics(np.where(y, 1, -1), s)


def heuristic_scores(task: RawTask, method: str, seed: int) -> F64:
    """Scores of a baseline: ``chance``, ``vert`` (vertical first) or ``hori`` (horizontal first).

    Within each group the order is random (the paper: "chosen randomly from samples where").
    """
    r = chance_scores(len(task.y), _seed(seed, task.key, method))
    if method == "chance":
        return r
    vertical = task.height > task.width
    if method == "vert":
        return vertical.astype(np.float64) + r
    if method == "hori":
        return (~vertical).astype(np.float64) + r
    raise ValueError(f"placer_core/evaluation/stability_raw.py: unknown heuristic {method!r}")


def _stack(tasks: Sequence[RawTask], cols: slice) -> tuple[F64, NDArray[np.int64]]:
    X = np.vstack([t.X[:, cols] for t in tasks])
    y = np.concatenate([np.where(t.y, 1, -1) for t in tasks]).astype(np.int64)
    return X, y


def _fit_score(kernel: str, C: float, train: Sequence[RawTask], test: Sequence[RawTask], cols: slice,
               cfg: RawEvalConfig, seed: int) -> list[F64] | None:
    X, y = _stack(train, cols)
    if np.unique(y).size < 2:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        est = PlacementSVM(kernel=kernel, C=C, class_weight=cfg.class_weight, random_state=seed).fit(X, y)  # type: ignore[arg-type]
    return [est.decision_function(t.X[:, cols]) for t in test]


def _choose_c(kernel: str, train: Sequence[RawTask], cols: slice, cfg: RawEvalConfig, tag: str
              ) -> tuple[float, list[float]]:
    """Inner leave-one-object-out over the training objects: the C with the best mean AUC."""
    grid = cfg.c_linear if kernel == "linear" else cfg.c_poly
    objects = sorted({t.object for t in train})
    if len(grid) == 1 or len(objects) < 2:
        return grid[0], [float("nan")] * len(grid)
    scores = []
    for C in grid:
        aucs = []
        for o in objects:
            inner_test = [t for t in train if t.object == o]
            s = _fit_score(kernel, C, [t for t in train if t.object != o], inner_test, cols, cfg,
                           _seed(cfg.seed, tag, o))
            if s is not None:
                aucs += [_metrics(t.y, si)["AUC"] for t, si in zip(inner_test, s, strict=True)]
        a = np.array(aucs, dtype=np.float64)
        scores.append(float(np.nanmean(a)) if np.isfinite(a).any() else float("nan"))
    arr = np.array(scores)
    return grid[int(np.nanargmax(arr)) if np.isfinite(arr).any() else 0], scores


def run_raw(tasks: Sequence[RawTask], cfg: RawEvalConfig | None = None,
            progress: Callable[[str], None] | None = None) -> RawRun:
    """Every method on every task, leave-one-object-out within each scene."""
    cfg = cfg or RawEvalConfig()
    if len({t.key for t in tasks}) != len(tasks):
        raise ValueError("placer_core/evaluation/stability_raw.py: tasks: duplicate scene/object/area")
    unknown = [m for m in cfg.methods if m not in METHODS]
    if unknown:
        raise ValueError(f"placer_core/evaluation/stability_raw.py: methods: unknown {unknown}")
    run = RawRun()
    for t in tasks:
        run.per_task[t.key] = {m: _metrics(t.y, heuristic_scores(t, m, cfg.seed)) for m in cfg.methods
                               if m in BASELINES}
    scenes = list(dict.fromkeys(t.scene for t in tasks))
    learned = [m for m in cfg.methods if m not in BASELINES]
    for scene in scenes:
        st = [t for t in tasks if t.scene == scene]
        for o in dict.fromkeys(t.object for t in st):
            test = [t for t in st if t.object == o]
            train = [t for t in st if t.object != o]
            for m in learned:
                kind, fam = m.split("_", 1)
                kernel = "linear" if kind == "lin" else "poly"
                cols = FAMILIES[fam]
                tag = f"{scene}/{o}/{m}"
                C, _ = _choose_c(kernel, train, cols, cfg, tag)
                run.chosen[tag] = {"C": C}
                s = _fit_score(kernel, C, train, test, cols, cfg, _seed(cfg.seed, tag)) if train else None
                for t, si in zip(test, s if s is not None else [None] * len(test), strict=True):
                    run.per_task[t.key][m] = _metrics(t.y, si) if si is not None else _metrics(t.y[:0], t.X[:0, 0])
            if progress:
                progress(f"{scene}: held out {o}")
    return run


def summarise(run: RawRun, tasks: Sequence[RawTask]) -> dict[str, Any]:
    """The JSON of the experiment: ``{"scenes": {scene: {method: {R0, P@5, AUC}}}, "average": ...}``.

    A scene's figure is the nan-aware mean over its tasks (a task without positives has no R0
    or AUC); the average is the mean over the scenes' figures.
    """
    scenes = [s for s in SCENE_ORDER if any(t.scene == s for t in tasks)]
    scenes += [s for s in dict.fromkeys(t.scene for t in tasks) if s not in scenes]
    methods = [m for m in METHODS if tasks and m in run.per_task[tasks[0].key]]
    out_scenes = {s: {m: mean_metrics({t.key: run.per_task[t.key][m] for t in tasks if t.scene == s})
                      for m in methods} for s in scenes}
    average = {m: {k: float(np.nanmean([out_scenes[s][m][k] for s in scenes]))
                   if np.isfinite([out_scenes[s][m][k] for s in scenes]).any() else float("nan")
                   for k in ("R0", "P@5", "AUC")} for m in methods}
    counts = {t.key: {"n": len(t.y), "pos": int(t.y.sum())} for t in tasks}
    return {"scenes": out_scenes, "average": average, "per_task": run.per_task, "counts": counts,
            "chosen": run.chosen}


def _fmt(v: float | None, metric: str) -> str:
    if v is None or v != v:
        return "  -  "
    return f"{v:5.1f}" if metric == "R0" else f"{v:5.2f}"


def table_text(result: dict[str, Any]) -> str:
    """The paper's layout: methods as rows, scenes + Average as columns; the paper's row below ours."""
    groups = [*result["scenes"], "average"]
    w = 18
    lines = [f"{'':14s}" + "".join(f"{g[:w]:^{w}s}" for g in groups),
             f"{'':14s}" + "".join(f"{'R0   P@5   AUC':^{w}s}" for _ in groups)]
    for m in result["average"]:
        cells = []
        for g in groups:
            r = result["average"][m] if g == "average" else result["scenes"][g][m]
            cells.append(" ".join(_fmt(r.get(k), k) for k in ("R0", "P@5", "AUC")))
        lines.append(f"{m:14s}" + "".join(f"{c:^{w}s}" for c in cells))
        if m in PAPER:
            pc = [" ".join(_fmt(v, k) for v, k in zip(PAPER[m][g], ("R0", "P@5", "AUC"), strict=True))
                  if g in PAPER[m] else "" for g in groups]
            lines.append(f"{'  (paper)':14s}" + "".join(f"{c:^{w}s}" for c in pc))
    return "\n".join(lines)
