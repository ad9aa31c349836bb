"""Model completion: register a fused partial object cloud against a library of model clouds.

Pipeline (partial -> model, because open3d's fitness is relative to the *source*):

1. the library (:mod:`skills.perception.model_library`) prepares every model once: a coarse
   cloud with normals and 33-D FPFH (for the global search), a fine cloud with normals (for
   the final ICP) and a k-d tree of a dense cloud (for scoring);
2. candidates are prefiltered by rotation-invariant extents (a tight box's sides) so only
   models of a compatible size are tried, best size match first;
3. per candidate, on the coarse clouds (the partial's at most ``coarse_max_points``): its
   hypotheses, each refined by point-to-plane ICP and scored.  Until one model fits strongly
   (``early_accept_fitness``) they are the global alignment from FPFH correspondences (FGR by
   default; RANSAC optional or as a fallback) and the 4 principal-frame ones; after that, the
   strong fit's pose and the principal-frame ones (canonical frames agree within a kind), and
   the models tried before it get its pose too;
4. the candidates that the coarse scores leave in contention are refined by ICP on the fine
   clouds and scored there, ranked by fitness (fraction of partial points within
   ``inlier_distance`` of the model), then RMSE; the best is accepted only if fitness >=
   ``min_fitness``, rmse <= ``max_rmse`` and model coverage >= ``min_coverage`` (fraction of
   model points that the partial explains, which rejects a small partial "fitting" inside a
   bigger model);
5. geometric ties are broken by colour (:func:`colour_tiebreak`), and the winner's turns
   about its principal axes are tried (:func:`refine_flips`).

The global search is what cost (FGR on a 5 mm cloud of a book: 1.4 s a model, and it ran for
every candidate); it needs only to land within ICP's reach, and the fine ICP then decides the
pose and the acceptance.

Frames: the partial cloud is in the HAND frame; library models are in their canonical object
frame.  ICP returns ``obj2hand`` (maps hand points into the model frame), so
``hand2obj = inv(obj2hand)`` and the completed cloud is ``hand2obj @ model_points``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from placer_core.geometry import FloatArray, check_points, invert_transform, rot_z, transform_from, transform_points
from skills.perception.clouds import o3d_threads, tight_extents
from skills.perception.model_library import (
    ModelLibrary,
    PreparedModel,
    RegistrationConfig,
    downsample_with_normals,
    fpfh_features,
    principal_frame,
)
from skills.perception.results import ObjectObservation, Reason

_reg = o3d.pipelines.registration

__all__ = ["Candidate", "ModelLibrary", "RegistrationConfig", "colour_distance", "colour_tiebreak", "complete_object",
           "refine_flips", "refine_from_prior", "register_candidates", "unmodelled_pose"]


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


def _global(src: o3d.geometry.PointCloud, fs: o3d.pipelines.registration.Feature, dst: o3d.geometry.PointCloud,
            fd: o3d.pipelines.registration.Feature, method: str, cfg: RegistrationConfig, v: float) -> FloatArray:
    # FGR's tuple test samples with open3d's global random engine, like RANSAC: unseeded, the
    # same partial registered differently on every call (a replayed mission diverged at the
    # first in-hand perception), so it is seeded before every global alignment
    o3d.utility.random.seed(cfg.seed)
    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        # a coarse cloud with few distinctive features warns "not enough correspondences" and
        # FGR returns the identity, which ICP and the other hypotheses then judge
        return _global_alignment(src, fs, dst, fd, method, cfg, v)


def _global_alignment(src: o3d.geometry.PointCloud, fs: o3d.pipelines.registration.Feature,
                      dst: o3d.geometry.PointCloud, fd: o3d.pipelines.registration.Feature, method: str,
                      cfg: RegistrationConfig, v: float) -> FloatArray:
    if method == "fgr":
        opt = _reg.FastGlobalRegistrationOption(maximum_correspondence_distance=1.5 * v)
        res = _reg.registration_fgr_based_on_feature_matching(src, dst, fs, fd, opt)
    else:
        res = _reg.registration_ransac_based_on_feature_matching(
            src, dst, fs, fd, False, 1.5 * v, _reg.TransformationEstimationPointToPoint(False), 3,
            [_reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), _reg.CorrespondenceCheckerBasedOnDistance(1.5 * v)],
            _reg.RANSACConvergenceCriteria(cfg.ransac_iterations, cfg.ransac_confidence))
    return np.asarray(res.transformation, dtype=np.float64)


def _pca_hypotheses(partial: FloatArray, model: PreparedModel) -> list[FloatArray]:
    """The 4 transforms aligning the partial's principal frame with the model's (sign flips).

    A good initialiser where FPFH is weak (flat, thin or rotationally symmetric objects such
    as plates and bottles, whose features are all alike).
    """
    cp, Ap = principal_frame(partial)
    cm, Am = model.centre, model.axes
    out = []
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        F = np.diag([sx, sy, sx * sy]).astype(np.float64)
        R = Am @ F @ Ap.T
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = cm - R @ cp
        out.append(T)
    return out


def _icp_result(src: o3d.geometry.PointCloud, dst: o3d.geometry.PointCloud, init: FloatArray, dist: float,
                iters: int, tol: float) -> o3d.pipelines.registration.RegistrationResult:
    """Point-to-plane ICP (Tukey loss of width ``dist``) from ``init``, at most ``iters`` iterations."""
    est = _reg.TransformationEstimationPointToPlane(_reg.TukeyLoss(k=dist))
    crit = _reg.ICPConvergenceCriteria(relative_fitness=tol, relative_rmse=tol, max_iteration=iters)
    return _reg.registration_icp(src, dst, dist, init, est, crit)


def _icp(src: o3d.geometry.PointCloud, dst: o3d.geometry.PointCloud, init: FloatArray, dist: float, iters: int,
         tol: float) -> FloatArray:
    """The (4, 4) transform of :func:`_icp_result`."""
    return np.asarray(_icp_result(src, dst, init, dist, iters, tol).transformation, dtype=np.float64)


def _thinned(pc: o3d.geometry.PointCloud, max_points: int) -> tuple[o3d.geometry.PointCloud, int]:
    """Every k-th point of ``pc`` (a fixed choice: replays agree), ``max_points`` at most, and k."""
    k = int(np.ceil(len(pc.points) / max(max_points, 1)))
    return (pc.uniform_down_sample(k) if k > 1 else pc), max(k, 1)


#: the two ICP stages of a refinement: (correspondence distance in voxels, iterations)
_STAGES = ((4.0, 15), (1.5, 10))


def _refine(src: o3d.geometry.PointCloud, dst: o3d.geometry.PointCloud, init: FloatArray, v: float,
            tol: float, skip: int = 0) -> FloatArray:
    """Both ICP stages from ``init`` at voxel ``v`` (the first less ``skip`` iterations already run)."""
    T = init
    for k, (dist, iters) in enumerate(_STAGES):
        n = iters - skip if k == 0 else iters
        if n > 0:
            T = _icp(src, dst, T, dist * v, n, tol)
    return T


def _score(src: o3d.geometry.PointCloud, model: PreparedModel, T: FloatArray,
           cfg: RegistrationConfig) -> tuple[float, float, float]:
    """(fitness, rmse, coverage) of ``T`` (maps ``src`` into the model frame) on the model's tree."""
    P = np.asarray(src.points, dtype=np.float64)
    if not len(P):
        return 0.0, float("inf"), 0.0
    moved = P @ T[:3, :3].T + T[:3, 3]
    d, _ = model.tree.query(moved, distance_upper_bound=cfg.inlier_distance)
    inl = np.isfinite(d)
    fitness = float(np.mean(inl))
    rmse = float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf")
    dm, _ = cKDTree(moved).query(np.asarray(model.down.points), distance_upper_bound=cfg.coverage_distance)
    return fitness, rmse, float(np.mean(np.isfinite(dm))) if len(dm) else 0.0


