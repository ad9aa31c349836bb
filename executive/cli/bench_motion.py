"""`polar bench motion`: IK and OMPL planning figures for place queries in each scene, JSON out.

For every area with regions of each scene, the robot base is put in front of the area (the
side facing the room, ``standoff`` from the supporting furniture), placements of the scene's
objects are sampled on the area's regions (:func:`worlds.sampling.sampler_for`), and each
becomes a place query: a top-down grasp (palm down, ``grasp_gap`` above the object's top),
IK for place / pre-place / retreat with collision checking against the static map, then an
OMPL path from a ready configuration to pre-place. Optionally each path is re-checked in
pybullet (``getClosestPoints`` of the real robot against the world bodies at 0.01 rad steps).

Register with ``app.command("motion")(bench_motion.motion)`` on the bench typer app.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import typer

from executive.cli.output import emit
from placer_core.geometry import FloatArray, invert_transform, rot_x, rot_z, transform_from, yaw_of
from worlds.scene import Scene

#: hand pointing down with its closing axis across the base's forward direction
PALM_DOWN: FloatArray = rot_x(np.pi) @ rot_z(np.pi / 2)


def base_pose_in_front(scene: Scene, area_id: str, standoff: float = 0.08) -> FloatArray:
    """(4, 4) ``world2base`` facing ``area_id`` from its most open side.

    The side is the one of the area's four horizontal axes with the most room to the walls;
    the base's front edge stops ``standoff`` m before the footprint of the area (or of the
    furniture it stands on).
    """
    area = scene.area(area_id)
    foot = scene.area(area.on).footprint_world() if area.on else area.footprint_world()
    centre = area.world2area[:2, 3]
    hx, hy = scene.room.size[0] / 2, scene.room.size[1] / 2
    best: tuple[float, FloatArray] | None = None
    for k in range(4):
        ang = yaw_of(area.world2area) + k * np.pi / 2
        d = np.array([np.cos(ang), np.sin(ang)])
        free = min((hx - np.sign(d[0]) * centre[0]) / abs(d[0]) if abs(d[0]) > 1e-6 else np.inf,
                   (hy - np.sign(d[1]) * centre[1]) / abs(d[1]) if abs(d[1]) > 1e-6 else np.inf)
        if best is None or free > best[0]:
            best = (float(free), d)
    assert best is not None
    d = best[1]
    half = float(np.max((foot - centre) @ d))
    pos = centre + d * (half + standoff + 0.325)
    yaw = float(np.arctan2(-d[1], -d[0]))
    return transform_from(rot_z(yaw), (pos[0], pos[1], 0.0))


def top_grasp(world2obj: FloatArray, top_above_centre: float, yaw: float, grasp_gap: float = 0.01,
              pitch: float = 0.0) -> FloatArray:
    """(4, 4) ``hand2obj`` of a grasp from above ``grasp_gap`` over the object's top.

    The palm points down, its closing axis across the direction ``yaw`` (world), tilted by
    ``pitch`` rad so the fingers point away from the robot (a low shoulder reaches high
    targets only with a tilted hand).
    """
    R = rot_z(yaw) @ rot_y_(pitch) @ PALM_DOWN
    top = world2obj[:3, 3] + np.array([0.0, 0.0, top_above_centre])
    w2h = transform_from(R, top - R[:, 2] * grasp_gap)
    return invert_transform(w2h) @ world2obj


def rot_y_(a: float) -> FloatArray:
    """Rotation about +y by ``a`` (pitches a palm-down hand's fingers towards +x)."""
    from placer_core.geometry import rot_y  # noqa: PLC0415

    return rot_y(-a)


def _ready_q() -> FloatArray:
    from worlds.robot.kinematics import ik  # noqa: PLC0415
    from worlds.robot.urdf import base2shoulder, flange2hand  # noqa: PLC0415

    T = transform_from(PALM_DOWN, (base2shoulder()[0, 3] + 0.40, 0.0, 1.05))
    r = ik(invert_transform(base2shoulder()) @ T, np.array([0.0, 0.6, 0.0, 1.6, 0.0, 0.9, 0.0]),
           flange2tool=flange2hand())
    return r.q


def _bullet_path_free(client: Any, robot: Any, bodies: list[int], path: FloatArray, links: list[int]) -> bool:
    from skills.motion.ompl_adapter import dense_path  # noqa: PLC0415

    idx = [robot.joints.joint[f"wam_j{i}"] for i in range(1, 8)]
    for q in dense_path(path, 0.01):
        for j, v in zip(idx, q, strict=True):
            client.resetJointState(robot.body, j, float(v))
        for b in bodies:
            for link in links:
                if any(c[8] < 0.0 for c in client.getClosestPoints(robot.body, b, 0.0, linkIndexA=link)):
                    return False
    return True


def run_motion_bench(scenes: list[str], per_area: int, planner: str, time_limit: float, seed: int,
                     bullet_check: bool, max_checks: int | None = 20_000) -> dict[str, Any]:
    """The benchmark as a dict (see :func:`motion`)."""
    from skills.goals import Placement, PlanGoal  # noqa: PLC0415
    from skills.plan import MotionScene, PlanConfig, PlanSkill  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.polar import PolarRobot  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    q_ready = _ready_q()
    out_scenes: list[dict[str, Any]] = []
    all_rows: list[dict[str, Any]] = []
    for name in scenes:
        scene = load_scene(name)
        client = BulletClient()
        room = build_room(client, scene, seed=seed, objects=False, visual=False)
        obstacles = [(s.shape, s.world2shape) for s in room.static_geometry()]
        robot = PolarRobot(client)
        links = [robot.joints.link[n] for n in (*(f"wam_link{i}" for i in range(1, 8)), "wam_flange")]
        rows: list[dict[str, Any]] = []
        for area in scene.areas:
            if not area.model.regions:
                continue
            w2b_area = base_pose_in_front(scene, area.id)
            models = list({o.model.id: o.model for o in scene.objects}.values()) or []
            done = 0
            for attempt in range(per_area * 4):
                if done >= per_area or not models:
                    break
                obj = models[int(rng.integers(len(models)))]
                cands = sampler_for(obj, area.model, area.world2area, seed=int(rng.integers(1 << 30))).sample(8, rng)
                if not len(cands):
                    continue
                w2o = cands.world2obj[0]
                # base in front of the target: slide along the area's side to face it
                w2b = w2b_area.copy()
                side = w2b[:3, 1]
                w2b[:3, 3] += side * float(np.dot(w2o[:3, 3] - w2b[:3, 3], side))
                for jn, v in zip(("base_x", "base_y", "base_yaw"),
                                 (w2b[0, 3], w2b[1, 3], yaw_of(w2b)), strict=True):
                    client.resetJointState(robot.body, robot.joints.joint[jn], float(v))
                robot.base.reset_odometry(w2b)
                robot.arm.reset(q_ready)
                top = float(np.max((obj.shape.mesh().vertices @ w2o[:3, :3].T)[:, 2]))
                yaw = yaw_of(w2b)
                pl = Placement(f"{obj.id}@{area.id}#{attempt}", obj.id, area.id, world2obj=w2o)
                t0 = time.perf_counter()
                for pitch in (0.0, 0.6, 1.0):   # grasp variants, palm down first
                    motion_scene = MotionScene(obstacles, (obj.shape, top_grasp(w2o, top, yaw, pitch=pitch)),
                                               (0.2, 0.2, 0.2))

                    def scene_fn(_goal: PlanGoal, ms: MotionScene = motion_scene) -> MotionScene:
                        return ms

                    skill = PlanSkill(robot, scene_fn, PlanConfig(seed=seed, ik_restarts=6))
                    skill.start(PlanGoal(obj.id, pl, planner=planner, time_limit_s=time_limit, max_checks=max_checks))
                    res = skill.step()
                    while not res.done:
                        res = skill.step()
                    if res.ok or (res.reason is not None and res.reason.value not in ("no_ik", "collision")):
                        break
                row: dict[str, Any] = {"scene": name, "area": area.id, "object": obj.id, "ok": res.ok,
                                       "msg": res.message,
                                       "reason": None if res.reason is None else res.reason.value,
                                       "total_s": time.perf_counter() - t0,
                                       "ik_s": res.data.get("ik_s"), "plan_s": res.data.get("plan_s"),
                                       "path_length": res.data.get("path_length"),
                                       "ik_ok": res.ok or (res.reason is not None and res.reason.value not in
                                                           ("no_ik", "collision", "unreachable"))}
                if res.ok and bullet_check:
                    plan = res.data["trajectory"]
                    path = np.concatenate([plan.transit.waypoints, plan.descent.waypoints[1:]])
                    row["bullet_free"] = _bullet_path_free(client, robot, [s.body for s in room.static_geometry()],
                                                           path, links)
                    robot.arm.reset(q_ready)
                rows.append(row)
                done += 1
        client.close()
        out_scenes.append(_summary(rows) | {"scene": name})
        all_rows.extend(rows)
    return {"planner": planner, "time_limit_s": time_limit, "max_checks": max_checks, "seed": seed,
            "per_area": per_area, "scenes": out_scenes, "total": _summary(all_rows),
            "failures": {r["reason"]: sum(1 for x in all_rows if x["reason"] == r["reason"])
                         for r in all_rows if r["reason"]}}


def _summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    ik_ok = [r for r in rows if r["ik_ok"]]
    ok = [r for r in rows if r["ok"]]
    med = (lambda xs: float(np.median(xs)) if xs else None)  # noqa: E731
    out: dict[str, Any] = {
        "queries": n,
        "ik_success_rate": len(ik_ok) / n if n else None,
        "ik_median_s": med([r["ik_s"] for r in rows if r["ik_s"] is not None]),
        "plan_success_rate": len(ok) / len(ik_ok) if ik_ok else None,
        "plan_median_s": med([r["plan_s"] for r in ok if r["plan_s"] is not None]),
        "success_rate": len(ok) / n if n else None,
        "median_total_s": med([r["total_s"] for r in ok]),
        "median_path_length_rad": med([r["path_length"] for r in ok if r["path_length"] is not None]),
    }
    checked = [r for r in ok if "bullet_free" in r]
    if checked:
        out["bullet_free_rate"] = sum(bool(r["bullet_free"]) for r in checked) / len(checked)
    return out


def motion(scenes: str = typer.Option("table-small,dish-rack,dish-racks,stemware-holder,pen-holder,bookshelf,"
                                      "closet-rod,fridge", help="comma-separated scene names"),
           per_area: int = typer.Option(5, "--per-area", help="place queries per area"),
           planner: str = typer.Option("RRTConnect", help="OMPL planner"),
           time_limit: float = typer.Option(20.0, "--time-limit", help="planner wall-clock backstop, s"),
           max_checks: int = typer.Option(20_000, "--max-checks",
                                          help="validity checks per plan (the planner's work budget; 0: none)"),
           seed: int = typer.Option(0, help="seed of the placements, IK restarts and OMPL"),
           bullet_check: bool = typer.Option(True, "--bullet-check/--no-bullet-check",
                                             help="re-check each path in pybullet at 0.01 rad"),
           json_out: bool = typer.Option(False, "--json", help="print JSON only")) -> None:
    """IK success and time, OMPL planning success and median time, path length, per scene."""
    out = run_motion_bench([s.strip() for s in scenes.split(",") if s.strip()], per_area, planner, time_limit, seed,
                           bullet_check, max_checks or None)
    if json_out:
        emit(out)
        return
    for s in out["scenes"]:
        typer.echo(f"{s['scene']:>16}: {s['queries']} queries, IK {s['ik_success_rate']}, plan "
                   f"{s['plan_success_rate']}, median plan {s['plan_median_s']} s")


__all__ = ["base_pose_in_front", "motion", "run_motion_bench", "top_grasp"]
