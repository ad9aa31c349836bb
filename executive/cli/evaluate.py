"""`polar eval ...`: the paper's offline experiments (JSON out, tables beside the paper's)."""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from executive.cli.output import emit

app = typer.Typer(help="Offline experiments of the paper (JSON out).", no_args_is_help=True)

_ROW_NAMES = {"chance": "chance", "flat_up": "flat-up", "lowest": "lowest", "seso": "SESO",
              "neno_joint": "NENO joint", "neno_indep": "NENO indep.", "neno_shared": "NENO shared"}


def _fmt(v: float | None, metric: str) -> str:
    if v is None or v != v:
        return "  -  "
    return f"{v:5.1f}" if metric == "R0" else f"{v:5.2f}"


def _triple(m: dict[str, float] | None) -> str:
    m = m or {}
    return " ".join(_fmt(m.get(k), k) for k in ("R0", "P@5", "AUC"))


def table_text(title: str, groups: list[str], ours: dict[str, dict[str, dict[str, float]]],
               paper: dict[str, dict[str, tuple[float, float, float]]], average: dict[str, dict[str, float]],
               paper_avg: dict[str, tuple[float, float, float]]) -> str:
    """One of the paper's tables: methods as rows, ``groups`` (objects or areas) + Average as columns."""
    from placer_core.evaluation.paper_single import METHODS, as_dict  # noqa: PLC0415

    w = 17
    lines = [title, f"{'':14s}" + "".join(f"{g[:w]:^{w + 1}s}" for g in [*groups, "Average"]),
             f"{'':14s}" + "".join(f"{'R0   P@5   AUC':^{w + 1}s}" for _ in range(len(groups) + 1))]
    for m in METHODS:
        row = [_triple(ours.get(g, {}).get(m)) for g in groups] + [_triple(average.get(m))]
        lines.append(f"{_ROW_NAMES[m]:14s}" + "".join(f"{c:^{w + 1}s}" for c in row))
        prow = [_triple(as_dict(paper[g][m])) if g in paper else _triple(None) for g in groups]
        prow.append(_triple(as_dict(paper_avg[m])))
        lines.append(f"{'  (paper)':14s}" + "".join(f"{c:^{w + 1}s}" for c in prow))
    return "\n".join(lines)


def features_text(features: dict[str, dict[str, float]]) -> str:
    """Table "features": SESO with one feature family, ours and the paper's."""
    from placer_core.evaluation.paper_single import FEATURES, as_dict  # noqa: PLC0415

    fams = ["chance", "contact", "caging", "histogram", "all"]
    lines = ["Features (SESO, average over pairs): ours / paper",
             f"{'':6s}" + "".join(f"{f:>18s}" for f in fams)]
    for metric in ("R0", "P@5", "AUC"):
        cells = [f"{_fmt(features.get(f, {}).get(metric), metric)} / {_fmt(as_dict(FEATURES[f])[metric], metric)}"
                 for f in fams]
        lines.append(f"{metric:6s}" + "".join(f"{c:>18s}" for c in cells))
    return "\n".join(lines)


