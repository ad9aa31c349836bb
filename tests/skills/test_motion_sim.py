"""Motion planning with the real POLAR robot in pybullet: checker agreement, collision-free paths, placing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from placer_core.geometry import FloatArray, invert_transform, rot_x, rot_z, transform_from
from placer_core.shapes import Shape, box
from skills.goals import PlaceGoal, Placement, PlanGoal
from skills.motion.collision import ArmCollisionChecker
from skills.motion.ompl_adapter import dense_path
from skills.place import PlaceSkill
from skills.plan import MotionScene, PlanSkill
from worlds.bullet.bodies import body_pose, create_body, set_body_pose
from worlds.bullet.client import BulletClient
from worlds.bullet.polar import PolarRobot
from worlds.bullet.room import Room, build_room
from worlds.robot import kinematics as kin
from worlds.robot.arm_model import ArmModel
from worlds.robot.kinematics import ik
from worlds.robot.urdf import base2shoulder, flange2hand
from worlds.scene import load_scene

#: hand pointing down, F3 -> F1/F2 along base +y: a ready pose above the front of the base
DOWN = rot_x(np.pi) @ rot_z(np.pi / 2)


@dataclass
class World:
    client: BulletClient
    room: Room
    robot: PolarRobot
    body: int = -1
    com: FloatArray | None = None
    shape: Shape | None = None
    hand2obj: FloatArray | None = None

    def knowledge(self, goal: PlanGoal | None = None) -> MotionScene:
        """The robot's knowledge: the static map, and the grasp (shape, hand2obj)."""
        obstacles = [(s.shape, s.world2shape) for s in self.room.static_geometry()]
        assert self.shape is not None and self.hand2obj is not None
        return MotionScene(obstacles, (self.shape, self.hand2obj))

    def object_pose(self) -> FloatArray:
        assert self.com is not None
        return body_pose(self.client, self.body, self.com)


def world_in_front(scene: str, area_id: str, standoff: float = 0.12, lateral: float = 0.0) -> World:
    """Scene without objects, robot base facing ``area_id`` ``standoff`` m in front of its footprint."""
    client = BulletClient()
    sc = load_scene(scene)
    room = build_room(client, sc, seed=0, objects=False, visual=False)
    area = sc.area(area_id)
    fp = area.footprint_world()
    centre = fp.mean(axis=0)
    # face the area from the side of the room centre
    d = -centre / max(np.linalg.norm(centre), 1e-9)
    half = 0.5 * float(np.max(np.abs((fp - centre) @ d)))
    half = max(half, float(np.max(np.abs((fp - centre) @ d))))
    pos = centre + d * (half + standoff + 0.325)
    yaw = float(np.arctan2(-d[1], -d[0]))
    lat = np.array([-np.sin(yaw), np.cos(yaw)]) * lateral
    w2b = transform_from(rot_z(yaw), (pos[0] + lat[0], pos[1] + lat[1], 0.0))
    robot = PolarRobot(client, w2b)
    return World(client, room, robot)


def ready_q(height: float = 1.05, forward: float = 0.45) -> FloatArray:
    """A collision-free arm configuration with the palm pointing down in front of the base."""
    T = transform_from(DOWN, (urdf_mount_x() + forward, 0.0, height))
    res = ik(invert_transform(base2shoulder()) @ T, np.array([0.0, 0.6, 0.0, 1.6, 0.0, 0.9, 0.0]),
             flange2tool=flange2hand())
    assert res.success
    return res.q


def urdf_mount_x() -> float:
    return float(base2shoulder()[0, 3])


def grasp_into_hand(w: World, shape: Shape, mass: float, hand2obj: FloatArray, steps: int = 240) -> bool:
    """Put an object in the hand and close the fingers on it (teleport-held while closing)."""
    r = w.robot
    w2o = r.true_world2hand() @ hand2obj
    body, com = create_body(w.client, shape, mass, w2o, friction=0.9, visual=False)
    w.body, w.com, w.shape, w.hand2obj = body, com, shape, hand2obj
    r.hand.close()
    for _ in range(steps):
        set_body_pose(w.client, body, com, w2o)
        w.client.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])
        r.sim_step(1)
        if r.hand.held_body == body:
            break
    r.sim_step(60)
    return r.hand.held_body == body and r.hand.grasped()

pytestmark = pytest.mark.sim
ARM_LINKS = (*(f"wam_link{i}" for i in range(1, 8)), "wam_flange", "bh_f1_knuckle_link", "bh_f2_knuckle_link",
             *(f"bh_f{k}_{p}_link" for p in ("proximal", "distal") for k in (1, 2, 3)))


def _bullet_collides(w, q, bodies, links):
    r = w.robot
    for i, v in enumerate(q):
        w.client.resetJointState(r.body, r.joints.joint[f"wam_j{i + 1}"], float(v))
    return any(c[8] < 0.0 for b in bodies for link in links
               for c in w.client.getClosestPoints(r.body, b, 0.0, linkIndexA=link))


def _run(skill, max_ticks=3000):
    for _ in range(max_ticks):
        res = skill.step()
        if res.done:
            return res
    raise AssertionError("did not finish")


