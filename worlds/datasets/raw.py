"""The raw point-cloud stability dataset (the paper's "Placing Single New Objects with Raw Point-Cloud").

Four scenes, each one kind of placing area with the objects the paper tested on it:

- ``dish-racks``: rack1, rack2, rack3 x 6 plates;
- ``stemware-holder``: the stemware holder x 4 martini glasses (handled cups: see SCENES);
- ``closet``: the closet's hanging rod x 6 clothes on hangers;
- ``pen-holder``: pen-holder, pen-holder-wide x 3 stick objects (2 pens, a spoon).

Clouds (the learner's only input) come from the simulated Kinect (:mod:`worlds.bullet.kinect`,
noise, range limits, grazing-angle dropouts), never from the models:

- object: the object alone, held up in the air (as the robot holds it in front of its
  camera) in a seeded arbitrary orientation, seen from 5 directions (azimuths 72 degrees
  apart, elevations alternating +35 / -20 degrees), fused, expressed in the object's frame
  through the pose it was held at (the robot's hand pose: known to the robot), voxel-thinned;
- area: the area alone, one view from the front and above, aimed at its placing regions.

Segmentation: the paper "pre-processed the data and segmented the object from its
background".  Here the body is rendered with nothing else in the world, so no segmentation
step is needed; a geometric crop (a ball around the hold point, a box around the area) is
applied all the same, and the simulator's segmentation image is used only to *score* it
(``purity`` = share of the kept points that belong to the body; 1.0 by construction).

Candidates and labels use the library models (geometry only to generate and label):
positions and orientations from :func:`worlds.sampling.sampler_for` (the generic sampler:
random, the paper's negatives "chosen randomly"), plus "preferred proposals" (axis-aligned
orientations that satisfy the category's orientation rule, dropped the same way: the
stand-in for the placements the paper's labeller made by hand), each lowered until it
touches and collision-checked.  Label = stable in the rigid-body test AND preferred by
category_orientation.csv for the category on the area's type.  Per pair, at most half of
``n_per_pair`` are positives; the rest are negatives drawn at random among the generic
sampler's non-positive candidates.  Features are the 178 multi-object stability features of
the RAW object cloud placed at the candidate pose against the RAW area cloud.

Generation runs through the executor seam (clouds first, one job per body; then one job per
pair), and is cached on disk under a version key of the code and labels it depends on and
its parameters.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from placer_core.features.stability import MULTI_CONFIG, StabilityFeaturizer
from placer_core.geometry import FloatArray, axis_aligned_rotations, invert_transform, random_rotation, rot_z
from placer_core.parallel import Executor, SerialExecutor
from worlds.datasets.cache import cache_root
from worlds.datasets.cache import version_key as _version_key

_ROOT = Path(__file__).resolve().parents[2]
_DEPENDS = [
    "placer_core/candidates.py", "placer_core/shapes.py", "placer_core/collision.py", "placer_core/features",
    "worlds/bullet/stability.py", "worlds/bullet/bodies.py", "worlds/bullet/kinect.py", "worlds/library",
    "worlds/datasets/raw.py", "worlds/sampling.py", "worlds/labels",
]


@dataclass(frozen=True)
class SceneSpec:
    """One scene of the experiment: areas x objects, and labelled placements per pair."""

    areas: tuple[str, ...]
    objects: tuple[str, ...]
    n_per_pair: int


#: The paper's 4 scenes.  The paper's stemware scene mixed martini glasses and handled cups; on
#: our holder a mug is never both stable and preferred (upside down, 150-180 degrees): 0 of
#: 8000 generic draws and 2000 preferred proposals, so its task would have no positive; the
#: scene uses 4 martini glasses instead. (3 x 6 x 17 + 4 x 26 + 6 x 17 + 6 x 18 = 620 placements).
SCENES: dict[str, SceneSpec] = {
    "dish-racks": SceneSpec(("rack1", "rack2", "rack3"),
                            ("plate", "dishware-01", "dishware-02", "dishware-03", "dishware-04", "dishware-09"), 17),
    "stemware-holder": SceneSpec(("stemware-holder",),
                                 ("martini_glass-01", "martini_glass-02", "martini_glass-03", "martini_glass-04"), 26),
    "closet": SceneSpec(("closet",), tuple(f"clothes-0{i}" for i in range(1, 7)), 17),
    "pen-holder": SceneSpec(("pen-holder", "pen-holder-wide"), ("stationery-01", "stationery-02", "utensil-01"), 18),
}

#: A small version for tests and --quick: 2-3 objects, one area per scene, fewer placements.
QUICK_SCENES: dict[str, SceneSpec] = {
    "dish-racks": SceneSpec(("rack1",), ("plate", "dishware-01", "dishware-03"), 12),
    "stemware-holder": SceneSpec(("stemware-holder",), ("martini_glass-01", "martini_glass-02"), 12),
    "closet": SceneSpec(("closet",), ("clothes-01", "clothes-02"), 12),
    "pen-holder": SceneSpec(("pen-holder",), ("stationery-01", "utensil-01"), 12),
}

#: Object views: distance floor (m, above the 0.8 m minimum range), elevations (deg), voxel (m),
#: cap on kept points; area view: elevation (deg), distance floor, voxel, cap.
OBJECT_VIEW_MIN_DIST = 0.9
OBJECT_ELEVATIONS = (35.0, -20.0, 35.0, -20.0, 35.0)
OBJECT_VOXEL = 0.003
OBJECT_MAX_POINTS = 2500
AREA_ELEVATION = 35.0
AREA_VIEW_MIN_DIST = 1.0
AREA_VOXEL = 0.004
AREA_MAX_POINTS = 25000
HOLD_POINT = (0.0, 0.0, 1.5)  # m, where the robot holds the object up (world frame)
BATCH = 400  # generic candidates drawn per round


def version_key(params: dict[str, object]) -> str:
    """Hash of the source and label files the data depends on, and of the parameters."""
    return _version_key(_DEPENDS, params)


def _seed(*parts: object) -> int:
    return int.from_bytes(hashlib.sha1("/".join(map(str, parts)).encode()).digest()[:4], "little")


def _thin(points: FloatArray, voxel: float, cap: int, rng: np.random.Generator) -> FloatArray:
    """One point per voxel (the first), then at most ``cap`` points at random (seeded)."""
    if len(points) == 0:
        return points
    keys = np.floor(points / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    pts = points[np.sort(first)]
    if len(pts) > cap:
        pts = pts[np.sort(rng.choice(len(pts), cap, replace=False))]
    return pts


# Clouds --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Cloud:
    """A raw cloud and how it was made.

    Attributes:
        points: (N, 3): object clouds in the object frame, area clouds in the area frame
            (= world, the area at identity).
        n_views: Kinect views fused.
        n_raw: returns before cropping and thinning.
        purity: share of the cropped returns the segmentation image assigns to the body
            (scoring only).
    """

    points: FloatArray
    n_views: int
    n_raw: int
    purity: float


@dataclass(frozen=True)
class CloudJob:
    """Render one body: ``kind`` "object" or "area", its library id, the seed."""

    kind: str
    body_id: str
    seed: int


def _views_object(centre: FloatArray, dist: float) -> list[FloatArray]:
    from worlds.bullet.kinect import look_at  # noqa: PLC0415

    out = []
    for k, el_deg in enumerate(OBJECT_ELEVATIONS):
        az, el = 2 * np.pi * k / len(OBJECT_ELEVATIONS), np.radians(el_deg)
        eye = centre + dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        out.append(look_at(eye, centre))
    return out


def run_cloud_job(job: CloudJob) -> Cloud:
    """Render the body alone with the simulated Kinect and crop (runs in a worker process)."""
    from worlds.bullet.bodies import create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import Kinect, look_at  # noqa: PLC0415
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415

    rng = np.random.default_rng(job.seed)
    model = get_object(job.body_id) if job.kind == "object" else None
    area = get_area(job.body_id) if job.kind == "area" else None
    shape = model.shape if model is not None else area.shape  # type: ignore[union-attr]
    lo, hi = (np.asarray(b, dtype=np.float64) for b in shape.bounds())
    size = float(np.linalg.norm(hi - lo))
    pts_all, purity_num, n_raw = [], 0, 0
    with BulletClient() as client:
        cam = Kinect(client, rng=np.random.default_rng(job.seed + 1))
        half_fov = 0.42  # rad, a little under the vertical half field of view (atan(240 / 525))
        if job.kind == "object":
            world2body = np.eye(4)
            world2body[:3, :3] = random_rotation(rng)
            world2body[:3, 3] = HOLD_POINT
            body, _ = create_body(client, shape, 0.0, world2body, visual=True)
            centre = np.asarray(HOLD_POINT, dtype=np.float64)
            dist = max(OBJECT_VIEW_MIN_DIST, 0.5 * size / np.tan(half_fov) + 0.15)
            cams = _views_object(centre, dist)
            crop_r = 0.5 * size + 0.05  # the hand knows where it holds the object
        else:
            world2body = np.eye(4)
            body, _ = create_body(client, shape, 0.0, world2body, visual=True)
            assert area is not None
            regs = np.array([r.area2region[:3, 3] for r in area.regions])
            centre = regs.mean(axis=0)
            # the regions' spread and size, plus room for the objects placed there
            span = float(np.linalg.norm(np.ptp(regs, axis=0)) + max(np.linalg.norm(r.size) for r in area.regions)) + 0.4
            dist = max(AREA_VIEW_MIN_DIST, 0.5 * span / np.tan(half_fov) + 0.2)
            el = np.radians(AREA_ELEVATION)
            cams = [look_at(centre + dist * np.array([0.0, -np.cos(el), np.sin(el)]), centre)]
        for w2c in cams:
            f = cam.capture(w2c)
            p = f.points
            if job.kind == "object":
                keep = np.linalg.norm(p - centre, axis=1) <= crop_r
            else:  # the area's known footprint from the map, 5 cm margin
                keep = np.all((p >= lo - 0.05) & (p <= hi + 0.05), axis=1)
            n_raw += len(p)
            seg = f.gt_segmentation.ravel()[f.pixel_index[keep]]  # scoring only
            purity_num += int((seg == body).sum())
            pts_all.append(p[keep])
    pts = np.concatenate(pts_all) if pts_all else np.zeros((0, 3))
    purity = purity_num / max(1, len(pts))
    T = invert_transform(world2body)
    pts = pts @ T[:3, :3].T + T[:3, 3]
    if job.kind == "object":
        pts = _thin(pts, OBJECT_VOXEL, OBJECT_MAX_POINTS, rng)
    else:
        pts = _thin(pts, AREA_VOXEL, AREA_MAX_POINTS, rng)
    return Cloud(pts, len(cams), n_raw, float(purity))


# Placements -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RawPair:
    """One labelled (object, area) task of a scene."""

    scene: str
    object_id: str
    area_id: str
    n: int  # labelled placements wanted

    @property
    def key(self) -> str:
        """``"scene/object/area"``."""
        return f"{self.scene}/{self.object_id}/{self.area_id}"


@dataclass(frozen=True)
class PairJob:
    """Sample, label and featurise one pair with the given raw clouds."""

    pair: RawPair
    object_cloud: FloatArray  # (N, 3) object frame
    area_cloud: FloatArray  # (M, 3) world = area frame
    seed: int
    max_draws: int


@dataclass(frozen=True)
class RawSet:
    """The labelled placements of one pair (K of them).

    Attributes:
        X: (K, 178) stability features from the raw clouds.
        y: (K,) bool, stable and preferred.
        stable: (K,) bool, the rigid-body test.
        preferred: (K,) bool, the category's orientation rule.
        world2obj: (K, 4, 4) candidate poses.
        height: (K,) m, vertical extent of the raw object cloud at the pose.
        width: (K,) m, largest horizontal extent of the raw object cloud at the pose.
        proposal: (K,) bool, from the preferred proposals (else the generic sampler).
        n_drawn: generic candidates drawn (preferred proposals: at most as many again).
    """

    X: FloatArray
    y: np.ndarray
    stable: np.ndarray
    preferred: np.ndarray
    world2obj: FloatArray
    height: FloatArray
    width: FloatArray
    proposal: np.ndarray
    n_drawn: int


def cloud_extents(points_local: FloatArray, world2obj: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Height (K,) and width (K,) of a cloud (N, 3, object frame) at poses (K, 4, 4).

    Width = the larger extent along the principal axes of the horizontal projection (the
    paper's vertical heuristic: "the height is greater than the width").
    """
    h, w = np.zeros(len(world2obj)), np.zeros(len(world2obj))
    for i, T in enumerate(world2obj):
        p = points_local @ T[:3, :3].T
        h[i] = float(np.ptp(p[:, 2]))
        xy = p[:, :2] - p[:, :2].mean(axis=0)
        _, vecs = np.linalg.eigh(xy.T @ xy)
        w[i] = float(np.ptp(xy @ vecs, axis=0).max())
    return h, w


