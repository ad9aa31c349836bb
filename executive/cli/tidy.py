"""`polar tidy [SCENE | MISSION.yaml] --seed N --out DIR`: tidy a room with the simulated POLAR robot.

The composition root: a pybullet client, the room (the scene's seeded scatter), the robot, the
robot's knowledge (the static map: the scene's areas, walls and floor; the library's object
models for recognition, "with models"), the real skills (:func:`skills.registry.build_skills`),
the learned strategy models (theta_s / theta_p trained on the library objects that are NOT in
the scene, cached on disk), and the mission runner. A progress bar and the live tree view run
on the terminal unless ``--quiet``; Ctrl-C halts the tree safely (any held object is put
down). Afterwards the world is simulated 2 s more and scored with simulator ground truth (only
here): per object placed / stable (the labels' definition) / correct (Co, stacking included) /
preferred (orientation rule) / area; written to DIR/metrics.json, DIR/report.md,
DIR/before.png, DIR/after.png and DIR/events.json.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_args

import numpy as np
import typer
import yaml

DEFAULT_TARGET = "tidy-small"
METRIC_KEYS = ("objects", "placed", "stable", "correct", "preferred", "St", "Co", "recoveries", "failures",
               "sim_seconds", "wall_seconds", "per_object")


# ------------------------------------------------------------------------------------------
# Mission / models


def resolve_mission(target: str, seed: int | None) -> Any:
    """A mission from a mission YAML (has ``kind``), a mission name, or a scene name/path.

    A mission file is checked against its scene (:func:`executive.mission.check_mission_scene`):
    a scene that does not load, objects the room does not hold, areas it does not have raise
    one :class:`executive.mission.MissionError` naming the file and the field.
    """
    from executive.mission import (  # noqa: PLC0415
        MISSIONS_DIR,
        MissionError,
        TidyRoomMission,
        check_mission_scene,
        load_mission,
    )
    from worlds.scene import SceneError, load_scene  # noqa: PLC0415

    p = Path(target)
    source = None
    if p.suffix in (".yaml", ".yml") and p.exists():
        data = yaml.safe_load(p.read_text())
        is_mission = isinstance(data, dict) and "kind" in data
        m = load_mission(p) if is_mission else TidyRoomMission(scene=str(p))
        source = str(p) if is_mission else None
    elif not p.suffix and (MISSIONS_DIR / f"{p.name}.yaml").exists():
        m = load_mission(p)
        source = str(MISSIONS_DIR / f"{p.name}.yaml")
    else:
        m = TidyRoomMission(scene=target)
    if source is not None:
        try:
            scene = load_scene(m.scene)
        except SceneError as err:
            raise MissionError(f"{source}: field 'scene': {err}") from None
        check_mission_scene(m, scene, source)
    if seed is not None:
        m = m.model_copy(update={"seed": seed})
    return m


def model_library(models: dict[str, Any]) -> Any:
    """The robot's model library of ``models`` (id -> ObjectModel): what the tidy recognises objects against."""
    from skills.perception.registration import ModelLibrary, RegistrationConfig  # noqa: PLC0415

    # the Kinect (half resolution) leaves registrations of the right model at 3.3-3.8 mm rmse
    # (measured, tidy-small): the default 3 mm bound rejected them all
    return ModelLibrary.from_shapes({k: v.shape for k, v in models.items()}, n_points=4000, seed=0,
                                    config=RegistrationConfig(max_rmse=0.0045))


