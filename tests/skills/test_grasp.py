"""The grasp skill and the predefined grasps: fake-robot failure reasons, pybullet lift and slip."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from placer_core.geometry import invert_transform, rot_z, transform_points
from placer_core.shapes import Shape, box
from skills.goals import GraspGoal
from skills.grasp import GraspConfig, GraspSkill
from skills.grasps import grasps_for
from skills.infer import MIN_BOX_EXTENT, box_geometry
from skills.result import FailureReason, SkillResult
from worlds.library.objects import all_objects, get_object
from worlds.robot import kinematics as kin
from worlds.robot import urdf
from worlds.robot.interface import HandState, IKResult


def _run(skill: GraspSkill, n: int = 2000) -> SkillResult:
    for _ in range(n):
        r = skill.step()
        if r.done:
            return r
    raise AssertionError("grasp did not finish")


def test_every_library_object_has_a_grasp_with_fingers_across_a_narrow_part() -> None:
    objs = all_objects()
    for oid, m in objs.items():
        gs = grasps_for(m)
        assert gs, oid
        for g in gs:
            R = g.obj2hand[:3, :3]
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) == pytest.approx(1.0)
    mug = grasps_for(get_object("mug"))[0]
    assert mug.name == "top" and mug.obj2hand[2, 2] == pytest.approx(-1.0)  # approach straight down
    assert grasps_for(get_object("plate"))[0].name == "rim" and grasps_for(get_object("plate"))[0].yaw_free
    assert np.allclose(mug.hand2obj @ mug.obj2hand, np.eye(4))


class _Arm:
    def __init__(self, reach_ok: bool) -> None:
        self.q = np.zeros(7)
        self.reach_ok = reach_ok
        self.base2shoulder = urdf.base2shoulder()
        self.lower, self.upper = kin.WAM_LOWER, kin.WAM_UPPER

    def joint_positions(self) -> np.ndarray:
        return self.q.copy()

    def set_joint_targets(self, q: np.ndarray) -> None:
        self.q = np.asarray(q, dtype=np.float64).copy()

    def at_target(self, tol: float = 0.01) -> bool:
        return True

    def fk(self, q: np.ndarray | None = None) -> np.ndarray:
        return kin.fk(self.q if q is None else q, self.base2shoulder, urdf.flange2hand())

    def ik(self, T: np.ndarray, q0: np.ndarray | None = None) -> IKResult:
        return IKResult(np.zeros(7), self.reach_ok, 0.0, 0.0, 1)


class _Hand:
    def __init__(self, holds: bool, slips_after: int | None) -> None:
        self.closed, self.holds, self.slips_after, self.ticks = False, holds, slips_after, 0

    def open(self) -> None:
        self.closed = False

    def close(self) -> None:
        self.closed = True
        self.ticks = 0

    def state(self) -> HandState:
        hold = self.closed and self.holds and (self.slips_after is None or self.ticks < self.slips_after)
        return HandState(self.closed, (1.0, 1.0, 1.0), (hold, hold, hold), hold)


class _Base:
    def odometry(self) -> np.ndarray:
        return np.eye(4)


class FakeRobot:
    def __init__(self, reach_ok: bool = True, holds: bool = True, slips_after: int | None = None) -> None:
        self.arm, self.hand, self.base = _Arm(reach_ok), _Hand(holds, slips_after), _Base()

    def sim_step(self, n: int = 1) -> None:
        self.hand.ticks += 1


def _skill(robot: FakeRobot, pose: tuple[float, float, float] = (0.7, 0.0, 0.5), known: bool = True) -> GraspSkill:
    mug = get_object("mug-01")
    W = np.eye(4)
    W[:3, 3] = pose
    return GraspSkill(robot, lambda o: mug, lambda o: W if known else None,  # type: ignore[arg-type]
                      GraspConfig(refine=False))


@pytest.mark.parametrize(("robot", "pose", "known", "reason"), [
    (FakeRobot(), (0.7, 0.0, 0.5), False, FailureReason.OBJECT_LOST),
    (FakeRobot(reach_ok=False), (0.7, 0.0, 0.5), True, FailureReason.NO_IK),
    (FakeRobot(reach_ok=False), (2.5, 0.0, 0.5), True, FailureReason.UNREACHABLE),
    (FakeRobot(holds=False), (0.7, 0.0, 0.5), True, FailureReason.GRASP_FAILED),
    (FakeRobot(slips_after=20), (0.7, 0.0, 0.5), True, FailureReason.GRASP_SLIPPED),
])
def test_grasp_failure_reasons(robot: FakeRobot, pose: tuple[float, float, float], known: bool,
                               reason: FailureReason) -> None:
    sk = _skill(robot, pose, known)
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    assert res.reason is reason, res.message
    if reason in (FailureReason.GRASP_FAILED, FailureReason.GRASP_SLIPPED):
        assert not robot.hand.closed  # opened: safe


def test_grasp_success_on_fake_and_cancel_idempotent() -> None:
    robot = FakeRobot()
    sk = _skill(robot)
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    assert res.ok and res.data["holding"] == "mug-01" and res.data["hand2obj"].shape == (4, 4)
    sk.start(GraspGoal("mug-01"))
    sk.step()
    sk.cancel()
    sk.cancel()
    assert sk.last is not None and sk.last.reason is FailureReason.CANCELLED


# --- pybullet ---------------------------------------------------------------------------------


def _table_mug(slip: bool):  # type: ignore[no-untyped-def]
    from placer_core.shapes import Shape, box  # noqa: PLC0415
    from worlds.bullet.bodies import create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.robot.interface import FaultPlan  # noqa: PLC0415

    c = BulletClient()
    robot = PolarRobot(c, config=PolarConfig(kinect=KinectConfig(resolution_scale=0.5)),
                       faults=FaultPlan(grasp_slip_prob=1.0) if slip else None)
    T = np.eye(4)
    T[:3, 3] = (0.75, 0.0, 0.225)
    create_body(c, Shape((box((0.6, 0.6, 0.45)),)), 0.0, T)
    mug = get_object("mug-01")
    W = np.eye(4)
    W[:3, 3] = (0.72, 0.03, 0.45 + mug.shape.extents()[2] / 2 + 0.002)
    body, com = create_body(c, mug.shape, mug.mass, W, mug.friction)
    robot.sim_step(120)
    belief = W.copy()
    belief[:2, 3] += (0.02, -0.015)  # the executive's belief is 2.5 cm off: perception refines it
    return c, robot, mug, body, com, belief


@pytest.mark.sim
def test_grasp_lifts_a_mug_from_a_table() -> None:
    from worlds.bullet.bodies import body_pose  # noqa: PLC0415

    c, robot, mug, body, com, belief = _table_mug(slip=False)
    with c:
        z0 = body_pose(c, body, com)[2, 3]
        sk = GraspSkill(robot, lambda o: mug, lambda o: belief)
        sk.start(GraspGoal("mug-01"))
        res = _run(sk)
        assert res.ok, res.message
        W = body_pose(c, body, com)  # ground truth: scoring only
        assert W[2, 3] - z0 > 0.1 and robot.hand.state().holding
        assert np.linalg.norm(res.data["world2obj"][:2, 3] - (0.72, 0.03)) < 0.015  # refined belief
        h2o_true = invert_transform(robot.true_world2hand()) @ W
        assert np.linalg.norm(res.data["hand2obj"][:3, 3] - h2o_true[:3, 3]) < 0.03


@pytest.mark.sim
def test_slipped_grasp_is_reported() -> None:
    c, robot, mug, body, com, belief = _table_mug(slip=True)
    with c:
        sk = GraspSkill(robot, lambda o: mug, lambda o: belief)
        sk.start(GraspGoal("mug-01"))
        res = _run(sk)
        assert res.reason is FailureReason.GRASP_SLIPPED, res.message
        assert not robot.hand.state().holding


def test_top_grasps_keep_open_fingertips_above_the_support() -> None:
    from skills.grasps import FINGER_REACH, FLOOR_CLEARANCE, NARROW  # noqa: PLC0415

    for oid in ("small_bottle-01", "mug-01", "book-01"):
        m = get_object(oid)
        bottom = float(m.shape.bounds()[0][2])
        tops = [g for g in grasps_for(m) if g.name == "top"]
        assert tops, oid
        for g in tops:
            # palm height above the object's bottom minus the open fingers' reach
            assert g.obj2hand[2, 3] - bottom - FINGER_REACH >= FLOOR_CLEARANCE - 1e-9, oid
    # the 8 cm bottle: 3 cm above its top would put the fingertips 2 cm into the floor
    bottle = get_object("small_bottle-01")
    assert bottle.shape.extents()[2] + 0.03 < FINGER_REACH
    # thinner than the F1-F2 gap: gripped from the side first (all three fingers touch)
    assert max(bottle.shape.extents()[:2]) < NARROW and grasps_for(bottle)[0].name == "side"
    # the book stands on its spine edge: fingers close across its 2.2 cm thickness (hand x ~ obj y)
    book = grasps_for(get_object("book-01"))[0]
    assert abs(book.obj2hand[1, 0]) == pytest.approx(1.0)


def _lying(oid: str, xy: tuple[float, float]) -> np.ndarray:
    """world2obj of ``oid`` on its side on the floor at ``xy`` (its z along the world's y)."""
    from worlds.library.objects import get_object  # noqa: PLC0415

    m = get_object(oid)
    W = np.eye(4)
    W[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # rot_x(90 deg)
    W[:3, 3] = (xy[0], xy[1], m.shape.extents()[1] / 2 + 0.001)
    return W


def test_grasps_of_a_fallen_object_come_from_above_and_clear_the_floor() -> None:
    from skills.grasps import FINGER_REACH, FLOOR_CLEARANCE, PINCH_PRESS, grasps_for_pose  # noqa: PLC0415

    for oid in ("small_bottle-01", "book-01", "mug-01"):
        m = get_object(oid)
        W = _lying(oid, (0.0, 0.0))
        upright = grasps_for_pose(m, np.eye(4))  # upright: the predefined ones
        predefined = grasps_for(m)
        assert [(g.name, g.obj2hand.tobytes()) for g in upright] == [(g.name, g.obj2hand.tobytes()) for g in predefined]
        gs = grasps_for_pose(m, W)
        assert gs, oid
        verts = np.concatenate([p.mesh().vertices for p in m.shape.parts]) @ W[:3, :3].T + W[:3, 3]
        for g in gs:
            world2hand = W @ g.obj2hand
            assert world2hand[:3, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-9), oid  # straight down
            # an edge pinch of a flat book goes lower (fingertips pressed to the floor) by design
            clearance = FLOOR_CLEARANCE if g.name == "top" else -PINCH_PRESS
            assert world2hand[2, 3] - FINGER_REACH >= verts[:, 2].min() + clearance - 1e-9, oid
            if g.name != "top":
                continue
            # above the middle of the lying object, fingers across its narrow side
            assert np.linalg.norm(world2hand[:2, 3] - 0.5 * (verts.min(0) + verts.max(0))[:2]) < 1e-6, oid
    # the bottle lies along the world's y: its 4.4 cm diameter is across x, so the fingers close along x
    g = grasps_for_pose(get_object("small_bottle-01"), _lying("small_bottle-01", (0.0, 0.0)))[0]
    assert abs((_lying("small_bottle-01", (0.0, 0.0)) @ g.obj2hand)[0, 0]) == pytest.approx(1.0)


def _robot_on_floor(c: Any) -> Any:
    """A POLAR robot at the origin of client ``c``, on a 4 x 4 m floor whose top is z = 0."""
    from placer_core.shapes import Shape, box  # noqa: PLC0415
    from worlds.bullet.bodies import create_body  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415

    robot = PolarRobot(c, config=PolarConfig(kinect=KinectConfig(resolution_scale=0.5)))
    floor = np.eye(4)
    floor[2, 3] = -0.05
    create_body(c, Shape((box((4.0, 4.0, 0.1)),)), 0.0, floor)
    return robot


@pytest.mark.sim
def test_grasp_lifts_a_bottle_fallen_on_the_floor() -> None:
    # measured in tidy-small before: the upright grasps of a fallen bottle, all 16 without IK
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415

    bottle = get_object("small_bottle-01")
    with BulletClient() as c:
        robot = _robot_on_floor(c)
        W = _lying("small_bottle-01", (0.62, 0.05))
        body, com = create_body(c, bottle.shape, bottle.mass, W, bottle.friction)
        robot.sim_step(120)
        belief = body_pose(c, body, com)   # as the executive would have registered it
        sk = GraspSkill(robot, lambda o: bottle, lambda o: belief, config=GraspConfig(refine=False))
        sk.start(GraspGoal("small_bottle-01"))
        res = _run(sk)
        assert res.ok, res.message
        assert body_pose(c, body, com)[2, 3] > 0.1 and robot.hand.state().holding  # lifted


def test_flat_objects_are_gripped_with_the_fingertips_along_the_floor() -> None:
    from skills.grasps import FINGER_REACH, FLAT, FLAT_CLEARANCE, FLOOR_CLEARANCE, grasps_for_pose  # noqa: PLC0415

    for oid, flat in (("stationery-01", True), ("stationery-03", True), ("small_bottle-01", False)):
        m = get_object(oid)
        W = _lying(oid, (0.0, 0.0))
        verts = np.concatenate([p.mesh().vertices for p in m.shape.parts]) @ W[:3, :3].T + W[:3, 3]
        assert (np.ptp(verts[:, 2]) < FLAT) == flat, oid
        tops = [W @ g.obj2hand for g in grasps_for_pose(m, W) if g.name == "top"]
        assert tops, oid
        assert all(g.sweep == flat for g in grasps_for_pose(m, W)), oid   # the palm follows the fingers down
        for T in tops:
            clearance = T[2, 3] - FINGER_REACH - verts[:, 2].min()
            if flat:   # the fingertips close along the floor
                assert clearance == pytest.approx(FLAT_CLEARANCE), oid
            else:
                assert clearance >= FLOOR_CLEARANCE - 1e-9, oid


@pytest.mark.sim
@pytest.mark.parametrize("oid", ["stationery-03", "stationery-07"])
def test_grasp_lifts_a_pen_and_an_eraser_from_the_floor(oid: str) -> None:
    # with the open fingertips 8 mm above the floor they closed over these (polar bench grasp
    # --modes model, 13 stationery and utensils: 1 lifted; 5 with them 1 mm above it)
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415

    m = get_object(oid)
    with BulletClient() as c:
        robot = _robot_on_floor(c)
        W = _lying(oid, (0.62, 0.05)) if m.shape.extents()[2] > 0.05 else np.eye(4)
        if m.shape.extents()[2] <= 0.05:   # the eraser lies flat as modelled
            W[:3, 3] = (0.62, 0.05, m.shape.extents()[2] / 2 + 0.001)
        body, com = create_body(c, m.shape, m.mass, W, m.friction)
        robot.sim_step(120)
        belief = body_pose(c, body, com)   # as the executive would have registered it
        z0 = belief[2, 3]
        sk = GraspSkill(robot, lambda o: m, lambda o: belief, config=GraspConfig(refine=False))
        sk.start(GraspGoal(oid))
        res = _run(sk)
        assert res.ok, res.message
        assert body_pose(c, body, com)[2, 3] - z0 > 0.05 and robot.hand.state().holding  # lifted



def test_fingertip_rise_is_the_lowest_point_of_the_modelled_finger() -> None:
    # the palm of a sweeping close follows the fingers down by this: it must be the finger's own
    # lowest point (the distal box's outer corner), else the fingertips dig into the support
    from placer_core.geometry import transform_points  # noqa: PLC0415
    from skills.grasps import fingertip_rise  # noqa: PLC0415
    from worlds.robot.arm_model import ArmModel  # noqa: PLC0415

    arm = ArmModel()
    parts = arm.hand_parts

    def deepest(theta: float) -> float:   # along the flange's z (the approach), F1..F3 alike at spread 0
        frames = arm.finger_frames(np.eye(4), (theta, theta, theta))
        out = []
        for part, T in zip(parts[1:], frames, strict=True):
            out.append(transform_points(T, np.asarray(part.shape.parts[0].mesh().vertices))[:, 2].max())
        return float(max(out))

    open_depth = deepest(0.0)
    for theta in (0.05, 0.2, 0.3, 0.45, 0.6):
        assert open_depth - deepest(theta) == pytest.approx(fingertip_rise(theta), abs=1e-6), theta
    assert fingertip_rise(0.0) == 0.0


@pytest.mark.sim
@pytest.mark.parametrize("sweep", [True, False])
def test_a_pen_is_lifted_from_the_floor_only_when_the_palm_follows_the_closing_fingers(sweep: bool) -> None:
    # an 8 mm pen lying on the floor: from 1 mm above it the fingertips rose over it while closing
    # (polar bench grasp: "closed on nothing" with the model known, in office-1 and office-2)
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415

    m = get_object("stationery-01")
    with BulletClient() as c:
        robot = _robot_on_floor(c)
        body, com = create_body(c, m.shape, m.mass, _lying("stationery-01", (0.62, 0.05)), m.friction)
        robot.sim_step(120)
        belief = body_pose(c, body, com)
        z0 = belief[2, 3]
        cfg = GraspConfig(refine=False, sweep_max_angle=0.6 if sweep else 0.0)
        sk = GraspSkill(robot, lambda o: m, lambda o: belief, config=cfg)
        sk.start(GraspGoal("stationery-01"))
        res = _run(sk)
        lifted = bool(body_pose(c, body, com)[2, 3] - z0 > 0.05 and robot.hand.state().holding)
        assert res.ok == lifted == sweep, res.message
        if not sweep:
            assert res.reason == FailureReason.GRASP_FAILED


def _top_cloud(oid: str, W: np.ndarray, above: float = 0.004) -> np.ndarray:
    """(N, 3) world points of ``oid`` at ``W`` a camera above could see: its surface over ``above``."""
    from placer_core.geometry import transform_points  # noqa: PLC0415

    pts = transform_points(W, get_object(oid).shape.sample_surface(3000, np.random.default_rng(0))[0])
    return pts[pts[:, 2] > above]


def test_an_unmodelled_object_on_the_floor_is_a_box_down_to_the_floor() -> None:
    # a camera sees a thin object's top only: padded to 2 cm about its cloud, a pen's box reached
    # under the floor and its grasp closed over the pen (polar bench grasp --modes kinect)
    from skills.grasps import FINGER_REACH, FLAT, FLAT_CLEARANCE, grasps_for_pose  # noqa: PLC0415
    from skills.perception.clouds import upright_box_pose  # noqa: PLC0415

    for oid in ("stationery-07", "stationery-03", "small_bottle-01"):
        m = get_object(oid)
        W = _lying(oid, (0.6, 0.0)) if m.shape.extents()[2] > 0.05 else np.eye(4)
        if m.shape.extents()[2] <= 0.05:
            W[:3, 3] = (0.6, 0.0, m.shape.extents()[2] / 2)
        verts = np.concatenate([p.mesh().vertices for p in m.shape.parts]) @ W[:3, :3].T + W[:3, 3]
        height = float(np.ptp(verts[:, 2]))
        pts = _top_cloud(oid, W)
        belief = upright_box_pose(pts)
        on_floor = box_geometry("b", belief, pts, support_z=0.0)
        padded = box_geometry("b", belief, pts)
        lo, hi = (belief @ np.append(c, 1.0) for c in on_floor.shape.parts[0].mesh().bounds)
        assert lo[2] == pytest.approx(0.0, abs=1e-9), oid          # down to the floor
        assert hi[2] == pytest.approx(height, abs=0.004), oid      # up to its top
        assert padded.shape.extents()[2] >= MIN_BOX_EXTENT - 1e-9
        for model, flat in ((on_floor, height < FLAT), (padded, False)):
            for g in grasps_for_pose(model, belief):
                if g.name == "top":
                    tips = (belief @ g.obj2hand)[2, 3] - FINGER_REACH
                    assert (tips == pytest.approx(FLAT_CLEARANCE, abs=1e-6)) == flat, (oid, tips)


@pytest.mark.sim
def test_an_eraser_known_only_by_its_box_is_lifted_from_the_floor() -> None:
    # its box from the top surface a camera sees, down to the floor: the flat grasp (closed over
    # it from the box padded to 2 cm: polar bench grasp --modes kinect, 0 of 2 lifted, then 2)
    from skills.infer import box_geometry  # noqa: PLC0415
    from skills.perception.clouds import upright_box_pose  # noqa: PLC0415
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415

    m = get_object("stationery-07")
    with BulletClient() as c:
        robot = _robot_on_floor(c)
        W = np.eye(4)
        W[:3, :3] = rot_z(0.4)
        W[:3, 3] = (0.62, 0.05, m.shape.extents()[2] / 2 + 0.001)
        body, com = create_body(c, m.shape, m.mass, W, m.friction)
        robot.sim_step(120)
        rest = body_pose(c, body, com)
        pts = _top_cloud("stationery-07", rest)
        belief = upright_box_pose(pts)
        known = box_geometry("eraser-box", belief, pts, support_z=0.0)
        sk = GraspSkill(robot, lambda o: known, lambda o: belief, config=GraspConfig(refine=False))
        sk.start(GraspGoal("eraser"))
        res = _run(sk)
        assert res.ok, res.message
        assert body_pose(c, body, com)[2, 3] - rest[2, 3] > 0.05 and robot.hand.state().holding


def test_an_object_the_close_view_shows_elsewhere_is_lost_and_a_moved_one_is_grasped_where_it_is() -> None:
    from types import SimpleNamespace  # noqa: PLC0415

    robot = FakeRobot()
    # the support under the believed place is in sight: 20 points 5 cm under its centre
    support = np.tile([0.7, 0.0, 0.45], (20, 1))
    view = {"points": support}
    robot.camera = SimpleNamespace(look_at=lambda p: None,  # type: ignore[attr-defined]
                                   capture=lambda: SimpleNamespace(points=view["points"],
                                                                   colors=np.zeros((len(view["points"]), 3))))
    mug = get_object("mug-01")
    belief = {"mug-01": np.eye(4)}
    belief["mug-01"][:3, 3] = (0.7, 0.0, 0.5)
    # the fake camera gives points, no depth image (so no seen-empty test)
    one = GraspConfig(refine=False, locate_frames=1, empty_fraction=None)
    lost = GraspSkill(robot, lambda o: mug, belief.get, one,  # type: ignore[arg-type]
                      recognise=lambda o, view, colors, frame: None)
    lost.start(GraspGoal("mug-01"))
    res = _run(lost)
    assert res.reason is FailureReason.OBJECT_LOST and not robot.hand.closed and res.data["place_empty"] is True
    # the same verdict with its place out of sight (no point near it): grasped where it was believed
    view["points"] = np.zeros((0, 3))
    hidden = GraspSkill(robot, lambda o: mug, belief.get, one,  # type: ignore[arg-type]
                        recognise=lambda o, view, colors, frame: None)
    hidden.start(GraspGoal("mug-01"))
    res = _run(hidden)
    assert res.ok and res.data["world2obj"][0, 3] == pytest.approx(0.7)
    robot.hand.open()

    def moved(oid: str, view: np.ndarray, colors: np.ndarray, frame: object) -> bool:   # found 8 cm further on
        belief[oid] = belief[oid].copy()
        belief[oid][0, 3] += 0.08
        return False
    sk = GraspSkill(robot, lambda o: mug, belief.get, one,  # type: ignore[arg-type]
                    recognise=moved)
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    assert res.ok and res.data["world2obj"][0, 3] == pytest.approx(0.78)   # grasped where it is now


def test_the_locate_view_is_the_latest_frame_when_the_head_still_moves() -> None:
    from types import SimpleNamespace  # noqa: PLC0415

    from worlds.robot.interface import CameraFrame, CameraIntrinsics  # noqa: PLC0415

    intr = CameraIntrinsics().scaled(0.125)
    frames: list[CameraFrame] = []

    def capture() -> CameraFrame:   # each frame 2 degrees further round: never one still view
        k = len(frames)
        T = np.eye(4)
        T[:3, :3] = rot_z(np.radians(2.0 * k))
        depth = np.full((intr.height, intr.width), 1.0 + k)
        idx, cam = intr.unproject(depth, depth > 0)
        z = np.zeros(depth.shape, np.int64)
        frames.append(CameraFrame(depth, np.zeros((*depth.shape, 3), np.uint8), cam @ T[:3, :3].T, np.zeros(cam.shape),
                                  idx, T, np.eye(4), intr, 0.0, z, z, T))
        return frames[-1]

    robot = FakeRobot()
    robot.camera = SimpleNamespace(look_at=lambda p: None, capture=capture)  # type: ignore[attr-defined]
    seen: list[np.ndarray] = []
    mug = get_object("mug-01")
    W = np.eye(4)
    W[:3, 3] = (0.7, 0.0, 0.5)
    sk = GraspSkill(robot, lambda o: mug, lambda o: W, GraspConfig(refine=False),  # type: ignore[arg-type]
                    recognise=lambda o, view, colors, frame: seen.append(view) or False)
    sk.start(GraspGoal("mug-01"))
    _run(sk)
    assert len(frames) == 4 and len(seen) == 1
    assert np.array_equal(seen[0], frames[-1].points) and sk.info["locate_frames"] == 1


def test_a_grasp_that_slipped_or_closed_on_nothing_is_tried_after_the_others() -> None:
    bottle = get_object("small_bottle-01")
    W = np.eye(4)
    W[:3, 3] = (0.7, 0.0, 0.5)
    robot = FakeRobot(slips_after=20)
    sk = GraspSkill(robot, lambda o: bottle, lambda o: W, GraspConfig(refine=False))  # type: ignore[arg-type]
    first = grasps_for(bottle)[0].name
    sk.start(GraspGoal("b"))
    assert _run(sk).reason is FailureReason.GRASP_SLIPPED
    assert sk.failures == {"b": {first: 1}}
    robot.hand.slips_after = None
    sk.start(GraspGoal("b"))
    res = _run(sk)
    assert res.ok and res.data["grasp"] != first            # the other grasp first now
    sk.start(GraspGoal("other"))
    assert _run(sk).data["grasp"] == first                   # per object
    robot.hand.holds = False
    sk.start(GraspGoal("b"))
    assert _run(sk).reason is FailureReason.GRASP_FAILED      # closed on nothing: counted too
    assert sum(sk.failures["b"].values()) == 2


def test_no_grasp_once_every_grasp_failed_max_times_on_the_object() -> None:
    robot = FakeRobot(slips_after=20)
    sk = _skill(robot)   # the mug: its grasps are all named "top"
    for _ in range(GraspConfig().max_grasp_failures):
        sk.start(GraspGoal("mug-01"))
        assert _run(sk).reason is FailureReason.GRASP_SLIPPED
    assert sk.failures == {"mug-01": {"top": 2}}
    robot.arm.q = np.full(7, 0.3)
    robot.hand.slips_after = None   # it would hold now, but no grasp is left to try
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    assert res.reason is FailureReason.NO_GRASP and "top 2x" in res.message
    assert np.allclose(robot.arm.q, 0.3) and not robot.hand.closed   # decided before moving
    sk.start(GraspGoal("mug-02"))   # another object is grasped as before
    assert _run(sk).ok


@pytest.mark.parametrize(("requested", "known", "expect"), [
    (("mug",), True, None),                       # its category
    (("mug-01", "book"), True, None),             # its model
    (("book",), True, "a mug-01 (mug)"),          # recognised as something else
    (("mug",), False, None),                      # only a box: grasped, for the in-hand views to tell
])
def test_only_an_object_the_mission_asks_for_is_grasped(requested: tuple[str, ...], known: bool,
                                                         expect: str | None) -> None:
    robot = FakeRobot()
    robot.arm.q = np.full(7, 0.3)
    mug = get_object("mug-01")
    W = np.eye(4)
    W[:3, 3] = (0.7, 0.0, 0.5)
    model = mug if known else box_geometry("obj-01-box", W, transform_points(W, mug.shape.sample_surface(
        500, np.random.default_rng(0))[0]))
    sk = GraspSkill(robot, lambda o: model, lambda o: W, GraspConfig(refine=False))
    sk.start(GraspGoal("obj-01", requested=requested))
    res = _run(sk)
    if expect is None:
        assert res.ok, res.message
        return
    assert res.reason is FailureReason.NOT_REQUESTED and expect in res.message, res.message
    assert res.data["holding"] is None
    assert np.allclose(robot.arm.q, 0.3) and not robot.hand.closed   # nothing moved


def _table_view(hole: float = 0.0, blob: tuple[float, float] | None = None, n_blob: int = 20) -> SimpleNamespace:
    """A close view (world) of a table top at z 0.45 around (0.7, 0): no points within ``hole``
    of it (out of sight), and ``n_blob`` points of a small object centred at ``blob`` (x, y)."""
    rng = np.random.default_rng(0)
    xy = rng.uniform((0.45, -0.25), (0.95, 0.25), (6000, 2))
    xy = xy[np.hypot(xy[:, 0] - 0.7, xy[:, 1]) >= hole]
    P = np.column_stack([xy, 0.45 + rng.normal(0, 0.001, len(xy))])
    if blob is not None:
        P = np.vstack([P, np.column_stack([blob[0] + rng.uniform(-0.01, 0.01, n_blob),
                                           blob[1] + rng.uniform(-0.01, 0.01, n_blob),
                                           rng.uniform(0.456, 0.461, n_blob)])])
    return SimpleNamespace(points=P, colors=np.full((len(P), 3), 0.5))


@pytest.mark.parametrize(("view", "expect"), [
    (_table_view(hole=0.05), "hidden"),                 # nothing at its place: out of sight, grasped there
    (_table_view(), "lost"),                            # the table seen bare there: it is gone
    (_table_view(blob=(0.73, 0.02)), "centroid"),        # 20 points of it, 3.6 cm off: moved there
])
def test_the_locate_view_tells_a_hidden_place_from_an_empty_one(view: SimpleNamespace, expect: str) -> None:
    robot = FakeRobot()
    robot.camera = SimpleNamespace(look_at=lambda p: None, capture=lambda: view)  # type: ignore[attr-defined]
    eraser = get_object("stationery-07")
    W = np.eye(4)
    W[:3, 3] = (0.7, 0.0, 0.456)
    # points-only views (no depth image: no seen-empty test, which has its own below)
    sk = GraspSkill(robot, lambda o: eraser, lambda o: W, GraspConfig(locate_frames=1, empty_fraction=None))  # type: ignore[arg-type]
    sk.start(GraspGoal("e"))
    res = _run(sk)
    if expect == "lost":
        assert res.reason is FailureReason.OBJECT_LOST and "not seen where believed" in res.message
        return
    assert res.ok and sk.info["locate"] == expect
    want = (0.7, 0.0) if expect == "hidden" else (0.73, 0.02)
    assert res.data["world2obj"][:2, 3] == pytest.approx(want, abs=0.003)


def _depth_view(world2camera: np.ndarray, plane_z: float, boxes: list[tuple[np.ndarray, np.ndarray]]) -> Any:
    """A frame whose depth image shows a horizontal plane at ``plane_z`` and axis-aligned boxes (lo, hi)."""
    from worlds.robot.interface import CameraFrame, CameraIntrinsics  # noqa: PLC0415

    intr = CameraIntrinsics().scaled(0.5)
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], -1).reshape(-1, 3)
    d, o = rays @ world2camera[:3, :3].T, world2camera[:3, 3]
    t = np.where(d[:, 2] < -1e-9, (plane_z - o[2]) / np.minimum(d[:, 2], -1e-9), np.inf)
    for lo, hi in boxes:
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - o) / d, (hi - o) / d
        near, far = np.nanmax(np.minimum(t1, t2), axis=1), np.nanmin(np.maximum(t1, t2), axis=1)
        t = np.where((near <= far) & (near > 0) & (near < t), near, t)
    depth = np.where(np.isfinite(t), t, 0.0).reshape(intr.height, intr.width)
    idx, cam = intr.unproject(depth, depth > 0)
    pts = cam @ world2camera[:3, :3].T + o
    z = np.zeros(depth.shape, np.int64)
    return CameraFrame(depth, np.zeros((*depth.shape, 3), np.uint8), pts, np.zeros_like(pts), idx, world2camera,
                       np.eye(4), intr, 0.0, z, z, world2camera)


