"""`polar`: one CLI, sub-commands registered from one module each."""

from __future__ import annotations

import typer

app = typer.Typer(help="polar-tidy: a POLAR robot that tidies rooms.", no_args_is_help=True,
                  pretty_exceptions_enable=False, add_completion=False)


def _register() -> None:
    from executive.cli import bench, world  # noqa: PLC0415

    app.add_typer(world.app, name="world")
    app.add_typer(bench.app, name="bench")


def main() -> None:
    """Entry point of the `polar` console script."""
    _register()
    app()