def strategy_models(exclude: set[str], seed: int = 0, log: Any = print, preference: str | None = None
                    ) -> tuple[Any, Any, dict[str, Any]]:
    """theta_s, theta_p trained on the library objects not in ``exclude`` (pickled).

    ``preference``: theta_p's learner, by default the missions' (:data:`executive.mission.DEFAULT_PREFERENCE`).
    """
    from executive.mission import DEFAULT_PREFERENCE  # noqa: PLC0415
    from worlds.datasets.cache import cache_root  # noqa: PLC0415
    from worlds.datasets.multi import DATA_VERSION, PREFERENCE_VERSION, train_models  # noqa: PLC0415

    preference = preference or DEFAULT_PREFERENCE
    parts: list[Any] = [sorted(exclude), seed, DATA_VERSION, PREFERENCE_VERSION, preference]
    key = hashlib.sha1(json.dumps(parts).encode()).hexdigest()[:16]
    path = cache_root() / "models" / f"tidy-{key}.pkl"
    if path.exists():
        try:
            with path.open("rb") as f:
                stab, pref, info = pickle.load(f)
            return stab, pref, {**info, "cached": str(path)}
        except Exception:  # noqa: BLE001 - a stale pickle is retrained
            pass
    log(f"training the strategy models (theta_s, theta_p) without the scene's {len(exclude)} models ...")
    t0 = time.perf_counter()
    stab, pref, info = train_models(exclude, seed, pref_kernel=preference)
    info = {**info, "preference": preference, "train_seconds": round(time.perf_counter() - t0, 1)}
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        pickle.dump((stab, pref, info), f)
    return stab, pref, info


# ------------------------------------------------------------------------------------------
# World and knowledge


@dataclass
class World:
    """Everything the composition root built."""

    client: Any
    scene: Any
    room: Any
    robot: Any
    knowledge: Any
    skills: dict[str, Any]
    state: Any
    tester: Any
    model_info: dict[str, Any]
    #: the RestKeeper stepping with the robot (off while the judge scores), None for none
    rest_keeper: Any = None


def build_world(mission: Any, log: Any = print, models: tuple[Any, Any, dict[str, Any]] | None = None,
                check: bool = True) -> World:
    """Client, room, robot, knowledge and skills for a mission (the CLI's composition root)."""
    from executive.mission import fault_injector  # noqa: PLC0415
    from skills.infer import MapAreaModel  # noqa: PLC0415
    from skills.knowledge import Knowledge, MapArea, ObjectModelInfo  # noqa: PLC0415
    from skills.localise import room_map_from_geometry  # noqa: PLC0415
    from skills.motion.ompl_adapter import reseed_ompl  # noqa: PLC0415
    from skills.navigation.footprint import FootprintMap  # noqa: PLC0415
    from skills.registry import TidyState, build_skills  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.bullet.sleeping import RestKeeper  # noqa: PLC0415
    from worlds.bullet.stability import StabilityTester, full_test_config  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415
    from worlds.sampling import sampling_boxes  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    scene = load_scene(mission.scene)
    seed = mission.seed
    # the same seed, the same run, whatever this process planned before (the e2e test runs
    # after other tests in its worker; a Python API user may run several missions)
    reseed_ompl(seed)
    stab, pref, info = models if models is not None else strategy_models({o.model.id for o in scene.objects}, 0, log,
                                                                            mission.preference)
    client = BulletClient()
    room = build_room(client, scene, seed, sleeping=True)   # resting objects sleep: a step costs an eighth
    sx, sy = scene.room.size
    bounds = np.array([[-sx / 2, -sy / 2], [sx / 2, sy / 2]])
    pieces = [(p.shape, p.world2shape) for p in room.static]
    robot = PolarRobot(client, scene.world2robot(), PolarConfig(seed=seed, kinect=KinectConfig(resolution_scale=0.5)))
    # objects jittering in place would keep their neighbours awake for good (see RestKeeper)
    keeper = RestKeeper(client, room.object_bodies.values(), robot.body, lambda: robot.hand.held_body)
    robot.add_step_hook(keeper.step)
    lib_objects = {k: v for k, v in all_objects().items() if v.category is not None}
    areas = {a.id: MapAreaModel(a.id, a.model, a.world2area) for a in scene.areas}
    probe = next(iter(lib_objects.values()))
    map_areas = {a.id: MapArea(a.id, a.model.type, a.model.shape, a.world2area, tuple(sampling_boxes(a.model, probe)))
                 for a in scene.areas}
    infos = {k: ObjectModelInfo(k, v.category, v.shape, v.mass) for k, v in lib_objects.items()}
    knowledge = Knowledge(map_areas, infos,
                          room_size=(sx, sy),
                          walls=tuple((p.shape, p.world2shape) for p in room.static if p.kind in ("wall", "floor")))
    library = model_library(lib_objects)
    tester = StabilityTester(full_test_config()) if check else None   # the labels' 2 s in full: see there

    def check_placement(model_id: str, world2obj: np.ndarray, area_id: str) -> bool:
        a = areas.get(area_id)
        if tester is None or a is None or model_id not in lib_objects:
            return True
        return bool(tester.test(lib_objects[model_id], world2obj, a.model, a.world2area).stable)

    state = TidyState()
    skills = build_skills(robot, knowledge, areas=areas, room_map=room_map_from_geometry(pieces, bounds),
                          footprint=FootprintMap.from_geometry(pieces, bounds), stability=stab, preference=pref,
                          library=library, check_placement=check_placement if check else None,
                          injector=fault_injector(mission), state=state)
    return World(client, scene, room, robot, knowledge, skills, state, tester, info, keeper)