class _Partial:
    """The partial cloud prepared once per voxel: with normals (fine) or also FPFH (coarse)."""

    def __init__(self, points: FloatArray, cfg: RegistrationConfig) -> None:
        self.points, self.cfg = points, cfg
        self._down: dict[float, o3d.geometry.PointCloud] = {}
        self._at: dict[float, tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]] = {}
        self._fine: dict[float, o3d.geometry.PointCloud] = {}

    def _downsampled(self, voxel: float) -> o3d.geometry.PointCloud:
        """The whole partial downsampled at ``voxel`` with normals (both subsets below are drawn from it)."""
        if voxel not in self._down:
            self._down[voxel] = downsample_with_normals(self.points, None, self.cfg, voxel)
        return self._down[voxel]

    def at(self, voxel: float) -> tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]:
        """Downsampled at ``voxel`` with normals and FPFH, ``coarse_max_points`` at most (the global search's source).

        Every k-th point of the downsampled cloud is kept with its feature (computed for those
        points only, from their neighbourhoods in the whole cloud): the hypotheses' ICP and
        scores cost in proportion to the source's points (a shoe's 25 coarse refinements took
        1.4 s on its 3,000) and need only to rank the hypotheses; the fine ICP decides the pose.
        """
        if voxel not in self._at:
            down = self._downsampled(voxel)
            kept, k = _thinned(down, self.cfg.coarse_max_points)   # indices 0, k, 2k, ...
            # the features of the kept points only (the same as the whole cloud's there)
            fpfh = fpfh_features(down, self.cfg, voxel, range(0, len(down.points), k) if k > 1 else None)
            self._at[voxel] = (kept, fpfh)
        return self._at[voxel]

    def fine(self, voxel: float) -> o3d.geometry.PointCloud:
        """Downsampled at ``voxel`` with normals only (ICP needs no FPFH), ``fine_max_points`` at most.

        A book's partial at 5 mm has 8,000 points and each fine ICP took 0.06 s; every k-th
        point (a fixed choice: replays agree) fits and scores as well at a fraction of it.
        """
        if voxel not in self._fine:
            self._fine[voxel] = _thinned(self._downsampled(voxel), self.cfg.fine_max_points)[0]
        return self._fine[voxel]


