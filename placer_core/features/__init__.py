"""Features of "Learning to Place New Objects in a Scene" (Jiang, Lim, Zheng, Saxena).

- Stability of a candidate placement: ``single_features`` (145: contact 12, caging 37,
  histogram 96; ``SINGLE_FAMILIES``), ``multi_stability_features`` (178; ``MULTI_FAMILIES``),
  and ``StabilityFeaturizer`` for many candidates on one area.
- Semantic preference of an (object, base) pair: ``SemanticFeaturizer`` (801;
  ``SEMANTIC_FAMILIES``), built from ``zernike_descriptors`` and the descriptors module.

Pure numpy / scipy / open3d / scikit-learn; world-frame clouds, Z up.
"""

from placer_core.features.config import MULTI_CONFIG, SINGLE_CONFIG, StabilityConfig
from placer_core.features.descriptors import FPFHVocabulary, color_histogram, curvature_histogram, shape_eigen
from placer_core.features.semantic import N_SEMANTIC, SEMANTIC_FAMILIES, Cloud, SemanticFeaturizer, SemanticPair
from placer_core.features.stability import (
    MULTI_FAMILIES,
    SINGLE_FAMILIES,
    StabilityFeaturizer,
    multi_stability_features,
    single_features,
)
from placer_core.features.zernike import zernike_descriptors, zernike_indices

__all__ = [
    "MULTI_CONFIG", "MULTI_FAMILIES", "N_SEMANTIC", "SEMANTIC_FAMILIES", "SINGLE_CONFIG", "SINGLE_FAMILIES",
    "Cloud", "FPFHVocabulary", "SemanticFeaturizer", "SemanticPair", "StabilityConfig", "StabilityFeaturizer",
    "color_histogram", "curvature_histogram", "multi_stability_features", "shape_eigen", "single_features",
    "zernike_descriptors", "zernike_indices",
]
