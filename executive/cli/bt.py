"""`polar bt ...`: the behaviour tree, rendered without a simulator."""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(help="Behaviour trees.", no_args_is_help=True)


@app.command("show")
def show(mission: str = typer.Argument(None, help="mission YAML (default: the tidy-room tree)"),
         out: Path = typer.Option(..., "--out", help="tree.dot, tree.txt or tree.png/svg (needs graphviz)")) -> None:
    """Render the tree of a mission (or the default tidy tree) to a file."""
    from executive.mission import MissionError  # noqa: PLC0415
    from executive.render import RenderError, show_tree  # noqa: PLC0415

    try:
        show_tree(mission, out)
    except (MissionError, RenderError) as e:
        typer.echo(f"error: {e}", err=True)
        raise typer.Exit(2) from e
    typer.echo(f"wrote {out}")