def _proposal_rotations(rule: object, world2area: FloatArray) -> list[FloatArray]:
    """The 24 area-aligned rotations that satisfy the orientation rule (all if there is none)."""
    Ra = world2area[:3, :3]
    rots = [Ra @ R for R in axis_aligned_rotations()]
    if rule is None:
        return rots
    return [R for R in rots if rule.preferred(R)]  # type: ignore[attr-defined]


def _propose(sampler: object, rots: list[FloatArray], n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` preferred proposals lowered and collision-checked like the sampler's own candidates.

    Uses the sampler's drop and collision machinery (``CandidateSampler`` has no public way
    to pass orientations; see the report).
    """
    from placer_core.candidates import _RELEASE_GAP  # noqa: PLC0415
    from placer_core.geometry import transform_points  # noqa: PLC0415

    s = sampler  # CandidateSampler
    boxes = s.boxes  # type: ignore[attr-defined]
    box_idx = rng.integers(0, len(boxes), size=n)
    R = np.stack([rots[int(i)] for i in rng.integers(0, len(rots), size=n)])
    yaw = rng.random(n) < 0.25  # a quarter turned about the vertical by a small random angle
    for i in np.flatnonzero(yaw):
        R[i] = rot_z(rng.uniform(-0.3, 0.3)) @ R[i]
    starts = np.empty((n, 3))
    drop = np.full(n, np.nan)
    for b, box in enumerate(boxes):
        sel = np.flatnonzero(box_idx == b)
        u = rng.uniform(-0.5, 0.5, size=(len(sel), 3)) * np.asarray(box.size)
        u[:, 2] = rng.uniform(-0.5 * box.size[2] - box.below, 0.5 * box.size[2] + box.above, size=len(sel))
        starts[sel] = transform_points(s.world2area @ box.area2box, u)  # type: ignore[attr-defined]
        if len(sel):
            drop[sel] = s._drops(R[sel], starts[sel], b)  # type: ignore[attr-defined]  # noqa: SLF001
    ok = np.isfinite(drop)
    poses = np.zeros((n, 4, 4))
    poses[:, :3, :3] = R
    poses[:, :3, 3] = starts
    poses[:, 2, 3] -= np.where(ok, drop, 0.0) - _RELEASE_GAP
    poses[:, 3, 3] = 1.0
    for i in np.flatnonzero(ok):
        s._moving.set_pose(poses[i])  # type: ignore[attr-defined]  # noqa: SLF001
        ok[i] = not s._scene.collides(s._moving)  # type: ignore[attr-defined]  # noqa: SLF001
    return poses[ok]


def run_pair_job(job: PairJob) -> RawSet:
    """Sample, label and featurise one pair (runs in a worker process)."""
    from worlds.bullet.labelling import _tester  # noqa: PLC0415
    from worlds.labels import category_rule  # noqa: PLC0415
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415

    pair = job.pair
    obj, area = get_object(pair.object_id), get_area(pair.area_id)
    world2area = np.eye(4)
    rng = np.random.default_rng(job.seed)
    sampler = sampler_for(obj, area, world2area, seed=job.seed)
    rule = category_rule(str(obj.category), area.type)
    tester = _tester()
    n_pos_max = pair.n // 2

    def pref(T: FloatArray) -> bool:
        return True if rule is None else bool(rule.preferred(T[:3, :3]))

    def stable(T: FloatArray) -> bool:
        return bool(tester.test(obj, T, area, world2area).stable)

    pos: list[tuple[FloatArray, bool]] = []  # (pose, from a proposal)
    neg: list[tuple[FloatArray, bool, bool]] = []  # (pose, stable, preferred)
    drawn = proposed = 0
    rots = _proposal_rotations(rule, world2area)
    while len(pos) < n_pos_max or len(neg) < pair.n:
        gen_ok = drawn < job.max_draws
        prop_ok = bool(rots) and proposed < job.max_draws and len(pos) < n_pos_max
        if not gen_ok and not prop_ok:
            break
        if gen_ok and (len(neg) < pair.n or not prop_ok):
            cand = sampler.sample(BATCH, rng).world2obj
            drawn += BATCH
            for T in cand[rng.permutation(len(cand))]:
                p = pref(T)
                need_neg = len(neg) < pair.n  # collected up to n, trimmed to n - positives at the end
                if not need_neg and (not p or len(pos) >= n_pos_max):
                    continue
                s = stable(T)
                if p and s:
                    if len(pos) < n_pos_max:
                        pos.append((T, False))
                elif need_neg:
                    neg.append((T, s, p))
        if prop_ok:
            proposed += BATCH
            for T in _propose(sampler, rots, BATCH, rng):
                if len(pos) >= n_pos_max:
                    break
                if pref(T) and stable(T):
                    pos.append((T, True))
    n_neg = pair.n - len(pos)
    neg = neg[:n_neg]
    poses = np.array([t for t, _ in pos] + [t for t, _, _ in neg]).reshape(-1, 4, 4)
    y = np.array([True] * len(pos) + [False] * len(neg), dtype=bool)
    st = np.array([True] * len(pos) + [s for _, s, _ in neg], dtype=bool)
    pr = np.array([True] * len(pos) + [p for _, _, p in neg], dtype=bool)
    prop = np.array([b for _, b in pos] + [False] * len(neg), dtype=bool)
    feat = StabilityFeaturizer(job.area_cloud, MULTI_CONFIG)
    X = feat.batch(job.object_cloud, poses) if len(poses) else np.zeros((0, feat.n_features))
    h, w = cloud_extents(job.object_cloud, poses)
    return RawSet(X, y, st, pr, poses, h, w, prop, drawn)


# Cache and generation -------------------------------------------------------------------------

_FIELDS = ("X", "y", "stable", "preferred", "world2obj", "height", "width", "proposal", "n_drawn")


def _save_npz(path: Path, **arrays: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
    tmp.replace(path)


def _load_set(path: Path) -> RawSet:
    with np.load(path) as d:
        vals = {f: d[f] for f in _FIELDS}
    vals["n_drawn"] = int(vals["n_drawn"])
    return RawSet(**vals)  # type: ignore[arg-type]


def _load_cloud(path: Path) -> Cloud:
    with np.load(path) as d:
        return Cloud(d["points"], int(d["n_views"]), int(d["n_raw"]), float(d["purity"]))


def scene_pairs(scenes: dict[str, SceneSpec]) -> list[RawPair]:
    """Every (scene, object, area) pair of ``scenes``."""
    return [RawPair(name, o, a, spec.n_per_pair) for name, spec in scenes.items() for o in spec.objects
            for a in spec.areas]


@dataclass(frozen=True)
class RawDataset:
    """The generated dataset: per pair its placements, per body its raw cloud."""

    sets: dict[str, RawSet]  # pair key -> set
    pairs: list[RawPair]
    object_clouds: dict[str, Cloud]
    area_clouds: dict[str, Cloud]
    root: Path


def dataset_root(scenes: dict[str, SceneSpec], seed: int, max_draws: int) -> Path:
    """The cache folder of the dataset with these parameters (under the current version key)."""
    spec = {k: (v.areas, v.objects, v.n_per_pair) for k, v in sorted(scenes.items())}
    return cache_root() / "data" / "raw" / version_key({"scenes": spec, "seed": seed, "max_draws": max_draws})


def generate(scenes: dict[str, SceneSpec] | None = None, seed: int = 0, max_draws: int = 4000,
             executor: Executor | None = None, progress: Callable[[int], None] | None = None,
             cache: bool = True) -> RawDataset:
    """Generate (or load from cache) the dataset through ``executor``: clouds, then pairs.

    Args:
        scenes: which scenes (default :data:`SCENES`).
        seed: dataset seed (every job's seed derives from it and the job's name).
        max_draws: generic candidates (and, separately, preferred proposals) drawn per pair at most.
        executor: where jobs run (serial if None).
        progress: called with the number of jobs that just finished.
        cache: read and write the on-disk cache.
    """
    scenes = scenes if scenes is not None else SCENES
    root = dataset_root(scenes, seed, max_draws)
    ex = executor or SerialExecutor()
    pairs = scene_pairs(scenes)
    objs = sorted({p.object_id for p in pairs})
    areas = sorted({p.area_id for p in pairs})
    cjobs = [CloudJob("object", o, _seed(seed, "object", o)) for o in objs]
    cjobs += [CloudJob("area", a, _seed(seed, "area", a)) for a in areas]

    def cpath(j: CloudJob) -> Path:
        return root / "clouds" / f"{j.kind}__{j.body_id}.npz"

    clouds: dict[tuple[str, str], Cloud] = {}
    todo = [j for j in cjobs if not (cache and cpath(j).exists())]
    for j, c in zip(todo, ex.map(run_cloud_job, todo, progress), strict=True):
        clouds[(j.kind, j.body_id)] = c
        if cache:
            _save_npz(cpath(j), points=c.points, n_views=c.n_views, n_raw=c.n_raw, purity=c.purity)
    for j in cjobs:
        if (j.kind, j.body_id) not in clouds:
            clouds[(j.kind, j.body_id)] = _load_cloud(cpath(j))

    def ppath(p: RawPair) -> Path:
        return root / f"{p.scene}__{p.object_id}__{p.area_id}.npz"

    pjobs = [PairJob(p, clouds[("object", p.object_id)].points, clouds[("area", p.area_id)].points,
                     _seed(seed, p.key), max_draws) for p in pairs if not (cache and ppath(p).exists())]
    sets: dict[str, RawSet] = {}
    for pj, rs in zip(pjobs, ex.map(run_pair_job, pjobs, progress), strict=True):
        sets[pj.pair.key] = rs
        if cache:
            _save_npz(ppath(pj.pair), **{f: getattr(rs, f) for f in _FIELDS})
    for p in pairs:
        if p.key not in sets:
            sets[p.key] = _load_set(ppath(p))
    return RawDataset(sets, pairs, {o: clouds[("object", o)] for o in objs}, {a: clouds[("area", a)] for a in areas},
                      root)