def test_fcl_checker_agrees_with_pybullet():
    w = world_in_front("table-small", "table-small", standoff=0.0)
    links = [w.robot.joints.link[n] for n in ARM_LINKS]
    bodies = [s.body for s in w.room.static_geometry()]
    chk = ArmCollisionChecker(ArmModel(), [(s.shape, s.world2shape) for s in w.room.static_geometry()], margin=0.0,
                              world2base=w.robot.base.odometry(), self_collision=False, check_body=False)
    rng = np.random.default_rng(0)
    n, agree, hits = 300, 0, 0
    for _ in range(n):
        q = rng.uniform(kin.WAM_LOWER, kin.WAM_UPPER)
        b = _bullet_collides(w, q, bodies, links)
        hits += b
        agree += b == (not chk.is_valid(q))
    w.client.close()
    assert hits > 20                       # the table and floor are really in reach
    assert agree / n >= 0.99


def test_planned_path_is_collision_free_in_pybullet():
    w = world_in_front("table-small", "table-small")
    r = w.robot
    r.arm.reset(ready_q())
    table = w.room.scene.area("table-small")
    # a perceived obstacle (a tall box on the table) between the hand and the target
    tall = Shape((box((0.08, 0.3, 0.35)),))
    t2 = transform_from(np.eye(3), (table.world2area[0, 3] - 0.02, table.world2area[1, 3] + 0.1, 0.72 + 0.175))
    from worlds.bullet.bodies import create_body  # noqa: PLC0415

    tall_body, _ = create_body(w.client, tall, 0.0, t2, visual=False)
    shape = Shape((box((0.06, 0.06, 0.10)),))
    h2o = transform_from(rot_x(np.pi), (0, 0, 0.10))
    assert grasp_into_hand(w, shape, 0.2, h2o)
    target = transform_from(np.eye(3), (table.world2area[0, 3] - 0.2, table.world2area[1, 3] - 0.05, 0.772))
    obstacles = [(s.shape, s.world2shape) for s in w.room.static_geometry()] + [(tall, t2)]
    skill = PlanSkill(r, lambda g: MotionScene(obstacles, (shape, h2o)))
    skill.start(PlanGoal("box", Placement("p", "box", "table-small", world2obj=target)))
    res = _run(skill)
    assert res.ok, res.message
    plan = res.data["trajectory"]
    links = [r.joints.link[n] for n in ARM_LINKS]
    bodies = [s.body for s in w.room.static_geometry()] + [tall_body]
    path = np.concatenate([plan.transit.waypoints, plan.descent.waypoints[1:]])
    assert not any(_bullet_collides(w, q, bodies, links) for q in dense_path(path, 0.01))
    w.client.close()


def _box_held_over_table() -> tuple[World, Shape, FloatArray]:
    """table-small's world, the arm at :func:`ready_q` holding a 10 cm box upside down below the palm."""
    w = world_in_front("table-small", "table-small")
    w.robot.arm.reset(ready_q())
    w.robot.sim_step(10)
    shape = Shape((box((0.06, 0.06, 0.10)),))
    h2o = transform_from(rot_x(np.pi), (0, 0, 0.10))
    assert grasp_into_hand(w, shape, 0.2, h2o)
    return w, shape, h2o


def test_plan_and_place_box_on_table():
    w, _, _ = _box_held_over_table()
    r = w.robot
    table = w.room.scene.area("table-small")
    target = transform_from(np.eye(3), (table.world2area[0, 3] + 0.1, table.world2area[1, 3] - 0.05, 0.772))
    pl = Placement("box@table", "box", "table-small", world2obj=target)
    plan = _run(_start(PlanSkill(r, w.knowledge), PlanGoal("box", pl)))
    assert plan.ok, plan.message
    res = _run(_start(PlaceSkill(r), PlaceGoal("box", pl, plan.data["trajectory"])))
    assert res.ok, res.message
    assert r.hand.held_body is None and not r.hand.is_closed()
    r.sim_step(240)
    P = w.object_pose()
    assert np.linalg.norm(P[:3, 3] - target[:3, 3]) < 0.02
    assert P[2, 2] > 0.99                                  # upright
    w.client.close()