def _coarse_key(c: Candidate, cfg: RegistrationConfig) -> tuple[bool, float, float]:
    """Ranking of coarse fits: :func:`_key` without the rmse threshold.

    A coarse cloud's points are voxel centroids, off a curved surface by a few millimetres, so
    its rmse says little about the fine fit's and is not held to ``max_rmse``.
    """
    ok = c.fitness >= cfg.min_fitness and c.coverage >= cfg.min_coverage
    return (ok, _fit_score(c, cfg), -c.rmse)


def _strong(c: Candidate, cfg: RegistrationConfig) -> bool:
    """A coarse fit good enough to stop trying hypotheses (``early_accept_fitness``)."""
    return _coarse_key(c, cfg)[0] and c.fitness >= cfg.early_accept_fitness


def _register_one(partial: _Partial, m: PreparedModel, method: str, cfg: RegistrationConfig,
                  rival_of: FloatArray | None = None) -> Candidate:
    """Coarse fit: the best of its hypotheses, each refined by ICP on the coarse clouds and scored.

    The hypotheses are the global alignment (``method``) and the 4 principal-frame ones; once
    another model fits strongly (``rival_of``: that fit's obj2hand), its pose and the
    principal-frame ones instead: the library's canonical frames agree within a kind (upright,
    centred), so a rival that is the right model is found from there, and the global search,
    the costly step, runs once per registration instead of once per candidate.
    """
    t0 = time.perf_counter()
    src, fs = partial.at(m.coarse_voxel)
    inits = [_global(src, fs, m.coarse, m.coarse_fpfh, method, cfg, m.coarse_voxel)] if rival_of is None \
        else [np.asarray(rival_of, dtype=np.float64)]
    if cfg.pca_hypotheses:
        inits += _pca_hypotheses(partial.points, m)
    v, tol = m.coarse_voxel, cfg.icp_relative_tol
    # Screening: a few wide ICP iterations rank the hypotheses, and only the best go on (on
    # a 22-object sample of the perception eval's captures: 22 right against 21, in about half
    # the coarse ICP time); a strong fit ends the search as before.
    skip = cfg.screen_iterations if len(inits) > cfg.screen_keep else 0
    if skip:
        # ranked by ICP's own inlier fraction and rmse: scoring each on the model's tree
        # (with its coverage) cost more than the screening's ICP itself
        screened = []
        sub = _thinned(src, cfg.screen_max_points)[0]
        for init in inits:
            r = _icp_result(sub, m.coarse, init, _STAGES[0][0] * v, skip, tol)
            screened.append((r.fitness, -r.inlier_rmse, np.asarray(r.transformation, dtype=np.float64)))
        screened.sort(key=lambda x: (x[0], x[1]), reverse=True)
        inits = [T for _, _, T in screened[:cfg.screen_keep]]
    best: Candidate | None = None
    for init in inits:
        T = _refine(src, m.coarse, init, v, tol, skip)
        c = Candidate(m.id, T, *_score(src, m, T, cfg), 0.0)
        if best is None or _coarse_key(c, cfg) > _coarse_key(best, cfg):
            best = c
        if _strong(best, cfg):
            break  # good enough: skip the remaining hypotheses
    assert best is not None
    return Candidate(best.model_id, best.obj2hand, best.fitness, best.rmse, best.coverage, time.perf_counter() - t0)


