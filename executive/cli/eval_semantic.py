"""`polar eval semantic`: the paper's semantic-preference experiment (Table "semantic").

Objects: every library object with a category (102), excluding the 8 single-experiment
objects (the paper used 98 objects from 16 categories).  Areas: one library instance of each of
the paper's 11 (:data:`AREA_IDS`).  Labels: ../shared/labels/semantic_preferences.csv (score >= 2).

Clouds (``--clouds``): ``model`` samples each model's surface with its colours (object frame
upright, area frame floor at z = 0); ``kinect`` renders the simulated Kinect alone with the
body (nothing else in the world, so every return belongs to it and no segmentation is needed):
objects from 5 views around them, fused, areas from a single view from the front.  Per-cloud
descriptors are cached under $POLAR_CACHE (or ~/.cache/polar-tidy)/data/semantic/<version key>.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path

import numpy as np
import typer

from executive.cli.output import emit
from placer_core.evaluation.semantic import (
    CONTRACT_METHODS,
    METHODS,
    CloudDescriptors,
    SemanticConfig,
    SemanticData,
    describe_cloud,
    run_semantic,
    summarise,
)

AREA_IDS = ("floor-rug", "rack1", "rack2", "rack3", "utensil-organizer", "stemware-holder", "table-small",
            "closet", "pen-holder", "sink-kitchen", "bookshelf-low")
"""The experiment's 11 areas: floor, 3 dish racks, utensil organizer, stemware holder, table,
hanging rod, pen holder, sink, bookshelf."""

OBJECT_POINTS = 3000
AREA_POINT_DENSITY = 25000.0
AREA_POINTS = (2000, 30000)

#: The paper's Table "semantic" (our category names; AVG under "average").
PAPER: dict[str, dict[str, float]] = {}
_PAPER_CATS = ("big_bottle", "book", "box", "clothes", "computer_accessory", "hat_glove", "dishware", "food",
               "misc_household", "martini_glass", "mug", "shoe", "small_bottle", "stationery", "toy", "utensil",
               "average")
_PAPER_ROWS = {
    "chance": ".50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50 .50",
    "table": ".70 .61 .59 .90 .69 .78 .61 1.0 .65 .32 .45 .60 .64 .57 .66 .50 .66",
    "size": ".68 .67 .67 .80 .81 .80 .66 1.0 .83 .46 .52 .90 .70 .60 .82 .51 .72",
    "lin_bow": ".90 1.0 .98 .08 .93 .96 .86 1.0 .91 .68 .89 .70 .96 .86 .94 .79 .85",
    "lin_color": ".75 1.0 1.0 .15 .96 .93 .59 1.0 .80 .64 .72 .45 .98 .95 .86 .61 .79",
    "lin_curv": ".85 .90 .89 .78 .92 .85 .62 1.0 .74 .61 .67 .60 .86 .82 .83 .48 .79",
    "lin_eigen": ".67 .93 .93 .40 .93 .95 .53 1.0 .87 .43 .47 .90 .89 .89 .96 .53 .79",
    "lin_zernike": ".86 1.0 .91 .20 .86 .89 .73 .80 .83 .79 .74 .65 .80 .82 .84 .59 .77",
    "lin_all": ".93 1.0 1.0 .60 .93 .96 .84 1.0 .88 .71 .87 .50 .99 .89 .89 .82 .85",
    "poly_bow": ".86 1.0 .89 .47 .90 .97 .90 1.0 .89 .82 .87 .75 .96 .85 .87 .82 .87",
    "poly_all": ".91 1.0 1.0 .62 .90 .99 .93 1.0 .89 .86 .89 .75 1.0 .89 .88 .84 .90",
}
for _m, _row in _PAPER_ROWS.items():
    for _c, _v in zip(_PAPER_CATS, _row.split(), strict=True):
        PAPER.setdefault(_c, {})[_m] = float(_v)

_ROOT = Path(__file__).resolve().parents[2]
_DEPENDS = ["placer_core/shapes.py", "placer_core/features/descriptors.py", "placer_core/features/zernike.py",
            "placer_core/evaluation/semantic.py", "worlds/library", "worlds/bullet/kinect.py",
            "worlds/bullet/bodies.py"]


def _version_key(params: dict[str, object]) -> str:
    from worlds.datasets.cache import version_key  # noqa: PLC0415

    return version_key(_DEPENDS, params)


def _seed(seed: int, name: str) -> int:
    return int.from_bytes(hashlib.sha1(f"{seed}/{name}".encode()).digest()[:4], "little")


def _model_cloud(shape, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    return shape.sample_surface(n, np.random.default_rng(seed))


def _kinect_cloud(shape, is_area: bool, seed: int) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """Fused cloud of the body alone seen by the simulated Kinect (frame: the body's, floor z = 0)."""
    from worlds.bullet.bodies import create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import Kinect, KinectConfig, look_at  # noqa: PLC0415

    lo, hi = np.asarray(shape.bounds())
    pts_all, col_all = [], []
    with BulletClient() as client:
        create_body(client, shape, 0.0, np.eye(4), visual=True)
        cam = Kinect(client, config=KinectConfig(resolution_scale=0.5), rng=np.random.default_rng(seed))
        centre = (lo + hi) / 2
        size = float(np.linalg.norm(hi - lo))
        dist = max(1.1, 1.2 * size + 0.6)
        if is_area:  # a single view from the front (-Y) and above, as a robot sees furniture
            views = [(-np.pi / 2, np.radians(35.0))]
        else:  # 5 views around the object from above (the robot's head looking down)
            views = [(a, np.radians(45.0)) for a in np.linspace(0, 2 * np.pi, 5, endpoint=False)]
        for az, el in views:
            eye = centre + dist * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
            f = cam.capture(look_at(eye, centre))
            pts_all.append(f.points)
            col_all.append(f.colors)
    return np.concatenate(pts_all), np.concatenate(col_all)


def _describe_all(clouds: str, seed: int, cfg: SemanticConfig, object_ids: list[str], echo: bool
                  ) -> tuple[list[CloudDescriptors], list[CloudDescriptors]]:
    from worlds.datasets.single import cache_root  # noqa: PLC0415
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415

    key = _version_key({"clouds": clouds, "seed": seed, "object_points": OBJECT_POINTS,
                        "area_density": AREA_POINT_DENSITY, "area_points": AREA_POINTS,
                        "descr": (cfg.zernike_order, cfg.curvature_knn, cfg.fpfh_voxel, cfg.fpfh_normal_radius,
                                  cfg.fpfh_feature_radius)})
    root = cache_root() / "data" / "semantic" / key
    root.mkdir(parents=True, exist_ok=True)
    objs, areas = all_objects(), all_areas()

    def one(name: str, shape, is_area: bool) -> CloudDescriptors:  # type: ignore[no-untyped-def]
        path = root / f"{'area' if is_area else 'object'}-{name}.npz"
        if path.exists():
            with np.load(path) as z:
                return CloudDescriptors.from_arrays({k: z[k] for k in z.files})
        s = _seed(seed, name)
        if clouds == "kinect":
            pts, cols = _kinect_cloud(shape, is_area, s)
        else:
            n = OBJECT_POINTS if not is_area else int(np.clip(shape.mesh().area * AREA_POINT_DENSITY, *AREA_POINTS))
            pts, cols = _model_cloud(shape, n, s)
        d = describe_cloud(pts, cols, cfg)
        np.savez(path, **d.to_arrays())  # type: ignore[arg-type]
        return d

    t0 = time.perf_counter()
    od = [one(i, objs[i].shape, False) for i in object_ids]
    ad = [one(i, areas[i].shape, True) for i in AREA_IDS]
    if echo:
        typer.echo(f"descriptors of {len(od)} objects and {len(ad)} areas ({clouds} clouds) in "
                   f"{time.perf_counter() - t0:.1f} s, cache {root}")
    return od, ad


def build_data(clouds: str = "model", seed: int = 0, per_category: int | None = None,
               config: SemanticConfig | None = None, echo: bool = False) -> SemanticData:
    """The experiment's inputs from the library (``per_category``: at most that many objects each)."""
    from worlds.labels import semantically_correct  # noqa: PLC0415
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415

    cfg = config or SemanticConfig()
    objs = {k: o for k, o in all_objects().items() if o.category is not None and o.single is None}
    ids = sorted(objs)
    if per_category is not None:
        counts: dict[str, int] = {}
        keep = []
        for i in ids:
            c = str(objs[i].category)
            if counts.get(c, 0) < per_category:
                keep.append(i)
                counts[c] = counts.get(c, 0) + 1
        ids = keep
    areas = all_areas()
    types = [areas[a].type for a in AREA_IDS]
    cats = [str(objs[i].category) for i in ids]
    labels = np.array([[semantically_correct(c, t) for t in types] for c in cats], dtype=bool)
    od, ad = _describe_all(clouds, seed, cfg, ids, echo)
    return SemanticData(ids, cats, list(AREA_IDS), types, od, ad, labels)


def _fmt(v: float | None) -> str:
    if v is None or not np.isfinite(v):
        return "  - "
    return f"{v:.2f}"[1:] if 0 <= v < 1 else f"{v:.1f}"


def table_text(result: dict, methods: list[str]) -> str:
    """The paper's layout: one row per method, one column per category then AVG; paper's row below ours."""
    cats = [c for c in _PAPER_CATS if c in result["per_category"]]
    cats += [c for c in result["per_category"] if c not in cats]
    head = "method        " + " ".join(f"{c[:5]:>5s}" for c in cats) + "   AVG"
    lines = [head]
    for m in methods:
        ours = [result["per_category"][c].get(m) for c in cats] + [result["average"].get(m)]
        lines.append(f"{m:13s} " + " ".join(f"{_fmt(v):>5s}" for v in ours))
        if m in _PAPER_ROWS:
            paper = [PAPER.get(c, {}).get(m) for c in cats] + [PAPER["average"][m]]
            lines.append(f"{'  paper':13s} " + " ".join(f"{_fmt(v):>5s}" for v in paper))
    return "\n".join(lines)


def semantic(json_path: Path = typer.Option(..., "--json", help="write the results JSON here"),  # noqa: B008
             quick: bool = typer.Option(False, "--quick", help="2 objects per category, 4 folds (< 2 min)"),
             seed: int = typer.Option(0, "--seed", help="seed of clouds, folds, vocabularies, SVMs"),
             clouds: str = typer.Option("model", "--clouds", help="model (sampled surfaces) or kinect (simulated)"),
             folds: int = typer.Option(0, "--folds", help="outer object folds (0 = leave-one-object-out)")) -> None:
    """Semantic preference AUC (paper Table "semantic"): objects x 11 areas, test objects held out."""
    if clouds not in ("model", "kinect"):
        raise typer.BadParameter("--clouds must be model or kinect")
    if quick:
        cfg = SemanticConfig(n_folds=4, inner_folds=2, c_linear=(0.01,), c_poly=(1.0,), kmeans_init=1,
                             random_state=seed, signatures_per_cloud=200, max_descriptors=8000)
    else:
        cfg = SemanticConfig(n_folds=folds or None, random_state=seed)
    t0 = time.perf_counter()
    data = build_data(clouds, seed, 2 if quick else None, cfg, echo=True)
    typer.echo(f"{len(data.object_ids)} objects x {len(data.area_ids)} areas, "
               f"{int(data.labels.sum())} positive pairs of {data.labels.size}")

    def progress(k: int, n: int) -> None:
        if k == n or k % max(1, n // 10) == 0:
            typer.echo(f"  fold {k}/{n}  {time.perf_counter() - t0:.0f} s")

    run = run_semantic(data, cfg, progress)
    result = summarise(run)
    result["config"] = {"clouds": clouds, "quick": quick, "seed": seed, "n_objects": len(data.object_ids),
                        "areas": list(AREA_IDS), "area_types": data.area_types, "n_folds": len(run.folds),
                        "chosen_C": {m: sorted(set(v)) for m, v in run.chosen_c.items()},
                        "seconds": round(time.perf_counter() - t0, 1), **cfg.model_dump(mode="json")}
    result["paper"] = PAPER
    emit(result, json_path)
    methods = [m for m in METHODS if m in result["average"]]
    typer.echo(table_text(result, methods))
    missing = [m for m in CONTRACT_METHODS if m not in result["average"]]
    if missing:
        typer.echo(f"missing methods: {missing}", err=True)
    typer.echo(f"wrote {json_path} in {time.perf_counter() - t0:.0f} s")


def markdown_table(result: dict, methods: list[str] | None = None) -> str:
    """Markdown version of :func:`table_text`: "ours (paper)" per cell, categories in the paper's order."""
    cats = [c for c in _PAPER_CATS if c in result["per_category"]]
    ms = methods or [m for m in METHODS if m in result["average"]]
    lines = ["| method | " + " | ".join(cats) + " | **AVG** |", "|---" * (len(cats) + 2) + "|"]
    for m in ms:
        cells = []
        for c in [*cats, "average"]:
            v = result["average"][m] if c == "average" else result["per_category"][c].get(m)
            p = PAPER.get(c, {}).get(m)
            cells.append(f"{v:.2f}" + (f" ({p:.2f})" if p is not None else ""))
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
