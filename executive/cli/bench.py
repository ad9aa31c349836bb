"""`polar bench ...`: speed and quality benchmarks, JSON out."""

from __future__ import annotations

import time

import numpy as np
import typer

from executive.cli.output import emit

app = typer.Typer(help="Benchmarks (JSON out).", no_args_is_help=True)


@app.command("stability")
def stability(n: int = typer.Option(2000, "--n", help="number of stability tests"),
              seed: int = typer.Option(0, help="seed of the random placements"),
              jobs: int = typer.Option(0, help="worker processes (0 = all cores)"),
              json_out: bool = typer.Option(False, "--json", help="print JSON only")) -> None:
    """Stability tests per second over random placements of library objects on library areas."""
    from placer_core.parallel import LocalExecutor  # noqa: PLC0415
    from worlds.bullet.labelling import LabelJob, label  # noqa: PLC0415
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    objects, areas = all_objects(), [a for a in all_areas().values() if a.regions]
    obj_ids = sorted(objects)
    # Candidates first (not timed): per job one (object, area) pair and a batch of poses.
    t_cand = time.perf_counter()
    job_list: list[LabelJob] = []
    per_job = 25
    total = 0
    while total < n:
        obj = objects[obj_ids[int(rng.integers(len(obj_ids)))]]
        area = areas[int(rng.integers(len(areas)))]
        c = sampler_for(obj, area, seed=int(rng.integers(1 << 30))).sample(per_job * 2, rng)
        poses = c.world2obj[: min(per_job, n - total)]
        if len(poses):
            job_list.append(LabelJob(obj.id, area.id, np.eye(4), poses))
            total += len(poses)
    cand_s = time.perf_counter() - t_cand
    ex = LocalExecutor(n_jobs=jobs or None, batch_size=1)
    # warm the workers (imports, physics client) so the figure is the steady-state test rate
    ex.map(_noop, list(range(ex.n_jobs * 2)))
    t0 = time.perf_counter()
    results = label(job_list, ex)
    secs = time.perf_counter() - t0
    stable = int(sum(int(r.stable.sum()) for r in results))
    out = {"tests": total, "seconds": round(secs, 3), "tests_per_s": round(total / secs, 1),
           "stable_fraction": round(stable / total, 4), "workers": ex.n_jobs,
           "candidate_seconds": round(cand_s, 3), "seed": seed}
    emit(out) if json_out else typer.echo(
        f"{total} tests in {secs:.2f} s on {ex.n_jobs} workers: {total / secs:.0f} tests/s, "
        f"{100 * stable / total:.1f}% stable (candidates: {cand_s:.2f} s)")


def _noop(i: int) -> int:
    from worlds.bullet.labelling import _tester  # noqa: PLC0415

    _tester()
    return i