# ------------------------------------------------------------------------------------------
# Scoring (simulator ground truth: here only)


def _bottom_area(room: Any, oid: str, contacts: dict[str, set[int]], seen: set[str] | None = None
                 ) -> tuple[str | None, str | None]:
    """(area id at the bottom of the object's pile, object directly below) from contacts."""
    seen = seen or {oid}
    body2area = {b: a for a, b in room.area_bodies.items()}
    below_objs = []
    for b in contacts[oid]:
        if b in body2area:
            return body2area[b], None
    pose = room.object_pose(oid)
    body2obj = {b: o for o, b in room.object_bodies.items()}
    for b in contacts[oid]:
        other = body2obj.get(b)
        if other is not None and other not in seen and room.object_pose(other)[2, 3] < pose[2, 3]:
            below_objs.append(other)
    for other in below_objs:
        area, _ = _bottom_area(room, other, contacts, seen | {other})
        if area is not None:
            return area, other
    return None, None


def score_world(world: World, duration_s: float = 2.0) -> list[dict[str, Any]]:
    """Simulate ``duration_s`` with everything free and score every scene object (module docstring)."""
    from placer_core.geometry import rotation_angle  # noqa: PLC0415
    from worlds.bullet.sleeping import wake  # noqa: PLC0415
    from worlds.bullet.stability import judge  # noqa: PLC0415
    from worlds.labels import category_rule, semantically_correct, stacked_correct  # noqa: PLC0415

    room, c = world.room, world.client
    if world.rest_keeper is not None:
        world.rest_keeper.enabled = False   # the judge's 2 s are Bullet's own, every object awake
    wake(c, room.object_bodies.values())
    start = room.object_poses()
    world.robot.sim_step(int(round(duration_s * 240)))
    out = []
    contacts = {o: {pt[2] for pt in c.getContactPoints(bodyA=b)} for o, b in room.object_bodies.items()}
    for o in world.scene.objects:
        body = room.object_bodies[o.id]
        T0, T = start[o.id], room.object_pose(o.id)
        disp = float(np.linalg.norm(T[:3, 3] - T0[:3, 3]))
        rot = float(np.degrees(rotation_angle(T[:3, :3], T0[:3, :3])))
        moved = float(np.linalg.norm(T[:3, 3] - room.initial_poses[o.id][:3, 3]))
        lin, ang = c.getBaseVelocity(body)
        area, below = _bottom_area(room, o.id, contacts)
        on_floor = room.floor in contacts[o.id]
        if area is None:
            reason = "not_on_an_area"
        else:  # the labels' definition; supported: it rests on an area (or a pile on one)
            on_floor = on_floor and world.scene.area(area).model.type != "floor"
            reason = judge(disp, rot, float(np.linalg.norm(lin)), float(np.degrees(np.linalg.norm(ang))), True,
                           on_floor)
        cat = str(o.model.category)
        atype = world.scene.area(area).model.type if area is not None else None
        correct = False
        preferred = False
        if atype is not None:
            correct = semantically_correct(cat, atype) if below is None else stacked_correct(
                cat, atype, str(world.scene.object(below).model.category))
            rule = category_rule(cat, atype)
            preferred = rule is None or bool(rule.preferred(T[:3, :3]))
        out.append({"id": o.id, "model": o.model.id, "category": cat, "placed": area is not None and moved > 0.05,
                    "stable": reason == "stable", "stable_reason": reason, "correct": bool(correct),
                    "preferred": bool(preferred), "area": area, "on_object": below,
                    "moved_m": round(moved, 3), "final_xyz": [round(float(v), 3) for v in T[:3, 3]]})
    return out


