"""`polar eval stability-raw`: the paper's raw point-cloud stability experiment (Table "stability").

Data: :mod:`worlds.datasets.raw` (4 scenes, simulated Kinect clouds, about 620 labelled
placements; cached under $POLAR_CACHE or ~/.cache/polar-tidy/data/raw/<version key>).
Evaluation: :mod:`placer_core.evaluation.stability_raw` (leave-one-object-out per scene).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import typer

from executive.cli.output import emit


def stability_raw(json_path: Path = typer.Option(..., "--json", help="write the results JSON here"),  # noqa: B008
                  quick: bool = typer.Option(False, "--quick", help="2-3 objects and one area per scene, "
                                             "12 placements per pair, one C per kernel (a few minutes)"),
                  seed: int = typer.Option(0, "--seed", help="seed of the data, baselines and SVMs"),
                  jobs: int = typer.Option(0, "--jobs", help="worker processes for data generation (0 = all)"),
                  max_draws: int = typer.Option(4000, "--max-draws", help="generic candidates drawn per pair at "
                                                "most")) -> None:
    """Raw-cloud stability (paper Table "stability"): 4 scenes, new objects held out, R0/P@5/AUC."""
    from placer_core.evaluation.stability_raw import PAPER, RawEvalConfig, RawTask, run_raw, summarise, table_text  # noqa: E501, PLC0415
    from placer_core.parallel import LocalExecutor  # noqa: PLC0415
    from worlds.datasets.raw import QUICK_SCENES, SCENES, generate  # noqa: PLC0415

    t0 = time.perf_counter()
    scenes = QUICK_SCENES if quick else SCENES
    ds = generate(scenes, seed, 1000 if quick and max_draws == 4000 else max_draws,
                  LocalExecutor(jobs or None, batch_size=1))
    tasks = [RawTask(p.scene, p.object_id, p.area_id, s.X, s.y.astype(bool), s.height, s.width)
             for p in ds.pairs for s in [ds.sets[p.key]]]
    n = sum(len(t.y) for t in tasks)
    pos = sum(int(t.y.sum()) for t in tasks)
    typer.echo(f"data: {ds.root} ({len(tasks)} tasks, {n} placements, {pos} positive, "
               f"{time.perf_counter() - t0:.0f} s)")
    cfg = RawEvalConfig(seed=seed, c_linear=(0.1,) if quick else (0.01, 0.1, 1.0),
                        c_poly=(1.0,) if quick else (0.1, 1.0, 10.0))
    run = run_raw(tasks, cfg, lambda msg: typer.echo(f"  {msg}  {time.perf_counter() - t0:.0f} s"))
    result = summarise(run, tasks)
    clouds = {**{f"object/{k}": c for k, c in ds.object_clouds.items()},
              **{f"area/{k}": c for k, c in ds.area_clouds.items()}}
    result["clouds"] = {k: {"points": len(c.points), "views": c.n_views, "returns": c.n_raw, "purity": c.purity}
                        for k, c in clouds.items()}
    result["config"] = {"quick": quick, "seed": seed, "max_draws": max_draws, "data": str(ds.root),
                        "tasks": len(tasks), "placements": n, "positives": pos,
                        "proposal_positives": int(sum(int(ds.sets[p.key].proposal.sum()) for p in ds.pairs)),
                        "seconds": round(time.perf_counter() - t0, 1), **cfg.model_dump(mode="json")}
    result["paper"] = {m: {g: dict(zip(("R0", "P@5", "AUC"), v, strict=True)) for g, v in r.items()}
                       for m, r in PAPER.items()}
    emit(result, json_path)
    typer.echo(table_text(result))
    npos = np.array([c["pos"] for c in result["counts"].values()])
    typer.echo(f"positives per task: min {npos.min()}, median {int(np.median(npos))}, max {npos.max()}; "
               f"tasks without positives: {int((npos == 0).sum())}")
    typer.echo(f"wrote {json_path} in {time.perf_counter() - t0:.0f} s")