@pytest.mark.parametrize("there", [True, False, "smaller"])
def test_a_place_the_close_view_sees_empty_is_not_grasped_at(there: bool | str) -> None:
    # a mug believed on a table: the close view shows it there, or the table bare where it was
    # (knocked away since), and the fingers are not closed on nothing there; or something much
    # smaller than believed stands there (a box believed from afar larger than its object):
    # most of the belief is seen through, but the place is not empty
    mug = get_object("mug-01")
    e = np.asarray(mug.shape.extents())
    W = np.eye(4)
    W[:3, 3] = (0.7, 0.0, 0.45 + e[2] / 2)
    eye, target = np.array([0.0, 0.0, 1.5]), W[:3, 3]
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    cam = np.eye(4)
    cam[:3, :3], cam[:3, 3] = np.column_stack([x, np.cross(z, x), z]), eye
    small = np.array([0.03, 0.03, 0.05])
    box = {True: [(W[:3, 3] - e / 2, W[:3, 3] + e / 2)], False: [],
           "smaller": [(W[:3, 3] - (small[0] / 2, small[1] / 2, e[2] / 2),
                        W[:3, 3] + (small[0] / 2, small[1] / 2, small[2] - e[2] / 2))]}[there]
    view = _depth_view(cam, 0.45, box)
    robot = FakeRobot()
    robot.camera = SimpleNamespace(look_at=lambda p: None, capture=lambda: view)  # type: ignore[attr-defined]
    # the small box's sides hide 18 % of the belief (its bottom centimetres are within
    # empty_tol of the table, as for the bare table): a looser fraction, so that it is the box
    # test that keeps the grasp
    frac = 0.75 if there == "smaller" else 0.85
    sk = GraspSkill(robot, lambda o: mug, lambda o: W, GraspConfig(refine=False, locate_frames=1,  # type: ignore[arg-type]
                                                                   empty_fraction=frac),
                    recognise=lambda o, view, colors, frame: False)
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    if there:
        assert res.ok
        if there == "smaller":   # by the points inside the believed box alone
            assert sk.info["empty_inside_points"] >= 30
            blind_cfg = GraspConfig(refine=False, locate_frames=1, empty_fraction=frac, empty_inside_points=10**9)
            blind = GraspSkill(robot, lambda o: mug, lambda o: W, blind_cfg,  # type: ignore[arg-type]
                               recognise=lambda o, view, colors, frame: False)
            blind.start(GraspGoal("mug-01"))
            assert "seen empty" in _run(blind).message
    else:
        assert res.reason is FailureReason.OBJECT_LOST and "seen empty" in res.message and not robot.hand.closed
        assert res.data["seen_through"] > 0.85   # (its bottom centimetres are within empty_tol of the table)
    # the test can be switched off
    off = GraspSkill(robot, lambda o: mug, lambda o: W, GraspConfig(refine=False, locate_frames=1,  # type: ignore[arg-type]
                                                                     empty_fraction=None),
                     recognise=lambda o, view, colors, frame: False)
    off.start(GraspGoal("mug-01"))
    assert _run(off).reason is not FailureReason.OBJECT_LOST