def mission_scope(truth: list[dict[str, Any]], mission: Any, scene: Any) -> list[dict[str, Any]]:
    """The scores of the objects the mission is about, judged by its task.

    A mission that lists its objects (model ids or categories) is scored on the scene objects
    that are of them (:func:`skills.requests.is_requested`, on the truth); a task mission's
    ``target`` (an area type or id) is what "correct" means for them: the object ends in such
    an area (on it or on a pile on it), where a tidy-room mission's is the labels' semantic
    preference.
    """
    from executive.mission import TaskMission  # noqa: PLC0415
    from skills.requests import is_requested  # noqa: PLC0415

    asked = None if mission.objects == "all" else tuple(mission.objects)
    out = [dict(t) for t in truth if is_requested(asked, t["model"], t["category"])]
    if isinstance(mission, TaskMission) and mission.target is not None:
        for t in out:
            area = t["area"]
            t["correct"] = area is not None and mission.target in (area, scene.area(area).model.type)
    return out


def match_perceived(world: World, truth: list[dict[str, Any]]) -> dict[str, str]:
    """Perceived id -> the scene object it is (for the report): nearest initial true position.

    Identity is decided where the object was first met: where segmentation first saw it (else
    the pose it was picked from, else the last belief) against the scene's initial poses. The
    robot's last belief is no guide to which object it was (measured: a mug placed and
    verified, then pushed 2.6 m into a corner by the stalled base, was reported "not seen").
    """
    out: dict[str, str] = {}
    start = {t["id"]: world.room.initial_poses[t["id"]][:3, 3] for t in truth if t["id"] in world.room.initial_poses}
    known = world.knowledge.objects
    # the objects believed now, and those forgotten since (skills.registry.forget_lost: their place
    # seen empty), which were perceived all the same
    for pid in dict.fromkeys([*known, *world.state.first_seen]):
        first = world.state.first_seen.get(pid)
        if first is None:   # then it is believed now (every forgotten object was first seen)
            first = world.state.origin.get(pid, known[pid].world2obj)
        p = np.asarray(first, dtype=np.float64)[:3, 3]
        best = min(start, key=lambda k: float(np.linalg.norm(start[k] - p)), default=None)
        if best is not None and float(np.linalg.norm(start[best] - p)) < 0.25:
            out[pid] = best
    return out


# ------------------------------------------------------------------------------------------
# The run


