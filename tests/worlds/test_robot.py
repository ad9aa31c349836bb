"""The simulated POLAR robot: URDF, WAM kinematics, hand grasping, base error, faults."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from placer_core.geometry import invert_transform
from placer_core.shapes import Shape, box, cylinder
from worlds.bullet.bodies import body_pose, create_body
from worlds.bullet.client import BulletClient
from worlds.bullet.kinect import KinectConfig
from worlds.bullet.polar import PolarConfig, PolarRobot
from worlds.robot import interface, kinematics, urdf

pytestmark = pytest.mark.sim

TABLE_TOP = 0.45
MUG_XY = (0.75, 0.0)
MUG_H = 0.12
DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # hand z pointing at the floor


def _mug(r: float = 0.04, h: float = MUG_H, t: float = 0.006, n: int = 12) -> Shape:
    """A mug from wall segments, a bottom and a handle (open top: a real cavity)."""
    red = (0.8, 0.2, 0.2, 1.0)
    parts = []
    for k in range(n):
        a = 2 * np.pi * k / n
        R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        parts.append(box((t, 2 * r * np.tan(np.pi / n) + 0.002, h), at=(r * np.cos(a), r * np.sin(a), h / 2), R=R,
                         rgba=red))
    parts.append(cylinder(r, 0.01, at=(0, 0, 0.005), rgba=red))
    parts.append(box((0.01, 0.03, 0.07), at=(0, r + 0.025, h / 2), rgba=red))
    return Shape(tuple(parts))


def _pose(R: np.ndarray, p: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


@pytest.fixture
def client() -> Iterator[BulletClient]:
    with BulletClient() as c:
        yield c


def _scene(client: BulletClient, config: PolarConfig | None = None,
           faults: interface.FaultPlan | None = None) -> tuple[PolarRobot, int, np.ndarray]:
    robot = PolarRobot(client, config=config or PolarConfig(kinect=KinectConfig(resolution_scale=0.5)), faults=faults)
    create_body(client, Shape((box((0.6, 0.6, TABLE_TOP)),)), 0.0, _pose(np.eye(3), (*MUG_XY, TABLE_TOP / 2)))
    mug, com = create_body(client, _mug(), 0.3, _pose(np.eye(3), (*MUG_XY, TABLE_TOP)))
    return robot, mug, com


def _move_hand(robot: PolarRobot, p: tuple[float, float, float], R: np.ndarray = DOWN, secs: float = 3.0) -> None:
    res = robot.arm.ik(_pose(R, p))
    assert res.success, res
    robot.arm.set_joint_targets(res.q)
    assert robot.wait(secs)


def _grasp_mug(robot: PolarRobot) -> None:
    _move_hand(robot, (*MUG_XY, TABLE_TOP + MUG_H + 0.12))
    _move_hand(robot, (*MUG_XY, TABLE_TOP + MUG_H + 0.03))
    robot.hand.close()
    robot.sim_step(240)


# --- kinematics --------------------------------------------------------------------------


def _dh_reference(q: np.ndarray) -> np.ndarray:
    """Independent standard-DH product Rz(q) Tz(d) Tx(a) Rx(alpha) from elementary matrices."""
    def rz(t: float) -> np.ndarray:
        c, s = np.cos(t), np.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def rx(t: float) -> np.ndarray:
        c, s = np.cos(t), np.sin(t)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def tr(x: float, z: float) -> np.ndarray:
        T = np.eye(4)
        T[0, 3], T[2, 3] = x, z
        return T

    table = [(0, -np.pi / 2, 0), (0, np.pi / 2, 0), (0.045, -np.pi / 2, 0.55), (-0.045, np.pi / 2, 0),
             (0, -np.pi / 2, 0.3), (0, np.pi / 2, 0), (0, 0, 0.06)]  # WAM manual Table 5
    T = np.eye(4)
    for (a, alpha, d), qi in zip(table, q, strict=True):
        T = T @ rz(qi) @ tr(0, d) @ tr(a, 0) @ rx(alpha)
    return T


def test_fk_matches_the_dh_table() -> None:
    assert np.allclose(kinematics.fk(np.zeros(7))[:3, 3], [0, 0, 0.91], atol=1e-12)
    assert np.allclose(kinematics.fk(np.array([0, 0, 0, np.pi / 2, 0, 0, 0]))[:3, 3], [0.405, 0, 0.595], atol=1e-12)
    rng = np.random.default_rng(1)
    for _ in range(100):
        q = rng.uniform(kinematics.WAM_LOWER, kinematics.WAM_UPPER)
        assert np.abs(kinematics.fk(q) - _dh_reference(q)).max() < 1e-12
    assert np.allclose(kinematics.WAM_LOWER, [-2.6, -2.0, -2.8, -0.9, -4.76, -1.6, -3.0])
    assert np.allclose(kinematics.WAM_UPPER, [2.6, 2.0, 2.8, 3.1, 1.24, 1.6, 3.0])


def test_jacobian_matches_finite_differences() -> None:
    q = np.random.default_rng(2).uniform(kinematics.WAM_LOWER, kinematics.WAM_UPPER)
    T, J = kinematics.jacobian(q)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = 1e-6
        dp = (kinematics.fk(q + dq)[:3, 3] - T[:3, 3]) / 1e-6
        assert np.allclose(dp, J[:3, i], atol=1e-5)


def test_urdf_chain_matches_kinematics_fk(client: BulletClient) -> None:
    robot = PolarRobot(client, world2base=_pose(np.eye(3), (1.0, -0.5, 0.0)))
    info = [client.getJointInfo(robot.body, robot.joints.joint[f"wam_j{i}"]) for i in range(1, 8)]
    assert np.allclose([i[8] for i in info], kinematics.WAM_LOWER)
    assert np.allclose([i[9] for i in info], kinematics.WAM_UPPER)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(kinematics.WAM_LOWER, kinematics.WAM_UPPER)
        robot.arm.reset(q)
        worst = max(worst, float(np.abs(robot.true_world2base() @ robot.arm.fk() - robot.true_world2hand()).max()))
    assert worst < 1e-3  # measured ~3e-7
    # shoulder 0.346 m above the WAM's own mount, which stands on the riser
    assert urdf.base2shoulder()[2, 3] == pytest.approx(urdf.BASE_TOP + urdf.ARM_RISER + 0.346)


def test_ik_solves_random_reachable_targets() -> None:
    rng = np.random.default_rng(4)
    f2h = urdf.flange2hand()
    ok = 0
    for i in range(30):
        q = rng.uniform(kinematics.WAM_LOWER, kinematics.WAM_UPPER)
        goal = kinematics.fk(q, flange2tool=f2h)
        res = kinematics.ik(goal, np.zeros(7), flange2tool=f2h, rng=np.random.default_rng(i))
        if res.success:
            ok += 1
            assert np.all(res.q >= kinematics.WAM_LOWER) and np.all(res.q <= kinematics.WAM_UPPER)
            assert np.linalg.norm(kinematics.fk(res.q, flange2tool=f2h)[:3, 3] - goal[:3, 3]) < 1e-3
    assert ok >= 28


def test_ik_reports_unreachable_target() -> None:
    goal = _pose(np.eye(3), (1.5, 0.0, 0.2))
    res = kinematics.ik(goal, restarts=2)
    assert not res.success and res.pos_err > 0.4


def test_ik_fails_at_once_beyond_the_wrist_reach_and_never_rules_out_a_reachable_pose() -> None:
    rng = np.random.default_rng(7)
    f2h = urdf.flange2hand()
    dists = []
    for _ in range(3000):
        q = rng.uniform(kinematics.WAM_LOWER, kinematics.WAM_UPPER)
        T = kinematics.fk(q, flange2tool=f2h)
        w = kinematics.wrist_centre(T, f2h)
        assert np.allclose(w, kinematics.fk_frames(q)[5][:3, 3], atol=1e-9)   # joints 5-7 meet there
        dists.append(float(np.linalg.norm(w)))
    assert max(dists) <= kinematics.WAM_WRIST_REACH + 1e-9     # sound: no pose of the arm is beyond it
    assert max(dists) > kinematics.WAM_WRIST_REACH - 0.01      # tight: the arm gets within 1 cm of it
    # a palm pose whose wrist centre is 2 cm beyond: no iterations spent
    T = kinematics.fk(np.zeros(7), flange2tool=f2h)
    w = kinematics.wrist_centre(T, f2h)
    T[:3, 3] += w / np.linalg.norm(w) * (kinematics.WAM_WRIST_REACH + 0.02 - np.linalg.norm(w))
    res = kinematics.ik(T, np.zeros(7), flange2tool=f2h)
    assert not res.success and res.iterations == 0 and res.pos_err == pytest.approx(0.02, abs=1e-6)


# --- hand ----------------------------------------------------------------------------------


def test_hand_closes_on_mug_and_holds_it_while_the_arm_moves(client: BulletClient) -> None:
    robot, mug, com = _scene(client)
    _grasp_mug(robot)
    st = robot.hand.state()
    assert st.contacts == (True, True, True) and st.holding and robot.hand.grasped()
    assert robot.hand.held_body == mug
    hand2obj = invert_transform(robot.true_world2hand()) @ body_pose(client, mug, com)
    _move_hand(robot, (0.6, 0.2, 0.9), secs=4.0)
    q0 = robot.arm.joint_positions()
    worst = 0.0
    for k in range(30):  # a swinging joint trajectory, wrist roll included
        robot.arm.set_joint_targets(q0 + np.array([0.8, 0.3, 0.5, -0.4, 0.8, 0.5, 1.5]) * np.sin(k / 30 * 2 * np.pi))
        robot.sim_step(24)
        now = invert_transform(robot.true_world2hand()) @ body_pose(client, mug, com)
        worst = max(worst, float(np.linalg.norm(now[:3, 3] - hand2obj[:3, 3])))
    assert body_pose(client, mug, com)[2, 3] > TABLE_TOP + 0.2  # lifted off the table
    assert worst < 0.015
    z_released = body_pose(client, mug, com)[2, 3]
    robot.hand.open()
    robot.sim_step(240)
    assert robot.hand.held_body is None and not robot.hand.grasped()
    assert body_pose(client, mug, com)[2, 3] < z_released - 0.2  # it fell out of the open hand


def test_opening_the_hand_lets_a_set_down_object_stay_where_it_was_put(client: BulletClient) -> None:
    # the closed fingers press into a constrained object; opening, they used to drag it along
    # (a martini glass set down upright was pulled 6 cm and fell over)
    robot, mug, com = _scene(client)
    _grasp_mug(robot)
    _move_hand(robot, (*MUG_XY, TABLE_TOP + MUG_H + 0.09))
    _move_hand(robot, (*MUG_XY, TABLE_TOP + MUG_H + 0.031))
    put = body_pose(client, mug, com)
    robot.hand.open()
    robot.sim_step(240)
    now = body_pose(client, mug, com)
    assert robot.hand.held_body is None and not robot.hand.grasped()
    assert np.linalg.norm(now[:3, 3] - put[:3, 3]) < 0.005
    assert now[2, 2] > np.cos(np.radians(3.0))  # still upright
    robot.hand.close()  # the fingers collide with it again: a new grasp holds it
    robot.sim_step(240)
    assert robot.hand.held_body == mug and robot.hand.state().contacts == (True, True, True)


def test_hand_grips_by_friction_alone(client: BulletClient) -> None:
    robot, mug, com = _scene(client, PolarConfig(grasp_constraint=False, finger_force=6.0))
    _grasp_mug(robot)
    assert robot.hand.held_body is None and robot.hand.grasped()
    z0 = body_pose(client, mug, com)[2, 3]
    _move_hand(robot, (*MUG_XY, TABLE_TOP + MUG_H + 0.2))
    assert body_pose(client, mug, com)[2, 3] - z0 > 0.1


def test_hand_closing_on_nothing_is_not_holding(client: BulletClient) -> None:
    robot = PolarRobot(client)
    robot.hand.close()
    robot.sim_step(480)
    st = robot.hand.state()
    assert st.closed and not st.holding and st.contacts == (False, False, False)
    assert min(st.finger_angles) > urdf.PROXIMAL_MAX - 0.05


def test_slip_and_drop_faults_lose_the_object(client: BulletClient) -> None:
    robot, mug, com = _scene(client, faults=interface.FaultPlan(grasp_slip_prob=1.0, slip_delay_s=1.0))
    _grasp_mug(robot)
    assert robot.hand.held_body == mug
    _move_hand(robot, (*MUG_XY, TABLE_TOP + MUG_H + 0.25))
    robot.sim_step(480)
    h2o = invert_transform(robot.true_world2hand()) @ body_pose(client, mug, com)
    assert robot.hand.held_body is None and np.linalg.norm(h2o[:3, 3]) > 0.1  # slipped out, fell away

    with BulletClient() as c2:
        robot2, mug2, com2 = _scene(c2)
        _grasp_mug(robot2)
        robot2.set_faults(interface.FaultPlan(drop_at_time=robot2.time() + 0.5))
        _move_hand(robot2, (*MUG_XY, TABLE_TOP + MUG_H + 0.25))
        robot2.sim_step(480)
        assert not robot2.hand.grasped() and body_pose(c2, mug2, com2)[2, 3] < TABLE_TOP + 0.2


# --- base ----------------------------------------------------------------------------------


def test_base_reaches_commanded_pose_only_to_about_10cm(client: BulletClient) -> None:
    robot = PolarRobot(client, config=PolarConfig(seed=5))
    errs, yaw_errs = [], []
    for k in range(16):
        robot.base.command_velocity(0.5, 0.0 if k % 2 else 0.2, 0.3)
        robot.sim_step(480)
        robot.base.stop()
        robot.sim_step(120)
        odom, true = robot.base.odometry(), robot.true_world2base()
        errs.append(np.linalg.norm(odom[:2, 3] - true[:2, 3]))
        yaw_errs.append(abs(np.arctan2((odom[:3, :3].T @ true[:3, :3])[1, 0], (odom[:3, :3].T @ true[:3, :3])[0, 0])))
        robot.base.reset_odometry(true)  # as localisation would
    rms = float(np.sqrt(np.mean(np.square(errs))))
    assert 0.06 < rms < 0.15
    assert np.degrees(np.sqrt(np.mean(np.square(yaw_errs)))) < 8.0
    # odometry reports the commanded motion exactly: 2 s at 0.5 m/s from the reset pose
    start = robot.base.odometry()
    robot.base.command_velocity(0.5, 0.0, 0.0)
    robot.sim_step(480)
    robot.base.stop()
    assert np.linalg.norm(robot.base.odometry()[:3, 3] - start[:3, 3]) == pytest.approx(1.0, abs=1e-9)


def test_base_without_error_tracks_and_carries_the_arm(client: BulletClient) -> None:
    robot = PolarRobot(client, config=PolarConfig(pose_sigma_xy=0.0, pose_sigma_yaw_deg=0.0))
    robot.base.command_velocity(0.4, -0.2, 0.0)
    robot.sim_step(600)
    robot.base.stop()
    robot.sim_step(120)
    assert np.linalg.norm(robot.true_world2base()[:2, 3] - [1.0, -0.5]) < 0.01
    assert np.abs(robot.true_world2base() @ robot.arm.fk() - robot.true_world2hand()).max() < 1e-3


def test_base_turned_past_half_a_turn_starts_its_next_segment_where_it_is(client: BulletClient) -> None:
    # the yaw joint keeps its turns (here -209 deg); a set-point from the wrapped pose (+151 deg)
    # made the next segment spin the base a full turn at full force
    a = np.radians(120.0)
    world2base = np.eye(4)
    world2base[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    robot = PolarRobot(client, world2base,
                       config=PolarConfig(pose_sigma_xy=0.0, pose_sigma_yaw_deg=0.0))
    robot.base.command_velocity(0.0, 0.0, -1.0)
    robot.sim_step(int(round(5.7 * 240)))   # 120 - 327 = -207 deg on the joint
    robot.base.stop()
    robot.sim_step(120)
    yaws = []
    robot.base.command_velocity(0.2, 0.0, 0.0)
    for _ in range(48):
        robot.sim_step(5)
        T = robot.true_world2base()
        yaws.append(np.degrees(np.arctan2(T[1, 0], T[0, 0])))
    robot.base.stop()
    assert np.degrees(np.arctan2(*robot.true_world2base()[[1, 0], 0])) == pytest.approx(153.4, abs=2.0)
    assert np.ptp(np.unwrap(np.radians(yaws))) < np.radians(2.0)   # it drove straight, no spin


def test_blocked_path_fault_stalls_the_base(client: BulletClient) -> None:
    robot = PolarRobot(client, config=PolarConfig(pose_sigma_xy=0.0, pose_sigma_yaw_deg=0.0),
                       faults=interface.FaultPlan(base_blocked_after_m=0.3))
    robot.base.command_velocity(0.5, 0.0, 0.0)
    robot.sim_step(480)
    assert robot.base.is_stalled()
    assert robot.true_world2base()[0, 3] == pytest.approx(0.3, abs=0.02)
    assert robot.base.odometry()[0, 3] == pytest.approx(1.0, abs=1e-6)


def test_the_base_passes_over_a_pen_but_pushes_a_block(client: BulletClient) -> None:
    # a pen the survey never saw lies in the base's way: the deck (4 cm up) must pass over it,
    # not push it ahead for metres; an 8 cm block beside it is pushed (contact is real)
    create_body(client, Shape((box((8.0, 8.0, 0.1)),)), 0.0, _pose(np.eye(3), (0.0, 0.0, -0.05)))
    pen, pen_com = create_body(client, Shape((box((0.015, 0.14, 0.016)),)), 0.02, _pose(np.eye(3), (0.8, 0.0, 0.008)))
    block, block_com = create_body(client, Shape((box((0.1, 0.1, 0.08)),)), 0.3, _pose(np.eye(3), (0.8, -0.15, 0.04)))
    robot = PolarRobot(client, config=PolarConfig(pose_sigma_xy=0.0, pose_sigma_yaw_deg=0.0))
    robot.base.command_velocity(0.4, 0.0, 0.0)
    robot.sim_step(720)   # 1.2 m: the deck's front (0.33 m ahead of the centre) passes both
    robot.base.stop()
    robot.sim_step(120)
    assert robot.true_world2base()[0, 3] == pytest.approx(1.2, abs=0.02)
    assert np.linalg.norm(body_pose(client, pen, pen_com)[:2, 3] - [0.8, 0.0]) < 0.01
    assert body_pose(client, block, block_com)[0, 3] > 1.0


def test_robot_satisfies_the_protocols(client: BulletClient) -> None:
    robot = PolarRobot(client)
    assert isinstance(robot, interface.Robot)
    assert isinstance(robot.base, interface.Base) and isinstance(robot.arm, interface.Arm)
    assert isinstance(robot.hand, interface.Hand) and isinstance(robot.camera, interface.Camera)
    with pytest.raises(ValueError, match="q"):
        robot.arm.set_joint_targets(np.zeros(6))


def test_capture_held_object_from_five_views(client: BulletClient) -> None:
    robot, mug, com = _scene(client)
    _grasp_mug(robot)
    _move_hand(robot, (0.6, 0.0, 0.9))
    hand2mug = invert_transform(robot.true_world2hand()) @ body_pose(client, mug, com)  # ground truth, to score
    views = robot.capture_held_object(5)
    assert len(views.frames) == 5
    centres = []
    for f, w2h in zip(views.frames, views.world2hand, strict=True):
        world2mug = w2h @ hand2mug
        on_mug = f.gt_segmentation.ravel()[f.pixel_index] == mug
        assert on_mug.sum() > 100  # at 320x240
        # every view's points lie on the mug (odometry is exact here, so belief = truth)
        local = (invert_transform(world2mug) @ np.c_[f.points[on_mug], np.ones(on_mug.sum())].T).T[:, :3]
        inside = np.all((local > [-0.05, -0.05, -0.01]) & (local < [0.05, 0.09, MUG_H + 0.01]), axis=1)
        assert inside.mean() > 0.95
        centres.append(local.mean(0))
    assert robot.hand.held_body == mug
    # the views see different sides: the visible centroid moves around the mug
    assert np.ptp(np.array(centres)[:, :2], axis=0).max() > 0.02