def test_splay_for_straddles_parts_wider_than_the_straight_gap() -> None:
    from skills.grasps import INNER_GAP_HALF, SPLAY_CLEAR, splay_for  # noqa: PLC0415

    assert INNER_GAP_HALF == pytest.approx(0.046)   # the straight open fingers' 9.2 cm gap
    # a 5 cm part leaves 2 cm either side: straight, as tuned
    assert splay_for(np.array([0.02]), np.array([0.025])) == 0.0
    # a 12 cm box whose top is 3 cm below the hinges: the inner faces, lines out from the hinges
    # at the splay, pass its top edge SPLAY_CLEAR outside it
    s = splay_for(np.array([0.03]), np.array([0.06]))
    assert s is not None
    assert INNER_GAP_HALF + 0.03 * np.tan(s) == pytest.approx(0.06 + SPLAY_CLEAR)
    # the shallowest cross-section decides
    assert splay_for(np.array([0.03, 0.08]), np.array([0.06, 0.06])) == pytest.approx(s)
    # 30 cm across, 1 cm below the hinges: more than the fingers open
    assert splay_for(np.array([0.01]), np.array([0.15])) is None


def test_wide_boxes_get_a_splayed_top_grasp_whose_tips_meet_their_sides() -> None:
    from skills.grasps import HINGE_DEPTH, INNER_GAP_HALF, SPLAY_BITE, tip_contact_depth  # noqa: PLC0415

    for oid in ("box-03", "toy-02", "food-04", "hat_glove-02"):   # 11-19 cm across their narrower side
        m = get_object(oid)
        lo, hi = m.shape.bounds()
        tops = [g for g in grasps_for(m) if g.name == "top"]
        assert tops and all(g.splay > 0 for g in tops), oid
        for g in tops:
            across = np.abs(g.obj2hand[:3, 0])   # hand x: the closing direction, in the object frame
            hw = float(np.dot(across, hi - lo)) / 2
            assert hw > INNER_GAP_HALF, oid   # the straight fingers would land on it
            depth_top = g.obj2hand[2, 3] - HINGE_DEPTH - hi[2]   # its top below the hinges
            # open: the inner faces clear the top edge; closing: the tips meet the sides below it
            assert INNER_GAP_HALF + depth_top * np.tan(g.splay) >= hw + 0.02, oid
            assert depth_top + SPLAY_BITE <= tip_contact_depth(hw) + 1e-9, oid
            assert g.obj2hand[2, 3] - HINGE_DEPTH - tip_contact_depth(hw) > lo[2], oid   # above the floor
    # narrow parts keep their straight grasps
    assert all(g.splay == 0.0 for g in grasps_for(get_object("book-01")) + grasps_for(get_object("mug-01")))


