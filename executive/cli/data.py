"""`polar data ...`: generate (and cache) the labelled datasets of the offline experiments."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import typer

app = typer.Typer(help="Generate the labelled datasets (cached on disk).", no_args_is_help=True)

#: The pairs of ``--quick`` (a subset where every test pair still has a NENO training set).
QUICK_PAIRS: tuple[tuple[str, str], ...] = (
    ("plate", "flat"), ("plate", "rack1"), ("mug", "flat"), ("mug", "rack3"), ("candy_cane", "hook"),
    ("spoon", "pen-holder"), ("tuning_fork", "flat"), ("tuning_fork", "pen-holder"),
)
QUICK_N_RAW = 300


def generate_single(n_raw: int, seed: int, jobs: int, quick: bool, echo: bool = True):  # type: ignore[no-untyped-def]  # noqa: ANN201
    """Generate (or load) the single-object dataset with a rich progress bar.

    Returns:
        (data {(object, area, split): SingleSet}, pairs, cache folder, seconds).
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn  # noqa: PLC0415

    from placer_core.parallel import LocalExecutor  # noqa: PLC0415
    from worlds.datasets.single import generate, single_pairs  # noqa: PLC0415

    pairs = single_pairs()
    if quick:
        pairs = [p for p in pairs if (p.object_id, p.area_id) in QUICK_PAIRS]
    ex = LocalExecutor(n_jobs=jobs or None, batch_size=1)
    t0 = time.perf_counter()
    with Progress(TextColumn("[bold]single-object data"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  disable=not echo, transient=False) as bar:
        task = bar.add_task("jobs", total=2 * len(pairs))
        data, root = generate(pairs, n_raw=n_raw, seed=seed, executor=ex,
                              progress=lambda k: bar.advance(task, k))
    return data, pairs, root, time.perf_counter() - t0


def single_pair_data(data: Any, pairs: Any) -> list[Any]:
    """The study's :class:`~placer_core.evaluation.single.PairData` of each pair from its cached sets.

    Args:
        data: {(object, area, "train" | "test"): SingleSet} as :func:`generate_single` returns.
        pairs: the pairs (``object_id``, ``area_id``), in the order wanted.
    """
    from placer_core.evaluation.single import PairData, Split  # noqa: PLC0415

    def split(s: Any) -> Split:
        return Split(s.X, s.y.astype(bool), s.up_angle, s.flatness, s.lowest, s.stable.astype(bool))

    return [PairData(p.object_id, p.area_id, split(data[(p.object_id, p.area_id, "train")]),
                     split(data[(p.object_id, p.area_id, "test")])) for p in pairs]


@app.command("single")
def single(n_raw: int = typer.Option(1800, "--n-raw", help="random placements per pair and split (paper: 1800)"),
           seed: int = typer.Option(0, "--seed", help="dataset seed"),
           jobs: int = typer.Option(0, "--jobs", help="worker processes (0 = all cores)"),
           quick: bool = typer.Option(False, "--quick", help=f"{len(QUICK_PAIRS)} pairs, {QUICK_N_RAW} raw placements")
           ) -> None:
    """The single-object dataset: 27 object-area pairs x (train, test), labelled by simulation."""
    n_raw = QUICK_N_RAW if quick and n_raw == 1800 else n_raw
    data, pairs, root, secs = generate_single(n_raw, seed, jobs, quick)
    typer.echo(f"{'pair':32s} {'split':5s} {'kept':>5s} {'stable':>6s} {'pos':>5s}")
    kept = pos = 0
    for p in pairs:
        for split in ("train", "test"):
            s = data[(p.object_id, p.area_id, split)]
            kept += len(s.y)
            pos += int(s.y.sum())
            typer.echo(f"{p.object_id + '/' + p.area_id:32s} {split:5s} {len(s.y):5d} {int(s.stable.sum()):6d} "
                       f"{int(s.y.sum()):5d}")
    counts = np.array([int(data[(p.object_id, p.area_id, "test")].y.sum()) for p in pairs])
    typer.echo(f"{len(pairs)} pairs, {2 * len(pairs) * n_raw} raw placements, {kept} collision-free, {pos} positive; "
               f"test positives per pair: min {counts.min()}, median {int(np.median(counts))}, max {counts.max()}")
    typer.echo(f"cache: {root}")
    typer.echo(f"generation took {secs:.1f} s")


@app.command("reach-table")
def reach_table(out: str = typer.Option("", "--out", help="where to write it (default: the shipped table)"),
                jobs: int = typer.Option(0, "--jobs", help="worker processes (0 = all cores)")) -> None:
    """Rebuild the arm's tabulated top-down reach (skills/navigation/data/reach_topdown.json).

    About 500 IK tests: 10 minutes on 2 cores. Needed only when the arm's kinematics change
    (its key no longer matches; the skills then rebuild it into the cache on first use).
    """
    from pathlib import Path  # noqa: PLC0415

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn  # noqa: PLC0415

    from placer_core.parallel import LocalExecutor  # noqa: PLC0415
    from skills.navigate import NavigateConfig  # noqa: PLC0415
    from skills.navigation.reach_table import DISTANCES, HEIGHTS, SHIPPED, compute_reach_table  # noqa: PLC0415

    heights = NavigateConfig().reach_heights
    t0 = time.perf_counter()
    with Progress(TextColumn("[bold]reach table"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn()) as bar:
        task = bar.add_task("cells", total=len(DISTANCES) * len(HEIGHTS))
        table = compute_reach_table(heights, executor=LocalExecutor(n_jobs=jobs or None, batch_size=4),
                                    progress=lambda k: bar.advance(task, k))
    path = Path(out) if out else SHIPPED
    path.write_text(table.to_json())
    typer.echo(f"{int(table.reachable.sum())} of {table.reachable.size} cells reachable; key {table.key}; "
               f"{time.perf_counter() - t0:.0f} s; written to {path}")
