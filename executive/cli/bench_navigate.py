"""`polar bench navigate --json`: base planning and navigation over random goals in the paper scenes.

Per scene: the footprint map from the static geometry, random free goal poses; for each goal
the SE(2) plan (time, length, success) and, with ``--drive``, the full navigate skill in
pybullet (final pose error before and after re-localisation, against the true pose: scoring).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import typer

from executive.cli.output import emit
from placer_core.geometry import FloatArray, yaw_of


def navigate(goals: int = typer.Option(5, help="random goals per scene"),
             scenes: str = typer.Option("", help="comma-separated scenes (default: all)"),
             drive: int = typer.Option(1, help="goals per scene also driven in pybullet (0 = plan only)"),
             seed: int = typer.Option(0, help="seed"),
             json_out: bool = typer.Option(False, "--json", help="print JSON only")) -> None:
    """Planning time, path length, success and final pose error before/after re-localisation."""
    from skills.goals import NavigateGoal  # noqa: PLC0415
    from skills.localise import LocaliseSkill, room_map_from_geometry  # noqa: PLC0415
    from skills.navigate import NavigateSkill  # noqa: PLC0415
    from skills.navigation import FootprintMap, plan_se2  # noqa: PLC0415
    from skills.navigation.reach import se2_matrix  # noqa: PLC0415
    from skills.perception.localisation import pose_error  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.scene import list_scenes, load_scene  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    names = [s for s in scenes.split(",") if s] or list_scenes()
    rows: list[dict[str, Any]] = []
    for name in names:
        scene = load_scene(name)
        with BulletClient() as c:
            room = build_room(c, scene, seed)
            sx, sy = scene.room.size
            b = np.array([[-sx / 2, -sy / 2], [sx / 2, sy / 2]])
            pieces = [(p.shape, p.world2shape) for p in room.static]
            fmap = FootprintMap.from_geometry(pieces, b)
            start = np.array(scene.robot_pose)
            picked: list[FloatArray] = []
            while len(picked) < goals:
                g = np.array([rng.uniform(*b[:, 0]), rng.uniform(*b[:, 1]), rng.uniform(-np.pi, np.pi)])
                if fmap.is_free(g, 0.015):
                    picked.append(g)
            robot = nav = None
            for k, g in enumerate(picked):
                res = plan_se2(fmap, start, g)
                row: dict[str, Any] = {"scene": name, "plan_ok": res.ok, "plan_status": res.status,
                                       "plan_ms": 1000 * res.seconds, "path_length_m": res.length_m}
                if k < drive and res.ok:
                    if robot is None:
                        robot = PolarRobot(c, scene.world2robot(),
                                           PolarConfig(seed=seed, kinect=KinectConfig(resolution_scale=0.5)))
                        nav = NavigateSkill(robot, fmap, LocaliseSkill(robot, room_map_from_geometry(pieces, b)))
                    assert nav is not None
                    goal = se2_matrix(g)
                    nav.config.relocalise = False
                    t0 = time.perf_counter()
                    nav.start(NavigateGoal(world2base_target=goal))
                    while not (r := nav.step()).done:
                        pass
                    before = pose_error(goal, robot.true_world2base())  # GROUND TRUTH: scoring only
                    nav.config.relocalise = True
                    nav.start(NavigateGoal(world2base_target=goal))
                    while not (r := nav.step()).done:
                        pass
                    after = pose_error(goal, robot.true_world2base())
                    row.update(drive_ok=r.ok, reason=r.reason.value if r.reason else None,
                               err_before_m=before[0], err_before_deg=before[1], err_after_m=after[0],
                               err_after_deg=after[1], corrections=r.data.get("corrections"),
                               drive_wall_s=time.perf_counter() - t0)
                    start = np.array([robot.base.odometry()[0, 3], robot.base.odometry()[1, 3],
                                      yaw_of(robot.base.odometry())])
                rows.append(row)

    def med(key: str) -> float | None:
        v = [r[key] for r in rows if r.get(key) is not None]
        return float(np.median(v)) if v else None

    def fmt(v: float | None, spec: str) -> str:
        return "n/a" if v is None else format(v, spec)

    plan_rate = float(np.mean([r["plan_ok"] for r in rows])) if rows else None
    out: dict[str, Any] = {"n_goals": len(rows), "plan_success_rate": plan_rate,
                           "median_plan_ms": med("plan_ms"), "median_path_length_m": med("path_length_m"),
                           "drives": sum("drive_ok" in r for r in rows),
                           "drive_success_rate": float(np.mean([r["drive_ok"] for r in rows if "drive_ok" in r]))
                           if any("drive_ok" in r for r in rows) else None,
                           "median_err_before_m": med("err_before_m"), "median_err_after_m": med("err_after_m"),
                           "median_err_after_deg": med("err_after_deg"), "rows": rows, "seed": seed}
    emit(out) if json_out else typer.echo(
        f"{len(rows)} goals: plan {fmt(None if plan_rate is None else 100 * plan_rate, '.0f')}% in "
        f"{fmt(out['median_plan_ms'], '.0f')} ms median; error {fmt(out['median_err_before_m'], '.3f')} m -> "
        f"{fmt(out['median_err_after_m'], '.3f')} m after re-localisation")


__all__ = ["navigate"]
