"""`polar bench grasp --json`: how often each object's predefined grasps pick it up, in pybullet.

The grasp is what limits whole-room tidying (office-1 seed 0 at 91b6aaa: 21 re-grasps, 11
closes on nothing and 9 slips, one object placed), so this measures the grasp alone: each
object of the chosen scenes, resting on the floor as the scene starts it (its rest
orientation, a random yaw), grasped by the grasp skill from the stowed arm (no obstacles
planned around, no recognition). Where the robot stands (``--approach``):

- ``navigate`` (default): the object lies 1.2-1.6 m from the robot's start in a free 4 x 4 m
  room; the navigate skill stows the arm, chooses the base pose (reach and, by default, the
  camera's line of sight), plans and drives there (no re-localisation), as in the tidy;
- ``front``: the robot stays at the origin and the object lies 0.55-0.75 m ahead of it, within
  10 cm of the centre line (where the arm's shoulder hides the floor from the head camera).

Two modes of what the robot knows:

- ``model``: the robot knows the object's library model; its belief is the true pose moved
  2 cm sideways (perception refines it from the close view, as in the tidy);
- ``box``: the object is unmodelled, known only as the box around its cloud. The cloud is the
  model's surface sampled above the floor (not a Kinect capture), so this measures the box
  grasps, not perception;
- ``kinect``: unmodelled too, but its cloud is what the tidy's survey has of it: the segment
  skill's sweep of Kinect frames from the robot's start (the object within 60 deg of ahead),
  segmented as that skill does
  (:func:`skills.perception.segmentation.segment_scene`, the largest object segment); so
  this measures the box grasps of an unrecognised object as the tidy makes them (office-1 seed
  0 at fc11de4: all 11 objects given up ``no_grasp`` were unrecognised);
- ``recognise``: as ``kinect``, and the grasp's close view is registered against the library
  of every categorised model as the tidy does it (:func:`skills.close_recognition.recognise_close`:
  the close view alone when big enough, fused with the start's segment, the free-space test):
  a model it believes is grasped at its registered pose, otherwise the box. The row says which
  model (``recognised_as``); ``recognised_right`` whether it is the object's own (scoring only).

Ground truth places the objects and scores the trials (lifted: still held, its centre 5 cm
higher than it rested); it is never the robot's input beyond the belief built from it here.
A trial is an item of the executor seam (``placer_core.parallel``): one pybullet client each.
"""

from __future__ import annotations

import functools
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import typer

from executive.cli.output import emit

#: the scenes whose objects the tidy meets (every paper scene and the small test scenes)
DEFAULT_SCENES = "office-1,office-2,office-3,apt-1,apt-2,tidy-small"
MAX_TICKS = 2000       # grasp skill steps per trial (24 physics steps each: 200 s simulated)
EXTRA_HOLD_S = 2.0     # held this much longer after success (slips during transport show up)


