"""Model completion: register a fused partial object cloud against a library of model clouds.

Pipeline (partial -> model, because open3d's fitness is relative to the *source*):

1. the library prepares every model once (voxel downsample, normals, 33-D FPFH) and caches it;
2. candidates are prefiltered by rotation-invariant extents (principal-axis box sides) so only
   models of a compatible size are tried;
3. per candidate: global alignment from FPFH correspondences (FGR by default, the faster;
   RANSAC optional or as a fallback), then point-to-plane ICP coarse -> fine;
4. candidates are ranked by fitness (fraction of partial points within ``inlier_distance`` of
   the model), then RMSE; the best is accepted only if fitness >= ``min_fitness``,
   rmse <= ``max_rmse`` and model coverage >= ``min_coverage`` (fraction of model points that
   the partial explains, which rejects a small partial "fitting" inside a bigger model).

Frames: the partial cloud is in the HAND frame; library models are in their canonical object
frame.  ICP returns ``obj2hand`` (maps hand points into the model frame), so
``hand2obj = inv(obj2hand)`` and the completed cloud is ``hand2obj @ model_points``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, check_points, invert_transform, rot_z, transform_from, transform_points
from placer_core.shapes import Shape
from skills.perception.clouds import o3d_threads, pca_extents, to_o3d, with_normals
from skills.perception.results import ObjectObservation, Reason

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
    extent_abs_tol: float = 0.015
    min_extent_ratio: float = 0.6
    max_candidates: int = 5
    min_points: int = 60
    voxel_per_extent: float = 0.01
    seed: int = 0
    threads: int | None = 1
    colour_fitness_tol: float = 0.02
    colour_rmse_ratio: float = 1.25

    def voxel_for(self, extents: ArrayLike) -> float:
        """The matching voxel of a model of principal extents (3,): ``voxel``, coarser for large ones.

        A 1 m garment at 5 mm has 36,000 points, and FGR took 3 s on it per candidate (13-30 s
        a registration); 1 % of the longest side keeps it near 10,000.
        """
        return max(self.voxel, self.voxel_per_extent * float(np.max(np.asarray(extents, dtype=np.float64))))


@dataclass(frozen=True)
class PreparedModel:
    """A library model prepared once for registration (all in the model's canonical frame).

    Attributes:
        id: model id.
        points: (M, 3) full-resolution model cloud.
        colors: (M, 3) its colours (zeros when unknown).
        down: open3d cloud downsampled at the config voxel, with normals.
        fpfh: open3d FPFH features of ``down``.
        extents: (3,) principal-axis box sides, descending.
        dense: open3d cloud at ``voxel / 2.5`` (the config's) used to score fits (fitness, rmse).
        voxel: the voxel of ``down`` and ``fpfh`` (:meth:`RegistrationConfig.voxel_for`).
    """

    id: str
    points: FloatArray
    colors: FloatArray
    down: o3d.geometry.PointCloud
    fpfh: o3d.pipelines.registration.Feature
    extents: FloatArray
    dense: o3d.geometry.PointCloud
    voxel: float


@dataclass(frozen=True)
class Candidate:
    """One model's registration of the partial cloud.

    Attributes:
        model_id: the model.
        obj2hand: (4, 4) transform mapping partial (hand-frame) points into the model frame.
        fitness: fraction of partial points within ``inlier_distance`` of the model.
        rmse: RMS inlier distance (m).
        coverage: fraction of model points within ``coverage_distance`` of the partial.
        seconds: time spent on this candidate.
    """

    model_id: str
    obj2hand: FloatArray
    fitness: float
    rmse: float
    coverage: float
    seconds: float

    def accepted(self, cfg: RegistrationConfig) -> bool:
        """Whether this candidate passes the acceptance thresholds of ``cfg``."""
        return self.fitness >= cfg.min_fitness and self.rmse <= cfg.max_rmse and self.coverage >= cfg.min_coverage


def _downsample(points: FloatArray, normals: FloatArray | None, cfg: RegistrationConfig, v: float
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


def _prepare(points: FloatArray, normals: FloatArray | None, cfg: RegistrationConfig, v: float,
             ) -> tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]:
    """:func:`_downsample` and the FPFH features of the result (for global alignment)."""
    down = _downsample(points, normals, cfg, v)
    # open3d 0.20's generated stub drops the default of ``indices`` (None: every point); passing
    # ``[]`` instead would compute no features at all, hence the ignore.
    fpfh = _reg.compute_fpfh_feature(  # type: ignore[call-arg]
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=cfg.fpfh_radius_factor * v, max_nn=100))
    return down, fpfh


class ModelLibrary:
    """Object model clouds, prepared lazily once and cached.

    Args:
        models: id -> (M, 3) points, or (points, normals) / (points, normals, colors) with
            (M, 3) arrays (normals may be None), all in the model's canonical object frame.
        config: registration parameters (the voxel used for the cache).
    """

    def __init__(self, models: Mapping[str, ArrayLike | tuple], config: RegistrationConfig | None = None) -> None:
        self.config = config or RegistrationConfig()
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
        return cls(models, config)

    @property
    def ids(self) -> tuple[str, ...]:
        """Model ids in insertion order."""
        return tuple(self._raw)

    def prepared(self, model_id: str) -> PreparedModel:
        """The cached prepared model (prepared on first use)."""
        if model_id not in self._prepared:
            pts, nrm, col = self._raw[model_id]
            ext = pca_extents(pts)
            v = self.config.voxel_for(ext)
            down, fpfh = _prepare(pts, nrm, self.config, v)
            dense = to_o3d(pts).voxel_down_sample(self.config.voxel / 2.5)
            self._prepared[model_id] = PreparedModel(model_id, pts, col, down, fpfh, ext, dense, v)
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


def _global(src: o3d.geometry.PointCloud, fs: o3d.pipelines.registration.Feature, dst: o3d.geometry.PointCloud,
            fd: o3d.pipelines.registration.Feature, method: str, cfg: RegistrationConfig, v: float) -> FloatArray:
    # FGR's tuple test samples with open3d's global random engine, like RANSAC: unseeded, the
    # same partial registered differently on every call (a replayed mission diverged at the
    # first in-hand perception), so it is seeded before every global alignment
    o3d.utility.random.seed(cfg.seed)
    if method == "fgr":
        opt = _reg.FastGlobalRegistrationOption(maximum_correspondence_distance=1.5 * v)
        res = _reg.registration_fgr_based_on_feature_matching(src, dst, fs, fd, opt)
    else:
        res = _reg.registration_ransac_based_on_feature_matching(
            src, dst, fs, fd, False, 1.5 * v, _reg.TransformationEstimationPointToPoint(False), 3,
            [_reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), _reg.CorrespondenceCheckerBasedOnDistance(1.5 * v)],
            _reg.RANSACConvergenceCriteria(cfg.ransac_iterations, cfg.ransac_confidence))
    return np.asarray(res.transformation, dtype=np.float64)


def _principal_frame(points: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centroid (3,) and principal axes (3, 3) (columns, descending variance, right-handed)."""
    c = points.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((points - c).T))
    axes = vecs[:, ::-1].copy()
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    return c, axes


def _pca_hypotheses(partial: FloatArray, model: FloatArray) -> list[FloatArray]:
    """The 4 transforms aligning the partial's principal frame with the model's (sign flips).

    A good initialiser where FPFH is weak (flat, thin or rotationally symmetric objects such
    as plates and bottles, whose features are all alike).
    """
    cp, Ap = _principal_frame(partial)
    cm, Am = _principal_frame(model)
    out = []
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        F = np.diag([sx, sy, sx * sy]).astype(np.float64)
        R = Am @ F @ Ap.T
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = cm - R @ cp
        out.append(T)
    return out


def _refine(src: o3d.geometry.PointCloud, dst: o3d.geometry.PointCloud, init: FloatArray, v: float) -> FloatArray:
    T = init
    for dist, iters in ((4 * v, 15), (1.5 * v, 10)):
        est = _reg.TransformationEstimationPointToPlane(_reg.TukeyLoss(k=dist))
        res = _reg.registration_icp(src, dst, dist, T, est, _reg.ICPConvergenceCriteria(max_iteration=iters))
        T = np.asarray(res.transformation, dtype=np.float64)
    return T


def _score(src: o3d.geometry.PointCloud, model: PreparedModel, T: FloatArray,
           cfg: RegistrationConfig) -> tuple[float, float, float]:
    """(fitness, rmse, coverage) of ``T`` against the model's dense cloud."""
    ev = _reg.evaluate_registration(src, model.dense, cfg.inlier_distance, T)
    moved = o3d.geometry.PointCloud(src)
    moved.transform(T)  # in place (the stub types the returned self as Geometry3D)
    d = np.asarray(model.down.compute_point_cloud_distance(moved))
    cov = float(np.mean(d <= cfg.coverage_distance)) if len(d) else 0.0
    rmse = float(ev.inlier_rmse) if ev.fitness > 0 else float("inf")
    return float(ev.fitness), rmse, cov


class _Partial:
    """The partial cloud prepared (downsampled, normals, FPFH) once per model voxel."""

    def __init__(self, points: FloatArray, cfg: RegistrationConfig) -> None:
        self.points, self.cfg = points, cfg
        self._at: dict[float, tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]] = {}

    def at(self, voxel: float) -> tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]:
        if voxel not in self._at:
            self._at[voxel] = _prepare(self.points, None, self.cfg, voxel)
        return self._at[voxel]