@pytest.mark.sim
@pytest.mark.parametrize("splay", [True, False])
def test_splayed_fingers_lift_a_box_wider_than_the_straight_gap(splay: bool) -> None:
    # box-03 (25 x 12 x 11 cm): before the splay its only grasps were the edge pinches, which
    # closed on nothing (polar bench grasp, model) or slipped (box); False: those
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415

    m = get_object("box-03")
    grasps = [g for g in grasps_for(m) if g.name == ("top" if splay else "edge")]
    assert grasps
    with BulletClient() as c:
        robot = _robot_on_floor(c)
        W = np.eye(4)
        W[:3, :3] = rot_z(np.pi / 2)   # its 12 cm side across the robot's x
        W[:3, 3] = (0.62, 0.0, -m.shape.bounds()[0][2] + 0.001)
        body, com = create_body(c, m.shape, m.mass, W, m.friction)
        robot.sim_step(120)
        belief = body_pose(c, body, com)
        z0 = belief[2, 3]
        sk = GraspSkill(robot, lambda o: m, lambda o: belief, config=GraspConfig(refine=False))
        sk._ranked = lambda: grasps  # type: ignore[method-assign]   # only the top grasps, as given
        sk.start(GraspGoal("box-03"))
        res = _run(sk)
        lifted = body_pose(c, body, com)[2, 3] - z0 > 0.05 and robot.hand.state().holding
        assert lifted == splay, res.message
        assert res.reason in (None, FailureReason.GRASP_FAILED, FailureReason.GRASP_SLIPPED), res.message   # it tried
        if splay:
            assert res.ok and res.data["grasp"] == "top"
            assert robot.hand.splay == pytest.approx(grasps[0].splay)   # kept for the release


