"""`polar eval robot`: the paper's robotic experiment in simulation (Table "online_results").

Trains the SESO and NENO (shared-sparsity) scorers of the 10 object-area tasks on the
single-object dataset, then runs seeded trials through the executor seam, one trial per job
(:func:`executive.cli.robot_trials.run_trial`), and writes the robot.json contract.
"""

from __future__ import annotations

import json
import pickle
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from executive.cli.output import emit

_RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"


def _study(*path: str) -> Any:
    """The field at ``path`` of the committed single-object study (docs/results/single.json), or None."""
    try:
        out: Any = json.loads((_RESULTS / "single.json").read_text())
        for k in path:
            out = out[k]
    except (OSError, KeyError, TypeError, ValueError):
        return None
    return out


def _training_key() -> str:
    """16 hex digits of the code that trains the robot's scorers and of single.json's NENO choice."""
    import hashlib  # noqa: PLC0415

    import placer_core.evaluation.robot as robot_mod  # noqa: PLC0415
    import placer_core.evaluation.single as single_mod  # noqa: PLC0415
    import worlds.datasets.partial as partial_mod  # noqa: PLC0415
    import worlds.datasets.single_raw as raw_mod  # noqa: PLC0415

    h = hashlib.sha1()
    for mod in (single_mod, robot_mod, raw_mod, partial_mod):
        h.update(Path(str(mod.__file__)).read_bytes())
    choice = _study("chosen", "neno_shared")
    h.update(b"no single.json" if choice is None else json.dumps(choice, sort_keys=True).encode())
    return h.hexdigest()[:16]


def _pair_data(data_dir: Path | None, n_raw: int, seed: int, jobs: int, raw: bool = False) -> tuple[list[Any], str]:
    """The study's pairs (:class:`PairData`) and the data folder; ``raw``: with the partial-cloud features."""
    from executive.cli.data import single_pair_data  # noqa: PLC0415
    from placer_core.parallel import LocalExecutor  # noqa: PLC0415
    from worlds.datasets.single import _load, generate, single_pairs  # noqa: PLC0415
    from worlds.datasets.single_raw import raw_sets  # noqa: PLC0415

    pairs = single_pairs()
    if data_dir is None:   # the folder the committed single-object study used, if it is still there
        folder = _study("config", "data")
        cand = None if folder is None else Path(folder)
        data_dir = cand if cand is not None and all((cand / f"{p.object_id}__{p.area_id}__{s}.npz").exists()
                                                    for p in pairs for s in ("train", "test")) else None
    if data_dir is not None:
        data = {(p.object_id, p.area_id, s): _load(data_dir / f"{p.object_id}__{p.area_id}__{s}.npz")
                for p in pairs for s in ("train", "test")}
        root = str(data_dir)
    else:
        data, r = generate(pairs, n_raw, seed, LocalExecutor(n_jobs=jobs or None, batch_size=1))
        root = str(r)
    if raw:
        data = raw_sets(data, Path(root), seed, LocalExecutor(n_jobs=jobs or None, batch_size=1))
    return single_pair_data(data, pairs), root


def _neno_job(job: tuple[tuple[str, str], list[Any], dict[str, Any], Any]) -> Any:
    from placer_core.evaluation.robot import train_neno  # noqa: PLC0415

    return train_neno(*job)


def _seso_job(job: tuple[Any, Any]) -> Any:
    from placer_core.evaluation.robot import train_seso  # noqa: PLC0415

    return train_seso(*job)[0]