def _register_one(partial: _Partial, m: PreparedModel, method: str, cfg: RegistrationConfig, pca: bool) -> Candidate:
    """Best of the global alignment (``method``) and, with ``pca``, the 4 principal-frame hypotheses.

    Each is refined by ICP and scored on the model's dense cloud.
    """
    t0 = time.perf_counter()
    P = partial.points
    src, fs = partial.at(m.voxel)
    inits = [_global(src, fs, m.down, m.fpfh, method, cfg, m.voxel)]
    if pca:
        inits += _pca_hypotheses(P, m.points)
    best: Candidate | None = None
    for init in inits:
        T = _refine(src, m.down, init, m.voxel)
        c = Candidate(m.id, T, *_score(src, m, T, cfg), 0.0)
        if best is None or _key(c, cfg) > _key(best, cfg):
            best = c
        if best.accepted(cfg) and best.fitness >= cfg.early_accept_fitness:
            break  # good enough: skip the remaining hypotheses
    assert best is not None
    if cfg.flip_hypotheses:
        best = refine_flips(src, m, best, cfg)
    return Candidate(best.model_id, best.obj2hand, best.fitness, best.rmse, best.coverage, time.perf_counter() - t0)


def refine_flips(src: o3d.geometry.PointCloud, m: PreparedModel, best: Candidate, cfg: RegistrationConfig
                 ) -> Candidate:
    """``best`` or one of its 3 turns by 180 degrees about the model's principal axes, refined.

    A near-symmetric model (a box with a small feature on one face, a mouse, a pen) fits its
    partial cloud almost as well turned over, and the first fit that is good enough is kept
    (``early_accept_fitness``); the turns are tried from the fit and the one with the lower
    rmse wins at a fitness within ``flip_fitness_tol`` (measured over the perception eval's 220
    registrations: 11 of its 30 failures were such turns).

    Args:
        src: the partial cloud (hand frame), prepared at the model's voxel.
        m: the prepared model.
        best: its registration so far.
        cfg: thresholds.
    """
    c, axes = _principal_frame(m.points)
    out = best
    for k in range(3):
        a = axes[:, k]
        F = np.eye(4)
        F[:3, :3] = 2.0 * np.outer(a, a) - np.eye(3)   # 180 degrees about principal axis k through c
        F[:3, 3] = c - F[:3, :3] @ c
        T = _refine(src, m.down, F @ best.obj2hand, m.voxel)   # each turn of the first fit
        k_c = Candidate(m.id, T, *_score(src, m, T, cfg), 0.0)
        if k_c.accepted(cfg) and k_c.fitness >= out.fitness - cfg.flip_fitness_tol and k_c.rmse < out.rmse:
            out = k_c
    return out