class _BentArm(_Arm):
    def ik(self, T: np.ndarray, q0: np.ndarray | None = None) -> IKResult:
        return IKResult(np.array([0.0, 0.9, 0.0, 1.3, 0.0, 0.6, 0.0]), self.reach_ok, 0.0, 0.0, 1)


def test_an_approach_pose_in_a_perceived_object_fails_collision_and_names_it() -> None:
    # the fake arm's IK answers one bent configuration for every pose: a box around the open
    # hand there blocks every grasp's approach; the grasp names the perceived object, not the map
    bent = np.array([0.0, 0.9, 0.0, 1.3, 0.0, 0.6, 0.0])
    robot = FakeRobot()
    robot.arm = _BentArm(True)
    hand = robot.arm.fk(bent)
    around = np.eye(4)
    around[:3, 3] = hand[:3, 3]
    block = (Shape((box((0.3, 0.3, 0.3)),)), around)
    far = np.eye(4)
    far[:3, 3] = (-3.0, 0.0, 0.5)
    wall = (Shape((box((0.1, 2.0, 1.0)),)), far)
    mug = get_object("mug-01")
    W = np.eye(4)
    W[:3, 3] = (0.7, 0.0, 0.5)

    def skill(obstacles: list[Any], ids: list[str | None]) -> GraspSkill:
        return GraspSkill(robot, lambda o: mug, lambda o: W, GraspConfig(refine=False),  # type: ignore[arg-type]
                          scene=lambda o: obstacles, scene_ids=lambda o: ids)

    sk = skill([wall, block], [None, "book-9"])
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    assert res.reason is FailureReason.COLLISION, res.message
    assert tuple(res.data["blockers"]) == ("book-9",) and "book-9" in res.message
    sk = skill([block], [None])   # the same box, part of the static map: nothing to tidy first
    sk.start(GraspGoal("mug-01"))
    res = _run(sk)
    assert res.reason is FailureReason.COLLISION and tuple(res.data["blockers"]) == ()
    sk = skill([wall], [None])
    sk.start(GraspGoal("mug-01"))
    assert _run(sk).ok