def grasp_trial(item: dict[str, Any]) -> dict[str, Any]:
    """One trial: ``item`` = {scene, object, mode, approach, seed}; returns the row of the JSON ``trials``."""
    from placer_core.geometry import rot_z, transform_points  # noqa: PLC0415
    from placer_core.shapes import Shape, box  # noqa: PLC0415
    from skills.goals import GraspGoal, NavigateGoal  # noqa: PLC0415
    from skills.grasp import GraspSkill  # noqa: PLC0415
    from skills.infer import box_geometry  # noqa: PLC0415
    from skills.navigate import NavigateConfig, NavigateSkill  # noqa: PLC0415
    from skills.navigation import FootprintMap  # noqa: PLC0415
    from skills.navigation.reach_table import load_reach_table  # noqa: PLC0415
    from skills.perception.clouds import upright_box_pose  # noqa: PLC0415
    from skills.plan import MotionScene  # noqa: PLC0415
    from skills.stow import StowGoal, StowSkill  # noqa: PLC0415
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.sleeping import enable_sleeping  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    scene = load_scene(item["scene"])
    so = next(o for o in scene.objects if o.id == item["object"])
    model = so.model
    rng = np.random.default_rng(item["seed"])
    t0 = time.perf_counter()
    with BulletClient() as c:
        robot = PolarRobot(c, config=PolarConfig(kinect=KinectConfig(resolution_scale=0.5),
                                                 seed=int(item["seed"])))
        floor = np.eye(4)
        floor[2, 3] = -0.05
        create_body(c, Shape((box((4.0, 4.0, 0.1)),)), 0.0, floor)
        yaw = rng.uniform(-np.pi, np.pi)
        W = np.eye(4)
        W[:3, :3] = rot_z(yaw) @ so.rest
        verts = np.concatenate([p.mesh().vertices for p in model.shape.parts])
        if "at" in item:   # a given floor point (x, y) with the robot at the origin (tests, studies)
            W[:3, 3] = (float(item["at"][0]), float(item["at"][1]), 0.0)
        elif item["approach"] == "front":
            W[:3, 3] = (rng.uniform(0.55, 0.75), rng.uniform(-0.1, 0.1), 0.0)
        else:
            dist, a = rng.uniform(1.2, 1.6), rng.uniform(-np.pi, np.pi)
            if item["mode"] in ("kinect", "recognise"):   # within the start sweep's sight (pans up to 75 deg)
                a /= 3.0
            W[:3, 3] = (dist * np.cos(a), dist * np.sin(a), 0.0)
        W[2, 3] = 0.002 - float((verts @ W[:3, :3].T)[:, 2].min())
        body, com = create_body(c, model.shape, model.mass, W, model.friction)
        robot.sim_step(240)
        enable_sleeping(c, [body])   # as polar tidy's room does
        seen = _start_view(robot) if item["mode"] in ("kinect", "recognise") else None
        nav_row: dict[str, Any] = {}

        def row(**outcome: Any) -> dict[str, Any]:
            """The trial's row of the JSON ``trials``: what was tried, the navigation, ``outcome``."""
            return {"scene": item["scene"], "object": so.id, "model": model.id, "category": model.category,
                    "mode": item["mode"], "approach": item["approach"], "seed": item["seed"], **nav_row, **outcome,
                    "extents_m": [round(float(x), 3) for x in model.shape.extents()],
                    "sim_s": round(robot.time(), 2), "wall_s": round(time.perf_counter() - t0, 2)}
        if item["approach"] == "front" or "at" in item:   # stowed, as the tidy grasps
            stow = StowSkill(robot, MotionScene)
            stow.start(StowGoal())
            for _ in range(MAX_TICKS):
                if stow.step().done:
                    break
        else:
            fmap = FootprintMap.from_geometry([], np.array([[-2.0, -2.0], [2.0, 2.0]]))
            nav = NavigateSkill(robot, fmap, None, stow=StowSkill(robot, MotionScene),
                                config=NavigateConfig(relocalise=False, see_target=item.get("see", True)),
                                reach_table=load_reach_table())
            nav.start(NavigateGoal(target=(float(W[0, 3]), float(W[1, 3]), float(W[2, 3]))))
            for _ in range(MAX_TICKS):
                nres = nav.step()
                if nres.done:
                    break
            base = robot.true_world2base()   # scoring only: where the base stopped
            o = np.linalg.inv(base) @ np.append(W[:3, 3], 1.0)
            nav_row = {"navigate": _why(nres),
                       "object_distance_m": round(float(np.hypot(o[0], o[1])), 3),
                       "object_bearing_deg": round(float(np.degrees(np.arctan2(o[1], o[0]))), 1)}
            if not nres.ok:
                return row(ok=False, reason="navigate_" + _why(nres), message=nres.message, grasp=None,
                           held_after_s=False, lifted=False, ticks=0)
        rest = body_pose(c, body, com)   # ground truth: the belief is built from it, then scored
        if item["mode"] in ("kinect", "recognise"):
            if seen is None:
                return row(ok=False, reason="not_segmented", message="no object segment in the start view",
                           grasp=None, held_after_s=False, lifted=False, ticks=0)
            belief = upright_box_pose(seen)
            known = box_geometry(f"{model.id}-box", belief, seen, support_z=0.0)
        elif item["mode"] == "model":
            belief = rest.copy()
            a = rng.uniform(-np.pi, np.pi)
            belief[:2, 3] += 0.02 * np.array([np.cos(a), np.sin(a)])
            known = model
        else:
            pts = transform_points(rest, model.shape.sample_surface(3000, rng)[0])
            pts = pts[pts[:, 2] > 0.004]   # what a camera could see of it: not its underside
            belief = upright_box_pose(pts)
            known = box_geometry(f"{model.id}-box", belief, pts, support_z=0.0)
        recognised: dict[str, Any] = {}
        if item["mode"] == "recognise":
            recognise = _close_recogniser(robot, seen, belief, recognised)
            sk = GraspSkill(robot, lambda _o: recognised.get("model", known),
                            lambda _o: recognised.get("world2obj", belief), recognise=recognise)
        else:
            sk = GraspSkill(robot, lambda _o: known, lambda _o: belief)
        sk.start(GraspGoal(so.id))
        res, ticks = None, 0
        for ticks in range(1, MAX_TICKS + 1):   # noqa: B007 - the count is reported
            r = sk.step()
            if r.done:
                res = r
                break
        held_after = False
        if res is not None and res.ok:
            robot.sim_step(int(EXTRA_HOLD_S * 240))
            held_after = bool(robot.hand.state().holding)
        end = body_pose(c, body, com)
        lifted = bool(robot.hand.state().holding) and bool(end[2, 3] - rest[2, 3] > 0.05)
        if item["mode"] == "recognise":
            nav_row["recognised_as"] = recognised.get("id")
            nav_row["recognised_right"] = recognised.get("id") == model.id
            nav_row["close_points"] = recognised.get("points", 0)
        return row(ok=bool(res is not None and res.ok), reason="timeout" if res is None else _why(res),
                   message="" if res is None else res.message,
                   grasp=None if res is None else (res.data.get("grasp") if res.ok else None),
                   held_after_s=held_after, lifted=lifted and held_after, ticks=ticks)