def run_tidy(target: str = DEFAULT_TARGET, seed: int = 0, out: Path | None = Path("out/tidy"), quiet: bool = True,
             models: tuple[Any, Any, dict[str, Any]] | None = None, check: bool = True,
             max_ticks: int | None = None, preference: str | None = None) -> dict[str, Any]:
    """Run a tidy mission end to end and write the outputs (see the module docstring).

    ``preference``: theta_p's learner, overriding the mission's (:class:`executive.mission.TidyRoomMission`).

    Returns:
        ``{"metrics": metrics.json dict, "extra": the report's other figures (``outside_mission``:
        the scene objects the mission does not ask for, where they ended), "events": [...],
        "report": RunReport}``.
    """
    import open3d as o3d  # noqa: PLC0415

    from executive import keys  # noqa: PLC0415
    from executive.runner import mission_runner  # noqa: PLC0415

    # open3d's C++ warnings ("Not enough correspondences for tuple test") are registration
    # internals the registration's own result already reports; keep them off the user's screen
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    t_wall = time.perf_counter()
    log = (lambda *a: None) if quiet else print
    mission = resolve_mission(target, seed)
    if preference is not None:
        mission = mission.model_validate(mission.model_dump() | {"preference": preference})
    world = build_world(mission, log, models, check)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _picture(world, out / "before.png")
    live = _Live(quiet)
    live.state = world.state
    runner = mission_runner(mission, world.skills, world.robot, post_tick=live.update)
    if max_ticks is not None:
        runner.max_ticks = max_ticks
    live.start(runner)
    try:
        report = runner.run()
    except KeyboardInterrupt:
        runner.halt("interrupted (Ctrl-C)")
        report = runner.report()
    finally:
        live.stop()
    held_bb = runner.metrics()["holding_at_end"]
    held_hand = bool(world.robot.hand.grasped())
    if held_hand:  # last resort, reported as a failure: open the hand low where it is
        world.robot.hand.open()
        world.robot.sim_step(240)
    scored = score_world(world)
    truth = mission_scope(scored, mission, world.scene)
    # what became of the objects the mission does not ask for (they should not have moved)
    in_scope = {t["id"] for t in truth}
    others = [{k: t[k] for k in ("id", "model", "area", "moved_m", "final_xyz")}
              for t in scored if t["id"] not in in_scope]
    if out is not None:
        _picture(world, out / "after.png")
    m = report.metrics
    n = len(truth)
    matched = match_perceived(world, truth)
    outcomes = {o["object"]: o for o in m["per_object"]}
    for t in truth:
        mine = [pid for pid, tid in matched.items() if tid == t["id"]]
        t["perceived_as"] = mine[0] if mine else None
        oc = outcomes.get(mine[0]) if mine else None
        t["executive"] = oc["status"] if oc else ("not_seen" if not mine else "not_attempted")
        t["reason"] = oc.get("reason") if oc else None
        t["attempts"] = oc.get("attempts", 0) if oc else 0
        if mine and mine[0] in world.state.recognised:
            t["recognised_as"] = world.state.recognised[mine[0]]
    failures = dict(m["failures"])
    not_seen = sum(t["executive"] == "not_seen" for t in truth)
    if not_seen:
        failures["not_seen"] = not_seen
    # placed and verified by the executive, yet not on an area at the end: moved afterwards
    displaced = sum(t["executive"] == "placed" and not t["placed"] for t in truth)
    if displaced:
        failures["displaced_after_placing"] = displaced
    if m["not_attempted"]:
        failures["not_attempted"] = m["not_attempted"]
    # one the mission asks for, which the robot took for something else (or never identified)
    mistaken = sum(t["executive"] == "skipped" for t in truth)
    if mistaken:
        failures["not_requested"] = failures.get("not_requested", 0) + mistaken
    metrics = {
        "objects": n,
        "placed": sum(t["placed"] for t in truth),
        "stable": sum(t["stable"] for t in truth),
        "correct": sum(t["correct"] for t in truth),
        "preferred": sum(t["preferred"] for t in truth),
        "St": round(100.0 * sum(t["stable"] for t in truth) / max(1, n), 1),
        "Co": round(100.0 * sum(t["correct"] for t in truth) / max(1, n), 1),
        "recoveries": m["recoveries"],
        "failures": failures,
        "sim_seconds": round(float(world.robot.time()), 2),
        "wall_seconds": round(time.perf_counter() - t_wall, 1),
        "per_object": truth,
    }
    extra = {"scene": world.scene.name, "seed": mission.seed, "mission": mission.kind, "status": m["status"],
             "halted": m["halted"], "placed_reported": m["placed"], "gave_up": m["gave_up"], "skipped": m["skipped"],
             "recoveries_by_kind": m["recoveries_by_kind"], "skill_failures": m["skill_failures"],
             "held_at_end": {"blackboard": held_bb, "hand": held_hand}, "ticks": m["ticks"],
             "models": world.model_info, "perceived": len(world.knowledge.objects),
             "knowledge_events": list(world.state.events), "skill_time": m["skill_time"],
             "outside_mission": others}
    try:
        failure_log = runner.bb.get(keys.FAILURE_LOG)
    except KeyError:
        failure_log = []
    if out is not None:
        (out / "metrics.json").write_text(json.dumps(metrics, indent=1, default=str))
        (out / "events.json").write_text(json.dumps(report.events, indent=1, default=str))
        # metrics.json keeps the exact keys; the time profile is a file of its own
        (out / "profile.json").write_text(json.dumps({"wall_seconds": metrics["wall_seconds"],
                                                      "sim_seconds": metrics["sim_seconds"],
                                                      "skills": m["skill_time"]}, indent=1))
        (out / "report.md").write_text(_report_md(metrics, extra, list(failure_log or []), world))
    if world.tester is not None:
        world.tester.close()
    world.client.close()
    return {"metrics": metrics, "extra": extra, "events": report.events, "report": report}


