"""The paper's "Selecting Semantically Preferred Placing Areas" experiment (Table "semantic").

Every object is paired with every placing area of the experiment; a pair is a positive iff the
object's category scores >= 2 on the area's type (labels' README).  The semantic features
(801, :mod:`placer_core.features.semantic` layout) of the pairs train a max-margin classifier
(:class:`placer_core.learning.PlacementSVM`, linear or degree-2 polynomial) on some feature
families; it is evaluated with objects held out, so every test object is new.

Protocol (documented choices):

- Folds are groups of objects (``n_folds = None``: leave-one-object-out, the paper's protocol);
  objects are dealt to folds round-robin within each category, so each fold spans categories.
  A test object's pairs never enter training, its cloud never enters the FPFH vocabulary, and
  hyper-parameters are chosen by an inner object-grouped CV on the training objects only.
- The FPFH bag-of-words vocabulary is relearnt on every outer fold from the training objects'
  and the areas' signatures (at most ``signatures_per_cloud`` per cloud, then at most
  ``max_descriptors`` in all, so the large area clouds do not drown the objects' words).
  It mirrors :class:`placer_core.features.descriptors.FPFHVocabulary` but works from cached
  signatures, so FPFH runs once per cloud, not once per fold.
- AUC is computed per object, ranking the experiment's areas for it ("given a single object
  and multiple placing areas ... picks out the most suitable placing area"); a category's AUC
  is the mean over its objects; ``average`` is the mean over categories (the paper's AVG column
  sits beside per-category columns), ``average_objects`` the mean over objects.
- Baselines: ``chance`` a constant score (every AUC 0.5, the paper's row); ``table`` scores 1
  for areas of type table, 0 otherwise; ``size`` scores 1 when the area "can cover the object":
  the object's two horizontal cloud extents (sorted) are each no larger than the area's.

No pybullet here: clouds come in from the caller (model-sampled or simulated Kinect clouds).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict
from scipy.spatial import cKDTree
from sklearn.cluster import KMeans

from placer_core.features.descriptors import color_histogram, curvature_histogram, fpfh, shape_eigen
from placer_core.features.semantic import SEMANTIC_FAMILIES
from placer_core.features.zernike import zernike_descriptors
from placer_core.learning.metrics import auc
from placer_core.learning.svm import PlacementSVM
from placer_core.learning.trees import boosted_trees

FloatArray = NDArray[np.float64]

FAMILY_ORDER = ("zernike", "bow", "color", "curv", "eigen")
"""Families of the 801 features in layout order (then the base height)."""

BASELINES = ("chance", "table", "size")
LEARNED = {
    "lin_bow": ("linear", ("bow",)),
    "lin_color": ("linear", ("color",)),
    "lin_curv": ("linear", ("curv",)),
    "lin_eigen": ("linear", ("eigen",)),
    "lin_zernike": ("linear", ("zernike",)),
    "lin_all": ("linear", ("all",)),
    "poly_bow": ("poly", ("bow",)),
    "poly_color": ("poly", ("color",)),
    "poly_curv": ("poly", ("curv",)),
    "poly_eigen": ("poly", ("eigen",)),
    "poly_zernike": ("poly", ("zernike",)),
    "poly_all": ("poly", ("all",)),
    "trees_all": ("trees", ("all",)),
}
"""Learned methods: (kernel, families); "all" is the whole 801-vector including the height.