def _key(c: Candidate, cfg: RegistrationConfig) -> tuple[bool, float, float]:
    return (c.accepted(cfg), round(c.fitness * min(1.0, c.coverage / max(cfg.min_coverage, 1e-9)), 3), -c.rmse)


def register_candidates(partial: ArrayLike, library: ModelLibrary, model_ids: list[str] | None = None,
                        method: str | None = None, colors: ArrayLike | None = None) -> list[Candidate]:
    """Register a partial cloud against candidate models; best first (open3d on ``config.threads``).

    Args:
        partial: (N, 3) fused partial cloud, hand frame.
        library: the prepared model library (its config is used).
        model_ids: models to try; default the extent prefilter's candidates.
        method: "fgr" or "ransac"; default the config's ``global_method``.
        colors: (N, 3) the partial's colours in [0, 1]; when given, models that fit the
            geometry equally well are told apart by colour (:func:`colour_tiebreak`).

    Returns:
        candidates sorted by (accepted, fitness, -rmse), each with ``obj2hand``.
    """
    with o3d_threads(library.config.threads):
        out = _register_candidates(partial, library, model_ids, method)
    if colors is not None and len(out) > 1:
        out = colour_tiebreak(out, check_points(partial, "partial"), check_points(colors, "colors"), library)
    return out