def _retry_from(partial: _Partial, m: PreparedModel, c: Candidate, obj2hand: FloatArray,
               cfg: RegistrationConfig) -> Candidate:
    """``c``, or the coarse fit of ``m`` from ``obj2hand`` where that ranks higher."""
    t0 = time.perf_counter()
    src, _ = partial.at(m.coarse_voxel)
    T = _refine(src, m.coarse, obj2hand, m.coarse_voxel, cfg.icp_relative_tol)
    r = Candidate(m.id, T, *_score(src, m, T, cfg), c.seconds + time.perf_counter() - t0)
    return r if _coarse_key(r, cfg) > _coarse_key(c, cfg) else \
        Candidate(c.model_id, c.obj2hand, c.fitness, c.rmse, c.coverage, r.seconds)


def _finish(partial: _Partial, m: PreparedModel, coarse: Candidate, cfg: RegistrationConfig) -> Candidate:
    """The coarse fit refined by ICP on the fine clouds and scored there."""
    t0 = time.perf_counter()
    src = partial.fine(m.voxel)
    T = _refine(src, m.down, coarse.obj2hand, m.voxel, cfg.icp_relative_tol)
    return Candidate(m.id, T, *_score(src, m, T, cfg), coarse.seconds + time.perf_counter() - t0)


def refine_flips(src: o3d.geometry.PointCloud, m: PreparedModel, best: Candidate, cfg: RegistrationConfig
                 ) -> Candidate:
    """``best`` or one of its turns about the model's principal axes, refined.

    A near-symmetric model (a box with a small feature on one face, a mouse, a pen) fits its
    partial cloud almost as well turned over, and the first fit that is good enough is kept
    (``early_accept_fitness``); the turns are tried from the fit and the one with the lower
    rmse wins at a fitness within ``flip_fitness_tol`` (measured over the perception eval's 220
    registrations: 11 of its 30 failures were such turns).  The turns are by 180 degrees about
    each axis and, about an axis across which the model is about as wide one way as the other
    (sides within ``quarter_turn_ratio``: a box with a square end, a mug's body), by 90 and 270
    degrees too (box-04 and mug-04 came out a quarter turn off, rmse 2.7 mm against 1.5).

    Args:
        src: the partial cloud (hand frame), prepared at the model's voxel.
        m: the prepared model.
        best: its registration so far.
        cfg: thresholds.
    """
    c, axes = m.centre, m.axes
    sides = np.ptp((np.asarray(m.down.points) - c) @ axes, axis=0)
    turns: list[tuple[int, float]] = []
    for k in range(3):
        i, j = [x for x in range(3) if x != k]
        square = min(sides[i], sides[j]) >= cfg.quarter_turn_ratio * max(sides[i], sides[j])
        turns += [(k, np.pi)] + ([(k, np.pi / 2), (k, -np.pi / 2)] if square else [])
    out = best
    v, tol = m.voxel, cfg.icp_relative_tol
    dist = _STAGES[0][0] * v
    sub = _thinned(src, cfg.screen_max_points)[0]
    # the fit's own inlier fraction on the screening subset: a turn that after a few ICP
    # iterations explains clearly less (most of them: the object is not that symmetric) is
    # not refined in full
    own = _reg.evaluate_registration(sub, m.down, dist, best.obj2hand).fitness if cfg.screen_iterations else 0.0
    for k, angle in turns:
        F = np.eye(4)
        F[:3, :3] = _axis_rotation(axes[:, k], angle)   # about principal axis k through c
        F[:3, 3] = c - F[:3, :3] @ c
        init = F @ best.obj2hand   # each turn of the first fit
        if cfg.screen_iterations:
            r = _icp_result(sub, m.down, init, dist, cfg.screen_iterations, tol)
            if r.fitness < own - cfg.flip_screen_tol:
                continue
        T = _refine(src, m.down, init, v, tol)
        k_c = Candidate(m.id, T, *_score(src, m, T, cfg), best.seconds)
        if k_c.accepted(cfg) and k_c.fitness >= out.fitness - cfg.flip_fitness_tol and k_c.rmse < out.rmse:
            out = k_c
    return out


