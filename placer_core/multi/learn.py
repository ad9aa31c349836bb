"""theta_s and theta_p: the two max-margin models of the paper's multi-object section.

- :class:`StabilityModel` (theta_s): a :class:`~placer_core.learning.PlacementSVM` on the 178
  multi-object stability features of a candidate (object cloud at its pose against the base's
  cloud, an area or another object).  Labels: stable in the rigid-body test and in a preferred
  orientation (category_orientation.csv), generated in simulation on training objects.
- :class:`PreferenceModel` (theta_p): a PlacementSVM on the 801 semantic features of an
  (object cloud, base cloud) pair, with the FPFH bag-of-words vocabulary learnt from the
  training clouds.  Labels: semantic_preferences.csv (score >= 2) for areas, the README's
  stacking rule for object bases.  Nothing of the labels is used at inference: a scene's objects
  are scored through their clouds' features only.

:func:`paper_weight` turns the two decision values into a variable's ILP weight.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from placer_core.evaluation.semantic import CloudDescriptors, Vocabulary, pair_features
from placer_core.learning.svm import PlacementSVM
from placer_core.learning.trees import boosted_trees

__all__ = ["StabilityModel", "PreferenceModel", "paper_weight", "Pair"]

FloatArray = NDArray[np.float64]
Pair = tuple[CloudDescriptors, CloudDescriptors, float]
"""(object descriptors, base descriptors, base height above the floor in m; 0 for an object base)."""


def paper_weight(a: ArrayLike, b: ArrayLike, kind: str = "paper") -> FloatArray:
    """ILP weight of a placement from its stability score ``a`` and preference score ``b``.

    ``"paper"``: the factor ``psi(x, x^s, x^p) = [x = x^s AND x^p]`` with log-linear
    ``psi^s(1) = e^a``, ``psi^s(0) = 1`` (same for ``b``) gives ``Psi(x=1) = e^(a+b)`` and
    ``Psi(x=0) = 1 + e^a + e^b``, so the weight ``log Psi(1) - log Psi(0)`` is
    ``a + b - log(1 + e^a + e^b)``: a soft AND (high only when both are high).  ``"sum"``: a + b.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if kind == "sum":
        return a + b
    if kind != "paper":
        raise ValueError(f"placer_core/multi/learn.py: weight must be 'paper' or 'sum', got {kind!r}")
    m = np.maximum(0.0, np.maximum(a, b))
    return a + b - (m + np.log(np.exp(-m) + np.exp(a - m) + np.exp(b - m)))


class StabilityModel:
    """theta_s: SVM over 178 stability features.

    Args:
        kernel: "linear" or "poly".
        C: soft-margin penalty.
        max_samples: fit on at most this many samples (random, stratified by label).
        random_state: seed.
    """

    def __init__(self, kernel: str = "poly", C: float = 1.0, max_samples: int = 6000, random_state: int = 0) -> None:
        self.kernel = kernel
        self.C = C
        self.max_samples = max_samples
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike) -> StabilityModel:
        """Fit on features (n, 178) and labels (n,) bool."""
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=bool)
        rng = np.random.default_rng(self.random_state)
        if len(y) > self.max_samples:
            idx = rng.choice(len(y), self.max_samples, replace=False)
            X, y = X[idx], y[idx]
        self.svm_ = PlacementSVM(self.kernel, self.C, "balanced", random_state=self.random_state)  # type: ignore[arg-type]
        self.svm_.fit(X, y.astype(int))
        return self

    def decision(self, X: ArrayLike) -> FloatArray:
        """Scores (n,) ``theta_s . phi_s`` (higher = more likely stable and preferred)."""
        X = np.asarray(X, dtype=np.float64)
        if len(X) == 0:
            return np.zeros(0)
        return np.asarray(self.svm_.decision_function(X), dtype=np.float64)


class PreferenceModel:
    """theta_p: SVM over the 801 semantic features of (object, base) pairs.

    Args:
        kernel: "linear" or "poly" (the paper's max-margin model), or "trees": gradient-boosted
            trees (scikit-learn's HistGradientBoostingClassifier) on the same features, not the
            paper's method: measured on the scenes' objects (`polar eval scenes`), the SVM's best
            area is correct for 58-90 % of a scene's objects, the trees' for 72-100 %.  Their
            decision is the log-odds.
        C: soft-margin penalty (SVMs only).
        n_words: FPFH vocabulary size (paper 100).
        random_state: seed of the vocabulary and the learner.
    """

    def __init__(self, kernel: str = "poly", C: float = 1.0, n_words: int = 100, random_state: int = 0) -> None:
        self.kernel = kernel
        self.C = C
        self.n_words = n_words
        self.random_state = random_state

    def fit(self, pairs: Sequence[Pair], y: ArrayLike) -> PreferenceModel:
        """Learn the vocabulary from the pairs' distinct clouds, then the SVM."""
        y = np.asarray(y, dtype=bool)
        clouds: dict[int, CloudDescriptors] = {}
        for o, b, _ in pairs:
            clouds.setdefault(id(o), o)
            clouds.setdefault(id(b), b)
        self.vocab_ = Vocabulary(self.n_words, 300, 20000, 1, self.random_state).fit(
            [c.fpfh for c in clouds.values()])
        X = self.features(pairs)
        self.svm_: Any
        if self.kernel == "trees":
            self.svm_ = boosted_trees(self.random_state)
        else:
            self.svm_ = PlacementSVM(self.kernel, self.C, "balanced", random_state=self.random_state)  # type: ignore[arg-type]
        self.svm_.fit(X, y.astype(int))
        return self

    def features(self, pairs: Sequence[Pair]) -> FloatArray:
        """(n, 801) features of the pairs."""
        memo: dict[int, dict[str, FloatArray]] = {}

        def fam(d: CloudDescriptors) -> dict[str, FloatArray]:
            if id(d) not in memo:
                memo[id(d)] = {"zernike": d.zernike, "bow": self.vocab_.transform(d.fpfh), "color": d.color,
                               "curv": d.curv, "eigen": d.eigen}
            return memo[id(d)]

        if not pairs:
            return np.zeros((0, 4 * (37 + self.n_words + 46 + 12 + 5) + 1))
        return np.stack([pair_features(fam(o), fam(b), h) for o, b, h in pairs])

    def decision(self, pairs: Sequence[Pair]) -> FloatArray:
        """Scores (n,) ``theta_p . phi_p``."""
        if not pairs:
            return np.zeros(0)
        return np.asarray(self.svm_.decision_function(self.features(pairs)), dtype=np.float64)
