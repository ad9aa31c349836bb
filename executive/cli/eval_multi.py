"""`polar eval multi-area`, `polar eval scenes`, `polar bench strategy`: the multi-object experiments.

The lead registers the three command functions (``multi_area``, ``scenes``, ``bench_strategy``).
Inference (:mod:`placer_core.multi`) sees clouds only; theta_s and theta_p are trained per test
set on the library objects whose models are not in it (:func:`worlds.datasets.multi.train_models`);
the simulator's ground truth is used to label training data and to score
(:mod:`worlds.bullet.realise`), never as inference input.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any, get_args

import numpy as np
import typer

from executive.cli.output import emit

SCENES = ("office-1", "office-2", "office-3", "apt-1", "apt-2")
PAPER_SCENES: dict[str, dict[str, dict[str, float]]] = {
    "office-1": {"vert": {"St": 36, "Co": 60, "Sc": 2.4}, "hori": {"St": 50, "Co": 62, "Sc": 2.9},
                 "prior": {"St": 45, "Co": 52, "Sc": 2.4}, "ours": {"St": 78, "Co": 79, "Sc": 4.4}},
    "office-2": {"vert": {"St": 33, "Co": 52, "Sc": 2.4}, "hori": {"St": 57, "Co": 52, "Sc": 2.7},
                 "prior": {"St": 64, "Co": 59, "Sc": 2.8}, "ours": {"St": 83, "Co": 88, "Sc": 4.9}},
    "office-3": {"vert": {"St": 52, "Co": 59, "Sc": 2.8}, "hori": {"St": 69, "Co": 60, "Sc": 3.4},
                 "prior": {"St": 69, "Co": 60, "Sc": 3.5}, "ours": {"St": 90, "Co": 81, "Sc": 4.5}},
    "apt-1": {"vert": {"St": 38, "Co": 41, "Sc": 1.9}, "hori": {"St": 54, "Co": 50, "Sc": 2.5},
              "prior": {"St": 44, "Co": 43, "Sc": 2.3}, "ours": {"St": 81, "Co": 80, "Sc": 3.8}},
    "apt-2": {"vert": {"St": 46, "Co": 59, "Sc": 3.0}, "hori": {"St": 60, "Co": 53, "Sc": 2.7},
              "prior": {"St": 61, "Co": 55, "Sc": 2.7}, "ours": {"St": 80, "Co": 71, "Sc": 4.2}},
    "average": {"vert": {"St": 39, "Co": 59, "Sc": 2.4}, "hori": {"St": 57, "Co": 58, "Sc": 2.7},
                "prior": {"St": 55, "Co": 53, "Sc": 2.7}, "ours": {"St": 83, "Co": 82, "Sc": 4.4}},
}
METHODS = ("ours", "vert", "hori", "prior")
CHECKED = "ours_checked"
_MODELS: dict[tuple[frozenset[str], str], Any] = {}
_PREFS: dict[tuple[frozenset[str], str], Any] = {}


def _fold_preferences(scene: Any, problem: Any, n_folds: int, seed: int, kernel: str = "poly"
                      ) -> tuple[list[Any], dict[str, Any]]:
    """One theta_p per problem object: fold k's model trained without fold k's scene objects.

    The "object" holdout: every object is new to the model that scores it (the semantic
    study's leave-out), but its category may be seen in the scene's other folds; the default
    "scene" holdout trains without every object of the scene (whole categories unseen when a
    scene holds all of them: apt-2's shoes, toys and clothes).
    """
    from placer_core.evaluation.semantic import object_folds  # noqa: PLC0415
    from worlds.datasets.multi import train_preference  # noqa: PLC0415

    model_of = {o.id: o.model for o in scene.objects}
    models = sorted({model_of[o.id].id: model_of[o.id] for o in problem.objects}.items())
    # the semantic study's folds: round-robin within each category, so each is spread over the folds
    folds = [[models[int(j)][0] for j in idx]
             for idx in object_folds([str(m.category) for _, m in models], n_folds, seed)]
    t0 = time.perf_counter()
    by_model: dict[str, Any] = {}
    for fold in folds:
        key = (frozenset(fold), kernel)
        if key not in _PREFS:
            _PREFS[key] = train_preference(fold, seed, kernel)[0]
        by_model |= {m: _PREFS[key] for m in fold}
    info = {"holdout": "object", "folds": len(folds), "fold_seconds": round(time.perf_counter() - t0, 1)}
    return [by_model[model_of[o.id].id] for o in problem.objects], info


def _models(exclude: set[str], seed: int, pref_kernel: str = "poly") -> Any:
    from worlds.datasets.multi import train_models  # noqa: PLC0415

    key = (frozenset(exclude), pref_kernel)
    if key not in _MODELS:
        t0 = time.perf_counter()
        stab, pref, info = train_models(exclude, seed, pref_kernel=pref_kernel)
        info["seconds"] = round(time.perf_counter() - t0, 1)
        _MODELS[key] = (stab, pref, info)
    return _MODELS[key]


def _instances_dir() -> Path:
    from worlds.datasets.single import cache_root  # noqa: PLC0415

    return cache_root() / "multi-instances"


def save_instance(inst: Any, path: Path) -> None:
    """Write a StrategyInstance to npz (for ``polar bench strategy``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, n=np.array([inst.n_objects, inst.n_areas]), obj=inst.obj, config=inst.config,
                        on_object=inst.on_object, base=inst.base, base_config=inst.base_config,
                        location=inst.location, score=inst.score, projected_area=inst.projected_area,
                        conflicts=inst.conflicts, **({} if inst.pile_ok is None else {"pile_ok": inst.pile_ok}))


def load_instance(path: Path) -> Any:
    """Inverse of :func:`save_instance`."""
    from placer_core.strategy import StrategyInstance  # noqa: PLC0415

    with np.load(path) as z:
        n = z["n"]
        return StrategyInstance(int(n[0]), int(n[1]), z["obj"], z["config"], z["on_object"], z["base"],
                                z["base_config"], z["location"], z["score"], z["projected_area"], z["conflicts"],
                                z["pile_ok"] if "pile_ok" in z else None)


def _planned(problem: Any, world: dict[int, np.ndarray], base: dict[int, tuple[str, int]]) -> dict[str, Any]:
    from worlds.bullet.realise import Planned  # noqa: PLC0415

    out = {}
    for i, T in world.items():
        kind, b = base[i]
        bid = problem.areas[b].id if kind == "area" else problem.objects[b].id
        out[problem.objects[i].id] = Planned(T, kind, bid)  # type: ignore[arg-type]
    return out


def _object_rows(res: Any, planned: dict[str, Any]) -> list[dict[str, Any]]:
    """Per-object outcome of a realised plan (the details JSON's rows)."""
    return [{"id": s.id, "stable": s.stable, "correct": s.correct, "preferred": s.preferred, "area": s.bottom_area,
             "reason": s.reason, "on": planned[s.id].base_id if s.id in planned else None} for s in res.objects]


def run_scene(scene: Any, exclude: set[str], area_ids: list[str] | None = None, object_ids: list[str] | None = None,
              stacking: bool = True, baselines: bool = True, pictures: Path | None = None, name: str | None = None,
              seed: int = 0, quick: bool = False, save_as: str | None = None, check: bool = False,
              joint: bool = True, folds: int = 0, pref_kernel: str = "poly") -> dict[str, Any]:
    """Infer, realise and score our strategy (and the baselines) on one scene.

    ``check``: also score "ours_checked", the same strategy with its chosen placements tested in
    the rigid-body simulator with the object models and re-solved without the failures
    (:func:`placer_core.multi.refine_by_check`, the paper's protocol for known objects);
    ``joint``: the check also simulates all the chosen placements together (objects that pass
    alone but not beside their neighbours are re-placed); ``folds`` > 0: theta_p per object from
    ``folds`` folds over the scene's objects (:func:`_fold_preferences`), else the one trained
    without ``exclude``; ``pref_kernel``: theta_p's learner (:class:`~placer_core.multi.PreferenceModel`).
    """
    from placer_core.evaluation.scenes import BASELINES, baseline_plan  # noqa: PLC0415
    from placer_core.multi import MultiConfig, plan  # noqa: PLC0415
    from worlds.bullet.realise import realise  # noqa: PLC0415
    from worlds.datasets.multi import problem_from_scene  # noqa: PLC0415

    stab, pref, info = _models(exclude, seed, pref_kernel)
    problem = problem_from_scene(scene, area_ids, object_ids, seed)
    preference: Any = pref
    info = info | {"holdout": "scene", "preference": pref_kernel}
    if folds > 0:
        preference, fold_info = _fold_preferences(scene, problem, folds, seed, pref_kernel)
        info = info | fold_info
    cfg = MultiConfig(stacking=stacking, seed=seed)
    if quick:
        cfg = cfg.model_copy(update={"n_raw": 80, "max_per_pair": 30})
    t0 = time.perf_counter()
    mp = plan(problem, stab, preference, cfg)
    t_plan = time.perf_counter() - t0
    if save_as:
        save_instance(mp.instance, _instances_dir() / f"{save_as}.npz")
    planned = _planned(problem, mp.world2obj, mp.base)
    order = [problem.objects[i].id for i in mp.order]
    res = realise(scene, planned, order, seed, pictures=pictures, name=name)
    stats = {k: v for k, v in mp.stats.items() if k != "semantic_area_scores"}
    checked: dict[str, Any] | None = None
    if check:
        from placer_core.multi import refine_by_check  # noqa: PLC0415
        from worlds.bullet.realise import joint_checker, placement_checker  # noqa: PLC0415
        from worlds.bullet.stability import StabilityTester  # noqa: PLC0415

        t1 = time.perf_counter()
        tester = StabilityTester()
        try:
            oids, aids = [o.id for o in problem.objects], [a.id for a in problem.areas]
            mc = refine_by_check(mp, placement_checker(scene, oids, aids, tester), cfg,
                                 joint=joint_checker(scene, oids, aids) if joint else None)
        finally:
            tester.close()
        pc = _planned(problem, mc.world2obj, mc.base)
        rc = realise(scene, pc, [problem.objects[i].id for i in mc.order], seed,
                     pictures=pictures, name=None if name is None else f"{name}_checked")
        seconds = round(time.perf_counter() - t1, 1)
        checked = {"summary": rc.summary(), "check": mc.stats["check"] | {"seconds": seconds},
                   "stacked": mc.stats["stacked"], "unplaced": mc.stats["unplaced"],
                   "objects": _object_rows(rc, pc)}
    out: dict[str, Any] = {"ours": res.summary(), "plan_seconds": round(t_plan, 1), "strategy": stats,
                           "training": info,
                           "objects": _object_rows(res, planned),
                           "pictures": res.pictures}
    if checked is not None:
        out["ours_checked"] = checked["summary"]
        out["checked"] = {k: v for k, v in checked.items() if k != "summary"}
    if baselines:
        cache: dict[Any, Any] = {}
        for b in BASELINES:
            world, base = baseline_plan(problem, b, seed, cache=cache)
            out[b] = realise(scene, _planned(problem, world, base), None, seed).summary()
    return out


def _scene_from(name: str, objects: list[dict[str, str]] | None) -> Any:
    from worlds.scene import SCENE_DIR, load_scene  # noqa: PLC0415

    if objects is None:
        return load_scene(name)
    # text surgery on the objects block (yaml.safe_load would read the key "on" as True)
    text = (SCENE_DIR / f"{name}.yaml").read_text()
    head, rest = text.split("\nobjects:\n", 1)
    tail = rest[rest.index("\nscatter:"):]
    body = "".join("  - " + ", ".join(f"{k}: {v}" for k, v in o.items()).replace(", ", "\n    ") + "\n"
                   for o in objects)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{name}.yaml"
        path.write_text(head + "\nobjects:\n" + body + tail.lstrip("\n"))
        return load_scene(path)


def multi_area(json_path: Path = typer.Option(..., "--json", help="write the results JSON here"),  # noqa: B008
               pictures: Path = typer.Option(Path("docs/results"), "--pictures", help="folder of the PNGs"),  # noqa: B008
               quick: bool = typer.Option(False, "--quick", help="fewer candidates"),
               seed: int = typer.Option(0, "--seed")) -> None:
    """Multiple objects on one area: 14 plates in a dish rack, 17 objects on a small table, 5 clothes on a rod."""
    from worlds.library.objects import all_objects  # noqa: PLC0415

    objs = all_objects()
    plates = sorted(k for k, o in objs.items() if o.category == "dishware" and float(o.shape.extents()[2]) < 0.04)
    rack_objects = [{"id": f"plate-{k:02d}", "model": plates[k % len(plates)]} for k in range(14)]
    rod_objects = [{"model": f"clothes-{k:02d}"} for k in range(1, 6)]
    runs = {
        "dish_rack": ("dish-rack", rack_objects, ["rack1"], False),
        "small_table": ("table-small", None, ["table-small"], True),
        "closet_rod": ("closet-rod", rod_objects, ["closet"], False),
    }
    result: dict[str, Any] = {}
    t0 = time.perf_counter()
    for key, (scene_name, objects, areas, stacking) in runs.items():
        scene = _scene_from(scene_name, objects)
        exclude = {o.model.id for o in scene.objects}
        r = run_scene(scene, exclude, areas, None, stacking, baselines=False, pictures=pictures,
                      name=f"multi_area_{key}", seed=seed, quick=quick)
        n = len(r["objects"])
        result[key] = {"scene": scene_name, "objects": n, "areas": areas, "stacking": stacking,
                       "stable": r["ours"]["St"], "preferred": r["ours"]["preferred"],
                       "stable_and_preferred": round(100.0 * sum(o["stable"] and o["preferred"] for o in r["objects"])
                                                     / max(1, n), 1),
                       "correct": r["ours"]["Co"], "stacked": r["strategy"]["stacked"],
                       "unplaced": len(r["strategy"]["unplaced"]), "strategy": r["strategy"],
                       "per_object": r["objects"], "pictures": r["pictures"]}
        typer.echo(f"{key}: {n} objects, stable {r['ours']['St']:.0f}%, preferred {r['ours']['preferred']:.0f}%, "
                   f"stacked {r['strategy']['stacked']}, {time.perf_counter() - t0:.0f} s")
    emit(result, json_path)


def scenes(json_path: Path = typer.Option(..., "--json", help="write the results JSON here"),  # noqa: B008
           pictures: Path = typer.Option(Path("docs/results/scenes"), "--pictures"),  # noqa: B008
           only: str = typer.Option("", "--only", help="comma-separated scene names (default: all five)"),
           quick: bool = typer.Option(False, "--quick", help="fewer candidates"),
           check: bool = typer.Option(True, "--check/--no-check",
                                      help="also score ours_checked (chosen placements tested in the "
                                           "rigid-body simulator with the models, re-solved)"),
           joint: bool = typer.Option(True, "--joint/--no-joint",
                                      help="the check also simulates all chosen placements together"),
           holdout: str = typer.Option("scene", "--holdout",
                                       help="what theta_p is trained without: 'scene' (all the scene's objects) "
                                            "or 'object' (each object scored by a model trained without its fold)"),
           folds: int = typer.Option(5, "--folds", help="folds over the scene's objects with --holdout object"),
           preference: str = typer.Option("poly", "--preference",
                                          help="theta_p's learner: 'poly' or 'linear' (the paper's SVM) or "
                                               "'trees' (gradient-boosted trees, not the paper's)"),
           seed: int = typer.Option(0, "--seed")) -> None:
    """End-to-end test (paper Table "scenes"): St, Co, Sc of ours and the vert / hori / prior baselines."""
    if holdout not in ("scene", "object"):
        raise typer.BadParameter(f"unknown {holdout!r}: expected 'scene' or 'object'", param_hint="--holdout")
    from executive.mission import Preference  # noqa: PLC0415

    learners = get_args(Preference)
    if preference not in learners:
        raise typer.BadParameter(f"unknown {preference!r}: expected {', '.join(learners)}", param_hint="--preference")
    if holdout == "object" and folds < 2:
        raise typer.BadParameter(f"needs at least 2 folds, got {folds}", param_hint="--folds")
    from worlds.scene import load_scene  # noqa: PLC0415

    names = [s for s in only.split(",") if s] or list(SCENES)
    out: dict[str, Any] = {"scenes": {}}
    details: dict[str, Any] = {}
    t0 = time.perf_counter()
    for name in names:
        scene = load_scene(name)
        exclude = {o.model.id for o in scene.objects}
        r = run_scene(scene, exclude, pictures=pictures, name=name, seed=seed, quick=quick, save_as=name,
                      check=check, joint=joint, folds=folds if holdout == "object" else 0, pref_kernel=preference)
        methods = (*METHODS, CHECKED) if check else METHODS
        out["scenes"][name] = {m: {k: r[m][k] for k in ("St", "Co", "Sc")} for m in methods}
        details[name] = {k: v for k, v in r.items() if k not in methods} | {"ours_preferred": r["ours"]["preferred"]}
        s = out["scenes"][name]
        typer.echo(f"{name}: " + "  ".join(f"{m} St {s[m]['St']:.0f} Co {s[m]['Co']:.0f} Sc {s[m]['Sc']:.1f}"
                                           for m in methods) + f"  ({time.perf_counter() - t0:.0f} s)")
    out["average"] = {m: {k: round(float(np.mean([out["scenes"][n][m][k] for n in names])), 2)
                          for k in ("St", "Co", "Sc")} for m in methods}
    out["protocol"] = {"holdout": holdout, "folds": folds if holdout == "object" else None, "preference": preference,
                       "seed": seed}
    emit(out, json_path)
    emit({"details": details, "paper": PAPER_SCENES}, json_path.with_name(json_path.stem + "_details.json"))
    json_path.with_suffix(".md").write_text(scenes_markdown(out, details, json_path.name, pictures.name))


def _holdout_line(protocol: dict[str, Any] | None) -> str:
    learner = (protocol or {}).get("preference", "poly")
    head = ("theta_p: gradient-boosted trees on the 801 semantic features (`--preference trees`, not the paper's "
            "max-margin model). " if learner == "trees" else f"theta_p: the paper's {learner} SVM. ")
    return head + _holdout_text(protocol)


def _holdout_text(protocol: dict[str, Any] | None) -> str:
    if protocol and protocol.get("holdout") == "object":
        return (f"theta_p holdout `object` ({protocol['folds']} folds over the scene's objects): each object is "
                "scored by a model trained without it and the rest of its fold, so its category may be seen "
                "(the semantic study's leave-out); theta_s is trained without the whole scene.")
    return ("Holdout `scene`: theta_s and theta_p are trained without any of the scene's objects, so a category "
            "that the scene holds entirely (apt-2's shoes, toys and clothes) is unseen.")


def _command(protocol: dict[str, Any] | None, json_name: str) -> str:
    p = protocol or {}
    cmd = f"polar eval scenes --json docs/results/{json_name}"
    if p.get("preference", "poly") != "poly":
        cmd += f" --preference {p['preference']}"
    if p.get("holdout", "scene") != "scene":
        cmd += f" --holdout {p['holdout']} --folds {p['folds']}"
    return cmd + f" --seed {p.get('seed', 0)}"


def scenes_markdown(out: dict[str, Any], details: dict[str, Any], json_name: str = "scenes.json",
                    pictures_name: str = "scenes") -> str:
    """The scenes table (ours and the baselines, the paper's figures in brackets) and the check's figures."""
    methods = [m for m in (*METHODS, CHECKED) if m in out["average"]]
    names = [*out["scenes"], "average"]
    lines = ["# End-to-end scenes (paper Table \"end-to-end\")", "",
             f"Written by `{_command(out.get('protocol'), json_name)}`; per-object outcomes in "
             f"{json_name.removesuffix('.json')}_details.json, pictures in {pictures_name}/. "
             "St, Co: % of the scene's objects (labels' definitions); "
             "Sc: the automatic 0-5 score of worlds/bullet/realise.py (the paper's Sc came from two people). "
             "The paper's figures in brackets.", "",
             "- **ours**: theta_s, theta_p and the ILP from the clouds only. " + _holdout_line(out.get("protocol")),
             "- **ours_checked**: the same instance; the chosen placements tested in the rigid-body simulator "
             "with the object models (each pile simulated alone on its area) and the ILP re-solved without the "
             "failures (placer_core.multi.refine_by_check; the paper's protocol for known objects); then all "
             "the chosen placements simulated together (the scene's areas and the planned objects' models, "
             "nothing else) and the objects that did not stay re-placed, at most 6 re-solves "
             "(worlds.bullet.realise.joint_checker; `--no-joint` for the check alone).",
             "- **vert / hori / prior**: the paper's baselines (random areas).", "",
             "| scene | " + " | ".join(f"{m} St / Co / Sc" for m in methods) + " |",
             "|---" * (len(methods) + 1) + "|"]
    for n in names:
        row = out["average"] if n == "average" else out["scenes"][n]
        cells = []
        for m in methods:
            r = row[m]
            p = PAPER_SCENES.get(n, {}).get(m)
            paper = f" [{p['St']:.0f} / {p['Co']:.0f} / {p['Sc']:.1f}]" if p else ""
            cells.append(f"{r['St']:.1f} / {r['Co']:.1f} / {r['Sc']:.2f}{paper}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines += ["", "| scene | objects | stacked (ours) | plan s | check: solves / placements simulated / banned / s "
              "| joint: re-solves / tests / failing at the end |", "|---|---|---|---|---|---|"]
    for n, d in details.items():
        c = d.get("checked", {}).get("check")
        cs = f"{c['rounds']} / {c['tested']} / {c['banned']} / {c['seconds']}" if c else "-"
        joint = c is not None and "joint_tests" in c
        js = f"{c['joint_rounds']} / {c['joint_tests']} / {len(c['joint_failing'])}" if joint else "-"
        lines.append(f"| {n} | {d['strategy']['objects']} | {d['strategy']['stacked']} | {d['plan_seconds']} | {cs} "
                     f"| {js} |")
    return "\n".join(lines) + "\n"


def bench_strategy(json_path: Path | None = typer.Option(None, "--json", help="write JSON here (else stdout)"),  # noqa: B008
                   time_limit: float = typer.Option(60.0, "--time-limit"),
                   only: str = typer.Option("", "--only")) -> None:
    """Variables, constraints, LP and ILP seconds (CBC, HiGHS) and the LP-ILP gap of every scene's instance.

    Instances are the pruned ones saved by ``polar eval scenes``; a scene without one is built
    (trains its models first).
    """
    from placer_core.strategy import bench_strategy as bench  # noqa: PLC0415

    names = [s for s in only.split(",") if s] or list(SCENES)
    out: dict[str, Any] = {}
    for name in names:
        path = _instances_dir() / f"{name}.npz"
        if not path.exists():
            from placer_core.multi import MultiConfig, build_instance  # noqa: PLC0415
            from worlds.datasets.multi import problem_from_scene  # noqa: PLC0415
            from worlds.scene import load_scene  # noqa: PLC0415

            scene = load_scene(name)
            stab, pref, _ = _models({o.model.id for o in scene.objects}, 0)
            inst, _, _ = build_instance(problem_from_scene(scene), stab, pref, MultiConfig())
            save_instance(inst, path)
        inst = load_instance(path)
        b = bench(inst, time_limit)
        b["objects"], b["areas"] = inst.n_objects, inst.n_areas - 1
        out[name] = b
        typer.echo(f"{name}: {b['variables']} vars, {b['constraints']} cons, LP {b['lp_seconds']:.2f} s, "
                   f"ILP cbc {b['ilp_seconds'].get('cbc', float('nan')):.2f} s "
                   f"highs {b['ilp_seconds'].get('highs', float('nan')):.2f} s, gap {b['gap']}", err=True)
    emit(out, json_path)