def markdown(result: dict[str, Any]) -> str:
    """The study's tables in markdown: ours beside the paper's (``ours / paper``)."""
    from placer_core.evaluation.paper_single import AVERAGE, FEATURES, METHODS, PER_AREA, PER_OBJECT  # noqa: PLC0415

    def cell(m: dict[str, float] | None, p: tuple[float, float, float] | None) -> str:
        m = m or {}
        parts = []
        for i, k in enumerate(("R0", "P@5", "AUC")):
            ours = _fmt(m.get(k), k).strip()
            parts.append(f"{ours} / {_fmt(p[i], k).strip()}" if p else ours)
        return " · ".join(parts)

    out = ["Each cell: R0 · P@5 · AUC as `ours / paper`.", ""]
    out += ["## Average over the object-area pairs", "", "| method | R0 (ours / paper) | P@5 | AUC |",
            "|---|---|---|---|"]
    for m in METHODS:
        a, p = result["average"].get(m, {}), AVERAGE[m]
        out.append(f"| {_ROW_NAMES[m]} | " + " | ".join(
            f"{_fmt(a.get(k), k).strip()} / {_fmt(p[i], k).strip()}" for i, k in enumerate(("R0", "P@5", "AUC")))
            + " |")
    for m in ("seno_joint", "neso_joint"):
        if m in result["average"]:
            a = result["average"][m]
            out.append(f"| {m} (no paper figure) | " + " | ".join(_fmt(a.get(k), k).strip()
                                                                  for k in ("R0", "P@5", "AUC")) + " |")
    for title, key, paper in (("Object-wise, averaged over the placing areas", "per_object", PER_OBJECT),
                              ("Area-wise, averaged over the objects", "per_area", PER_AREA)):
        groups = list(result[key])
        out += ["", f"## {title}", "", "| method | " + " | ".join(groups) + " |",
                "|---|" + "---|" * len(groups)]
        for m in METHODS:
            out.append(f"| {_ROW_NAMES[m]} | " + " | ".join(
                cell(result[key][g].get(m), paper.get(g, {}).get(m)) for g in groups) + " |")
    fams = ["chance", "contact", "caging", "histogram", "all"]
    out += ["", "## Features (SESO, one family at a time)", "", "| | " + " | ".join(fams) + " |",
            "|---|" + "---|" * len(fams)]
    for i, k in enumerate(("R0", "P@5", "AUC")):
        out.append(f"| {k} | " + " | ".join(
            f"{_fmt(result['features'].get(f, {}).get(k), k).strip()} / {_fmt(FEATURES[f][i], k).strip()}"
            for f in fams) + " |")
    if result.get("kernels"):
        out += ["", "## SESO by kernel (ours)", "", "| kernel | R0 | P@5 | AUC |", "|---|---|---|---|"]
        for name, m in result["kernels"].items():
            out.append(f"| {name} | " + " | ".join(_fmt(m.get(k), k).strip() for k in ("R0", "P@5", "AUC")) + " |")
    out += ["", "## Data (per pair: collision-free train / test placements, positives)", "",
            "| pair | train | train pos | test | test pos |", "|---|---|---|---|---|"]
    for key, c in result["counts"].items():
        out.append(f"| {key} | {c['n_train']} | {c['pos_train']} | {c['n_test']} | {c['pos_test']} |")
    return "\n".join(out) + "\n"


def _load_dir(folder: Path, pairs: list[Any]) -> dict[tuple[str, str, str], Any]:
    from worlds.datasets.single import _load  # noqa: PLC0415

    out = {}
    for p in pairs:
        for split in ("train", "test"):
            f = folder / f"{p.object_id}__{p.area_id}__{split}.npz"
            if not f.exists():
                raise typer.BadParameter(f"{f} is missing (generate it with `polar data single`)")
            out[(p.object_id, p.area_id, split)] = _load(f)
    return out