def _picture(world: World, path: Path) -> None:
    from worlds.bullet.render import overview, save_png  # noqa: PLC0415

    save_png(overview(world.client, tuple(world.scene.room.size), 800, 600), path)  # type: ignore[arg-type]


def _report_md(m: dict[str, Any], x: dict[str, Any], failure_log: list[Any], world: World) -> str:
    held = x["held_at_end"]
    lines = [f"# polar tidy: {x['scene']} (seed {x['seed']}, mission {x['mission']})", "",
             f"Tree status **{x['status']}**" + (f", halted: {x['halted']}" if x["halted"] else "") +
             f"; {x['ticks']} ticks, {m['sim_seconds']} s simulated, {m['wall_seconds']} s wall.", "",
             "| objects | placed | stable | correct | preferred | St % | Co % | recoveries |",
             "|---|---|---|---|---|---|---|---|",
             f"| {m['objects']} | {m['placed']} | {m['stable']} | {m['correct']} | {m['preferred']} | {m['St']} | "
             f"{m['Co']} | {m['recoveries']} |", "",
             f"Perceived {x['perceived']} objects; the executive reported {x['placed_reported']} placed and gave up on "
             f"{x['gave_up']}" + (f", and left {x['skipped']} alone (not the mission's objects, seen from close "
                                   "range)" if x.get("skipped") else "")
             + f". Recoveries by kind: {x['recoveries_by_kind'] or 'none'}.", "",
             "**Nothing is left held.**" if not held["hand"] and held["blackboard"] is None else
             f"**WARNING: an object was left held at the end** (blackboard {held['blackboard']}, hand {held['hand']});"
             " the hand was opened where it stood.", "",
             "Strategy models: " + ", ".join(f"{k}={v}" for k, v in x["models"].items()), "",
             "## Per object (ground truth, scoring only)", "",
             "| object | perceived as | recognised | executive | attempts | placed | area | stable | correct | "
             "preferred |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in m["per_object"]:
        lines.append(f"| {t['id']} | {t['perceived_as'] or '-'} | {t.get('recognised_as') or '-'} | {t['executive']}"
                     + (f" ({t['reason']})" if t.get("reason") else "") + f" | {t['attempts']} | {t['placed']} | "
                     f"{t['area'] or '-'}{' on ' + t['on_object'] if t['on_object'] else ''} | "
                     f"{t['stable']} ({t['stable_reason']}) | {t['correct']} | {t['preferred']} |")
    lines += _time_md(x["skill_time"], m["wall_seconds"])
    lines += ["", "## Failures explained", ""]
    if not m["failures"] and not failure_log:
        lines.append("No failures.")
    for reason, k in m["failures"].items():
        lines.append(f"- **{reason}** x{k}: " + _EXPLAIN.get(reason, "a skill failure the tree gave up after."))
    if failure_log:
        lines += ["", "Every skill failure, in order (recovered or not):", ""]
        for r in failure_log:
            d = r if isinstance(r, dict) else (r.as_dict() if hasattr(r, "as_dict") else {"record": str(r)})
            lines.append(f"- {d.get('object') or '-'} / {d.get('skill')}: {d.get('reason')} - {d.get('message', '')}")
    bad = Counter(t["stable_reason"] for t in m["per_object"] if not t["stable"])
    if bad:
        lines += ["", "Not stable at the end: " + ", ".join(f"{k} x{v}" for k, v in bad.items()) +
                  " (`not_on_an_area`: the object is on the floor, never placed or put back there)."]
    if x["knowledge_events"]:
        lines += ["", "## What the robot learned on the way", ""] + [f"- {e}" for e in x["knowledge_events"]]
    lines += ["", "Files: metrics.json, events.json (every behaviour status change), profile.json (time per skill), "
              "before.png, after.png.", ""]
    return "\n".join(lines)


def _time_md(times: dict[str, dict[str, Any]], wall_seconds: float) -> list[str]:
    """The "where the time went" table: wall and simulated seconds per skill."""
    if not times:
        return []
    total = sum(t["wall_s"] for t in times.values())
    lines = ["", "## Where the time went", "",
             f"Inside skills: {total:.1f} s of {wall_seconds} s wall (the rest: building the world, training "
             "or loading models, the tree itself, scoring).", "",
             "| skill | starts | succeeded | failed | wall s | wall % | sim s | wall s / start |",
             "|---|---|---|---|---|---|---|---|"]
    for name, t in times.items():
        lines.append(f"| {name} | {t['starts']} | {t['succeeded']} | {t['failed']} | {t['wall_s']:.1f} | "
                     f"{100.0 * t['wall_s'] / max(total, 1e-9):.0f} | {t['sim_s']:.1f} | "
                     f"{t['wall_s'] / max(t['starts'], 1):.2f} |")
    return lines


_EXPLAIN = {
    "not_seen": "the room segmentation did not report this object (occluded, too far, or merged with another).",
    "not_attempted": "the mission ended (budget or halt) before the tree reached these objects.",
    "displaced_after_placing": "placed and verified, then moved off its area later (pushed by the robot or another "
                               "object).",
    "unreachable": "no base pose / arm configuration reaches the object or the placement.",
    "no_ik": "no inverse-kinematics solution for a grasp or place pose.",
    "no_placement": "every candidate placement was tried and rejected (or none was inferred).",
    "grasp_failed": "the fingers closed on nothing (pose belief off, or the object is too wide).",
    "grasp_slipped": "the object slipped out of the hand while lifting.",
    "no_grasp": "every predefined grasp of the object slipped or closed on nothing too often (given up early).",
    "object_lost": "the object was not where the robot believed it was.",
    "unstable": "the placed object moved during verification.",
    "wrong_orientation": "the placed object ended more than 15 degrees off the intended orientation.",
    "timeout": "the object ran out of its time budget.",
    "planning_failed": "OMPL found no collision-free path.",
    "planning_timeout": "OMPL hit its time limit.",
    "collision": "every IK solution of the place pose collides, or the arm was blocked.",
    "not_requested": "one of the mission's objects that the robot took for something else, or never identified "
                     "(left where it was, or put back).",
}


class _Live:
    """Progress bar + live tree view (rich), throttled; nothing when quiet."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self._last = 0.0
        self._live: Any = None
        self._seen = 0
        self._seen_k = 0
        self._t0 = time.monotonic()
        self.state: Any = None  # the tidy state shown in the progress line (set by run_tidy)

    def start(self, runner: Any) -> None:
        if self.quiet:
            return
        from rich.live import Live  # noqa: PLC0415
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn  # noqa: PLC0415

        self.progress = Progress(TextColumn("[bold]tidying"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.description}"), TimeElapsedColumn())
        self.task = self.progress.add_task("looking at the room", total=None)
        self._live = Live(self.progress, refresh_per_second=4, transient=False)
        self._live.start()

    def update(self, runner: Any) -> None:
        if os.environ.get("POLAR_TIDY_TRACE"):  # plain event trace (debugging, CI logs)
            for e in runner.log.events[self._seen:]:
                if e["type"] in ("SkillAction", "RecordOutcome") and e["to"] in ("SUCCESS", "FAILURE"):
                    print(f"[{time.monotonic() - self._t0:7.1f}s t{e['tick']}] {e['behaviour']} -> {e['to']}: "
                          f"{e['feedback']}", flush=True)
            self._seen = len(runner.log.events)
            st = getattr(self, "state", None)
            if st is not None:
                for line in st.events[self._seen_k:]:
                    print(f"    knowledge: {line}", flush=True)
                self._seen_k = len(st.events)
        if self.quiet or self._live is None:
            return
        now = time.monotonic()
        if now - self._last < 0.25:
            return
        self._last = now
        from rich.console import Group  # noqa: PLC0415
        from rich.text import Text  # noqa: PLC0415

        from executive import keys  # noqa: PLC0415
        from executive.render import live_view  # noqa: PLC0415

        objs = runner._get(keys.SCENE_OBJECTS) or []
        done = len(runner._get(keys.OUTCOMES) or {})
        cur = runner._get(keys.CURRENT_OBJECT)
        self.progress.update(self.task, total=len(objs) or None, completed=done,
                             description=f"object {cur or '-'}  tick {runner.ticks}")
        self._live.update(Group(self.progress, Text(live_view(runner.tree))))

    def stop(self) -> None:
        if self._live is not None:
            self._live.stop()


def tidy(target: str = typer.Argument(DEFAULT_TARGET, help="scene name/path or mission YAML"),
         seed: int = typer.Option(0, "--seed", help="scatter, robot and sampling seed"),
         out: Path = typer.Option(Path("out/tidy"), "--out", help="output folder"),
         quiet: bool = typer.Option(False, "--quiet", help="no progress bar or live tree"),
         preference: str | None = typer.Option(None, "--preference",
                                               help="theta_p's learner: poly or linear (the paper's SVM) or trees "
                                                    "(default: the mission's, else trees)")) -> None:
    """Tidy a room (or run a task mission) with the simulated POLAR robot and score the result."""
    from executive.mission import MissionError, Preference  # noqa: PLC0415
    from worlds.scene import SceneError  # noqa: PLC0415

    learners = get_args(Preference)
    if preference is not None and preference not in learners:
        raise typer.BadParameter(f"unknown {preference!r}: expected {', '.join(learners)}", param_hint="--preference")
    try:
        res = run_tidy(target, seed, out, quiet, preference=preference)
    except (MissionError, SceneError) as err:
        typer.echo(f"error: {err}", err=True)
        raise typer.Exit(2) from None
    m = res["metrics"]
    typer.echo(f"{res['extra']['scene']}: {m['placed']}/{m['objects']} placed, St {m['St']} %, Co {m['Co']} %, "
               f"{m['recoveries']} recoveries, {m['wall_seconds']} s")
    typer.echo(f"report: {out / 'report.md'}  (metrics.json, events.json, profile.json, before.png, after.png "
               f"in {out})")
    if res["extra"]["held_at_end"]["hand"]:
        raise typer.Exit(1)