def _axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    """(3, 3) rotation by ``angle`` (radians) about the unit ``axis`` (Rodrigues)."""
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def _fit_score(c: Candidate, cfg: RegistrationConfig) -> float:
    """Fitness, discounted where the partial explains under ``min_coverage`` of the model."""
    return round(c.fitness * min(1.0, c.coverage / max(cfg.min_coverage, 1e-9)), 3)


def _key(c: Candidate, cfg: RegistrationConfig) -> tuple[bool, float, float]:
    return (c.accepted(cfg), _fit_score(c, cfg), -c.rmse)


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
    cfg = library.config
    P = check_points(partial, "partial")
    if len(P) < cfg.min_points:
        return []
    part = _Partial(P, cfg)
    with o3d_threads(cfg.threads):
        out = _register_candidates(part, library, model_ids, method)
        if colors is not None and len(out) > 1:
            out = colour_tiebreak(out, P, check_points(colors, "colors"), library)
        if cfg.flip_hypotheses and out and out[0].accepted(cfg):
            # the turns (refine_flips) of the fit that comes first only: they settle its pose
            # (a small feature on one face), and trying them on every candidate cost three
            # fine ICPs a model for a ranking they did not change
            m = library.prepared(out[0].model_id)
            out[0] = refine_flips(part.fine(m.voxel), m, out[0], cfg)
    return out


def _chroma(c: FloatArray) -> FloatArray:
    """Chromaticity (N, 3): colour over its sum, so the Kinect's shading (brightness) drops out."""
    return c / np.maximum(c.sum(axis=1, keepdims=True), 1e-3)


def colour_distance(partial: FloatArray, colors: FloatArray, model: PreparedModel, obj2hand: FloatArray) -> float:
    """Median chromaticity difference (L1) between partial points and their nearest model points."""
    P = transform_points(obj2hand, partial)
    _, idx = model.tree.query(P)
    return float(np.median(np.abs(_chroma(colors) - _chroma(model.tree_colors[idx])).sum(axis=1)))


def colour_tiebreak(cands: list[Candidate], partial: FloatArray, colors: FloatArray, library: ModelLibrary
                    ) -> list[Candidate]:
    """Move to the front the best-coloured of the candidates that tie with the best on geometry.

    Models of one kind often fit the same cloud equally well (measured: mug variants, pens and
    spoons, a disc and a saucer, fitness 1.0 and RMSE within 0.3 mm), and their colours differ.
    A tie: accepted like the best, fitness within ``colour_fitness_tol``, RMSE within
    ``colour_rmse_ratio`` of the best's.

    A near tie counts too when its colour is far closer (distance under
    ``colour_clear_ratio`` times the tied pick's): fitness within ``colour_near_fitness_tol``
    and RMSE within ``colour_near_rmse_ratio``.  Thin look-alikes (a fork, a spoon, pens) fit
    a 1 cm thick cloud at fitness 1.0 while the right model, a few millimetres off, scored
    0.94-0.98; its colour distance was 0.001-0.002 against the others' 0.004-0.4 (measured on
    utensil-02, utensil-04 and the tuning fork).
    """
    cfg = library.config
    best = cands[0]
    if not best.accepted(cfg):
        return cands

    def colour(c: Candidate) -> float:
        return colour_distance(partial, colors, library.prepared(c.model_id), c.obj2hand)

    ties = [c for c in cands if c.accepted(cfg) and c.fitness >= best.fitness - cfg.colour_fitness_tol
            and c.rmse <= best.rmse * cfg.colour_rmse_ratio]
    tied = {id(c) for c in ties}
    near = [c for c in cands if c.accepted(cfg) and id(c) not in tied
            and c.fitness >= best.fitness - cfg.colour_near_fitness_tol
            and c.rmse <= best.rmse * cfg.colour_near_rmse_ratio]
    if len(ties) + len(near) < 2:
        return cands
    dist = {id(c): colour(c) for c in ties + near}
    pick = min(ties, key=lambda c: dist[id(c)])
    clear = [c for c in near if dist[id(c)] < cfg.colour_clear_ratio * dist[id(pick)]]
    if clear:
        pick = min(clear, key=lambda c: dist[id(c)])
    return [pick] + [c for c in cands if c is not pick]


