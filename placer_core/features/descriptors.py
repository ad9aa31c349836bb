"""Per-cloud semantic descriptors: FPFH bag of words, colour, curvature, overall shape.

Inputs are one cloud (N, 3) in any frame (every descriptor here is invariant to rigid motions,
except that FPFH normals are oriented away from the centroid) and its colours (N, 3) RGB in
[0, 1].  Histograms are normalised to sum 1 (all zeros for an empty cloud).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d
from matplotlib.colors import rgb_to_hsv
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from sklearn.cluster import KMeans

FloatArray = NDArray[np.float64]

N_COLOR = 46
N_CURV = 12
N_EIGEN = 5


def _normalised(h: FloatArray) -> FloatArray:
    s = h.sum()
    return h / s if s > 0 else h


def _pcd(points: FloatArray) -> o3d.geometry.PointCloud:
    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(np.ascontiguousarray(points, dtype=np.float64))
    return pcd


def fpfh(points: FloatArray, voxel: float = 0.01, normal_radius: float = 0.025,
         feature_radius: float = 0.05) -> FloatArray:
    """FPFH signatures (K, 33) of the cloud voxel-thinned at ``voxel`` (m); (0, 33) if too small.

    Normals (hybrid search, ``normal_radius``, 30 neighbours) are oriented away from the
    centroid; features use ``feature_radius`` and at most 100 neighbours (open3d).
    """
    if len(points) < 5:
        return np.zeros((0, 33))
    pcd = _pcd(points).voxel_down_sample(voxel) if voxel > 0 else _pcd(points)
    if len(pcd.points) < 5:
        return np.zeros((0, 33))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=normal_radius, max_nn=30))
    pcd.orient_normals_towards_camera_location(np.asarray(pcd.points).mean(axis=0))
    pcd.normals = o3d.utility.Vector3dVector(-np.asarray(pcd.normals))
    feat = o3d.pipelines.registration.compute_fpfh_feature(  # type: ignore[call-arg]
        pcd, o3d.geometry.KDTreeSearchParamHybrid(radius=feature_radius, max_nn=100))
    return np.asarray(feat.data, dtype=np.float64).T.copy()


class FPFHVocabulary:
    """Bag of words over FPFH signatures: k-means words learnt on training clouds.

    Args:
        n_words: vocabulary size (paper 100).
        voxel, normal_radius, feature_radius: see ``fpfh``.
        max_descriptors: at most this many signatures (drawn at random) are clustered.
        random_state: seed for the subsampling and k-means.

    Attributes:
        centers_: (n_words, 33) the words.
    """

    def __init__(self, n_words: int = 100, voxel: float = 0.01, normal_radius: float = 0.025,
                 feature_radius: float = 0.05, max_descriptors: int = 20000, random_state: int = 0) -> None:
        self.n_words = n_words
        self.voxel = voxel
        self.normal_radius = normal_radius
        self.feature_radius = feature_radius
        self.max_descriptors = max_descriptors
        self.random_state = random_state

    def signatures(self, points: FloatArray) -> FloatArray:
        """FPFH signatures (K, 33) of one cloud (N, 3) with this vocabulary's parameters."""
        return fpfh(points, self.voxel, self.normal_radius, self.feature_radius)

    def fit(self, clouds: Sequence[FloatArray]) -> FPFHVocabulary:
        """Learn the words from the FPFH of every point of ``clouds`` (each (N_i, 3))."""
        sig = [self.signatures(np.asarray(c, dtype=np.float64)) for c in clouds]
        X = np.concatenate(sig) if sig else np.zeros((0, 33))
        if len(X) < self.n_words:
            raise ValueError(f"placer_core/features/descriptors.py: clouds: {len(X)} FPFH signatures, "
                             f"fewer than n_words={self.n_words}")
        rng = np.random.default_rng(self.random_state)
        if len(X) > self.max_descriptors:
            X = X[rng.choice(len(X), self.max_descriptors, replace=False)]
        km = KMeans(n_clusters=self.n_words, n_init=3, random_state=self.random_state).fit(X)
        self.centers_ = km.cluster_centers_.astype(np.float64)
        self._tree = cKDTree(self.centers_)
        return self

    def transform_signatures(self, sig: FloatArray) -> FloatArray:
        """Normalised word histogram (n_words,) of FPFH signatures (K, 33)."""
        if not hasattr(self, "centers_"):
            raise ValueError("placer_core/features/descriptors.py: FPFHVocabulary: call fit first")
        if len(sig) == 0:
            return np.zeros(self.n_words)
        _, idx = self._tree.query(sig)
        return _normalised(np.bincount(idx, minlength=self.n_words).astype(np.float64))

    def transform(self, points: FloatArray) -> FloatArray:
        """Normalised word histogram (n_words,) of one cloud (N, 3)."""
        return self.transform_signatures(self.signatures(np.asarray(points, dtype=np.float64)))


def color_histogram(colors: FloatArray | None) -> FloatArray:
    """Hue-saturation 6 x 6 (row-major, hue rows) then intensity 10 bins: (46,).

    ``colors`` (N, 3) RGB in [0, 1]; intensity is the mean of R, G, B.  Each part sums to 1;
    None or empty gives zeros.
    """
    out = np.zeros(N_COLOR)
    if colors is None or len(colors) == 0:
        return out
    rgb = np.clip(np.asarray(colors, dtype=np.float64), 0.0, 1.0)
    hsv = rgb_to_hsv(rgb)
    ih = np.minimum((hsv[:, 0] * 6).astype(np.intp), 5)
    is_ = np.minimum((hsv[:, 1] * 6).astype(np.intp), 5)
    out[:36] = _normalised(np.bincount(ih * 6 + is_, minlength=36).astype(np.float64))
    ii = np.minimum((rgb.mean(axis=1) * 10).astype(np.intp), 9)
    out[36:] = _normalised(np.bincount(ii, minlength=10).astype(np.float64))
    return out


def curvature_histogram(points: FloatArray, knn: int = 20) -> FloatArray:
    """12-bin histogram over [0, 1/3] of the surface variation l0 / (l0 + l1 + l2), (12,).

    The eigenvalues are those of each point's ``knn``-neighbour covariance (open3d
    estimate_point_covariances, PCL's curvature estimate); fewer than 4 points give zeros.
    """
    if len(points) < 4:
        return np.zeros(N_CURV)
    cov = np.asarray(o3d.geometry.PointCloud.estimate_point_covariances(
        _pcd(points), o3d.geometry.KDTreeSearchParamKNN(min(knn, len(points)))))
    ev = np.clip(np.linalg.eigvalsh(cov), 0.0, None)
    tot = ev.sum(axis=1)
    curv = np.divide(ev[:, 0], tot, out=np.zeros(len(ev)), where=tot > 0)
    idx = np.minimum((curv * 3 * N_CURV).astype(np.intp), N_CURV - 1)
    return _normalised(np.bincount(idx, minlength=N_CURV).astype(np.float64))


def shape_eigen(points: FloatArray) -> FloatArray:
    """Covariance eigenvalues l1 >= l2 >= l3 (m^2) and l2 / l1, l3 / l2: (5,); 0 for 0 / 0."""
    out = np.zeros(N_EIGEN)
    if len(points) < 2:
        return out
    d = points - points.mean(axis=0)
    lam = np.clip(np.linalg.eigvalsh(d.T @ d / len(points))[::-1], 0.0, None)
    out[:3] = lam
    out[3] = lam[1] / lam[0] if lam[0] > 1e-15 else 0.0
    out[4] = lam[2] / lam[1] if lam[1] > 1e-15 else 0.0
    return out