def robot(json_out: Annotated[Path, typer.Option("--json", help="write the robot.json contract here")],
          trials: int = typer.Option(10, "--trials", help="seeded trials per task and condition"),
          quick: bool = typer.Option(False, "--quick", help="plate on flat only, 1 trial, SESO with models"),
          seed: int = typer.Option(0, "--seed", help="seed of the trials (and the learners)"),
          jobs: int = typer.Option(0, "--jobs", help="worker processes (0 = all cores)"),
          data_dir: Annotated[Path | None, typer.Option("--data", help="a `polar data single` cache folder")] = None,
          n_raw: int = typer.Option(1800, "--n-raw", help="raw placements per pair of the data (a `polar data "
                                    "single` cache under the current key is reused, else generated)"),
          scenarios: str = typer.Option("SESO,NENO", "--scenarios", help="comma-separated: SESO, NENO"),
          models: str = typer.Option("with,without", "--models", help="comma-separated: with, without"),
          tasks: str = typer.Option("", "--tasks", help="comma-separated object/area (default: the paper's 10)"),
          md_path: Annotated[Path | None, typer.Option("--md", help="also write the table as markdown")] = None,
          resume: bool = typer.Option(False, "--resume", help="keep the trials already in OUT.jsonl"),
          candidates: int = typer.Option(0, "--candidates", help="raw candidates drawn on the area per trial "
                                         "(0 = TrialConfig's default)"),
          grasp_candidates: int = typer.Option(-1, "--grasp-candidates",
                                               help="further draws kept when the hand clears them, once the grasp "
                                                    "is known (0 = none; -1 = TrialConfig's default)"),
          time_budget: float = typer.Option(0.0, "--time-budget", help="stop starting trials after this many "
                                            "seconds (0 = no limit)"),
          ) -> None:
    """The paper's robotic experiment: grasp, perceive, score, (simulate), plan, place, verify."""
    from executive.cli.robot_trials import TASKS, TrialConfig, TrialJob, run_trial  # noqa: PLC0415
    from placer_core.evaluation.robot import neno_params  # noqa: PLC0415
    from placer_core.evaluation.robot_summary import PAPER, summarise_trials  # noqa: PLC0415
    from placer_core.evaluation.single import SingleEvalConfig  # noqa: PLC0415
    from placer_core.parallel import LocalExecutor, chunks  # noqa: PLC0415

    t0 = time.perf_counter()
    task_list: list[tuple[str, str]] = []
    for spec in (x.strip() for x in tasks.split(",") if x.strip()):
        obj, sep, area = spec.partition("/")
        if not (obj and sep and area) or "/" in area:
            raise typer.BadParameter(f"{spec!r} is not OBJECT/AREA (e.g. plate/rack1)", param_hint="--tasks")
        task_list.append((obj, area))
    task_list = task_list or list(TASKS)
    scen = [s.strip().upper() for s in scenarios.split(",") if s.strip()]
    mods = [m.strip() for m in models.split(",") if m.strip()]
    if quick:
        task_list, scen, mods, trials = [("plate", "flat")], ["SESO"], ["with"], 1
    for s in scen:
        if s not in ("SESO", "NENO"):
            raise typer.BadParameter(f"--scenarios: unknown {s!r}")
    ex = LocalExecutor(n_jobs=jobs or None, batch_size=1)
    cfg = SingleEvalConfig(seed=seed)
    scorers: dict[tuple[str, str, str, str], Any] = {}
    chosen: dict[str, Any] = {}
    root = ""
    # "with" models: trained on the models' clouds; "without": on partial in-hand clouds
    # (worlds.datasets.single_raw), what the robot featurises when it knows no model
    for m in mods:
        pairs, root = _pair_data(data_dir, n_raw, seed, jobs, raw=m == "without")
        by_key = {(p.object, p.area): p for p in pairs}
        # trained scorers are reused by a rerun on the same data and the same training code (a
        # change of how they are trained, such as the NENO training target, must not reuse old ones)
        cache = Path(root) / f"robot_scorers_{seed}_{m}_{_training_key()}.pkl"
        got: dict[tuple[str, str, str], Any] = {}
        if cache.exists():
            got, chosen_m = pickle.loads(cache.read_bytes())
            chosen.update(chosen_m)
        scen_todo = [s for s in scen if not all((*t, s) in got for t in task_list)]
        if "SESO" in scen_todo:
            for t, est in zip(task_list, ex.map(_seso_job, [(by_key[t], cfg) for t in task_list]), strict=True):
                got[(*t, "SESO")] = est
        if "NENO" in scen_todo:
            # the offline study's choice (inner leave-one-pair-out CV on training splits)
            params = _study("chosen", "neno_shared", "params")
            if params is None:
                params = neno_params(pairs, cfg, ex)
            chosen["neno_shared"] = params
            for t, est in zip(task_list, ex.map(_neno_job, [(t, pairs, params, cfg) for t in task_list]), strict=True):
                got[(*t, "NENO")] = est
        if scen_todo:
            cache.write_bytes(pickle.dumps((got, chosen)))
        scorers.update({(*k, m): v for k, v in got.items()})
    typer.echo(f"trained {len(scorers)} scorers on {root} ({time.perf_counter() - t0:.0f} s)")
    # trial-major order, so a run cut short still covers every task and condition; every outcome is
    # appended to OUT.jsonl as it finishes, and --resume skips the trials already there
    overrides: dict[str, Any] = {}
    if candidates > 0:
        overrides["n_candidates"] = candidates
    if grasp_candidates >= 0:
        overrides["grasp_candidates"] = grasp_candidates
    trial_cfg = TrialConfig.model_validate(overrides)
    jobs_list = [TrialJob(o, a, s, m, seed * 1000 + k, scorers[(o, a, s, m)], trial_cfg)
                 for k in range(trials) for (o, a) in task_list for m in mods for s in scen]
    log = json_out.with_suffix(".jsonl")
    outcomes: list[dict[str, Any]] = []
    if resume and log.exists():
        outcomes = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    have = {(t["object"], t["area"], t["scenario"], t["models"], t["seed"]) for t in outcomes}
    jobs_list = [j for j in jobs_list if (j.object_id, j.area_id, j.scenario, j.models, j.seed) not in have]
    if not resume:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text("")
    t_trials = time.perf_counter()
    for chunk in chunks(jobs_list, max(1, ex.n_jobs)):
        if time_budget and time.perf_counter() - t_trials > time_budget:
            typer.echo(f"time budget of {time_budget:.0f} s spent: {len(jobs_list) - len(outcomes)} trials not run")
            break
        for out in ex.map(run_trial, list(chunk)):
            outcomes.append(out)
            with log.open("a") as fh:
                fh.write(json.dumps(out, default=str) + "\n")
        typer.echo(f"  trials {len(outcomes)} ({time.perf_counter() - t0:.0f} s)")
    result = summarise_trials(outcomes, task_list)
    result["trials"] = outcomes
    result["paper"] = {f"{m}/{s}": v for (m, s), v in PAPER.items()}
    result["config"] = {"trials_per_task_requested": trials, "trials_run": len(outcomes),
                        "seed": seed, "data": root, "scenarios": scen, "models": mods,
                        "tasks": [f"{o}/{a}" for o, a in task_list], "chosen": chosen, "trial": trial_cfg.model_dump(),
                        "seconds": round(time.perf_counter() - t0, 1)}
    emit(result, json_out)
    if md_path is not None:
        md_path.parent.mkdir(parents=True, exist_ok=True)
        md_path.write_text(markdown(result))
    for k, v in result["average"].items():
        typer.echo(f"{k}: R0 {v['R0']}, P_s {v['P_s']:.0f}%, P_p {v['P_p']:.0f}% over {v['trials']} trials; "
                   f"failures {v['failures']}")
    typer.echo(f"wrote {json_out} in {time.perf_counter() - t0:.0f} s")