def _close_recogniser(robot: Any, seen: Any, belief: Any, out: dict[str, Any]) -> Any:
    """The grasp skill's ``recognise`` callback for the ``recognise`` mode; a believed model goes into ``out``.

    As the tidy's (:func:`skills.registry.build_skills`) in a bare room: the robot's own points
    dropped, the object cropped around its believed centre, the close view alone / fused with the
    start's segment / the segment alone registered, the free-space test in the close frame.
    """
    from skills.close_recognition import close_view_points, recognise_close  # noqa: PLC0415
    from skills.registry import SkillSettings  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415

    library = _library()
    models = {k: v for k, v in all_objects().items() if v.category is not None}

    def recognise(_oid: str, view: Any, colors: Any, frame: Any) -> bool:
        pts, _, _ = close_view_points(robot, view, colors, belief[:3, 3], SkillSettings().self_margin)
        obs, _ = recognise_close(pts, seen, False, library, set(), frame, support_z=0.0)   # on the floor
        out["points"] = len(pts)
        if obs is None or obs.model_id is None:
            return False
        out.update(id=obs.model_id, model=models[obs.model_id], world2obj=obs.hand2obj)   # "hand" = world here
        return True
    return recognise


@functools.cache
def _library() -> Any:
    """The tidy's model library (every categorised model), built once per process."""
    from executive.cli.tidy import model_library  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415

    return model_library({k: v for k, v in all_objects().items() if v.category is not None})


def _start_view(robot: Any, settle_steps: int = 120) -> Any:
    """(N, 3) world points of the object segment the robot's start sweep shows, or None.

    The head sweeps the segment skill's views (:class:`skills.segment.SegmentConfig`), the
    frames are fused and segmented as that skill does (points near the base dropped, the
    sensor origin given); the largest object segment.
    """
    from placer_core.geometry import invert_transform, transform_points  # noqa: PLC0415
    from skills.perception.segmentation import segment_scene  # noqa: PLC0415
    from skills.segment import SegmentConfig  # noqa: PLC0415

    cfg = SegmentConfig()
    clouds, colors, origins = [], [], []
    for tilt in cfg.tilts_deg:
        for pan in cfg.pans_deg:
            robot.camera.set_pan_tilt(float(np.radians(pan)), float(np.radians(tilt)))
            robot.sim_step(settle_steps)
            frame = robot.camera.capture()
            clouds.append(frame.points)
            colors.append(frame.colors)
            origins.append(np.asarray(frame.world2camera, dtype=np.float64)[:3, 3])
    P, C = np.concatenate(clouds), np.concatenate(colors)
    local = transform_points(invert_transform(robot.base.odometry()), P)
    keep = np.hypot(local[:, 0], local[:, 1]) > cfg.robot_radius
    seg = segment_scene(P[keep], origin=np.mean(origins, axis=0), colors=C[keep])
    objects = [s for s in seg.objects if len(s.points) >= cfg.min_object_points]
    if not objects:
        return None
    return max(objects, key=lambda s: len(s.points)).points