``trees_all`` is not the paper's: gradient-boosted trees (:func:`placer_core.learning.trees.boosted_trees`)
on all the features, measured beside the SVMs."""

METHODS = BASELINES + tuple(LEARNED)
CONTRACT_METHODS = ("chance", "table", "size", "lin_bow", "lin_color", "lin_curv", "lin_eigen", "lin_zernike",
                    "lin_all", "poly_bow", "poly_all")
"""The methods the JSON contract requires (``METHODS`` adds the other poly_* columns)."""


class SemanticConfig(BaseModel):
    """Parameters of the experiment.

    Attributes:
        n_folds: outer object folds; None = leave-one-object-out.
        inner_folds: object-grouped folds of the inner CV that picks C.
        c_linear, c_poly: C grids of the linear and polynomial SVMs.
        class_weight: SVM class weighting.
        n_words: bag-of-words vocabulary size (paper 100).
        signatures_per_cloud: at most this many FPFH signatures of one cloud enter k-means.
        max_descriptors: at most this many signatures enter k-means in all.
        kmeans_init: k-means restarts.
        zernike_order, curvature_knn, fpfh_voxel, fpfh_normal_radius, fpfh_feature_radius:
            descriptor parameters (as :class:`placer_core.features.semantic.SemanticFeaturizer`).
        methods: the methods to run (default all of ``METHODS``).
        random_state: seed of folds, vocabularies and SVMs.
    """

    model_config = ConfigDict(extra="forbid")

    n_folds: int | None = None
    inner_folds: int = 3
    c_linear: tuple[float, ...] = (0.001, 0.01, 0.1)
    c_poly: tuple[float, ...] = (0.1, 1.0, 10.0)
    class_weight: str | None = "balanced"
    n_words: int = 100
    signatures_per_cloud: int = 400
    max_descriptors: int = 20000
    kmeans_init: int = 2
    zernike_order: int = 10
    curvature_knn: int = 20
    fpfh_voxel: float = 0.01
    fpfh_normal_radius: float = 0.025
    fpfh_feature_radius: float = 0.05
    methods: tuple[str, ...] = METHODS
    random_state: int = 0


@dataclass
class CloudDescriptors:
    """Vocabulary-free descriptors of one cloud (the bag of words needs a fold's vocabulary).

    Attributes:
        zernike: (37,) Zernike invariants + scale.
        color: (46,) colour histogram.
        curv: (12,) curvature histogram.
        eigen: (5,) overall shape.
        fpfh: (K, 33) FPFH signatures.
        extent: (3,) axis-aligned extents of the cloud (m), in its frame.
        top: 99th percentile of the point heights (m), the base height for areas.
    """

    zernike: FloatArray
    color: FloatArray
    curv: FloatArray
    eigen: FloatArray
    fpfh: FloatArray
    extent: FloatArray
    top: float

    def to_arrays(self) -> dict[str, FloatArray]:
        """Flat dict of arrays (for np.savez)."""
        return {"zernike": self.zernike, "color": self.color, "curv": self.curv, "eigen": self.eigen,
                "fpfh": self.fpfh, "extent": self.extent, "top": np.array([self.top])}

    @classmethod
    def from_arrays(cls, d: dict[str, FloatArray]) -> CloudDescriptors:
        """Inverse of :meth:`to_arrays`."""
        return cls(np.asarray(d["zernike"]), np.asarray(d["color"]), np.asarray(d["curv"]), np.asarray(d["eigen"]),
                   np.asarray(d["fpfh"]).reshape(-1, 33), np.asarray(d["extent"]), float(np.asarray(d["top"])[0]))


def describe_cloud(points: FloatArray, colors: FloatArray | None, config: SemanticConfig | None = None
                   ) -> CloudDescriptors:
    """Descriptors of one cloud: points (N, 3), colours (N, 3) RGB in [0, 1] or None.

    For objects the frame should have +Z up (the extents feed the size baseline); for areas
    +Z up with the floor at z = 0 (``top`` is the base height feature).
    """
    cfg = config or SemanticConfig()
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ValueError(f"placer_core/evaluation/semantic.py: points: expected (N>0, 3), got {pts.shape}")
    return CloudDescriptors(
        zernike=zernike_descriptors(pts, cfg.zernike_order),
        color=color_histogram(colors),
        curv=curvature_histogram(pts, cfg.curvature_knn),
        eigen=shape_eigen(pts),
        fpfh=fpfh(pts, cfg.fpfh_voxel, cfg.fpfh_normal_radius, cfg.fpfh_feature_radius),
        extent=np.ptp(pts, axis=0),
        top=float(np.percentile(pts[:, 2], 99)),
    )


@dataclass
class SemanticData:
    """The experiment's inputs.

    Attributes:
        object_ids: (n_obj,) ids.
        categories: (n_obj,) category per object.
        area_ids: (n_area,) ids.
        area_types: (n_area,) area type per area (e.g. "table").
        objects: descriptors per object.
        areas: descriptors per area.
        labels: (n_obj, n_area) bool, positive iff category score >= 2 on the area type.
    """

    object_ids: list[str]
    categories: list[str]
    area_ids: list[str]
    area_types: list[str]
    objects: list[CloudDescriptors]
    areas: list[CloudDescriptors]
    labels: NDArray[np.bool_]

    def __post_init__(self) -> None:
        no, na = len(self.object_ids), len(self.area_ids)
        if len(self.categories) != no or len(self.objects) != no:
            raise ValueError("placer_core/evaluation/semantic.py: SemanticData: categories/objects "
                             "do not match object_ids")
        if len(self.area_types) != na or len(self.areas) != na:
            raise ValueError("placer_core/evaluation/semantic.py: SemanticData: area_types/areas do not match area_ids")
        if np.shape(self.labels) != (no, na):
            raise ValueError(f"placer_core/evaluation/semantic.py: SemanticData: labels shape "
                             f"{np.shape(self.labels)} != ({no}, {na})")


def object_folds(categories: Sequence[str], n_folds: int | None, seed: int = 0) -> list[NDArray[np.intp]]:
    """Test-object index sets: round-robin within each (shuffled) category; None = one per object."""
    n = len(categories)
    if n_folds is None or n_folds >= n:
        return [np.array([i], dtype=np.intp) for i in range(n)]
    if n_folds < 2:
        raise ValueError(f"placer_core/evaluation/semantic.py: n_folds: need >= 2, got {n_folds}")
    rng = np.random.default_rng(seed)
    fold_of = np.empty(n, dtype=np.intp)
    k = 0
    for cat in sorted(set(categories)):
        idx = np.flatnonzero(np.asarray(categories) == cat)
        for i in rng.permutation(idx):
            fold_of[i] = k % n_folds
            k += 1
    return [np.flatnonzero(fold_of == f) for f in range(n_folds)]


class Vocabulary:
    """FPFH words learnt by k-means on cached signatures (mirrors ``FPFHVocabulary.fit``)."""

    def __init__(self, n_words: int, per_cloud: int, max_descriptors: int, n_init: int, random_state: int) -> None:
        self.n_words = n_words
        self.per_cloud = per_cloud
        self.max_descriptors = max_descriptors
        self.n_init = n_init
        self.random_state = random_state

    def fit(self, signatures: Sequence[FloatArray]) -> Vocabulary:
        """Learn the words from per-cloud signatures, each (K_i, 33)."""
        rng = np.random.default_rng(self.random_state)
        parts = [s[rng.choice(len(s), self.per_cloud, replace=False)] if len(s) > self.per_cloud else s
                 for s in signatures]
        X = np.concatenate(parts) if parts else np.zeros((0, 33))
        if len(X) < self.n_words:
            raise ValueError(f"placer_core/evaluation/semantic.py: signatures: {len(X)} FPFH signatures, "
                             f"fewer than n_words={self.n_words}")
        if len(X) > self.max_descriptors:
            X = X[rng.choice(len(X), self.max_descriptors, replace=False)]
        km = KMeans(n_clusters=self.n_words, n_init=self.n_init, random_state=self.random_state).fit(X)
        self.centers_ = km.cluster_centers_.astype(np.float64)
        self.tree_ = cKDTree(self.centers_)
        return self

    def transform(self, sig: FloatArray) -> FloatArray:
        """Normalised word histogram (n_words,) of signatures (K, 33)."""
        if len(sig) == 0:
            return np.zeros(self.n_words)
        _, idx = self.tree_.query(sig)
        h = np.bincount(idx, minlength=self.n_words).astype(np.float64)
        return h / h.sum()


def _family_vectors(d: CloudDescriptors, bow: FloatArray) -> dict[str, FloatArray]:
    return {"zernike": d.zernike, "bow": bow, "color": d.color, "curv": d.curv, "eigen": d.eigen}


def pair_features(obj: dict[str, FloatArray], base: dict[str, FloatArray], base_height: float) -> FloatArray:
    """The 801-vector of one pair from per-family descriptors, in ``SemanticFeaturizer``'s layout."""
    parts = []
    for name in FAMILY_ORDER:
        a, b = obj[name], base[name]
        parts += [a, b, a * b, np.minimum(a, b)]
    parts.append(np.array([base_height]))
    return np.nan_to_num(np.concatenate(parts))


def feature_tensor(data: SemanticData, vocab: Vocabulary) -> FloatArray:
    """Features (n_obj, n_area, 801) of every pair under one vocabulary."""
    of = [_family_vectors(d, vocab.transform(d.fpfh)) for d in data.objects]
    af = [_family_vectors(d, vocab.transform(d.fpfh)) for d in data.areas]
    return np.stack([np.stack([pair_features(o, a, d.top) for a, d in zip(af, data.areas, strict=True)])
                     for o in of])


def feature_families(n_words: int = 100) -> dict[str, slice]:
    """Slices per family of the pair vector (``SEMANTIC_FAMILIES`` for 100 words)."""
    sizes = {"zernike": 37, "bow": n_words, "color": 46, "curv": 12, "eigen": 5}
    out, start = {}, 0
    for name in FAMILY_ORDER:
        out[name] = slice(start, start + 4 * sizes[name])
        start += 4 * sizes[name]
    out["height"] = slice(start, start + 1)
    return out


def family_columns(families: Sequence[str], n_words: int = 100) -> NDArray[np.intp]:
    """Column indices of the pair vector (801 for 100 words) for families ("all" = every column)."""
    fam = SEMANTIC_FAMILIES if n_words == 100 else feature_families(n_words)
    if "all" in families:
        return np.arange(fam["height"].stop)
    return np.concatenate([np.arange(fam[f].start, fam[f].stop) for f in families])


def baseline_scores(data: SemanticData, method: str) -> FloatArray:
    """(n_obj, n_area) scores of a baseline (``chance``, ``table`` or ``size``)."""
    no, na = data.labels.shape
    if method == "chance":
        return np.zeros((no, na))
    if method == "table":
        return np.tile(np.array([1.0 if t == "table" else 0.0 for t in data.area_types]), (no, 1))
    if method == "size":
        oe = np.array([np.sort(d.extent[:2])[::-1] for d in data.objects])
        ae = np.array([np.sort(d.extent[:2])[::-1] for d in data.areas])
        return np.all(oe[:, None, :] <= ae[None, :, :], axis=2).astype(np.float64)
    raise ValueError(f"placer_core/evaluation/semantic.py: method: unknown baseline {method!r}")


def per_object_auc(labels: NDArray[np.bool_], scores: FloatArray) -> FloatArray:
    """(n_obj,) AUC of each object's ranking of the areas (nan where one class is absent)."""
    return np.array([auc(labels[i].astype(int), scores[i]) for i in range(len(labels))])


def _fit_score(kernel: str, C: float, cfg: SemanticConfig, Xtr: FloatArray, ytr: NDArray[np.bool_],
               Xte: FloatArray) -> FloatArray:
    if kernel == "trees":
        trees = boosted_trees(cfg.random_state)
        return np.asarray(trees.fit(Xtr, np.where(ytr, 1, -1)).decision_function(Xte), dtype=np.float64)
    svm = PlacementSVM(kernel=kernel, C=C, class_weight=cfg.class_weight,  # type: ignore[arg-type]
                       random_state=cfg.random_state)
    return svm.fit(Xtr, np.where(ytr, 1, -1)).decision_function(Xte)


def _choose_c(kernel: str, cfg: SemanticConfig, X: FloatArray, y: NDArray[np.bool_], cats: Sequence[str]) -> float:
    """C with the best mean per-object AUC in an object-grouped inner CV; X (n, n_area, p)."""
    if kernel == "trees":   # no C to choose (0 is recorded)
        return 0.0
    grid = cfg.c_linear if kernel == "linear" else cfg.c_poly
    if len(grid) == 1:
        return grid[0]
    folds = object_folds(cats, cfg.inner_folds, cfg.random_state + 1)
    best, best_c = -np.inf, grid[0]
    na, p = X.shape[1], X.shape[2]
    for C in grid:
        vals = []
        for te in folds:
            tr = np.setdiff1d(np.arange(len(X)), te)
            s = _fit_score(kernel, C, cfg, X[tr].reshape(-1, p), y[tr].ravel(), X[te].reshape(-1, p))
            vals.append(per_object_auc(y[te], s.reshape(len(te), na)))
        m = float(np.nanmean(np.concatenate(vals)))
        if m > best + 1e-9:
            best, best_c = m, C
    return best_c


@dataclass
class SemanticRun:
    """Scores of every method: ``scores[method]`` (n_obj, n_area), ``chosen_c[method]`` per fold."""

    data: SemanticData
    scores: dict[str, FloatArray]
    chosen_c: dict[str, list[float]]
    folds: list[NDArray[np.intp]]


def run_semantic(data: SemanticData, config: SemanticConfig | None = None,
                 progress: Callable[[int, int], None] | None = None) -> SemanticRun:
    """Baselines, and every learned method with objects held out fold by fold.

    Args:
        data: the objects, areas and labels.
        config: the protocol.
        progress: called with (folds done, folds) after each outer fold.

    Returns:
        The test scores of every object (each computed by models that never saw that object).
    """
    cfg = config or SemanticConfig()
    unknown = [m for m in cfg.methods if m not in METHODS]
    if unknown:
        raise ValueError(f"placer_core/evaluation/semantic.py: methods: unknown {unknown}; known {METHODS}")
    no, na = data.labels.shape
    scores = {m: baseline_scores(data, m) for m in cfg.methods if m in BASELINES}
    learned = [m for m in cfg.methods if m in LEARNED]
    for m in learned:
        scores[m] = np.full((no, na), np.nan)
    chosen: dict[str, list[float]] = {m: [] for m in learned}
    folds = object_folds(data.categories, cfg.n_folds, cfg.random_state)
    y = np.asarray(data.labels, dtype=bool)
    for k, te in enumerate(folds):
        tr = np.setdiff1d(np.arange(no), te)
        if learned:
            vocab = Vocabulary(cfg.n_words, cfg.signatures_per_cloud, cfg.max_descriptors, cfg.kmeans_init,
                               cfg.random_state + k).fit([data.objects[i].fpfh for i in tr]
                                                         + [a.fpfh for a in data.areas])
            X = feature_tensor(data, vocab)
        trc = [data.categories[i] for i in tr]
        for m in learned:
            kernel, fams = LEARNED[m]
            cols = family_columns(fams, cfg.n_words)
            Xs = X[:, :, cols]
            C = _choose_c(kernel, cfg, Xs[tr], y[tr], trc)
            chosen[m].append(C)
            p = len(cols)
            s = _fit_score(kernel, C, cfg, Xs[tr].reshape(-1, p), y[tr].ravel(), Xs[te].reshape(-1, p))
            scores[m][te] = s.reshape(len(te), na)
        if progress is not None:
            progress(k + 1, len(folds))
    return SemanticRun(data, scores, chosen, folds)


def summarise(run: SemanticRun) -> dict[str, dict]:
    """The JSON contract: ``{"per_category": {cat: {method: AUC}}, "average": {method: AUC}}``.

    Extra keys: ``average_objects`` (mean over objects), ``n_objects`` per category.
    """
    d = run.data
    cats = sorted(set(d.categories))
    per_obj = {m: per_object_auc(d.labels, s) for m, s in run.scores.items()}
    per_cat: dict[str, dict[str, float]] = {}
    for c in cats:
        mask = np.asarray(d.categories) == c
        per_cat[c] = {m: float(np.nanmean(v[mask])) for m, v in per_obj.items()}
    avg = {m: float(np.mean([per_cat[c][m] for c in cats])) for m in run.scores}
    avg_obj = {m: float(np.nanmean(v)) for m, v in per_obj.items()}
    return {"per_category": per_cat, "average": avg, "average_objects": avg_obj,
            "n_objects": {c: int(np.sum(np.asarray(d.categories) == c)) for c in cats}}