def markdown(result: dict[str, Any]) -> str:
    """The table of ours vs the paper's (per task and average)."""
    from executive.cli.robot_trials import TASKS  # noqa: PLC0415
    from placer_core.evaluation.robot_summary import PAPER  # noqa: PLC0415

    def f(v: Any, pct: bool) -> str:
        return "-" if v is None else (f"{v:.0f}" if pct else f"{v:.1f}")

    out = ["| models | scenario | metric | " + " | ".join(f"{o}/{a}" for o, a in TASKS) + " | average |",
           "|" + "---|" * (len(TASKS) + 4)]
    rows = {(r["models"], r["scenario"], r["object"], r["area"]): r for r in result["tasks"]}
    for key, avg in result["average"].items():
        m, s = key.split("/")
        for metric in ("R0", "P_s", "P_p", "P_p_settled"):
            pct = metric != "R0"
            # P_p_settled (the rule on the pose after the 2 s) has no paper figure
            paper = PAPER[(m, s)].get(metric, [None] * (len(TASKS) + 1))
            cells = []
            for i, (o, a) in enumerate(TASKS):
                r = rows.get((m, s, o, a))
                cells.append(f"{f(r.get(metric), pct) if r else 'n/a'} / {f(paper[i], pct)}")
            out.append(f"| {m} | {s} | {metric} | " + " | ".join(cells) + f" | {f(avg.get(metric), pct)} / "
                       f"{f(paper[-1], pct)} |")
    return "\n".join(out) + "\n"
