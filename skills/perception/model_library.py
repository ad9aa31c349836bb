"""The model library of registration: its parameters and the models prepared once for it.

:class:`ModelLibrary` holds object model clouds (canonical object frames) and prepares each
once, on first use, into a :class:`PreparedModel`: a coarse cloud with normals and FPFH for
the global search, a fine cloud with normals for the final ICP, a k-d tree for scoring, and
its tight extents for the size prefilter.  :class:`RegistrationConfig` holds every parameter
of model completion (:mod:`skills.perception.registration`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict
from scipy.spatial import cKDTree

from placer_core.geometry import FloatArray, check_points, invert_transform
from placer_core.shapes import Shape
from skills.perception.clouds import tight_extents, to_o3d, with_normals

_reg = o3d.pipelines.registration


class RegistrationConfig(BaseModel):
    """Parameters of model completion (metres unless named otherwise)."""

    model_config = ConfigDict(extra="forbid")

    voxel: float = 0.005
    normal_radius_factor: float = 2.0
    fpfh_radius_factor: float = 5.0
    global_method: Literal["fgr", "ransac"] = "fgr"
    fallback_to_ransac: bool = True
    fallback_candidates: int = 2
    pca_hypotheses: bool = True
    early_accept_fitness: float = 0.97
    ransac_iterations: int = 50_000
    ransac_confidence: float = 0.999
    inlier_distance: float = 0.008
    min_fitness: float = 0.85
    max_rmse: float = 0.003
    min_coverage: float = 0.4
    coverage_distance: float = 0.01
    extent_rel_tol: float = 0.15
    prior_fitness_tol: float = 0.02
    prior_rmse_ratio: float = 1.15
    flip_hypotheses: bool = True
    flip_fitness_tol: float = 0.01
    quarter_turn_ratio: float = 0.85
    extent_abs_tol: float = 0.015
    min_extent_ratio: float = 0.6
    max_candidates: int = 8
    min_points: int = 60
    voxel_per_extent: float = 0.01
    coarse_voxel: float = 0.005
    coarse_per_extent: float = 0.03
    coarse_ladder: float = 1.25
    fine_max_points: int = 3000
    coarse_max_points: int = 1000
    fine_margin: float = 0.05
    max_fine: int = 8
    # ICP stops once an iteration changes fitness and rmse by less than this (relative): at
    # open3d's 1e-6 most fits ran all their iterations for no change in the chosen pose
    icp_relative_tol: float = 1e-4
    # each coarse hypothesis gets this many ICP iterations first, and only the best
    # ``screen_keep`` of them the full refinement (0: every one refined in full)
    screen_iterations: int = 8
    screen_keep: int = 1
    screen_max_points: int = 300
    flip_screen_tol: float = 0.1
    seed: int = 0
    threads: int | None = 1
    colour_fitness_tol: float = 0.02
    colour_rmse_ratio: float = 1.25
    colour_near_fitness_tol: float = 0.06
    colour_near_rmse_ratio: float = 1.6
    colour_clear_ratio: float = 0.25

    def voxel_for(self, extents: ArrayLike) -> float:
        """The matching voxel of a model of principal extents (3,): ``voxel``, coarser for large ones.

        A 1 m garment at 5 mm has 36,000 points, and FGR took 3 s on it per candidate (13-30 s
        a registration); 1 % of the longest side keeps it near 10,000.
        """
        return max(self.voxel, self.voxel_per_extent * float(np.max(np.asarray(extents, dtype=np.float64))))

    def coarse_voxel_for(self, extents: ArrayLike) -> float:
        """The voxel of the global search for a model of principal extents (3,).

        ``coarse_voxel``, or ``coarse_per_extent`` of the longest side for large models (never
        finer than :meth:`voxel_for`), rounded down to the ladder ``coarse_voxel *
        coarse_ladder**k``: the candidates of one partial are of one size, so they mostly
        share a voxel and the partial's FPFH is computed once (five voxels cost five FPFH
        passes, 1.3 s on a book's partial).
        """
        longest = float(np.max(np.asarray(extents, dtype=np.float64)))
        v = max(self.voxel_for(extents), self.coarse_voxel, self.coarse_per_extent * longest)
        k = np.floor(np.log(v / self.coarse_voxel) / np.log(self.coarse_ladder) + 1e-9)
        return float(self.coarse_voxel * self.coarse_ladder ** max(0.0, k))


@dataclass(frozen=True)
class PreparedModel:
    """A library model prepared once for registration (all in the model's canonical frame).

    Attributes:
        id: model id.
        points: (M, 3) full-resolution model cloud.
        colors: (M, 3) its colours (zeros when unknown).
        down: open3d cloud downsampled at ``voxel``, with normals (the fine ICP's target).
        extents: (3,) tight box sides, descending (:func:`skills.perception.clouds.tight_extents`).
        tree: k-d tree of the model downsampled at the config's ``voxel / 2.5``, to score fits
            (fitness, rmse) and look up colours: built once, where open3d's evaluation built
            one per call.
        tree_colors: (K, 3) colours of the tree's points (voxel means).
        voxel: the voxel of ``down`` (:meth:`RegistrationConfig.voxel_for`).
        coarse: open3d cloud at ``coarse_voxel``, with normals (the global search's target).
        coarse_fpfh: open3d FPFH features of ``coarse``.
        coarse_voxel: :meth:`RegistrationConfig.coarse_voxel_for` the extents.
        centre: (3,) centroid of ``points``.
        axes: (3, 3) principal axes of ``points`` (columns, descending variance, right-handed).
    """

    id: str
    points: FloatArray
    colors: FloatArray
    down: o3d.geometry.PointCloud
    extents: FloatArray
    tree: cKDTree
    tree_colors: FloatArray
    voxel: float
    coarse: o3d.geometry.PointCloud
    coarse_fpfh: o3d.pipelines.registration.Feature
    coarse_voxel: float
    centre: FloatArray
    axes: FloatArray


def downsample_with_normals(points: FloatArray, normals: FloatArray | None, cfg: RegistrationConfig, v: float
                ) -> o3d.geometry.PointCloud:
    """The cloud downsampled at voxel ``v``, with outward normals (estimated when not given)."""
    down = to_o3d(points, None, normals).voxel_down_sample(v)
    if normals is None or not down.has_normals():
        with_normals(down, cfg.normal_radius_factor * v)
        down.orient_normals_towards_camera_location(np.asarray(points).mean(axis=0))
        # Normals pointing to the centroid: flip so they point outwards (sign is irrelevant for
        # point-to-plane ICP, but keeps FPFH consistent between model and partial).
        down.normals = o3d.utility.Vector3dVector(-np.asarray(down.normals))
    return down


def fpfh_features(down: o3d.geometry.PointCloud, cfg: RegistrationConfig, v: float,
                  indices: Sequence[int] | None = None) -> o3d.pipelines.registration.Feature:
    """The FPFH features (for global alignment) of a cloud downsampled at ``v``, with normals.

    ``indices``: only these points' features (their neighbourhoods still use every point, so
    each is the same as in the whole cloud's features, at a fraction of the cost).
    """
    param = o3d.geometry.KDTreeSearchParamHybrid(radius=cfg.fpfh_radius_factor * v, max_nn=100)
    if indices is not None:
        return _reg.compute_fpfh_feature(down, param, list(indices))
    # open3d 0.20's generated stub drops the default of ``indices`` (None: every point); passing
    # ``[]`` instead would compute no features at all, hence the ignore.
    return _reg.compute_fpfh_feature(down, param)  # type: ignore[call-arg]


class ModelLibrary:
    """Object model clouds, prepared lazily once and cached.

    Args:
        models: id -> (M, 3) points, or (points, normals) / (points, normals, colors) with
            (M, 3) arrays (normals may be None), all in the model's canonical object frame.
        config: registration parameters (the voxel used for the cache).
        shapes: id -> the model's :class:`Shape` (same frame), where known: the free-space
            test ray-casts it (:meth:`ray_depth`).
    """

    def __init__(self, models: Mapping[str, ArrayLike | tuple], config: RegistrationConfig | None = None,
                 shapes: Mapping[str, Shape] | None = None) -> None:
        self.config = config or RegistrationConfig()
        self._shapes = dict(shapes or {})
        self._scenes: dict[str, o3d.t.geometry.RaycastingScene] = {}
        self._raw: dict[str, tuple[FloatArray, FloatArray | None, FloatArray]] = {}
        for mid, m in models.items():
            if isinstance(m, tuple):
                pts = check_points(m[0], f"model {mid} points")
                nrm = None if len(m) < 2 or m[1] is None else check_points(m[1], f"model {mid} normals")
                col = np.zeros_like(pts) if len(m) < 3 or m[2] is None else check_points(m[2], f"model {mid} colors")
            else:
                pts, nrm = check_points(m, f"model {mid} points"), None
                col = np.zeros_like(pts)
            if len(pts) < 10:
                raise ValueError(f"registration.ModelLibrary: model {mid!r} has only {len(pts)} points")
            self._raw[mid] = (pts, nrm, col)
        self._prepared: dict[str, PreparedModel] = {}

    @classmethod
    def from_shapes(cls, shapes: Mapping[str, Shape], n_points: int = 20_000, seed: int = 0,
                    config: RegistrationConfig | None = None, spacing: float = 0.002,
                    max_points: int = 400_000) -> ModelLibrary:
        """Build a library by sampling each :class:`Shape`'s outer surface (canonical frame).

        Each model gets ``n_points`` or, for large surfaces, enough points to be ``spacing``
        apart (``max_points`` at most): fitness and RMSE are distances to the nearest model
        point, and 20,000 points on a 1.1 m^2 garment are 7 mm apart, so a perfect fit scored
        an RMSE of 3.2-4.3 mm and was rejected (measured on all five clothes models).
        """
        rng = np.random.default_rng(seed)
        models: dict[str, tuple] = {}
        for mid, s in shapes.items():
            area = float(sum(p.mesh().area for p in s.parts))
            n = int(min(max_points, max(n_points, np.ceil(area / spacing**2))))
            P, C = s.sample_surface(n, rng)
            models[mid] = (P, None, C)
        return cls(models, config, shapes)

    def __getstate__(self) -> dict[str, object]:
        # open3d's ray-casting scenes do not pickle; they are rebuilt on first use
        return {**self.__dict__, "_scenes": {}}

    def has_shape(self, model_id: str) -> bool:
        """Whether the model's shape is known (:meth:`ray_depth` works)."""
        return model_id in self._shapes

    def ray_depth(self, model_id: str, camera2obj: FloatArray, rays: FloatArray) -> FloatArray:
        """Depth (camera z) of the model's first surface along camera rays (its shape must be known).

        Args:
            model_id: the model.
            camera2obj: (4, 4) the model frame seen from the camera (the model at its
                hypothesised pose, in the camera's optical frame).
            rays: (K, 3) ray directions in the camera frame, scaled to z = 1.

        Returns:
            (K,) depth along each ray's z (inf where it misses the model).
        """
        cpu = o3d.core.Device("CPU:0")
        if model_id not in self._scenes:   # one scene per model, in its own frame: rays go into it
            mesh = self._shapes[model_id].mesh()
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32), o3d.core.float32, cpu),
                                o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32), o3d.core.uint32, cpu))
            self._scenes[model_id] = scene
        obj2camera = invert_transform(np.asarray(camera2obj, dtype=np.float64))
        d = np.asarray(rays, dtype=np.float64).reshape(-1, 3)
        dirs = d @ obj2camera[:3, :3].T   # a rigid map keeps the ray parameter: t stays the camera z
        R = np.hstack([np.broadcast_to(obj2camera[:3, 3], dirs.shape), dirs]).astype(np.float32)
        ans = self._scenes[model_id].cast_rays(o3d.core.Tensor(R, o3d.core.float32, cpu))
        return np.asarray(ans["t_hit"].numpy(), dtype=np.float64)

    @property
    def ids(self) -> tuple[str, ...]:
        """Model ids in insertion order."""
        return tuple(self._raw)

    def prepared(self, model_id: str) -> PreparedModel:
        """The cached prepared model (prepared on first use)."""
        if model_id not in self._prepared:
            pts, nrm, col = self._raw[model_id]
            ext = tight_extents(pts)
            v, vc = self.config.voxel_for(ext), self.config.coarse_voxel_for(ext)
            down = downsample_with_normals(pts, nrm, self.config, v)
            # a small model's coarse voxel is its fine one: the same cloud serves both
            coarse = down if vc == v else downsample_with_normals(pts, nrm, self.config, vc)
            fpfh = fpfh_features(coarse, self.config, vc)
            dense = to_o3d(pts, col).voxel_down_sample(self.config.voxel / 2.5)
            dense_c = np.asarray(dense.colors, dtype=np.float64) if dense.has_colors() \
                else np.zeros((len(dense.points), 3))
            self._prepared[model_id] = PreparedModel(model_id, pts, col, down, ext,
                                                     cKDTree(np.asarray(dense.points, dtype=np.float64)), dense_c,
                                                     v, coarse, fpfh, vc, *principal_frame(pts))
        return self._prepared[model_id]

    def prepare_all(self) -> float:
        """Prepare every model now; returns the seconds it took."""
        t0 = time.perf_counter()
        for mid in self._raw:
            self.prepared(mid)
        return time.perf_counter() - t0

    def candidates(self, partial_extents: ArrayLike) -> list[str]:
        """Model ids whose extents can contain a partial of ``partial_extents`` (3,), best first.

        A partial view is smaller than its model along every principal axis (within noise) and,
        after fusing several views, not much smaller along the largest one.
        """
        cfg = self.config
        e = np.sort(np.asarray(partial_extents, dtype=np.float64))[::-1]
        scored: list[tuple[float, str]] = []
        for mid in self._raw:
            me = self.prepared(mid).extents
            fits = bool(np.all(e[:2] <= me[:2] * (1 + cfg.extent_rel_tol) + cfg.extent_abs_tol))
            big_enough = e[0] >= cfg.min_extent_ratio * me[0] - cfg.extent_abs_tol
            if fits and big_enough:
                scored.append((float(np.linalg.norm(me - e)), mid))
        scored.sort()
        return [mid for _, mid in scored[: cfg.max_candidates]]


def principal_frame(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centroid (3,) and principal axes (3, 3) (columns, descending variance, right-handed)."""
    c = points.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((points - c).T))
    axes = vecs[:, ::-1].copy()
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return c, axes
