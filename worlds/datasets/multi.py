"""Multi-object data: the bridge from scenes to inference inputs, and labelled training data.

Bridge (:func:`problem_from_scene`): a scene's objects and areas as a
:class:`placer_core.multi.MultiProblem`: object clouds sampled from the models (the paper's
"with models" case; object frame, with colours), area clouds sampled from the area models and
posed in the world, the candidate sampler of :mod:`worlds.sampling` with the scene's other
areas as obstacles, location cells per region (10 cm on surfaces and in containers, 2 cm in
slots and on hang rails).  Nothing of the labels or the categories goes in.

Training data (labels from ../shared/labels, generated in simulation), per library object, cached
on disk (npz per object under ``$POLAR_CACHE/data/multi/<version key>``):

- stability (theta_s): the object sampled (``n_raw`` draws, all orientation kinds) in 2 library
  areas of a type its category scores >= 2 on and 1 other area, each at the identity pose, and
  stacked on one other library object (the base lying on its largest face on a plane); labelled
  positive iff stable in the rigid-body test (StabilityTester, with ``under=`` for stacks) and
  preferred (category_orientation.csv; for stacks the "table" rule).  Features: 178
  multi-object stability features.
- preference (theta_p): every (object, library area) pair, labelled by semantic_preferences.csv
  (score >= 2); small areas (footprint < 0.6 m) also appear lifted by 0.8 m (as on a counter or a
  desk) with the same label, since in scenes holders and racks stand on furniture, and bare
  boards (:data:`BOARD_HEIGHT`) appear lifted only; plus
  (object, object) stacking pairs labelled by the README's rule (same category below, or a book
  or a box).

Protocol: leave-one-scene-out by object model: the models of a test scene (or a multi-area
experiment) never enter its training data (:func:`train_models` ``exclude``).  Area models are
shared between training and test (the library has one model per furniture kind); deviation noted
in the results.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from placer_core.candidates import CandidateSampler, SamplingBox
from placer_core.evaluation.semantic import CloudDescriptors, describe_cloud
from placer_core.features.config import MULTI_CONFIG
from placer_core.features.stability import StabilityFeaturizer
from placer_core.geometry import FloatArray, invert_transform, transform_from, transform_points
from placer_core.multi import AreaInput, MultiProblem, ObjectInput, PreferenceModel, StabilityModel
from placer_core.multi.learn import Pair
from placer_core.parallel import Executor, LocalExecutor, SerialExecutor
from placer_core.shapes import Shape
from worlds.catalog import AreaModel, ObjectModel
from worlds.datasets.single import cache_root
from worlds.labels import category_rule, semantically_correct
from worlds.scene import Scene

OBJECT_POINTS = 2000
STABILITY_POINTS = 500
AREA_POINT_DENSITY = 25000.0
AREA_POINTS = (2000, 30000)
CELL_SURFACE = 0.10
CELL_FINE = 0.02
LIFT = 0.8
SMALL_AREA = 0.6
BOARD_HEIGHT = 0.04
"""A library area lower than this (m) and not of type floor is a bare board (the single-object
study's "flat", type table, 3 cm): trained lifted only. At floor level it looked like the floor
mat and the rug (1 cm) with the table's labels, and theta_p scored shoes and toys on the rug
like on a table (measured on office-2 at 2a98d74: shoe-01 table -1.2, rug -1.3)."""
N_RAW = 50
"""Candidates drawn per (object, area) and per (object, base) for the stability data."""

_ROOT = Path(__file__).resolve().parents[2]


def _seed(*parts: object) -> int:
    return int.from_bytes(hashlib.sha1("/".join(map(str, parts)).encode()).digest()[:4], "little")


def object_cloud(obj: ObjectModel, seed: int = 0) -> tuple[FloatArray, FloatArray]:
    """Model-sampled cloud of an object: points (N, 3) and colours (N, 3), object frame."""
    return obj.shape.sample_surface(OBJECT_POINTS, np.random.default_rng(_seed(seed, "obj", obj.id)))


def area_cloud(area: AreaModel, world2area: FloatArray, seed: int = 0) -> tuple[FloatArray, FloatArray]:
    """Model-sampled cloud of an area posed at ``world2area``: points (M, 3) world frame, colours."""
    n = int(np.clip(area.shape.mesh().area * AREA_POINT_DENSITY, *AREA_POINTS))
    p, c = area.shape.sample_surface(n, np.random.default_rng(_seed(seed, "area", area.id)))
    return transform_points(world2area, p), c


def region_cells(area: AreaModel) -> tuple[float, ...]:
    """Location cell per region: 2 cm in slots and hang regions, 10 cm elsewhere."""
    return tuple(CELL_FINE if r.kind in ("slot", "hang") else CELL_SURFACE for r in area.regions)


def is_flat(area: AreaModel) -> bool:
    """A flat support (surface regions, or containers at least 20 cm wide): the prior baseline's test."""
    return any(r.kind == "surface" or (r.kind == "inside" and min(r.size[:2]) >= 0.2) for r in area.regions)


def problem_from_scene(scene: Scene, area_ids: Iterable[str] | None = None, object_ids: Iterable[str] | None = None,
                       seed: int = 0) -> MultiProblem:
    """The inference inputs of a scene (module docstring); optionally only some areas / objects."""
    from worlds.sampling import sampler_for  # noqa: PLC0415

    areas = [a for a in scene.areas if area_ids is None or a.id in set(area_ids)]
    objs = [o for o in scene.objects if object_ids is None or o.id in set(object_ids)]
    ainputs = []
    for a in areas:
        p, c = area_cloud(a.model, a.world2area, seed)
        ainputs.append(AreaInput(a.id, a.world2area, p, c, region_cells(a.model), is_flat(a.model)))
    oinputs = []
    for o in objs:
        p, c = object_cloud(o.model, seed)
        oinputs.append(ObjectInput(o.id, o.model.shape, p, c))

    def near(a: int) -> list[tuple[Shape, FloatArray]]:
        ca = areas[a].world2area[:2, 3]
        ra = float(np.linalg.norm(areas[a].model.shape.extents()[:2])) / 2
        out = []
        for other in scene.areas:
            if other.id == areas[a].id:
                continue
            rb = float(np.linalg.norm(other.model.shape.extents()[:2])) / 2
            if np.linalg.norm(other.world2area[:2, 3] - ca) < ra + rb + 0.3:
                out.append((other.model.shape, other.world2area))
        return out

    obstacles = {a: near(a) for a in range(len(areas))}

    def factory(i: int, a: int) -> CandidateSampler:
        return sampler_for(objs[i].model, areas[a].model, areas[a].world2area,
                           obstacles=obstacles[a], seed=_seed(seed, objs[i].id, areas[a].id))

    return MultiProblem(oinputs, ainputs, factory, 0.0)


# --------------------------------------------------------------------------------------------
# Training data

_DEPENDS_EXTRA = ("worlds/labels/semantic_preferences.csv", "worlds/labels/category_orientation.csv")
DATA_VERSION = 1
"""Bump when the generation code in this module changes (it is not hashed, so that editing the
bridge or the training code does not throw away the simulated labels)."""
PREFERENCE_VERSION = 2
"""Bump when :func:`preference_data` changes (it is not simulated, so only trained models that
cache it go stale, not the stability labels). 2: bare boards lifted (:data:`BOARD_HEIGHT`)."""


def multi_version(params: dict[str, object]) -> str:
    """Version key of the multi-object data.

    It covers the multi-object label tables, :data:`DATA_VERSION` and the parameters.  The code
    it depends on (sampler, features, stability test, library) is *not* hashed: those files
    change often in a shared checkout and the labels take long to simulate, so bump
    :data:`DATA_VERSION` when a change should invalidate the data.
    """
    h = hashlib.sha1()
    for rel in _DEPENDS_EXTRA:
        h.update((_ROOT / rel).read_bytes())
    h.update(repr(sorted({**params, "data_version": DATA_VERSION}.items())).encode())
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class StabilitySet:
    """Labelled placements of one object: X (K, 178), y (K,) stable & preferred, stable (K,), stacked (K,)."""

    X: FloatArray
    y: np.ndarray
    stable: np.ndarray
    stacked: np.ndarray


def _resting(cloud: FloatArray, A: FloatArray) -> FloatArray:
    p = cloud @ A.T
    return transform_from(A, (0.0, 0.0, -float(p[:, 2].min())))


def _flattest(cloud: FloatArray) -> FloatArray:
    from placer_core.multi.problem import ROTATIONS  # noqa: PLC0415

    best = max(ROTATIONS, key=lambda A: float(np.prod(np.ptp(cloud @ A.T, axis=0)[:2])) - 1e-6 * float(
        np.ptp(cloud @ A.T, axis=0)[2]))
    return best


def stability_job(object_id: str, n_raw: int = N_RAW, seed: int = 0) -> StabilitySet:
    """Generate one object's stability data (module docstring)."""
    from worlds.bullet.labelling import _tester  # noqa: PLC0415
    from worlds.bullet.stability import floor_area  # noqa: PLC0415
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415

    objs, areas = all_objects(), all_areas()
    obj = objs[object_id]
    cat = str(obj.category)
    rng = np.random.default_rng(_seed(seed, "stab", object_id))
    ids = sorted(areas)
    good = [a for a in ids if semantically_correct(cat, areas[a].type)]
    bad = [a for a in ids if a not in good]
    chosen = list(rng.choice(good, min(2, len(good)), replace=False)) if good else []
    chosen += list(rng.choice(bad, 1)) if bad else []
    o_pts, _ = object_cloud(obj, seed)
    o_pts = o_pts[np.random.default_rng(seed).choice(len(o_pts), STABILITY_POINTS, replace=False)]
    tester = _tester()
    X, y, st, sk = [], [], [], []
    for aid in chosen:
        area = areas[str(aid)]
        cand = sampler_for(obj, area, np.eye(4), seed=_seed(seed, object_id, aid)).sample(n_raw, rng)
        if not len(cand):
            continue
        rule = category_rule(cat, area.type)
        ap, _ = area_cloud(area, np.eye(4), seed)
        X.append(StabilityFeaturizer(ap, MULTI_CONFIG).batch(o_pts, cand.world2obj))
        s = np.array([tester.test(obj, T, area, np.eye(4)).stable for T in cand.world2obj], dtype=bool)
        pref = np.array([True if rule is None else rule.preferred(T[:3, :3]) for T in cand.world2obj], dtype=bool)
        y.append(s & pref)
        st.append(s)
        sk.append(np.zeros(len(s), dtype=bool))
    others = [k for k in sorted(objs) if k != object_id and objs[k].category is not None]
    base = objs[str(rng.choice(others))]
    b_pts, _ = object_cloud(base, seed)
    L = _resting(b_pts, _flattest(b_pts))
    b_world = transform_points(L, b_pts)
    top = float(b_world[:, 2].max())
    hi = float(np.linalg.norm(obj.shape.extents())) / 2 + 0.01
    box = SamplingBox(invert_transform(L) @ transform_from(np.eye(3), (0.0, 0.0, top + hi / 2)), (0.06, 0.06, hi))
    cand = CandidateSampler(obj.shape, base.shape, L, [box], seed=_seed(seed, object_id, base.id)).sample(n_raw, rng)
    if len(cand):
        floor = floor_area()
        w2f = transform_from(np.eye(3), (0.0, 0.0, -0.02))
        rule = category_rule(cat, "table")
        X.append(StabilityFeaturizer(b_world, MULTI_CONFIG).batch(o_pts, cand.world2obj))
        s = np.array([tester.test(obj, T, floor, w2f, under=[(base, L)]).stable for T in cand.world2obj], dtype=bool)
        pref = np.array([True if rule is None else rule.preferred(T[:3, :3]) for T in cand.world2obj], dtype=bool)
        y.append(s & pref)
        st.append(s)
        sk.append(np.ones(len(s), dtype=bool))
    if not X:
        z = np.zeros(0, dtype=bool)
        return StabilitySet(np.zeros((0, MULTI_CONFIG.n_features())), z, z, z)
    return StabilitySet(np.concatenate(X), np.concatenate(y), np.concatenate(st), np.concatenate(sk))


def _stability_unit(args: tuple[str, int, int, Path]) -> str:
    """One object's data generated and written to the cache folder ``root`` (a worker's unit of work)."""
    oid, n_raw, seed, root = args
    s = stability_job(oid, n_raw, seed)
    path = root / f"stab-{oid}.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, X=s.X, y=s.y, stable=s.stable, stacked=s.stacked)
    tmp.replace(path)
    return oid


def stability_data(object_ids: Iterable[str], n_raw: int = N_RAW, seed: int = 0, cache: bool = True,
                   progress: Callable[[str], None] | None = None, executor: Executor | None = None
                   ) -> dict[str, StabilitySet]:
    """Stability data per object id, loaded from the cache.

    Objects the cache lacks (all of them when ``cache`` is False) are generated first through
    ``executor`` (a local process pool by default: one object is a couple of seconds of
    simulation).  ``progress(object id)`` is called as each generated object finishes.
    """
    ids = list(object_ids)
    # the version key hashes the label tables: computed once, not per object
    root = cache_root() / "data" / "multi" / multi_version({"n_raw": n_raw, "seed": seed})
    todo = [oid for oid in ids if not (cache and (root / f"stab-{oid}.npz").exists())]
    if todo:
        ex = executor if executor is not None else (LocalExecutor() if len(todo) > 1 else SerialExecutor())
        finished = iter(todo)  # the executors return (and report) in item order

        def tick(k: int) -> None:
            for _ in range(k):
                oid = next(finished)
                if progress is not None:
                    progress(oid)

        ex.map(_stability_unit, [(oid, n_raw, seed, root) for oid in todo], progress=tick)
    out = {}
    for oid in ids:
        with np.load(root / f"stab-{oid}.npz") as z:
            out[oid] = StabilitySet(z["X"], z["y"], z["stable"], z["stacked"])
    return out


def _describe_cached(kind: str, key: str, make: Callable[[], tuple[FloatArray, FloatArray]], seed: int
                     ) -> CloudDescriptors:
    root = cache_root() / "data" / "multi" / multi_version({"descr": 1, "seed": seed})
    path = root / f"{kind}-{key}.npz"
    if path.exists():
        with np.load(path) as z:
            return CloudDescriptors.from_arrays({k: z[k] for k in z.files})
    p, c = make()
    d = describe_cloud(p, c)
    root.mkdir(parents=True, exist_ok=True)
    np.savez(path, **d.to_arrays())  # type: ignore[arg-type]
    return d


def object_descriptors(obj: ObjectModel, seed: int = 0) -> CloudDescriptors:
    """Semantic descriptors of an object's model cloud (cached by model id)."""
    return _describe_cached("object", obj.id, lambda: object_cloud(obj, seed), seed)


def library_area_descriptors(area: AreaModel, seed: int = 0) -> CloudDescriptors:
    """Semantic descriptors of a library area standing on the floor (cached by model id)."""
    return _describe_cached("area", area.id, lambda: area_cloud(area, np.eye(4), seed), seed)


def preference_data(object_ids: Iterable[str], seed: int = 0, n_stack_pairs: int = 1500
                    ) -> tuple[list[Pair], np.ndarray]:
    """Labelled (object, base) pairs for theta_p (module docstring)."""
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415

    objs, areas = all_objects(), all_areas()
    ids = sorted(object_ids)
    od = {i: object_descriptors(objs[i], seed) for i in ids}
    pairs: list[Pair] = []
    y: list[bool] = []
    for aid in sorted(areas):
        a = areas[aid]
        d = library_area_descriptors(a, seed)
        ext = a.shape.extents()
        if float(ext[2]) < BOARD_HEIGHT and a.type != "floor":
            lifts = [LIFT]   # a bare board of a raised kind is furniture's top, never the floor
        elif float(np.max(ext[:2])) < SMALL_AREA:
            lifts = [0.0, LIFT]
        else:
            lifts = [0.0]
        for i in ids:
            lab = semantically_correct(str(objs[i].category), a.type)
            for lift in lifts:
                pairs.append((od[i], d, d.top + lift))
                y.append(lab)
    rng = np.random.default_rng(_seed(seed, "stackpairs"))
    cats = {i: str(objs[i].category) for i in ids}
    by_cat: dict[str, list[str]] = {}
    for i in ids:
        by_cat.setdefault(cats[i], []).append(i)
    flat = [i for i in ids if cats[i] in ("book", "box")]
    for _ in range(n_stack_pairs):
        i = str(rng.choice(ids))
        u = rng.random()
        pool = by_cat[cats[i]] if u < 0.35 else (flat if u < 0.55 and flat else ids)
        r = str(rng.choice(pool))
        if r == i:
            continue
        pairs.append((od[i], od[r], 0.0))
        y.append(cats[r] == cats[i] or cats[r] in ("book", "box"))
    return pairs, np.asarray(y, dtype=bool)


def training_objects(exclude: Iterable[str]) -> list[str]:
    """Library objects with a category, minus the excluded model ids."""
    from worlds.library.objects import all_objects  # noqa: PLC0415

    ex = set(exclude)
    return sorted(k for k, o in all_objects().items() if o.category is not None and k not in ex)


def train_preference(exclude: Iterable[str], seed: int = 0, kernel: str = "poly"
                     ) -> tuple[PreferenceModel, list[Pair], np.ndarray]:
    """theta_p fitted on the library objects not in ``exclude`` (model ids); with its training pairs and labels."""
    pairs, y = preference_data(training_objects(exclude), seed)
    return PreferenceModel(kernel, 1.0, random_state=seed).fit(pairs, y), pairs, y


def train_models(exclude: Iterable[str], seed: int = 0, n_raw: int = N_RAW, stab_kernel: str = "poly",
                 pref_kernel: str = "poly", progress: Callable[[str], None] | None = None
                 ) -> tuple[StabilityModel, PreferenceModel, dict[str, float]]:
    """theta_s and theta_p fitted on the library objects not in ``exclude`` (model ids).

    Returns:
        (stability model, preference model, info: sample counts and positive rates).
    """
    ids = training_objects(exclude)
    data = stability_data(ids, n_raw, seed, progress=progress)
    X = np.concatenate([d.X for d in data.values()])
    y = np.concatenate([d.y for d in data.values()])
    stab = StabilityModel(stab_kernel, 1.0, random_state=seed).fit(X, y)
    pref, pairs, py = train_preference(exclude, seed, pref_kernel)
    info = {"train_objects": len(ids), "stability_samples": int(len(y)), "stability_positive": float(y.mean()),
            "preference_pairs": len(pairs), "preference_positive": float(py.mean())}
    return stab, pref, info