def _register_candidates(part: _Partial, library: ModelLibrary, model_ids: list[str] | None,
                         method: str | None) -> list[Candidate]:
    cfg = library.config
    ids = library.candidates(tight_extents(part.points)) if model_ids is None else list(model_ids)
    meth = method or cfg.global_method
    coarse: list[Candidate] = []
    strong: Candidate | None = None
    for mid in ids:  # best extent match first
        coarse.append(_register_one(part, library.prepared(mid), meth, cfg,
                                    None if strong is None else strong.obj2hand))
        if strong is None and _strong(coarse[-1], cfg):
            strong = coarse[-1]
            # the candidates tried before it get its pose too (one ICP each): a thin model
            # whose own hypotheses all missed (utensil-04: fitness 0.94, 5 mm off) lost to a
            # look-alike that fitted from its own
            coarse[:-1] = [_retry_from(part, library.prepared(c.model_id), c, strong.obj2hand, cfg)
                           for c in coarse[:-1]]
    out = _refine_contenders(part, library, coarse)
    if out and not out[0].accepted(cfg) and cfg.fallback_to_ransac and meth == "fgr":
        # Second chance for the best-ranked few: RANSAC is slower but more robust than FGR.
        redo = [_register_one(part, library.prepared(c.model_id), "ransac", cfg)
                for c in out[: cfg.fallback_candidates]]
        merged = {c.model_id: c for c in out}
        for r in _refine_contenders(part, library, redo):
            old = merged[r.model_id]
            if _key(r, cfg) > _key(old, cfg):
                merged[r.model_id] = Candidate(r.model_id, r.obj2hand, r.fitness, r.rmse, r.coverage,
                                               r.seconds + old.seconds)
        out = sorted(merged.values(), key=lambda c: _key(c, cfg), reverse=True)
    return out


def _refine_contenders(part: _Partial, library: ModelLibrary, coarse: list[Candidate]) -> list[Candidate]:
    """All candidates, best first: the contenders (:func:`_finish`) then the rest, unrefined.

    Contenders are the ``max_fine`` best coarse fits within ``fine_margin`` fitness of the
    best.  The rest keep their coarse fit with an infinite rmse: never accepted, because
    acceptance is judged on the fine clouds only.
    """
    cfg = library.config
    if not coarse:
        return []
    ranked = sorted(coarse, key=lambda c: _coarse_key(c, cfg), reverse=True)
    top = ranked[0].fitness
    n = max(1, sum(1 for c in ranked[: cfg.max_fine] if c.fitness >= top - cfg.fine_margin))
    fine = sorted((_finish(part, library.prepared(c.model_id), c, cfg) for c in ranked[:n]),
                  key=lambda c: _key(c, cfg), reverse=True)
    rest = [Candidate(c.model_id, c.obj2hand, c.fitness, float("inf"), c.coverage, c.seconds) for c in ranked[n:]]
    return fine + rest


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
        src = downsample_with_normals(check_points(partial, "partial"), None, cfg, m.voxel)  # ICP needs no FPFH
        for start in starts:
            T = _refine(src, m.down, invert_transform(start), m.voxel, cfg.icp_relative_tol)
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