def _chroma(c: FloatArray) -> FloatArray:
    """Chromaticity (N, 3): colour over its sum, so the Kinect's shading (brightness) drops out."""
    return c / np.maximum(c.sum(axis=1, keepdims=True), 1e-3)


def colour_distance(partial: FloatArray, colors: FloatArray, model: PreparedModel, obj2hand: FloatArray) -> float:
    """Median chromaticity difference (L1) between partial points and their nearest model points."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    P = transform_points(obj2hand, partial)
    _, idx = cKDTree(model.points).query(P)
    return float(np.median(np.abs(_chroma(colors) - _chroma(model.colors[idx])).sum(axis=1)))


def colour_tiebreak(cands: list[Candidate], partial: FloatArray, colors: FloatArray, library: ModelLibrary
                    ) -> list[Candidate]:
    """Move to the front the best-coloured of the candidates that tie with the best on geometry.

    Models of one kind often fit the same cloud equally well (measured: mug variants, pens and
    spoons, a disc and a saucer, fitness 1.0 and RMSE within 0.3 mm), and their colours differ.
    A tie: accepted like the best, fitness within ``colour_fitness_tol``, RMSE within
    ``colour_rmse_ratio`` of the best's.
    """
    cfg = library.config
    best = cands[0]
    if not best.accepted(cfg):
        return cands
    ties = [c for c in cands if c.accepted(cfg) and c.fitness >= best.fitness - cfg.colour_fitness_tol
            and c.rmse <= best.rmse * cfg.colour_rmse_ratio]
    if len(ties) < 2:
        return cands
    pick = min(ties, key=lambda c: colour_distance(partial, colors, library.prepared(c.model_id), c.obj2hand))
    return [pick] + [c for c in cands if c is not pick]


def _register_candidates(partial: ArrayLike, library: ModelLibrary, model_ids: list[str] | None,
                         method: str | None) -> list[Candidate]:
    cfg = library.config
    P = check_points(partial, "partial")
    if len(P) < cfg.min_points:
        return []
    part = _Partial(P, cfg)
    ids = library.candidates(pca_extents(P)) if model_ids is None else list(model_ids)
    meth = method or cfg.global_method
    out: list[Candidate] = []
    pca = cfg.pca_hypotheses
    for mid in ids:  # best extent match first
        out.append(_register_one(part, library.prepared(mid), meth, cfg, pca))
        if out[-1].accepted(cfg) and out[-1].fitness >= cfg.early_accept_fitness:
            pca = False  # a strong match exists: rivals only get the (cheap) global hypothesis
    out.sort(key=lambda c: _key(c, cfg), reverse=True)
    if out and not out[0].accepted(cfg) and cfg.fallback_to_ransac and meth == "fgr":
        # Second chance for the best-ranked few: RANSAC is slower but more robust than FGR.
        redo = [_register_one(part, library.prepared(c.model_id), "ransac", cfg, False)
                for c in out[: cfg.fallback_candidates]]
        merged = {c.model_id: c for c in out}
        for r in redo:
            old = merged[r.model_id]
            if _key(r, cfg) > _key(old, cfg):
                merged[r.model_id] = Candidate(r.model_id, r.obj2hand, r.fitness, r.rmse, r.coverage,
                                               r.seconds + old.seconds)
        out = sorted(merged.values(), key=lambda c: _key(c, cfg), reverse=True)
    return out


def unmodelled_pose(points_hand: FloatArray) -> FloatArray:
    """hand2obj (4, 4) of a raw cloud: its hand-frame bounding-box centre, hand orientation."""
    T = np.eye(4)
    if len(points_hand):
        T[:3, 3] = (points_hand.min(axis=0) + points_hand.max(axis=0)) / 2
    return T


def refine_from_prior(partial: ArrayLike, library: ModelLibrary, best: Candidate, prior_hand2obj: ArrayLike,
                      yaw_free: bool = False, n_yaw: int = 8) -> Candidate:
    """The best candidate, or the fit refined from a prior pose when the data cannot tell them apart.

    A partial cloud of a bowl (a spherical cap with its rim under the fingers) fits its model
    equally well tilted by 10-15 degrees about the sphere's centre (measured: 1.87 vs 1.92 mm
    mean distance, the tilted fit the "better" one). The grasp the robot made is a prior on
    the pose: ICP from it, and its fit is taken when it explains the cloud about as well
    (fitness within ``prior_fitness_tol``, rmse within ``prior_rmse_ratio``) as the best.

    An object that was not recognised when grasped has a prior too (``yaw_free``): the cluster
    it was seen as rested with its frame's z up, so the model, upright in its canonical frame,
    is expected with its z along the prior's z, at any yaw about it (``n_yaw`` ICP starts).
    Measured in tidy-small seed 2: a mug grasped from the top, its rim under the palm, seen in
    the hand only from the sides, registered upside down (its z 180 degrees from the truth) and
    every placement of it then asked for the palm facing up (no IK).

    Args:
        partial: (N, 3) fused partial cloud, hand frame.
        library: the prepared library (config thresholds).
        best: the best candidate of :func:`register_candidates`.
        prior_hand2obj: (4, 4) the expected pose of the object in the hand (the grasp).
        yaw_free: the prior fixes the object's z axis only (an unrecognised cluster's frame).
        n_yaw: ICP starts about that axis when ``yaw_free``.
    """
    cfg = library.config
    m = library.prepared(best.model_id)
    prior = np.asarray(prior_hand2obj, dtype=np.float64)
    starts = [prior @ transform_from(rot_z(2 * np.pi * k / n_yaw), np.zeros(3)) for k in range(n_yaw)] if yaw_free \
        else [prior]
    c: Candidate | None = None
    with o3d_threads(cfg.threads):
        src = _downsample(check_points(partial, "partial"), None, cfg, m.voxel)  # ICP needs no FPFH
        for start in starts:
            T = _refine(src, m.down, invert_transform(start), m.voxel)
            k = Candidate(m.id, T, *_score(src, m, T, cfg), best.seconds)
            if c is None or (k.accepted(cfg), k.fitness, -k.rmse) > (c.accepted(cfg), c.fitness, -c.rmse):
                c = k
    assert c is not None
    if c.accepted(cfg) and c.fitness >= best.fitness - cfg.prior_fitness_tol \
            and c.rmse <= best.rmse * cfg.prior_rmse_ratio:
        return c
    return best


def complete_object(partial: ArrayLike, colors: ArrayLike | None, library: ModelLibrary | None,
                    method: str | None = None, prior: tuple[str | None, ArrayLike] | None = None) -> ObjectObservation:
    """Replace a fused partial cloud by the best-fitting complete model, or keep it raw.

    Args:
        partial: (N, 3) fused partial cloud in the hand frame.
        colors: (N, 3) its colours or None.
        library: models to try; None keeps the raw cloud ("without object models" mode).
        method: global registration method override ("fgr" or "ransac").
        prior: (model id or None, hand2obj (4, 4)) what the robot expects to hold, where (its
            grasp); the best model's fit from that pose is taken when the cloud cannot tell the
            poses apart (:func:`refine_from_prior`); with no model id (an unrecognised cluster)
            only the prior's z axis counts (``yaw_free``).

    Returns:
        an :class:`ObjectObservation`: modelled (model cloud in the hand frame, reason None),
        or raw with ``model_id=None`` and reason ``no_model_fits``/``no_candidate``, or
        ``too_few_points``.
    """
    P = check_points(partial, "partial")
    C = np.zeros_like(P) if colors is None else check_points(colors, "colors")
    min_pts = library.config.min_points if library is not None else 1
    if len(P) < min_pts:
        return ObjectObservation(P, C, unmodelled_pose(P), None, 0.0, float("inf"), Reason.TOO_FEW_POINTS)
    if library is None:
        return ObjectObservation(P, C, unmodelled_pose(P), None, 0.0, float("inf"), Reason.NO_MODEL_FITS)
    cands = register_candidates(P, library, method=method, colors=C if np.any(C) else None)
    if not cands:
        return ObjectObservation(P, C, unmodelled_pose(P), None, 0.0, float("inf"), Reason.NO_CANDIDATE)
    best = cands[0]
    if not best.accepted(library.config):
        return ObjectObservation(P, C, unmodelled_pose(P), None, best.fitness, best.rmse, Reason.NO_MODEL_FITS)
    if prior is not None:
        # also when the best model is another one than expected (a mug for another mug): the
        # library's canonical frames agree within a category (upright, centred), so the grasp's
        # pose still tells a flipped cylinder from an upright one
        best = refine_from_prior(P, library, best, prior[1], yaw_free=prior[0] is None)
    m = library.prepared(best.model_id)
    hand2obj = invert_transform(best.obj2hand)
    return ObjectObservation(transform_points(hand2obj, m.points), m.colors.copy(), hand2obj, best.model_id,
                             best.fitness, best.rmse, None)
