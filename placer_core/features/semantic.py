"""Semantic-preference features of an (object, base) pair: 801 values (paper's multi-object part).

For object and base clouds separately: 3D Zernike (37), FPFH bag of words (100), colour
histogram (46), curvature histogram (12), overall shape (5); for each family the object's
values, the base's, their product and their minimum (x 4, contiguous per family); then the
base's height above the floor: (37 + 100 + 46 + 12 + 5) * 4 + 1 = 801.  The features depend on
the clouds only, not on where in the base the object goes.
"""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from placer_core.features.descriptors import (
    N_COLOR,
    N_CURV,
    N_EIGEN,
    FPFHVocabulary,
    color_histogram,
    curvature_histogram,
    shape_eigen,
)
from placer_core.features.zernike import zernike_descriptors

FloatArray = NDArray[np.float64]

N_ZERNIKE = 37
N_BOW = 100
_SIZES = {"zernike": N_ZERNIKE, "bow": N_BOW, "color": N_COLOR, "curv": N_CURV, "eigen": N_EIGEN}


def _families(sizes: dict[str, int]) -> dict[str, slice]:
    out, start = {}, 0
    for name, n in sizes.items():
        out[name] = slice(start, start + 4 * n)
        start += 4 * n
    out["height"] = slice(start, start + 1)
    return out


SEMANTIC_FAMILIES: dict[str, slice] = _families(_SIZES)
"""Slices of the 801 features: zernike (148), bow (400), color (184), curv (48), eigen (20), height (1)."""

N_SEMANTIC = SEMANTIC_FAMILIES["height"].stop


@dataclass
class Cloud:
    """One segmented cloud: points (N, 3) world frame and colours (N, 3) RGB in [0, 1] or None."""

    points: FloatArray
    colors: FloatArray | None = None
    cache: tuple[str, dict[str, FloatArray]] | None = field(default=None, repr=False)
    """(the fit token of the featurizer that filled it, its descriptors), set on first use."""


@dataclass
class SemanticPair:
    """An (object, base) pair.

    Attributes:
        obj: the object's cloud.
        base: the base's cloud (an area or another object).
        base_height: the base's height above the floor (m); None: the 99th percentile of the
            base's point heights minus ``floor_z`` (its top surface).
        floor_z: the floor's height in the world frame (m).
    """

    obj: Cloud
    base: Cloud
    base_height: float | None = None
    floor_z: float = 0.0


class SemanticFeaturizer:
    """801 semantic features per (object, base) pair, scikit-learn style.

    ``fit`` learns the FPFH vocabulary from every distinct cloud in the training pairs;
    ``transform`` computes the features.  Per-cloud descriptors are cached on the ``Cloud``
    objects, so reuse one ``Cloud`` for an object that appears in many pairs.

    Args:
        n_words: FPFH vocabulary size (paper 100; the layout assumes 100 when ``n_words`` is 100).
        random_state: seed of the vocabulary's k-means.
        zernike_order: n_max of the Zernike descriptors (10 gives 36 + scale = 37).
        curvature_knn: neighbours of the curvature estimate.
        fpfh_voxel, fpfh_normal_radius, fpfh_feature_radius: FPFH parameters (m).
    """

    def __init__(self, n_words: int = 100, random_state: int = 0, zernike_order: int = 10,
                 curvature_knn: int = 20, fpfh_voxel: float = 0.01, fpfh_normal_radius: float = 0.025,
                 fpfh_feature_radius: float = 0.05) -> None:
        self.n_words = n_words
        self.random_state = random_state
        self.zernike_order = zernike_order
        self.curvature_knn = curvature_knn
        self.fpfh_voxel = fpfh_voxel
        self.fpfh_normal_radius = fpfh_normal_radius
        self.fpfh_feature_radius = fpfh_feature_radius

    @property
    def families(self) -> dict[str, slice]:
        """Slices of the feature vector per family (``SEMANTIC_FAMILIES`` for the defaults)."""
        return _families(self._sizes())

    def _sizes(self) -> dict[str, int]:
        nz = sum(n // 2 + 1 for n in range(self.zernike_order + 1)) + 1
        return {"zernike": nz, "bow": self.n_words, "color": N_COLOR, "curv": N_CURV, "eigen": N_EIGEN}

    def fit(self, pairs: Sequence[SemanticPair]) -> SemanticFeaturizer:
        """Learn the bag-of-words vocabulary from the pairs' distinct object and base clouds."""
        clouds: dict[int, Cloud] = {}
        for p in pairs:
            clouds.setdefault(id(p.obj), p.obj)
            clouds.setdefault(id(p.base), p.base)
        self.vocabulary_ = FPFHVocabulary(self.n_words, self.fpfh_voxel, self.fpfh_normal_radius,
                                          self.fpfh_feature_radius, random_state=self.random_state)
        self.vocabulary_.fit([c.points for c in clouds.values()])
        self.fit_token_ = uuid.uuid4().hex  # descriptors cached under another token are stale
        return self

    def describe(self, cloud: Cloud) -> dict[str, FloatArray]:
        """Per-cloud descriptors {family: (n,)} (cached on ``cloud``)."""
        if not hasattr(self, "vocabulary_"):
            raise ValueError("placer_core/features/semantic.py: SemanticFeaturizer: call fit first")
        if cloud.cache is not None and cloud.cache[0] == self.fit_token_:
            return cloud.cache[1]
        pts = np.asarray(cloud.points, dtype=np.float64)
        d = {
            "zernike": zernike_descriptors(pts, self.zernike_order),
            "bow": self.vocabulary_.transform(pts),
            "color": color_histogram(cloud.colors),
            "curv": curvature_histogram(pts, self.curvature_knn),
            "eigen": shape_eigen(pts),
        }
        cloud.cache = (self.fit_token_, d)
        return d

    def pair_features(self, pair: SemanticPair) -> FloatArray:
        """The features (n_features,) of one pair."""
        do, db = self.describe(pair.obj), self.describe(pair.base)
        parts = []
        for name in self._sizes():
            a, b = do[name], db[name]
            parts += [a, b, a * b, np.minimum(a, b)]
        if pair.base_height is not None:
            h = float(pair.base_height)
        else:
            bp = np.asarray(pair.base.points)
            h = float(np.percentile(bp[:, 2], 99)) - pair.floor_z if len(bp) else 0.0
        parts.append(np.array([h]))
        return np.nan_to_num(np.concatenate(parts))

    def transform(self, pairs: Sequence[SemanticPair]) -> FloatArray:
        """Features (n_pairs, n_features) of the pairs."""
        n = sum(self._sizes().values()) * 4 + 1
        out = np.empty((len(pairs), n))
        for i, p in enumerate(pairs):
            out[i] = self.pair_features(p)
        return out