def test_a_glass_held_from_the_side_stays_upright_when_the_hand_opens():
    # the closed fingers press into the constrained glass; opening they dragged it along and it
    # fell over (measured: pushed 4-6 cm, 60-90 deg, in 3 of 3 robot trials on the flat area)
    from skills.grasps import grasps_for  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415

    w = world_in_front("table-small", "table-small")
    r = w.robot
    r.arm.reset(ready_q())
    r.sim_step(10)
    glass = get_object("martini_glass")
    h2o = next(g for g in grasps_for(glass) if g.name == "side").hand2obj
    table = w.room.scene.area("table-small")
    lo = float(glass.shape.mesh().bounds[0][2])
    # turned about its stem so that the palm faces away from the robot (as rank_for_grasp does)
    base = r.true_world2base()
    yaw = float(np.arctan2(base[1, 0], base[0, 0]))
    # table top 0.722 m (the box test's 10 cm box stands at 0.772)
    away = table.world2area[:2, 3] - base[:2, 3]
    xy = table.world2area[:2, 3] + 0.1 * away / np.linalg.norm(away)  # 10 cm past the table's centre
    target = transform_from(rot_z(yaw), (xy[0], xy[1], 0.722 - lo + 0.002))
    R = target @ invert_transform(h2o)
    assert R[2, 2] < 0.2  # the hand is horizontal: a side grasp
    assert grasp_into_hand(w, glass.shape, glass.mass, h2o)
    pl = Placement("glass@table", "martini_glass", "table-small", world2obj=target)
    plan = _run(_start(PlanSkill(r, w.knowledge), PlanGoal("martini_glass", pl)))
    assert plan.ok, plan.message
    res = _run(_start(PlaceSkill(r), PlaceGoal("martini_glass", pl, plan.data["trajectory"])))
    assert res.ok, res.message
    r.sim_step(480)
    P = w.object_pose()
    assert np.linalg.norm(P[:3, 3] - target[:3, 3]) < 0.02
    assert P[2, 2] > np.cos(np.radians(5.0))              # upright
    w.client.close()


def _start(skill, goal):
    skill.start(goal)
    return skill


def test_the_finger_model_follows_the_distal_angles_the_hand_reports_after_the_breakaway():
    """A proximal link stopped, its distal one curled on (the breakaway): the model follows the hand."""
    w = world_in_front("table-small", "table-small")
    r = w.robot
    shape = Shape((box((0.10, 0.10, 0.10)),))
    assert grasp_into_hand(w, shape, 0.2, transform_from(rot_x(np.pi), (0, 0, 0.06)))
    # the held box no longer collides with the fingers, so they stay where they stalled; curl the
    # distal joints on as a breakaway leaves them (measured on a plate: 1.17 / 1.08 / 0.18 rad
    # against proximal 0.09 / -0.31 / 0.27)
    for k, curl in enumerate((0.9, 0.6, 0.0)):
        j = r.joints.joint[f"bh_f{k + 1}_distal"]
        w.client.resetJointState(r.body, j, w.client.getJointState(r.body, j)[0] + curl)
    st = r.hand.state()
    assert st.distal_angles is not None
    coupled = [a / 3.0 for a in st.finger_angles]
    # the breakaway: at least one distal joint far from its coupled angle
    assert max(abs(d - c) for d, c in zip(st.distal_angles, coupled, strict=True)) > 0.2
    model = ArmModel()
    w2h = r.true_world2hand()
    err_reported, err_coupled = [], []
    for k, name in enumerate(("bh_f1", "bh_f2", "bh_f3")):
        ls = w.client.getLinkState(r.body, r.joints.link[f"{name}_distal_link"], computeForwardKinematics=1)
        R_true = np.asarray(w.client.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
        for dist, errs in ((st.distal_angles, err_reported), (None, err_coupled)):
            parts = model.parts_in_hand(r.arm.joint_positions(), st.finger_angles, first_link=7, distal_angles=dist)
            R_model = (w2h @ parts[-3 + k][1])[:3, :3]
            errs.append(float(np.degrees(np.arccos(np.clip((np.trace(R_model.T @ R_true) - 1) / 2, -1, 1)))))
    w.client.close()
    assert max(err_reported) < 5.0, err_reported     # F1/F2 measured 1.9 and 3.7 deg (spread joint under load)
    assert max(err_coupled) > 10.0, err_coupled


def test_the_set_down_rests_the_held_box_on_the_table_below_the_hand():
    # the put-back's last resort, for real: the box is lowered until it presses on the table,
    # released there, and stays (no fall from the air, as the runner's open hand did)
    from skills.goals import PutBackGoal  # noqa: PLC0415
    from skills.put_back import PutBackSkill  # noqa: PLC0415

    w, shape, h2o = _box_held_over_table()
    r = w.robot
    start = w.object_pose()
    assert start[2, 3] - 0.05 > 0.722 + 0.15                      # held well above the table top
    skill = PutBackSkill(r, None, PlaceSkill(r), lambda o: shape,  # type: ignore[arg-type]
                         lambda o: r.base.odometry() @ r.arm.fk() @ h2o)
    res = _run(_start(skill, PutBackGoal("box", set_down=True)))
    assert res.ok and res.data["where"] == "here", res.message
    assert res.message.endswith("(on contact)")
    assert r.hand.held_body is None and not r.hand.is_closed()
    r.sim_step(480)
    P = w.object_pose()
    assert P[2, 3] == pytest.approx(0.722 + 0.05, abs=0.01)        # resting on the table
    assert P[2, 2] > 0.99 and np.linalg.norm(P[:2, 3] - start[:2, 3]) < 0.03
    lin, _ = w.client.getBaseVelocity(w.body)
    assert np.linalg.norm(lin) < 0.01
    assert r.arm.fk()[2, 3] > (np.linalg.inv(r.base.odometry()) @ P)[2, 3] + 0.15   # the hand went back up
    w.client.close()
