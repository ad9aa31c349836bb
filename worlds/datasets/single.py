"""The single-object placement dataset (the paper's 8 objects x 7 areas study).

For every labelled (object, area) pair, a training and a test set of ``n_raw`` random
placements each (1800 in the paper); placements colliding at release are eliminated, the rest
are labelled positive iff stable in the rigid-body test AND preferred by
orientation_preferences.csv.  Features are the 145 stability features of the object's cloud at
the candidate pose against the area's cloud; baseline inputs (the angle to upright, the
flatness of the area under the candidate, the lowest point) are stored beside them, computed
from the candidate pose and the area's point cloud only (robot- and simulator-independent).

Generation runs through the executor seam, one job per (pair, split), and is cached on disk
under a version key hashed from the code and label files it depends on and its parameters, so
a code or label change invalidates it and the same seed reproduces it exactly.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from placer_core.features.stability import StabilityFeaturizer
from placer_core.geometry import FloatArray, transform_points
from placer_core.parallel import Executor, SerialExecutor
from worlds.catalog import SINGLE_AREAS, AreaModel, ObjectModel
from worlds.datasets.cache import cache_root
from worlds.datasets.cache import version_key as _version_key
from worlds.labels import orientation_preferences, preferred_mask

#: Points in the object and area model clouds ("with models" case).
#: (Sized so that featurising, the dominant cost of generation, stays near 10 ms a candidate.)
OBJECT_POINTS = 600
AREA_POINT_DENSITY = 15000.0  # points per m^2 of area surface
MAX_AREA_POINTS = 15000

_ROOT = Path(__file__).resolve().parents[2]
_DEPENDS = [
    "placer_core/candidates.py", "placer_core/shapes.py", "placer_core/collision.py", "placer_core/features",
    "worlds/bullet/stability.py", "worlds/bullet/bodies.py", "worlds/library", "worlds/datasets/single.py",
    "worlds/sampling.py", "worlds/labels",
]


def version_key(params: dict[str, object]) -> str:
    """Hash of the source and label files the data depends on, and of the parameters."""
    return _version_key(_DEPENDS, params)


@dataclass(frozen=True)
class Pair:
    """One labelled (object, area) task of the study."""

    object_id: str  # library id, also the single-experiment name ("plate", ...)
    area_id: str  # library id ("rack1", "flat", ...)
    area_kind: str  # single-experiment kind ("rack", "flat", ...)


def single_pairs() -> list[Pair]:
    """The labelled pairs: orientation_preferences.csv rows, "rack" expanded to rack1-3 (27)."""
    from worlds.library.areas import all_areas  # noqa: PLC0415

    by_kind: dict[str, list[str]] = {k: [] for k in SINGLE_AREAS}
    for a in all_areas().values():
        if a.single is not None:
            by_kind[a.single].append(a.id)
    pairs = []
    for obj, kind in orientation_preferences():
        for area_id in sorted(by_kind[kind]):
            pairs.append(Pair(obj, area_id, kind))
    return pairs


@dataclass(frozen=True)
class SingleJob:
    """Generate one split of one pair."""

    pair: Pair
    split: str  # "train" or "test"
    n_raw: int
    seed: int


@dataclass(frozen=True)
class SingleSet:
    """Labelled placements of one pair and split (K of them after collision elimination).

    Attributes:
        X: (K, 145) stability features.
        y: (K,) bool, stable and preferred.
        stable: (K,) bool.
        preferred: (K,) bool.
        world2obj: (K, 4, 4) placements.
        up_angle: (K,) radians between the object's +Z (its pre-defined upright axis) and
            world +Z (flat-upright baseline).
        lowest: (K,) m, height of the object's lowest point above the area's lowest point
            (lowest-placing-point baseline).
        n_raw: placements drawn before elimination.
        flatness: (K,) in [0, 1], flatness of the area's cloud under the candidate
            (:func:`support_flatness`; flat-upright baseline).
        kind: (K,) orientation kind of the candidate (placer_core.candidates.Candidates.kind).
    """

    X: FloatArray
    y: np.ndarray
    stable: np.ndarray
    preferred: np.ndarray
    world2obj: FloatArray
    up_angle: FloatArray
    lowest: FloatArray
    n_raw: int
    flatness: FloatArray
    kind: np.ndarray


def model_clouds(obj: ObjectModel, area: AreaModel, seed: int = 0) -> tuple[FloatArray, FloatArray]:
    """Object cloud (N, 3, object frame) and area cloud (M, 3, area frame) from the models."""
    rng = np.random.default_rng(seed)
    o = obj.shape.sample_surface(OBJECT_POINTS, rng)[0]
    n_area = int(np.clip(area.shape.mesh().area * AREA_POINT_DENSITY, 2000, MAX_AREA_POINTS))
    a = area.shape.sample_surface(n_area, rng)[0]
    return o, a


#: Flatness: the support patch is the area's points under the object's footprint disc within
#: this band around the object's lowest point (m, below / above), the plane-fit residual at
#: which flatness reaches 0 (m), and the footprint coverage radius (m).
FLAT_BAND = (0.03, 0.01)
FLAT_RMS_ZERO = 0.006
FLAT_COVER_RADIUS = 0.012


def support_flatness(area_points: FloatArray, obj_points_local: FloatArray, world2obj: FloatArray,
                     tree: cKDTree | None = None) -> FloatArray:
    """How flat and horizontal the area is under each candidate, in [0, 1] (1 = a level plane).

    Computed from point clouds only (the flat-surface detector of the flat-upright baseline):
    the support patch is the area points within the object's horizontal footprint disc and in
    a thin band around the object's lowest point; a plane is fitted to it (PCA).  Flatness =
    |normal_z| * max(0, 1 - rms / FLAT_RMS_ZERO) * coverage, coverage being the share of the
    object's lowest points (its bottom 1 cm) that have a patch point within FLAT_COVER_RADIUS
    horizontally.  Fewer than 10 patch points give 0 (no surface found).

    Args:
        area_points: (M, 3) area cloud, world frame.
        obj_points_local: (N, 3) object cloud, object frame.
        world2obj: (K, 4, 4) candidate poses.
        tree: a k-d tree over ``area_points[:, :2]`` (built if None).

    Returns:
        (K,) flatness.
    """
    tree = tree if tree is not None else cKDTree(area_points[:, :2])
    out = np.zeros(len(world2obj))
    for i, T in enumerate(world2obj):
        o = obj_points_local @ T[:3, :3].T + T[:3, 3]
        cxy = o[:, :2].mean(axis=0)
        rho = float(np.max(np.linalg.norm(o[:, :2] - cxy, axis=1)))
        z0 = float(o[:, 2].min())
        idx = np.asarray(tree.query_ball_point(cxy, rho + 1e-6), dtype=np.intp)
        if idx.size < 10:
            continue
        patch = area_points[idx]
        patch = patch[(patch[:, 2] >= z0 - FLAT_BAND[0]) & (patch[:, 2] <= z0 + FLAT_BAND[1])]
        if len(patch) < 10:
            continue
        evals, evecs = np.linalg.eigh(np.cov((patch - patch.mean(axis=0)).T))
        normal_z = abs(float(evecs[2, 0]))
        rms = float(np.sqrt(max(evals[0], 0.0)))
        bottom = o[o[:, 2] <= z0 + 0.01, :2]
        d, _ = cKDTree(patch[:, :2]).query(bottom, k=1, distance_upper_bound=FLAT_COVER_RADIUS)
        coverage = float(np.isfinite(d).mean())
        out[i] = normal_z * max(0.0, 1.0 - rms / FLAT_RMS_ZERO) * coverage
    return out


def _job_seed(job: SingleJob) -> int:
    return int.from_bytes(hashlib.sha1(f"{job.seed}/{job.pair}/{job.split}".encode()).digest()[:4], "little")


def run_single_job(job: SingleJob) -> SingleSet:
    """Sample, label and featurise one split of one pair (runs in a worker process)."""
    from worlds.bullet.labelling import _tester  # noqa: PLC0415
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415

    obj, area = get_object(job.pair.object_id), get_area(job.pair.area_id)
    rng = np.random.default_rng(_job_seed(job))
    world2area = np.eye(4)
    cand = sampler_for(obj, area, world2area, seed=_job_seed(job)).sample(job.n_raw, rng)
    poses = cand.world2obj
    tester = _tester()
    stable = np.array([tester.test(obj, T, area, world2area).stable for T in poses], dtype=bool)
    rule = orientation_preferences()[(job.pair.object_id, job.pair.area_kind)]
    preferred = preferred_mask(rule, poses)
    o_local, a_local = model_clouds(obj, area)
    a_world = transform_points(world2area, a_local)
    feat = StabilityFeaturizer(a_world)
    X = feat.batch(o_local, poses) if len(cand) else np.zeros((0, feat.n_features))
    zs = np.einsum("kij,nj->kni", poses[:, :3, :3], o_local)[..., 2].min(axis=1) + poses[:, 2, 3]
    up = np.arccos(np.clip(poses[:, 2, 2], -1.0, 1.0))
    flat = support_flatness(a_world, o_local, poses) if len(cand) else np.zeros(0)
    return SingleSet(X, stable & preferred, stable, preferred, poses, up, zs - float(a_world[:, 2].min()),
                     job.n_raw, flat, np.asarray(cand.kind, dtype=np.int8))


_FIELDS = ("X", "y", "stable", "preferred", "world2obj", "up_angle", "lowest", "n_raw", "flatness", "kind")


def _cache_file(root: Path, job: SingleJob) -> Path:
    return root / f"{job.pair.object_id}__{job.pair.area_id}__{job.split}.npz"


def _save(path: Path, s: SingleSet) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **{f: getattr(s, f) for f in _FIELDS})
    tmp.replace(path)


def _load(path: Path) -> SingleSet:
    d = np.load(path)
    vals = {f: d[f] for f in _FIELDS}
    vals["n_raw"] = int(vals["n_raw"])
    return SingleSet(**vals)


def _run_and_save(job_root: tuple[SingleJob, Path]) -> None:
    job, root = job_root
    _save(_cache_file(root, job), run_single_job(job))


def dataset_root(n_raw: int = 1800, seed: int = 0) -> Path:
    """The cache folder of the dataset with these parameters (under the current version key)."""
    return cache_root() / "data" / "single" / version_key({"n_raw": n_raw, "seed": seed})


def generate(pairs: list[Pair] | None = None, n_raw: int = 1800, seed: int = 0, executor: Executor | None = None,
             progress: Callable[[int], None] | None = None, cache: bool = True
             ) -> tuple[dict[tuple[str, str, str], SingleSet], Path]:
    """Generate (or load from cache) the dataset: one job per (pair, split) through ``executor``.

    Args:
        pairs: the pairs to generate (all 27 of :func:`single_pairs` if None).
        n_raw: placements drawn per pair and split before collision elimination.
        seed: dataset seed (every job's seed is derived from it, the pair and the split).
        executor: where jobs run (serial if None).
        progress: called with the number of (pair, split) jobs that just finished (cached
            ones are reported at once).
        cache: read and write the on-disk cache.

    Returns:
        ({(object_id, area_id, split): SingleSet}, cache folder).
    """
    pairs = pairs if pairs is not None else single_pairs()
    root = dataset_root(n_raw, seed)
    jobs = [SingleJob(p, split, n_raw, seed) for p in pairs for split in ("train", "test")]
    todo = [j for j in jobs if not (cache and _cache_file(root, j).exists())]
    if progress and len(todo) < len(jobs):
        progress(len(jobs) - len(todo))
    if todo:
        ex = executor or SerialExecutor()
        if cache:  # workers write their own files, so an interrupted generation resumes where it stopped
            ex.map(_run_and_save, [(j, root) for j in todo], progress)
        else:
            for job, result in zip(todo, ex.map(run_single_job, todo, progress), strict=True):
                _MEMO[(job.pair.object_id, job.pair.area_id, job.split)] = result
    out = {}
    for j in jobs:
        key = (j.pair.object_id, j.pair.area_id, j.split)
        out[key] = _load(_cache_file(root, j)) if cache else _MEMO.pop(key)
    return out, root


_MEMO: dict[tuple[str, str, str], SingleSet] = {}
