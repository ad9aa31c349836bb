"""`polar`: one CLI, sub-commands registered from one module each."""

from __future__ import annotations

import os
import sys

import typer

app = typer.Typer(help="polar-tidy: a POLAR robot that tidies rooms.", no_args_is_help=True,
                  pretty_exceptions_enable=False, add_completion=False)


def _register() -> None:
    from executive.cli import (  # noqa: PLC0415
        bench,
        bench_grasp,
        bench_motion,
        bench_navigate,
        bt,
        data,
        eval_multi,
        eval_perception,
        eval_raw,
        eval_robot,
        evaluate,
        tidy,
        world,
    )

    # commands that live in their own modules join their sub-apps here
    bench.app.command("grasp")(bench_grasp.grasp)
    bench.app.command("motion")(bench_motion.motion)
    bench.app.command("navigate")(bench_navigate.navigate)
    evaluate.app.command("stability-raw")(eval_raw.stability_raw)
    evaluate.app.command("perception")(eval_perception.perception)
    evaluate.app.command("robot")(eval_robot.robot)
    evaluate.app.command("multi-area")(eval_multi.multi_area)
    evaluate.app.command("scenes")(eval_multi.scenes)
    bench.app.command("strategy")(eval_multi.bench_strategy)

    app.command("tidy")(tidy.tidy)
    app.add_typer(world.app, name="world")
    app.add_typer(bench.app, name="bench")
    app.add_typer(data.app, name="data")
    app.add_typer(evaluate.app, name="eval")
    app.add_typer(bt.app, name="bt")


def main() -> None:
    """Entry point of the `polar` console script.

    Runs under a fixed ``PYTHONHASHSEED``: with Python's per-process random string hashing,
    the iteration order of sets of object and area ids changes between runs, and a mission
    replayed from the same seed took another course (measured: tidy-mini's event logs parted
    at tick 278 of 375). The hash seed is read only at interpreter start, so the script
    re-executes itself once with it set.
    """
    if os.environ.get("PYTHONHASHSEED") is None:
        os.environ["PYTHONHASHSEED"] = "0"
        os.execv(sys.executable, [sys.executable, "-m", "executive.cli.main", *sys.argv[1:]])
    _register()
    app(prog_name="polar")


if __name__ == "__main__":
    main()