def _why(res: Any) -> str:
    """'ok' or the failure reason's name."""
    return "ok" if res.ok else (res.reason.value if res.reason is not None else "failed")


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per mode: lifted fraction overall and per category, and the failure reasons."""
    out: dict[str, Any] = {}
    for mode in sorted({r["mode"] for r in rows}):
        rs = [r for r in rows if r["mode"] == mode]
        cats: dict[str, list[bool]] = defaultdict(list)
        for r in rs:
            cats[r["category"] or "?"].append(r["lifted"])
        out[mode] = {"trials": len(rs), "lifted": sum(r["lifted"] for r in rs),
                     "lifted_rate": float(np.mean([r["lifted"] for r in rs])) if rs else 0.0,
                     "per_category": {k: {"trials": len(v), "lifted_rate": float(np.mean(v))}
                                      for k, v in sorted(cats.items())},
                     "reasons": dict(Counter(r["reason"] if not r["ok"] or r["lifted"] else "dropped_after"
                                             for r in rs if not r["lifted"])),
                     "median_sim_s": float(np.median([r["sim_s"] for r in rs])) if rs else 0.0}
        if mode == "recognise":   # how often the close view named a model, and the object's own
            named = [r for r in rs if r.get("recognised_as")]
            out[mode]["recognised"] = len(named)
            out[mode]["recognised_right"] = sum(bool(r.get("recognised_right")) for r in rs)
    return out


def markdown(result: dict[str, Any]) -> str:
    """The bench's JSON as a markdown report: lifted per category and mode, failure reasons."""
    summ = result["summary"]
    modes = sorted(summ)
    cats = sorted({c for m in modes for c in summ[m]["per_category"]})
    lines = ["# Grasp benchmark (`polar bench grasp`)", "",
             f"Command: `{result['command']} --approach {result['approach']} --trials {result['trials_per_object']}"
             f" --seed {result['seed']}`{'' if result['see_target'] else ' --no-see'}; scenes {result['scenes']};"
             f" {result['wall_seconds']:.0f} s wall here.", "",
             "Each object of those scenes lies on the floor as its scene starts it (rest orientation, random yaw);"
             " the robot grasps it with the grasp skill and must hold it lifted 2 s longer. `model`: the library"
             " model is known (belief 2 cm off); `box`: only the box around its surface is. Ground truth places"
             " and scores.", "",
             "| category | " + " | ".join(f"{m} lifted" for m in modes) + " |",
             "|---|" + "---|" * len(modes)]
    for c in cats:
        cells = []
        for m in modes:
            pc = summ[m]["per_category"].get(c)
            cells.append("-" if pc is None else f"{pc['lifted_rate'] * 100:.0f}% of {pc['trials']}")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    lines.append("| **all** | " + " | ".join(f"**{summ[m]['lifted_rate'] * 100:.1f}%** of {summ[m]['trials']}"
                                              for m in modes) + " |")
    lines += ["", "Failures by reason: " + "; ".join(
        f"{m}: " + ", ".join(f"{k} {v}" for k, v in sorted(summ[m]["reasons"].items(), key=lambda kv: -kv[1]))
        for m in modes) + "."]
    return "\n".join(lines) + "\n"


def grasp(scenes: str = typer.Option(DEFAULT_SCENES, help="comma-separated scenes whose objects are grasped"),
          modes: str = typer.Option("model,box", help="model (library model known), box (unmodelled), kinect "
                                                       "(unmodelled, its cloud from the start's Kinect sweep) and/or "
                                                       "recognise (kinect, then recognised from the close view)"),
          trials: int = typer.Option(1, help="seeded trials per object and mode"),
          approach: str = typer.Option("navigate", help="navigate (drive to a chosen base pose) or front"),
          see: bool = typer.Option(True, help="navigate prefers base poses whose camera sees the object"),
          objects: str = typer.Option("", help="only these model ids or categories (comma-separated)"),
          seed: int = typer.Option(0, help="seed"),
          jobs: int = typer.Option(0, help="worker processes (0 = all cores)"),
          json_path: Path | None = typer.Option(None, "--json", help="write the JSON here (default: stdout)"),
          md_path: Path | None = typer.Option(None, "--md", help="also write a markdown report here"),
          ) -> None:
    """Grasp success per object category: each scene object lifted from the floor in pybullet."""
    from placer_core.parallel import LocalExecutor  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    if approach not in ("navigate", "front"):
        raise typer.BadParameter(f"--approach: unknown {approach!r} (navigate, front)")
    only = {s for s in objects.split(",") if s}
    seen: set[str] = set()
    items: list[dict[str, Any]] = []
    for name in [s for s in scenes.split(",") if s]:
        for o in load_scene(name).objects:
            if o.model.id in seen or (only and not ({o.model.id, o.model.category or ""} & only)):
                continue   # each model once, where it first appears
            seen.add(o.model.id)
            for mode in [m for m in modes.split(",") if m]:
                if mode not in ("model", "box", "kinect", "recognise"):
                    raise typer.BadParameter(f"--modes: unknown mode {mode!r} (model, box, kinect, recognise)")
                items.extend({"scene": name, "object": o.id, "mode": mode, "approach": approach, "see": see,
                              "seed": seed * 1000 + k} for k in range(trials))
    t0 = time.perf_counter()
    rows = LocalExecutor(jobs or None, batch_size=1).map(grasp_trial, items)
    result = {"command": "polar bench grasp", "scenes": scenes, "trials_per_object": trials, "seed": seed,
              "approach": approach, "see_target": see,
              "wall_seconds": round(time.perf_counter() - t0, 1), "summary": summarise(rows), "trials": rows}
    emit(result, json_path)
    if md_path is not None:
        md_path.parent.mkdir(parents=True, exist_ok=True)
        md_path.write_text(markdown(result))


__all__ = ["grasp", "grasp_trial", "markdown", "summarise"]