@app.command("single")
def single(json_path: Annotated[Path, typer.Option("--json", help="write the results JSON here")],
           quick: bool = typer.Option(False, "--quick", help="8 pairs, 200 raw placements, small grids (< 2 min)"),
           seed: int = typer.Option(0, "--seed", help="seed of the data, folds, baselines and learners"),
           n_raw: int = typer.Option(1800, "--n-raw", help="raw placements per pair and split of the data"),
           data_dir: Annotated[Path | None, typer.Option("--data", help="a `polar data single` cache folder "
                                                         "(default: the current version key's; generated if missing)")
                               ] = None,
           nested: bool = typer.Option(False, "--nested", help="nest the cross-task hyperparameter CV per fold"),
           jobs: int = typer.Option(0, "--jobs", help="worker processes (0 = all cores)"),
           md_path: Annotated[Path | None, typer.Option("--md", help="also write the tables as markdown here")
                              ] = None) -> None:
    """Single-object placing (paper Tables "offline_results" and "features"): baselines, SESO, NENO."""
    import numpy as np  # noqa: PLC0415

    from executive.cli.data import QUICK_PAIRS, generate_single, single_pair_data  # noqa: PLC0415
    from placer_core.evaluation import paper_single as paper  # noqa: PLC0415
    from placer_core.evaluation.single import CONTRACT_METHODS, SingleEvalConfig, run_single, summarise  # noqa: PLC0415
    from worlds.datasets.single import single_pairs  # noqa: PLC0415

    t0 = time.perf_counter()
    if quick:
        n_raw = 200 if n_raw == 1800 else n_raw
        cfg = SingleEvalConfig(seed=seed, kernels=("linear",), c_linear=(0.1, 1.0), neno_kernels=("linear",),
                               shared_lambda_s=(0.05,), shared_lambda_b=(0.5,), shared_max_iter=1500,
                               inner_pairs=2, max_train_per_task=150, extra_scenarios=False, kernel_report=False,
                               nested=nested)
    else:
        cfg = SingleEvalConfig(seed=seed, nested=nested)
    if data_dir is not None:
        pairs = [p for p in single_pairs() if not quick or (p.object_id, p.area_id) in QUICK_PAIRS]
        data, root = _load_dir(data_dir, pairs), data_dir
    else:
        data, pairs, root, _ = generate_single(n_raw, seed, jobs, quick)
    typer.echo(f"data: {root} ({len(pairs)} pairs, {time.perf_counter() - t0:.0f} s)")
    pd = single_pair_data(data, pairs)
    def progress(msg: str) -> None:
        typer.echo(f"  done: {msg}  ({time.perf_counter() - t0:.0f} s)")

    from placer_core.parallel import LocalExecutor  # noqa: PLC0415

    run = run_single(pd, cfg, progress, LocalExecutor(n_jobs=jobs or None, batch_size=1))
    result = summarise(run, pd)
    result["config"] = {"quick": quick, "seed": seed, "n_raw": n_raw, "data": str(root), "pairs": len(pd),
                        "seconds": round(time.perf_counter() - t0, 1), **cfg.model_dump(mode="json")}
    result["paper"] = {"per_object": paper.PER_OBJECT, "per_area": paper.PER_AREA, "average": paper.AVERAGE,
                       "features": paper.FEATURES}
    emit(result, json_path)
    if md_path is not None:
        md_path.parent.mkdir(parents=True, exist_ok=True)
        md_path.write_text(markdown(result))
    objects = list(result["per_object"])
    areas = list(result["per_area"])
    typer.echo(table_text("Listed object-wise, averaged over the placing areas (ours, then the paper's)", objects,
                          {o: result["per_object"][o] for o in objects}, paper.PER_OBJECT, result["average"],
                          paper.AVERAGE))
    typer.echo(table_text("Listed placing area-wise, averaged over the objects (ours, then the paper's)", areas,
                          {a: result["per_area"][a] for a in areas}, paper.PER_AREA, result["average"],
                          paper.AVERAGE))
    typer.echo(features_text(result["features"]))
    pos = np.array([c["pos_test"] for c in result["counts"].values()])
    typer.echo(f"test positives per pair: min {pos.min()}, median {int(np.median(pos))}, max {pos.max()}; "
               f"pairs without test positives: {int((pos == 0).sum())}")
    missing = [m for m in CONTRACT_METHODS if m not in result["average"]]
    if missing:
        typer.echo(f"missing methods: {missing}", err=True)
    typer.echo(f"wrote {json_path} in {time.perf_counter() - t0:.0f} s")


if importlib.util.find_spec("executive.cli.eval_semantic") is not None:  # `polar eval semantic`, if present
    from executive.cli.eval_semantic import semantic as _semantic

    app.command("semantic")(_semantic)
