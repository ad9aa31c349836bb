"""`polar world ...`: the library, the scenes, pictures and Kinect clouds."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import typer

from executive.cli.output import emit

if TYPE_CHECKING:
    from worlds.bullet.client import BulletClient
    from worlds.bullet.polar import PolarRobot
    from worlds.bullet.room import Room
    from worlds.scene import Scene

app = typer.Typer(help="The simulated world: objects, areas, scenes.", no_args_is_help=True)


@app.command("list")
def list_cmd(json_out: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List every object model, placing area and scene."""
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415
    from worlds.scene import list_scenes, load_scene  # noqa: PLC0415

    objects = [{"id": o.id, "category": o.category, "single": o.single, "mass": round(o.mass, 4),
                "extents": [round(float(e), 4) for e in o.shape.extents()], "parts": len(o.shape.parts),
                "source": o.source} for o in all_objects().values()]
    areas = [{"id": a.id, "type": a.type, "single": a.single, "regions": len(a.regions),
              "height": round(a.height(), 3), "parts": len(a.shape.parts)} for a in all_areas().values()]
    scenes = []
    for name in list_scenes():
        s = load_scene(name)
        scenes.append({"id": name, "n_areas": s.n_areas, "n_objects": s.n_objects})
    data = {"objects": objects, "areas": areas, "scenes": scenes}
    if json_out:
        emit(data)
        return
    typer.echo(f"{len(objects)} objects, {len(areas)} areas, {len(scenes)} scenes")
    for row in scenes:
        typer.echo(f"  {row['id']:18s} {row['n_areas']:3d} areas {row['n_objects']:3d} objects")


def _build(scene_name: str, seed: int, visual: bool = True) -> tuple[Scene, BulletClient, Room, PolarRobot]:
    # The composition root: the only place the concrete pybullet world is built.
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    scene = load_scene(scene_name)
    client = BulletClient()
    room = build_room(client, scene, seed, visual=visual)
    robot = PolarRobot(client, scene.world2robot(), PolarConfig(seed=seed))
    return scene, client, room, robot


@app.command("show")
def show(scene: str = typer.Argument(..., help="scene name or YAML file"),
         out: Path = typer.Option(..., "--out", help="PNG file to write"),
         seed: int = typer.Option(0, help="scatter seed"),
         width: int = typer.Option(1024), height: int = typer.Option(768)) -> None:
    """Render the scene (robot included) to a PNG."""
    from worlds.bullet.render import overview, save_png  # noqa: PLC0415

    sc, client, _, _ = _build(scene, seed)
    try:
        save_png(overview(client, sc.room.size, width, height), out)
    finally:
        client.close()
    typer.echo(f"wrote {out}")


@app.command("cloud")
def cloud(scene: str = typer.Argument(..., help="scene name or YAML file"),
          out: Path = typer.Option(..., "--out", help="PLY file to write"),
          seed: int = typer.Option(0, help="scatter and sensor-noise seed"),
          target: str = typer.Option("scatter", help="where the Kinect looks: 'scatter' or an area id")) -> None:
    """Write what the robot's Kinect sees (world-frame coloured cloud) to a PLY file."""
    import open3d as o3d  # noqa: PLC0415

    sc, client, _, robot = _build(scene, seed)
    try:
        if target == "scatter":
            s = sc.scatter
            c = s.rect.mean(axis=0)
            point = (s.world2surface @ np.array([c[0], c[1], 0.0, 1.0]))[:3]
        else:
            point = sc.area(target).world2area[:3, 3] + np.array([0, 0, sc.area(target).model.height() / 2])
        robot.camera.look_at(point)
        robot.wait(2.0, arm=False, head=True)
        frame = robot.camera.capture()
    finally:
        client.close()
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(frame.points))
    pc.colors = o3d.utility.Vector3dVector(frame.colors)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not o3d.io.write_point_cloud(out, pc):
        raise typer.BadParameter(f"could not write {out}")
    typer.echo(f"wrote {out}: {len(frame.points)} points seen from the robot's Kinect")


@app.command("sheet")
def sheet(kind: str = typer.Argument(..., help="'objects' or 'areas'"),
          out: Path = typer.Option(..., "--out", help="PNG file to write"),
          tile: int = typer.Option(200, help="tile size in pixels")) -> None:
    """A contact sheet of every object model or every placing area."""
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.render import contact_sheet, render_shape  # noqa: PLC0415
    from worlds.library.areas import all_areas  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415

    if kind == "objects":
        items = [(o.id, o.shape, o.category or "?") for o in all_objects().values()]
    elif kind == "areas":
        items = [(a.id, a.shape, a.type) for a in all_areas().values()]
    else:
        raise typer.BadParameter(f"kind: expected 'objects' or 'areas', got {kind!r}")
    with BulletClient() as client:
        tiles = [render_shape(client, shape, tile) for _, shape, _ in items]
    contact_sheet(tiles, [f"{i}\n({c})" for i, _, c in items], out, cols=10 if kind == "objects" else 8)
    typer.echo(f"wrote {out}: {len(items)} {kind}")
