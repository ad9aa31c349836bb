"""`polar eval perception --json OUT`: registration, segmentation and localisation in pybullet.

- registration: every library object on a virtual turntable (the "hand" frame) in front of a
  free Kinect (:class:`worlds.bullet.kinect.Kinect`), 5 views fused in the hand frame, then
  model completion against the whole library; Kinect noise at 1x and 2x; success = right
  model, rotation error < 5 deg modulo symmetry (and < 1 cm);
- segmentation: the robot's first view in every scene, scored against the simulator's
  segmentation masks (ground truth used ONLY to score);
- localisation: in every scene a 10 cm / 5 deg odometry error is injected and the look-around
  :class:`skills.localise.LocaliseSkill` corrects it; errors against the true pose (scoring).

The document is :func:`skills.perception.evaluation.perception_report`'s (issue 5).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import typer

from executive.cli.output import emit


def _registration_cases(object_ids: list[str], noise: float, seed: int) -> tuple[list, list[float]]:
    from placer_core.geometry import random_rotation, rot_x, rot_z  # noqa: PLC0415
    from skills.perception.capture import CaptureView, fuse_views  # noqa: PLC0415
    from skills.perception.evaluation import RegistrationCase  # noqa: PLC0415
    from worlds.bullet.bodies import create_body, set_body_pose  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import Kinect, KinectConfig, look_at  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    cases, capture_s = [], []
    cam = look_at(np.array([0.0, -1.0, 1.3]), np.array([0.0, 0.0, 1.0]))
    with BulletClient() as c:
        kin = Kinect(c, config=KinectConfig(noise_coeff=1.425e-3 * noise), rng=np.random.default_rng(seed))
        for oid in object_ids:
            m = get_object(oid)
            hand2obj = np.eye(4)
            hand2obj[:3, :3] = random_rotation(rng)
            body, com = create_body(c, m.shape, 0.0, np.eye(4), visual=True)
            t0 = time.perf_counter()
            views = []
            for k in range(5):
                W = np.eye(4)
                W[:3, :3] = rot_z(2 * np.pi * k / 5) @ rot_x(0.5 * (k % 2) - 0.25)
                W[:3, 3] = (0.0, 0.0, 1.0)
                set_body_pose(c, body, com, W @ hand2obj)
                f = kin.capture(cam)
                views.append(CaptureView(f.points, W, f.colors))
            fused = fuse_views(views)
            capture_s.append(time.perf_counter() - t0)
            c.removeBody(body)
            cases.append(RegistrationCase(fused.points, oid, hand2obj, noise, fused.colors))
    return cases, capture_s


def _scene_cases(scenes: list[str], seed: int) -> tuple[list, dict]:
    from placer_core.geometry import rot_z  # noqa: PLC0415
    from skills.goals import LocaliseGoal  # noqa: PLC0415
    from skills.localise import LocaliseSkill, room_map_from_geometry  # noqa: PLC0415
    from skills.perception.evaluation import SegmentationCase  # noqa: PLC0415
    from skills.perception.localisation import pose_error  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    seg_cases = []
    odo, icp_t, icp_r, fails, times, per_scene = [], [], [], 0, [], []
    rng = np.random.default_rng(seed)
    for name in scenes:
        scene = load_scene(name)
        with BulletClient() as c:
            room = build_room(c, scene, seed)
            cfg = PolarConfig(seed=seed, kinect=KinectConfig(resolution_scale=0.5))
            robot = PolarRobot(c, scene.world2robot(), cfg)
            robot.sim_step(60)
            f = robot.camera.capture()
            labels = f.gt_segmentation.ravel()[f.pixel_index]  # GROUND TRUTH: scoring only
            kinds = {room.floor: "floor", **{w: "wall" for w in room.walls},
                     **{b: "area" for b in room.area_bodies.values()},
                     **{b: "object" for b in room.object_bodies.values()}}
            seg_cases.append(SegmentationCase(f.points, labels, kinds, origin=f.world2camera[:3, 3].copy(),
                                              colors=f.colors))
            sx, sy = scene.room.size
            rmap = room_map_from_geometry([(p.shape, p.world2shape) for p in room.static],
                                          np.array([[-sx / 2, -sy / 2], [sx / 2, sy / 2]]))
            true = robot.true_world2base()  # GROUND TRUTH: to inject the error and to score
            a = rng.uniform(0, 2 * np.pi)
            guess = true.copy()
            guess[:2, 3] += 0.1 * np.array([np.cos(a), np.sin(a)])
            guess[:3, :3] = rot_z(np.radians(5.0 * rng.choice([-1.0, 1.0]))) @ guess[:3, :3]
            robot.base.reset_odometry(guess)
            sk = LocaliseSkill(robot, rmap)
            sk.start(LocaliseGoal())
            t0 = time.perf_counter()
            while not (res := sk.step()).done:
                pass
            times.append(time.perf_counter() - t0)
            t, r = pose_error(true, robot.base.odometry())
            odo.append(pose_error(true, guess)[0])
            icp_t.append(t)
            icp_r.append(r)
            fails += int(not res.ok)
            per_scene.append({"scene": name, "ok": res.ok, "icp_err_m": t, "icp_err_deg": r})
    loc = {"odometry_err_m": float(np.median(odo)), "icp_err_m": float(np.median(icp_t)),
           "icp_err_deg": float(np.median(icp_r)), "icp_err_m_max": float(np.max(icp_t)), "failures": fails,
           "n": len(scenes), "per_scene": per_scene,
           "timing_ms": {"localisation_skill": 1000 * float(np.median(times))}}
    return seg_cases, loc


def perception(json_out: Path = typer.Option(..., "--json", help="write the JSON report here"),  # noqa: B008
               objects: int = typer.Option(0, help="first N library objects only (0 = all)"),
               scenes: str = typer.Option("", help="comma-separated scenes (default: all)"),
               seed: int = typer.Option(0, help="seed")) -> None:
    """Perception quality and speed over the library objects and the paper scenes (issue 5)."""
    from skills.perception.evaluation import (  # noqa: PLC0415
        evaluate_registration,
        evaluate_segmentation,
        perception_report,  # noqa: PLC0415
    )
    from skills.perception.registration import ModelLibrary  # noqa: PLC0415
    from worlds.library.objects import all_objects  # noqa: PLC0415
    from worlds.scene import list_scenes  # noqa: PLC0415

    lib_objs = all_objects()
    ids = sorted(lib_objs)[: objects or None]
    library = ModelLibrary.from_shapes({k: m.shape for k, m in lib_objs.items()})
    library.prepare_all()
    cases, cap_s = [], []
    for lv in (1.0, 2.0):
        cs, ts = _registration_cases(ids, lv, seed)
        cases += cs
        cap_s += ts
    reg = evaluate_registration(cases, library)
    reg_ms = reg["timing_ms"].get("registration", 0.0)
    reg["timing_ms"]["capture"] = 1000 * float(np.median(cap_s))
    reg["timing_ms"]["capture_plus_registration"] = reg["timing_ms"]["capture"] + reg_ms
    names = [s for s in scenes.split(",") if s] or list_scenes()
    seg_cases, loc = _scene_cases(names, seed)
    seg = evaluate_segmentation(seg_cases)
    out = perception_report(reg, seg, loc)
    json_out.parent.mkdir(parents=True, exist_ok=True)
    from executive.cli.output import dumps  # noqa: PLC0415

    json_out.write_text(dumps(out) + "\n")
    emit(out)


__all__ = ["perception"]
