"""Plan and place skills against a kinematic fake robot: success and every failure reason."""

import numpy as np
import pytest

from placer_core.geometry import invert_transform, transform_from
from placer_core.shapes import Shape, box
from skills.base import Fault, FaultInjector, FaultKind
from skills.goals import PlaceGoal, Placement, PlanGoal
from skills.place import PlaceConfig, PlaceSkill
from skills.plan import MotionScene, PlacePlan, PlanSkill
from skills.result import FailureReason
from worlds.robot import kinematics as kin
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import HandState

READY = np.array([0.0, 0.6, 0.0, 1.6, 0.0, 0.9, 0.0])
MODEL = ArmModel()
OBJ = Shape((box((0.06, 0.06, 0.10)),))
H2O = transform_from(np.diag([1.0, -1.0, -1.0]), (0, 0, 0.10))   # box hanging below the palm, upside down


class FakeArm:
    def __init__(self):
        self.q = READY.copy()
        self.target = READY.copy()
        self.blocked_after: int | None = None
        self.wall = None              # q -> True where something the arm cannot push through is
        self.delay_steps = 0          # follows the set-point sent this many physics steps before
        self._sent: list[np.ndarray] = []
        self.steps = 0
        lower, upper, max_velocity = kin.WAM_LOWER, kin.WAM_UPPER, kin.WAM_MAX_VELOCITY
        self.lower, self.upper, self.max_velocity = lower, upper, max_velocity
        self.base2shoulder = MODEL.base2shoulder

    def joint_positions(self):
        return self.q.copy()

    def set_joint_targets(self, q):
        self.target = np.clip(np.asarray(q, dtype=float), self.lower, self.upper)
        self._sent.append(self.target.copy())

    def at_target(self, tol=0.01):
        return bool(np.all(np.abs(self.q - self.target) < tol))

    def fk(self, q=None):
        return MODEL.base2hand(self.q if q is None else q)

    def step(self):
        self.steps += 1
        if self.blocked_after is not None and self.steps > self.blocked_after:
            return
        if self.delay_steps:   # a late position controller: exactly where the trajectory was
            k = len(self._sent) - 1 - self.delay_steps // 2   # set-points come every 2 steps
            self.q = self._sent[max(0, k)].copy() if self._sent else self.q
            return
        d = np.clip(self.target - self.q, -self.max_velocity / 240, self.max_velocity / 240)
        if self.wall is not None and self.wall(self.q + d):
            return
        self.q = self.q + d


class FakeHand:
    def __init__(self):
        self.closed, self.holding = True, True
        self.drop_after: int | None = None
        self.opened = 0

    def open(self):
        self.closed, self.holding = False, False
        self.opened += 1

    def close(self):
        self.closed = True

    def is_closed(self):
        return self.closed

    def state(self):
        return HandState(self.closed, (0.2, 0.2, 0.2), (self.holding,) * 3, self.holding)

    def finger_contacts(self):
        return (self.holding,) * 3

    def grasped(self):
        return self.holding


class FakeBase:
    def odometry(self):
        return transform_from(np.eye(3), (1.0, 2.0, 0.0))


class FakeRobot:
    def __init__(self):
        self.arm, self.hand, self.base = FakeArm(), FakeHand(), FakeBase()
        self.t = 0.0
        self.n = 0

    def sim_step(self, n=1):
        for _ in range(n):
            self.arm.step()
            self.n += 1
            if self.hand.drop_after is not None and self.n > self.hand.drop_after:
                self.hand.holding = False
            self.t += 1 / 240

    def time(self):
        return self.t


def _target(robot, dx=0.05, dy=0.08, dz=-0.12):
    """World pose of the held object with the hand moved by (dx, dy, dz) from READY (base frame)."""
    b2h = MODEL.base2hand(READY)
    b2h[:3, 3] += [dx, dy, dz]
    return robot.base.odometry() @ b2h @ H2O


def _plan(robot, world2obj, obstacles=(), held=(OBJ, H2O), injector=None, **goal):
    skill = PlanSkill(robot, lambda g: MotionScene(list(obstacles), held), injector=injector)
    skill.start(PlanGoal("box-1", Placement("p", "box-1", "table", world2obj=world2obj), **goal))
    for _ in range(10):
        res = skill.step()
        if res.done:
            return res
    raise AssertionError("plan did not finish in 10 steps")


def _table_under(world2obj, gap=0.003):
    top = world2obj[2, 3] - 0.05 - gap
    return (Shape((box((0.6, 0.6, 0.04)),)), transform_from(np.eye(3), (world2obj[0, 3], world2obj[1, 3], top - 0.02)))


def test_plan_success_contract():
    robot = FakeRobot()
    w2o = _target(robot)
    res = _plan(robot, w2o, [_table_under(w2o)])
    assert res.ok, res.message
    plan = res.data["trajectory"]
    assert isinstance(plan, PlacePlan)
    assert np.allclose(plan.transit.waypoints[0], READY) and np.allclose(plan.transit.waypoints[-1], plan.q_preplace)
    # the place configuration puts the object at the target (in the believed world frame)
    w2o_plan = robot.base.odometry() @ MODEL.base2hand(plan.q_place) @ H2O
    assert np.linalg.norm(w2o_plan[:3, 3] - w2o[:3, 3]) < 3e-3
    # pre-place is 10 cm above, along the approach (-z)
    pre = robot.base.odometry() @ MODEL.base2hand(plan.q_preplace) @ H2O
    assert np.allclose(pre[:3, 3] - w2o[:3, 3], [0, 0, 0.10], atol=3e-3)
    assert res.data["path_length"] >= 0 and plan.transit.duration > 0


def test_plan_unreachable_no_ik_collision_lost_invalid():
    robot = FakeRobot()
    far = _target(robot, dx=2.5)
    assert _plan(robot, far).reason is FailureReason.UNREACHABLE
    # the palm inside the shoulder: within reach radius, no IK
    b2h = transform_from(np.eye(3), MODEL.base2shoulder[:3, 3] + [0.05, 0.0, 0.05])
    assert _plan(robot, robot.base.odometry() @ b2h @ H2O).reason is FailureReason.NO_IK
    # the target pose is inside a known obstacle
    w2o = _target(robot)
    blocker = (Shape((box((0.3, 0.3, 0.3)),)), w2o)
    blocked = _plan(robot, w2o, [blocker])
    assert blocked.reason is FailureReason.COLLISION
    # the message says what hit it: the held object (and the hand) in the known obstacle 0
    assert "held" in blocked.message and "obstacle 0" in blocked.message, blocked.message
    assert _plan(robot, w2o, held=None).reason is FailureReason.OBJECT_LOST
    skill = PlanSkill(robot, lambda g: MotionScene([], (OBJ, H2O)))
    skill.start(PlanGoal("box-1", Placement("p", "box-1", "table")))
    assert skill.step().reason is FailureReason.INVALID_GOAL


def _hand_clear_of(q, shape, world2obj, world2base, margin):
    from skills.motion.collision import ArmCollisionChecker
    return ArmCollisionChecker(MODEL, [(shape, world2obj)], None, margin, 0.0, world2base, (0.0, 0.0, 0.0),
                               self_collision=False, check_body=False).is_valid(q)


def test_the_retreat_goes_on_until_the_open_fingers_are_clear_of_the_released_object():
    # a box held deep in the hand (touching the palm), wider than the open fingers' span
    # (0.092 m), released: the open fingertips reach 0.132 m past the palm and rest on it, so
    # the fixed 0.10 m retreat left them touching it (a book was dragged off the table by a
    # fingertip when the base drove away)
    from skills.plan import PlanConfig
    robot = FakeRobot()
    wide = Shape((box((0.10, 0.06, 0.10)),))
    deep = transform_from(np.diag([1.0, -1.0, -1.0]), (0, 0, 0.05))
    w2o = robot.base.odometry() @ MODEL.base2hand(READY) @ deep
    w2b = robot.base.odometry()
    for cfg, clear in ((PlanConfig(), True), (PlanConfig(max_retreat_distance=0.10), None)):
        skill = PlanSkill(robot, lambda g: MotionScene([], (wide, deep)), config=cfg)
        skill.start(PlanGoal("box-1", Placement("p", "box-1", "table", world2obj=w2o)))
        res = next(r for r in iter(skill.step, None) if r.done)
        if clear is None:   # the hand cannot get clear within 0.10 m: no plan, not a hooked object
            assert not res.ok and res.message == "no collision-free straight retreat"
            continue
        assert res.ok, res.message
        plan = res.data["trajectory"]
        q_end = plan.retreat.waypoints[-1]
        back = MODEL.base2hand(q_end)[:3, 3] - MODEL.base2hand(plan.q_place)[:3, 3]
        assert 0.14 <= float(np.linalg.norm(back)) <= 0.17
        assert _hand_clear_of(q_end, wide, w2o, w2b, 0.009)
        # 10 cm back along the same line the fingers still straddle the box
        ten = next(q for q in plan.retreat.waypoints
                   if np.linalg.norm(MODEL.base2hand(q)[:3, 3] - MODEL.base2hand(plan.q_place)[:3, 3]) >= 0.099)
        assert not _hand_clear_of(ten, wide, w2o, w2b, 0.0)


class _YawedBase:
    def __init__(self, yaw_deg: float) -> None:
        self.yaw = np.radians(yaw_deg)

    def odometry(self):
        from placer_core.geometry import rot_z
        return transform_from(rot_z(self.yaw), (1.0, 2.0, 0.0))


def test_a_placement_under_an_overhang_is_slid_in_when_the_vertical_descent_is_blocked():
    # a column with a foot reaching away from the robot, to be set down with the foot under a
    # ledge 2.5 cm above it (a glass's foot on the rails of a stemware holder): straight down,
    # the foot would pass through the ledge; a slide 10 deg below the horizontal gets it under.
    # The slides run along the world's axes (where the ledge is laid out) whatever the base's
    # heading
    from skills.motion.approaches import slide_approaches
    from skills.motion.collision import ArmCollisionChecker
    from skills.plan import PlanConfig
    c10, s10 = np.cos(np.radians(10)), np.sin(np.radians(10))
    for yaw, tilt in ((0.0, None), (0.0, 10.0), (30.0, 10.0)):
        robot = FakeRobot()
        robot.base = _YawedBase(yaw)
        held = Shape((box((0.06, 0.06, 0.10)), box((0.20, 0.06, 0.01), at=(-0.13, 0.0, -0.045))))
        t = _target(robot)[:3, 3]
        w2o = transform_from(np.diag([-1.0, -1.0, 1.0]), t)     # the foot along world +x
        ledge = (Shape((box((0.20, 0.20, 0.01)),)), transform_from(np.eye(3), t + [0.20, 0.0, -0.01]))
        obstacles = [_table_under(w2o), ledge]
        scene = MotionScene(obstacles, (held, H2O))
        skill = PlanSkill(robot, lambda g, scene=scene: scene, config=PlanConfig(slide_tilt_deg=tilt))
        skill.start(PlanGoal("box-1", Placement("p", "box-1", "table", world2obj=w2o)))
        res = next(r for r in iter(skill.step, None) if r.done)
        if tilt is None:
            assert res.reason is FailureReason.NO_IK and "descent" in res.message
            continue
        assert res.ok, (yaw, res.message)
        plan = res.data["trajectory"]
        assert res.data["slide"] is True
        # pre-place 10 cm back along the slide: towards the robot along world x, and 1.7 cm up
        w2b = robot.base.odometry()
        pre = w2b @ MODEL.base2hand(plan.q_preplace) @ H2O
        assert np.allclose(pre[:3, 3] - t, [-0.10 * c10, 0.0, 0.10 * s10], atol=3e-3)
        assert np.allclose(w2b[:3, :3] @ plan.approach_base, [c10, 0.0, -s10], atol=1e-6)
        # the whole descent is clear of the ledge and the table, the held object included
        check = ArmCollisionChecker(MODEL, obstacles, (held, H2O), 0.0, 0.0, w2b, robot.hand.state().finger_angles)
        assert all(check.is_valid(q) for q in plan.descent.waypoints)
    # four slides, unit, 10 deg down, the one along the robot-to-target direction first
    dirs = slide_approaches(np.array([0.0, 0.0, -1.0]), np.array([0.3, 0.1, -0.2]), 10.0)
    assert len(dirs) == 4 and np.allclose([np.linalg.norm(d) for d in dirs], 1.0)
    assert np.allclose([d[2] for d in dirs], -np.sin(np.radians(10)))
    assert np.allclose(dirs[0], [np.cos(np.radians(10)), 0.0, -np.sin(np.radians(10))])


def test_the_release_and_retreat_are_checked_with_the_hand_splayed_when_it_keeps_a_splay():
    from placer_core.geometry import transform_points
    robot = FakeRobot()
    w2o = _target(robot)
    table = _table_under(w2o)
    planned = _plan(robot, w2o, [table])
    assert planned.ok, planned.message
    q_place = planned.data["trajectory"].q_place
    world2hand = robot.base.odometry() @ MODEL.base2hand(q_place)

    def tips(fingers, distal):
        parts = MODEL.parts_in_hand(q_place, fingers, first_link=7, distal_angles=distal)[-3:]   # the distal links
        return np.array([transform_points(world2hand @ T, sh.mesh().vertices).mean(axis=0) for sh, T in parts])

    splayed, straight = tips((-0.8,) * 3, (0.0, 0.0, 0.0)), tips((0.0,) * 3, None)
    k = int(np.argmax(np.min(np.linalg.norm(splayed[:, None] - straight[None], axis=2), axis=1)))
    assert np.min(np.linalg.norm(splayed[k] - straight, axis=1)) > 0.04    # a spot only the splayed tip reaches
    post = (Shape((box((0.02, 0.02, 0.02)),)), transform_from(np.eye(3), splayed[k]))
    assert _plan(robot, w2o, [table, post]).ok                               # straight open fingers miss it
    robot.hand.splay = 0.8
    res = _plan(robot, w2o, [table, post])
    assert not res.ok and res.reason in (FailureReason.COLLISION, FailureReason.NO_IK), res.message


def test_plan_timeout_injected():
    robot = FakeRobot()
    inj = FaultInjector([Fault("plan", FaultKind.PLANNER_TIMEOUT, attempt=1, at_step=2)])
    res = _plan(robot, _target(robot), injector=inj)
    assert res.reason is FailureReason.PLANNING_TIMEOUT and res.data["injected"] == "planner_timeout"
    assert _plan(robot, _target(robot), injector=inj).ok      # attempt 2 is not scripted


def _planned(robot):
    w2o = _target(robot)
    res = _plan(robot, w2o, [_table_under(w2o)])
    assert res.ok
    return res.data["trajectory"], w2o


def _run(skill, max_ticks=2000):
    for _ in range(max_ticks):
        res = skill.step()
        if res.done:
            return res
    raise AssertionError("did not finish")


def test_place_success_opens_and_retreats():
    robot = FakeRobot()
    plan, w2o = _planned(robot)
    skill = PlaceSkill(robot)
    skill.start(PlaceGoal("box-1", Placement("p", "box-1", "table", world2obj=w2o), plan))
    res = _run(skill)
    assert res.ok and res.data["holding"] is None
    assert robot.hand.opened == 1
    # ended at the retreat, straight above the place pose, at least 10 cm and clear of the box
    end = MODEL.base2hand(robot.arm.q)[:3, 3]
    rise = end - MODEL.base2hand(plan.q_place)[:3, 3]
    assert np.allclose(rise[:2], 0.0, atol=0.01) and 0.09 <= rise[2] <= 0.27
    assert np.allclose(robot.arm.q, plan.retreat.waypoints[-1], atol=0.01)
    assert skill.steps < 400                                 # bounded: <= 24 physics steps per tick
    assert robot.n <= skill.steps * 24


def test_place_dropped_collision_lost_and_injected():
    robot = FakeRobot()
    plan, w2o = _planned(robot)
    goal = PlaceGoal("box-1", Placement("p", "box-1", "table", world2obj=w2o), plan)
    robot.hand.drop_after = 30
    skill = PlaceSkill(robot)
    skill.start(goal)
    assert _run(skill).reason is FailureReason.DROPPED

    robot = FakeRobot()
    far_w2o = _target(robot, dx=0.1, dy=0.35, dz=-0.15)
    far = _plan(robot, far_w2o, [_table_under(far_w2o)])
    assert far.ok and far.data["trajectory"].transit.duration > 0.5
    robot.arm.blocked_after = 150   # stuck for good, well out along the transit
    skill = PlaceSkill(robot)
    skill.start(PlaceGoal("box-1", Placement("p", "box-1", "table", world2obj=far_w2o), far.data["trajectory"]))
    res = _run(skill)
    assert res.reason is FailureReason.COLLISION
    assert np.allclose(robot.arm.target, robot.arm.q)        # stopped where it is: blocked backing out too
    assert res.data["backed_out"] is False and "backing out too" in res.message
    assert robot.hand.closed                                 # the object is still held

    # late (80 ms behind the trajectory, measured: the wrist 0.20 rad behind at 2.4 rad/s) is not blocked
    robot = FakeRobot()
    far = _plan(robot, far_w2o, [_table_under(far_w2o)])
    robot.arm.delay_steps = 20
    lag = max(float(np.max(np.abs(far.data["trajectory"].transit.sample(t) - far.data["trajectory"].transit.sample(
        t - 20 / 240)))) for t in np.linspace(20 / 240, far.data["trajectory"].transit.duration, 50))
    cfg = PlaceConfig(collision_tol=0.08)
    assert lag > cfg.collision_tol                           # the old test (lag behind the latest) would fail it
    skill = PlaceSkill(robot, cfg)
    skill.start(PlaceGoal("box-1", Placement("p", "box-1", "table", world2obj=far_w2o), far.data["trajectory"]))
    res = _run(skill)
    assert res.reason is not FailureReason.COLLISION, res.message

    robot = FakeRobot()
    robot.hand.holding = False
    skill = PlaceSkill(robot)
    skill.start(goal)
    assert _run(skill).reason is FailureReason.OBJECT_LOST

    robot = FakeRobot()
    skill = PlaceSkill(robot, injector=FaultInjector([Fault("place", FaultKind.DROP, at_step=3)]))
    skill.start(goal)
    res = _run(skill)
    assert res.reason is FailureReason.DROPPED and robot.hand.opened == 1

    robot = FakeRobot()
    robot.arm.q = READY + 0.2
    skill = PlaceSkill(robot)
    skill.start(goal)
    assert _run(skill).reason is FailureReason.INVALID_GOAL  # the arm moved since planning


def test_an_arm_blocked_in_transit_backs_out_to_the_start_still_holding():
    robot = FakeRobot()
    far_w2o = _target(robot, dx=0.1, dy=0.35, dz=-0.15)
    far = _plan(robot, far_w2o, [_table_under(far_w2o)])
    plan = far.data["trajectory"]
    # a wall across the transit half-way (in joint space): the arm stops on it, lagging
    mid, d = plan.transit.sample(plan.transit.duration / 2), plan.q_preplace - plan.q_start
    robot.arm.wall = lambda q: float(np.dot(q - mid, d)) > 0.0
    skill = PlaceSkill(robot)
    skill.start(PlaceGoal("box-1", Placement("p", "box-1", "table", world2obj=far_w2o), plan))
    seen = []
    for _ in range(2000):
        res = skill.step()
        seen.append(skill.phase)
        if res.done:
            break
    assert res.reason is FailureReason.COLLISION and res.data["backed_out"] is True, res.message
    assert "back_out" in seen and res.data["holding"] == "box-1" and robot.hand.closed and robot.hand.opened == 0
    assert np.max(np.abs(robot.arm.q - plan.q_start)) < 0.02   # where the next plan starts from
    assert float(np.dot(robot.arm.q - mid, d)) < 0              # never pushed through


def test_back_out_path_goes_back_along_the_waypoints_passed():
    from skills.motion.trajectory import back_out_path, time_parameterise
    W = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    traj = time_parameterise(W, np.array([1.0, 1.0]), np.array([1.0, 1.0]))
    t = float(traj.times[2]) + 0.3            # the set-points are on the third segment
    path = back_out_path(traj, t, np.array([1.0, 0.4]))   # the arm stuck on the second
    assert np.allclose(path, [[1.0, 0.4], [1.0, 0.0], [0.0, 0.0]])
    path = back_out_path(traj, t, np.array([0.9, 1.0]))   # it made it onto the third
    assert np.allclose(path, [[0.9, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    assert np.allclose(back_out_path(traj, 0.0, np.array([0.1, 0.0])), [[0.1, 0.0], [0.0, 0.0]])


def test_place_cancel_is_safe():
    robot = FakeRobot()
    plan, w2o = _planned(robot)
    skill = PlaceSkill(robot)
    skill.start(PlaceGoal("box-1", Placement("p", "box-1", "table", world2obj=w2o), plan))
    for _ in range(3):
        skill.step()
    q = robot.arm.q.copy()
    skill.cancel()
    assert skill.last.reason is FailureReason.CANCELLED
    assert np.allclose(robot.arm.target, q) and robot.hand.closed and robot.hand.opened == 0
    skill.cancel()   # idempotent
    assert invert_transform(np.eye(4)).shape == (4, 4)


# -- stow: the arm in over the base before the base drives -----------------------------------

def _stow(robot, obstacles=(), held=(OBJ, H2O), max_ticks=3000):
    from skills.stow import StowGoal, StowSkill
    skill = StowSkill(robot, lambda: MotionScene(list(obstacles), held))
    skill.start(StowGoal())
    return skill, _run(skill, max_ticks)


def test_stow_brings_the_hand_and_the_held_box_in_over_the_base_without_touching_the_table():
    from skills.motion.collision import ArmCollisionChecker
    from skills.stow import StowSkill
    robot = FakeRobot()
    w2o = _target(robot)
    table = _table_under(w2o)
    trail = []
    step = robot.arm.step
    robot.arm.step = lambda: (step(), trail.append(robot.arm.q.copy()))
    from worlds.bullet.polar import HOME_Q
    probe = StowSkill(robot, lambda: MotionScene([table], (OBJ, H2O)))
    assert not probe.stowed(READY, MotionScene([], (OBJ, H2O)))
    assert probe.stowed(HOME_Q, MotionScene([], None))      # the folded start pose needs no stowing
    skill, res = _stow(robot, [table])
    assert res.ok and res.data["moved"], res.message
    assert skill.stowed(robot.arm.q, MotionScene([], (OBJ, H2O)))
    hand = MODEL.base2hand(robot.arm.q)[:3, 3]
    assert abs(hand[0]) <= 0.325 and abs(hand[1]) <= 0.275
    checker = ArmCollisionChecker(MODEL, [table], (OBJ, H2O), 0.0, 0.0, robot.base.odometry(), (0.2, 0.2, 0.2))
    assert len(trail) > 50 and all(checker.is_valid(q) for q in trail[::5])
    # already stowed: nothing moves
    n = robot.arm.steps
    _, again = _stow(robot, [table])
    assert again.ok and not again.data["moved"] and robot.arm.steps == n


def test_a_stow_blocked_on_the_way_backs_out_to_where_it_started():
    robot = FakeRobot()
    q0 = robot.arm.q.copy()
    # a wall in joint space a third of the way from READY to a stowed configuration
    from worlds.bullet.polar import HOME_Q
    d = np.asarray(HOME_Q) - q0
    robot.arm.wall = lambda q: float(np.dot(q - q0, d)) > 0.3 * float(np.dot(d, d))
    skill, res = _stow(robot)
    assert res.reason is FailureReason.COLLISION and res.data["backed_out"] is True, res.message
    assert "backed out" in res.message and np.max(np.abs(robot.arm.q - q0)) < 0.02
    assert skill._seed(robot.arm.q) == 1     # a retry from here aims at another carry configuration
    # stuck for good: it stops where it is
    robot = FakeRobot()
    robot.arm.blocked_after = 200
    skill, res = _stow(robot)
    assert res.reason is FailureReason.COLLISION and res.data["backed_out"] is False, res.message
    assert np.allclose(robot.arm.target, robot.arm.q)


def test_a_stow_retried_from_where_one_was_blocked_goes_straight_up_first():
    from skills.stow import StowGoal
    robot = FakeRobot()
    q0 = robot.arm.q.copy()
    from worlds.bullet.polar import HOME_Q
    d = np.asarray(HOME_Q) - q0
    robot.arm.wall = lambda q: float(np.dot(q - q0, d)) > 0.3 * float(np.dot(d, d))   # unknown to the robot
    skill, res = _stow(robot)
    assert res.reason is FailureReason.COLLISION and res.data["backed_out"] is True, res.message
    robot.arm.wall = None   # what blocked it has gone (or the lift took the arm clear of it)
    p0 = MODEL.base2hand(robot.arm.q)[:3, 3]
    trail = []
    step = robot.arm.step
    robot.arm.step = lambda: (step(), trail.append(MODEL.base2hand(robot.arm.q)[:3, 3]))
    skill.start(StowGoal())
    res = _run(skill)
    assert res.ok and res.data["moved"], res.message
    rise = [p for p in trail if p[2] < p0[2] + 0.09]     # the palm goes up over where it was
    assert len(rise) > 10 and max(float(np.linalg.norm(p[:2] - p0[:2])) for p in rise) < 0.03
    assert max(p[2] for p in trail) > p0[2] + 0.09


def test_a_stow_retried_from_where_it_failed_draws_another_carry_ik_seed():
    from skills.stow import StowGoal, StowSkill
    robot = FakeRobot()
    lid = (Shape((box((0.9, 0.9, 0.1)),)), transform_from(np.eye(3), (1.0, 2.0, 1.0)))  # no carry pose is free
    skill = StowSkill(robot, lambda: MotionScene([lid], (OBJ, H2O)))
    seeds = []
    for _ in range(3):
        seeds.append(skill._seed(robot.arm.q))
        skill.start(StowGoal())
        assert _run(skill).reason is FailureReason.NO_IK
    assert seeds == [0, 1, 2]
    assert skill._seed(robot.arm.q + 0.1) == 0          # from elsewhere: the configured seed again


def test_a_stow_the_planner_finds_no_way_for_goes_straight_up_first_and_plans_from_there(monkeypatch):
    import skills.stow as stow_mod
    from skills.motion.ompl_adapter import PlanOutcome
    from skills.stow import StowGoal, StowSkill
    real = stow_mod.plan_joint_path
    starts = []

    def planner(q0, q1, *a, **k):   # misses the way out from where the arm is (a narrow passage)
        starts.append(np.asarray(q0).copy())
        if len(starts) == 1:
            return PlanOutcome(None, FailureReason.PLANNING_TIMEOUT, checks=7, status="Timeout")
        return real(q0, q1, *a, **k)

    monkeypatch.setattr(stow_mod, "plan_joint_path", planner)
    robot = FakeRobot()
    p0 = MODEL.base2hand(robot.arm.q)[:3, 3]
    trail = []
    step = robot.arm.step
    robot.arm.step = lambda: (step(), trail.append(MODEL.base2hand(robot.arm.q)[:3, 3]))
    skill = StowSkill(robot, lambda: MotionScene([], (OBJ, H2O)))
    skill.start(StowGoal())
    res = _run(skill)
    assert res.ok and res.data["moved"], res.message
    assert len(starts) == 2 and not np.allclose(starts[1], starts[0])
    lifted = MODEL.base2hand(starts[1])[:3, 3] - p0      # the second plan starts straight above (at most 30 cm)
    assert np.allclose(lifted[:2], 0.0, atol=0.01) and 0.1 < lifted[2] < 0.31
    rise = [p for p in trail if p[2] < p0[2] + 0.09]     # on the way up the palm stays over where it was
    assert len(rise) > 10 and max(float(np.linalg.norm(p[:2] - p0[:2])) for p in rise) < 0.03


def test_lag_monitor_tells_a_late_arm_from_a_stopped_one():
    from skills.motion.trajectory import LagMonitor
    mon = LagMonitor(window_s=0.15, dt=1 / 240, stride=2)     # 18 set-points kept
    ramp = [np.full(7, 2.4 * k * 2 / 240) for k in range(60)]  # 2.4 rad/s, a set-point every 2 steps
    for q in ramp:
        mon.sent(q)
    assert mon.lag(ramp[-11]) == 0.0                          # 83 ms behind: following late
    assert mon.lag(ramp[-30]) == pytest.approx(2.4 * 12 * 2 / 240)  # 12 set-points older than the window
    assert LagMonitor(0.15, 1 / 240).lag(READY) == 0.0        # nothing sent yet


def test_stow_tells_an_arm_that_follows_late_from_a_blocked_one():
    from skills.stow import StowConfig, StowGoal, StowSkill
    cfg = StowConfig(collision_tol=0.05)
    robot = FakeRobot()
    robot.arm.delay_steps = 20                                # 83 ms behind its set-points
    skill = StowSkill(robot, lambda: MotionScene([], (OBJ, H2O)), cfg)
    skill.start(StowGoal())
    res = _run(skill)
    assert res.ok and res.data["moved"], res.message
    trail = np.array(robot.arm._sent)
    assert np.abs(np.diff(trail[::10], axis=0)).max() > cfg.collision_tol   # lag behind the latest would fail it
    robot = FakeRobot()
    robot.arm.blocked_after = 20
    skill = StowSkill(robot, lambda: MotionScene([], (OBJ, H2O)), cfg)
    skill.start(StowGoal())
    res = _run(skill)
    assert res.reason is FailureReason.COLLISION, res.message
    assert np.max(np.abs(robot.arm.q - READY)) < 0.02         # stopped 20 steps out: that is where it started


def test_stow_fails_without_moving_when_no_carry_pose_is_free():
    robot = FakeRobot()
    lid = (Shape((box((0.9, 0.9, 0.1)),)), transform_from(np.eye(3), (1.0, 2.0, 1.0)))  # over the base at 1 m
    _, res = _stow(robot, [lid])
    assert res.reason is FailureReason.NO_IK and robot.arm.steps == 0


def test_navigate_does_not_drive_when_the_arm_cannot_be_stowed():
    from skills.goals import NavigateGoal
    from skills.navigate import NavigateSkill
    from skills.stow import StowSkill
    robot = FakeRobot()
    robot.base.command_velocity = lambda *a: (_ for _ in ()).throw(AssertionError("the base moved"))
    lid = (Shape((box((0.9, 0.9, 0.1)),)), transform_from(np.eye(3), (1.0, 2.0, 1.0)))
    nav = NavigateSkill(robot, None, stow=StowSkill(robot, lambda: MotionScene([lid], (OBJ, H2O))))  # type: ignore[arg-type]
    nav.start(NavigateGoal(target=(3.0, 2.0, 0.5)))
    res = _run(nav)
    assert res.reason is FailureReason.NO_IK and res.message.startswith("cannot stow the arm before driving")


def test_a_fault_injected_into_the_stow_stops_the_navigation_before_the_base_moves():
    from skills.goals import NavigateGoal
    from skills.navigate import NavigateSkill
    from skills.stow import StowSkill
    robot = FakeRobot()
    robot.base.command_velocity = lambda *a: (_ for _ in ()).throw(AssertionError("the base moved"))
    inj = FaultInjector([Fault("stow", FaultKind.PLANNER_TIMEOUT, attempt=1, at_step=1)])
    nav = NavigateSkill(robot, None, stow=StowSkill(robot, lambda: MotionScene([], (OBJ, H2O)), injector=inj))  # type: ignore[arg-type]
    nav.start(NavigateGoal(target=(3.0, 2.0, 0.5)))
    res = _run(nav)
    assert res.reason is FailureReason.PLANNING_TIMEOUT and "cannot stow the arm" in res.message
    assert robot.arm.steps == 0


def test_stow_gets_the_hand_out_of_an_object_it_is_believed_to_be_inside():
    # after a slipped grasp the fingers can sit inside the object's believed box: the arm is
    # physically there, so the stow forgives that contact near the start (tidy-small seed 2:
    # every stow was an invalid start and the object was given up)
    from skills.motion.collision import ArmCollisionChecker
    from skills.plan import start_tolerant
    from skills.stow import escape_valid
    robot = FakeRobot()
    hand_w = robot.base.odometry() @ MODEL.base2hand(READY)
    inside = (Shape((box((0.08, 0.08, 0.08)),)), hand_w)
    checker = ArmCollisionChecker(MODEL, [inside], (OBJ, H2O), 0.01, 0.0, robot.base.odometry(), (0.2, 0.2, 0.2))
    assert not start_tolerant(checker, READY, 0.35)(READY)          # the plan skill's rule: invalid start
    assert escape_valid(checker, READY, 0.35)(READY)
    skill, res = _stow(robot, [inside])
    assert res.ok and res.data["moved"], res.message
    assert skill.stowed(robot.arm.q, MotionScene([], (OBJ, H2O))) and checker.is_valid(robot.arm.q)


def test_a_put_back_finishes_the_retreat_after_the_hand_opens_and_says_where():
    # the hand is empty from the release on: the put-back must not take that for "nothing to
    # put back" and leave the open hand where it let go (office-1: every put-back did)
    from skills.goals import PutBackGoal
    from skills.put_back import PutBackSkill
    robot = FakeRobot()
    w2o = _target(robot)
    table = _table_under(w2o)
    planner = PlanSkill(robot, lambda g: MotionScene([table], (OBJ, H2O)))
    skill = PutBackSkill(robot, planner, PlaceSkill(robot), lambda o: OBJ, lambda o: None)
    skill.start(PutBackGoal("box-1", world2obj_origin=w2o, allow_floor=False))
    res = _run(skill)
    assert res.ok and res.data["where"] == "origin" and res.message == "put back at origin", res.message
    assert robot.hand.opened == 1
    place_z = (robot.base.odometry() @ MODEL.base2hand(READY))[2, 3] - 0.12       # _target's dz
    assert (robot.base.odometry() @ MODEL.base2hand(robot.arm.q))[2, 3] >= place_z + 0.09   # retreated


def test_stow_plans_for_open_fingers_when_the_hand_is_told_to_open():
    # after a grasp closed on nothing the fingers are still curled while the open command
    # moves them out: the stow must plan with them open (tidy-small seed 0: a placed mug swept
    # off the table by the opening fingertips)
    from skills.motion.collision import ArmCollisionChecker
    from skills.stow import StowSkill
    robot = FakeRobot()
    robot.hand.open()
    robot.hand.state = lambda: HandState(False, (2.4, 2.4, 2.4), (False,) * 3, False)  # curled, opening
    table = _table_under(_target(robot))
    probe = StowSkill(robot, lambda: MotionScene([table], None))
    assert probe._fingers(MotionScene([table], None)) == (0.0, 0.0, 0.0)
    robot.hand.state = lambda: HandState(True, (2.4, 2.4, 2.4), (False,) * 3, False)   # told to close
    assert probe._fingers(MotionScene([table], None)) == (2.4, 2.4, 2.4)
    robot.hand.state = lambda: HandState(False, (2.4, 2.4, 2.4), (False,) * 3, False)
    trail = []
    step = robot.arm.step
    robot.arm.step = lambda: (step(), trail.append(robot.arm.q.copy()))
    _, res = _stow(robot, [table], held=None)
    assert res.ok, res.message
    open_hand = ArmCollisionChecker(MODEL, [table], None, 0.0, 0.0, robot.base.odometry(), (0.0, 0.0, 0.0))
    assert trail and all(open_hand.is_valid(q) for q in trail[::5])


def test_the_grasp_plans_its_transit_around_what_the_straight_joint_move_would_hit():
    # the arm's move to the first pose above the object was a bare joint move (tidy-small seed
    # 0: the swing to above the small bottle flung the placed mug off the table)
    from skills.goals import GraspGoal
    from skills.grasp import GraspSkill
    from skills.motion.collision import ArmCollisionChecker
    from skills.motion.ompl_adapter import path_is_valid
    robot = FakeRobot()
    q0 = READY.copy()
    q1 = READY + np.array([1.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    mid = robot.base.odometry() @ MODEL.base2hand(READY + np.array([0.6, 0, 0, 0, 0, 0, 0]))
    mug = (Shape((box((0.1, 0.1, 0.1)),)), transform_from(np.eye(3), mid[:3, 3] - [0.0, 0.0, 0.12]))
    checker = ArmCollisionChecker(MODEL, [mug], None, 0.01, 0.0, robot.base.odometry(), (0.0, 0.0, 0.0))
    assert not path_is_valid(np.stack([q0, q1]), checker.is_valid, 0.01)   # the bare move hits it
    bare = GraspSkill(robot, lambda o: None, lambda o: None)   # type: ignore[arg-type]
    bare.start(GraspGoal("bottle"))
    assert bare._transit(q0, q1) == ([], None)
    asked: list[str] = []
    skill = GraspSkill(robot, lambda o: None, lambda o: None,   # type: ignore[arg-type]
                       scene=lambda oid: (asked.append(oid), [mug])[1])
    skill.start(GraspGoal("bottle"))
    way, met = skill._transit(q0, q1)
    assert way is not None and len(way) > 2 and asked == ["bottle"] and met is None
    path = np.stack([q0, *[q for q, _ in way], q1])
    assert path_is_valid(path, checker.is_valid, 0.01)   # every waypoint and the segments between
    assert max(float(np.max(np.abs(b - a))) for a, b in zip(path[:-1], path[1:], strict=True)) <= 0.05 + 1e-9
    blocked = (Shape((box((0.5, 0.5, 0.5)),)), robot.base.odometry() @ MODEL.base2hand(q1))   # around the goal
    skill.scene = lambda oid: [blocked]
    assert skill._transit(q0, q1) == (None, [])   # the goal itself collides, with nothing named


def test_the_set_down_lowers_the_object_straight_down_lets_go_and_goes_back_up():
    # the last resort of the put-back: nothing plannable, so straight down from where it is held
    from skills.goals import PutBackGoal
    from skills.put_back import PutBackSkill
    robot = FakeRobot()
    start = MODEL.base2hand(READY)
    held = robot.base.odometry() @ start @ H2O
    bottom = held[2, 3] - 0.05                                     # the 10 cm box's underside, world z
    skill = PutBackSkill(robot, None, PlaceSkill(robot), lambda o: OBJ, lambda o: held)  # type: ignore[arg-type]
    lowest = []
    step = robot.arm.step
    robot.arm.step = lambda: (step(), lowest.append(MODEL.base2hand(robot.arm.q)[2, 3]))
    skill.start(PutBackGoal("box-1", set_down=True))
    res = _run(skill)
    assert res.ok and res.data["where"] == "here", res.message
    assert robot.hand.opened == 1 and res.data["holding"] is None
    # lowered until its underside was 1 cm above the floor (the fake has no contact), palm kept level
    assert min(lowest) == pytest.approx(start[2, 3] - (bottom - 0.01), abs=0.01)
    assert res.data["world2obj"][2, 3] - 0.05 == pytest.approx(0.01, abs=0.01)
    np.testing.assert_allclose(robot.arm.q, READY, atol=0.02)     # back up the same line


def test_the_set_down_starts_from_an_arm_pushed_past_a_joint_limit():
    # apt-1 seed 0 at 088057a: the wrist 0.024 rad past its limit after a blocked transit
    from skills.goals import PutBackGoal
    from skills.put_back import PutBackSkill
    robot = FakeRobot()
    q0 = READY.copy()
    q0[6] = robot.arm.upper[6] + 0.024
    robot.arm.q = q0.copy()
    held = robot.base.odometry() @ MODEL.base2hand(q0) @ H2O
    skill = PutBackSkill(robot, None, PlaceSkill(robot), lambda o: OBJ, lambda o: held)  # type: ignore[arg-type]
    skill.start(PutBackGoal("box-1", set_down=True))
    res = _run(skill)
    assert res.ok and res.data["where"] == "here" and robot.hand.opened == 1, res.message
    assert res.data["world2obj"][2, 3] - 0.05 == pytest.approx(0.01, abs=0.01)   # lowered to the floor


def test_a_put_back_retried_from_the_same_state_does_not_plan_again_what_did_not_plan():
    from skills.goals import PutBackGoal
    from skills.put_back import PutBackSkill
    from skills.result import SkillResult

    class NoPlan:   # every target "collides" (the scripted planner counts what it was asked)
        def __init__(self):
            self.asked = []

        def start(self, goal):
            self.asked.append(goal.placement.id)

        def step(self):
            return SkillResult.failure(FailureReason.COLLISION, "every IK solution collides")

        def cancel(self):
            pass

    robot = FakeRobot()
    held = robot.base.odometry() @ MODEL.base2hand(READY) @ H2O
    origin = held.copy()
    origin[2, 3] = 0.05
    planner = NoPlan()
    skill = PutBackSkill(robot, planner, PlaceSkill(robot), lambda o: OBJ, lambda o: held)  # type: ignore[arg-type]
    skill.start(PutBackGoal("box-1", world2obj_origin=origin))
    first = _run(skill)
    n = len(planner.asked)
    assert first.reason is FailureReason.COLLISION and n == 25 and first.data["skipped"] == 0, first.message
    skill.start(PutBackGoal("box-1", world2obj_origin=origin))      # the tree's retry: nothing changed
    again = _run(skill)
    assert again.reason is FailureReason.COLLISION and len(planner.asked) == n
    assert again.data["skipped"] == 25 and "not planned again" in again.message
    assert robot.hand.closed and robot.hand.opened == 0 and again.data["holding"] == "box-1"
    robot.arm.q = READY + 0.1                                         # from elsewhere it plans them again
    skill.start(PutBackGoal("box-1", world2obj_origin=origin))
    assert _run(skill).data["skipped"] == 0 and len(planner.asked) == 2 * n


def test_the_set_down_refuses_over_the_robots_base_and_does_not_move():
    from skills.goals import PutBackGoal
    from skills.put_back import PutBackSkill
    from worlds.bullet.polar import HOME_Q
    robot = FakeRobot()
    robot.arm.q = robot.arm.target = HOME_Q.copy()
    held = robot.base.odometry() @ MODEL.base2hand(HOME_Q) @ H2O
    skill = PutBackSkill(robot, None, PlaceSkill(robot), lambda o: OBJ, lambda o: held)  # type: ignore[arg-type]
    skill.start(PutBackGoal("box-1", set_down=True))
    res = _run(skill)
    assert res.reason is FailureReason.NO_IK and "beside the base" in res.message
    assert robot.arm.steps == 0 and robot.hand.opened == 0 and res.data["holding"] == "box-1"


def test_the_set_down_moves_the_object_out_first_over_the_base_or_where_it_cannot_go_straight_down():
    from placer_core.geometry import transform_points
    from skills.goals import PutBackGoal
    from skills.put_back import BASE_KEEP_OUT, PutBackSkill
    from worlds.bullet.polar import HOME_Q

    def set_down(q0, no_descent_from_start=False):
        robot = FakeRobot()
        robot.arm.q = robot.arm.target = np.asarray(q0, dtype=float).copy()
        held = robot.base.odometry() @ MODEL.base2hand(robot.arm.q) @ H2O
        pose = {"T": held}
        planner = PlanSkill(robot, lambda g: MotionScene([], (OBJ, H2O)))
        skill = PutBackSkill(robot, planner, PlaceSkill(robot), lambda o: OBJ, lambda o: pose["T"])
        if no_descent_from_start:   # the arm stopped where it cannot go straight down
            down = skill._descent
            skill._descent = lambda q, z: None if np.allclose(q, q0) else down(q, z)   # type: ignore[method-assign]
        skill.start(PutBackGoal("box-1", set_down=True))
        res = _run(skill, 4000)
        return robot, res

    for q0, stuck in ((HOME_Q, False), (READY, True)):
        robot, res = set_down(q0, stuck)
        assert res.ok and res.data["where"] == "here", res.message
        assert robot.hand.opened == 1 and res.data["holding"] is None
        # let go beside the base, low: the box's centre out of the base's keep-out, its bottom near the floor
        w2o = res.data["world2obj"]
        c = transform_points(np.linalg.inv(robot.base.odometry()), w2o[:3, 3][None, :])[0]
        assert abs(c[0]) > BASE_KEEP_OUT[0] / 2 or abs(c[1]) > BASE_KEEP_OUT[1] / 2, c
        assert w2o[2, 3] - 0.05 < 0.1


def test_stow_turns_a_long_held_object_about_the_vertical_when_it_fits_no_other_way():
    # a 70 cm stick held across the hand, posts either side of every carry point: neither the
    # hand's orientation now nor palm-down (both with the stick along the base's y) is free;
    # a quarter turn about the vertical is, and the stick keeps its way up
    from skills.stow import StowSkill
    stick = Shape((box((0.03, 0.7, 0.03)),))
    h2o = transform_from(np.eye(3), (0, 0, 0.06))
    robot = FakeRobot()
    w2b = robot.base.odometry()
    posts = [(Shape((box((0.35, 0.04, 0.5)),)), w2b @ transform_from(np.eye(3), (0.175, s * 0.3, 1.0)))
             for s in (1, -1)]
    skill, res = _stow(robot, posts, (stick, h2o))
    assert res.ok and res.data["moved"], res.message
    hand = MODEL.base2hand(robot.arm.q)
    assert abs(hand[0, 1]) > 0.99                                   # the stick (hand y) along the base's x
    assert hand[2, 2] < -0.99                                       # the palm still down
    # 70 cm is longer than the base (65 cm): only its centre can be over it
    assert isinstance(skill, StowSkill) and skill.stowed(robot.arm.q, MotionScene([], (stick, h2o)), whole_held=False)
    assert res.data["whole_held"] is False
    assert res.data["overhang_m"] == pytest.approx(skill.overhang(robot.arm.q, MotionScene([], (stick, h2o))))
    assert res.data["overhang_m"] > 0.025           # its ends 35 cm either side of the hand; the base's 32.5 cm


def test_stow_keeps_the_whole_of_a_wide_held_garment_over_the_base():
    # a garment 50 cm wide hanging from the palm: with only its centre over the base it was
    # carried along the base's x, out to 0.36 m ahead (the base's front is at 0.325), past the
    # base planner's margin; the stow turns it to keep every corner over the base (0.65 x 0.55)
    from skills.stow import StowSkill
    garment = Shape((box((0.5, 0.04, 0.2)),))
    h2o = transform_from(np.eye(3), (0, 0, 0.13))
    scene = MotionScene([], (garment, h2o))
    robot = FakeRobot()
    skill, res = _stow(robot, [], (garment, h2o))
    assert res.ok and res.data["moved"] and res.data["whole_held"] and res.data["overhang_m"] == 0.0, res.message
    corners = np.array([[x, y, z] for x in (-0.25, 0.25) for y in (-0.02, 0.02) for z in (-0.1, 0.1)])
    base2obj = MODEL.base2hand(robot.arm.q) @ h2o
    pts = (base2obj[:3, :3] @ corners.T).T + base2obj[:3, 3]
    assert np.all(np.abs(pts[:, 0]) <= 0.325 + 1e-9) and np.all(np.abs(pts[:, 1]) <= 0.275 + 1e-9)
    assert pts[:, 2].min() > 0.31                                   # clear of the base's top
    assert StowSkill(robot, lambda: scene).stowed(robot.arm.q, scene)


def test_the_set_down_over_the_base_first_takes_the_object_out_beside_it():
    from skills.goals import PutBackGoal
    from skills.put_back import BASE_KEEP_OUT, PutBackSkill
    from worlds.bullet.polar import HOME_Q
    robot = FakeRobot()
    robot.arm.q = robot.arm.target = HOME_Q.copy()
    held0 = robot.base.odometry() @ MODEL.base2hand(HOME_Q) @ H2O
    planner = PlanSkill(robot, lambda g: MotionScene([], (OBJ, H2O)))
    skill = PutBackSkill(robot, planner, PlaceSkill(robot), lambda o: OBJ,
                         lambda o: robot.base.odometry() @ MODEL.base2hand(robot.arm.q) @ H2O)
    skill.start(PutBackGoal("box-1", set_down=True))
    res = _run(skill, 4000)
    assert res.ok and res.data["where"] == "here", res.message
    assert robot.hand.opened == 1
    W = np.linalg.inv(robot.base.odometry()) @ res.data["world2obj"]   # where it was let go, base frame
    assert abs(W[0, 3]) > BASE_KEEP_OUT[0] / 2 or abs(W[1, 3]) > BASE_KEEP_OUT[1] / 2
    assert 0.0 < W[2, 3] - 0.05 < 0.04        # let go at most 4 cm above the floor (from HOME_Q's palm)
    # turned about the vertical at most: the object keeps its way up
    np.testing.assert_allclose(W[2, :3], (np.linalg.inv(robot.base.odometry()) @ held0)[2, :3], atol=1e-3)


def test_the_place_ik_starts_from_the_navigations_solution(monkeypatch: pytest.MonkeyPatch) -> None:
    # the navigation chose the base pose by one IK solution of the place pose; the plan's own
    # search (from the arm's joints, then random restarts) must try it too, or it can miss the
    # one solution the navigation found clear
    import skills.plan as plan_mod  # noqa: PLC0415

    robot = FakeRobot()
    w2o = _target(robot)
    seen: list[list[np.ndarray]] = []
    real = plan_mod.solve_ik

    def spy(*args, **kwargs):  # type: ignore[no-untyped-def]
        seen.append(list(kwargs.get("seeds") or []))
        return real(*args, **kwargs)

    monkeypatch.setattr(plan_mod, "solve_ik", spy)
    seed = READY + 0.05
    skill = PlanSkill(robot, lambda g: MotionScene([], (OBJ, H2O), ik_seeds=[seed]))
    skill.start(PlanGoal("box-1", Placement("p", "box-1", "table", world2obj=w2o)))
    res = next(r for r in (skill.step() for _ in range(10)) if r.done)
    assert res.ok, res.message
    assert seen and np.allclose(seen[0][0], seed)
    assert _plan(robot, w2o).ok and seen[-1] == []   # no seed: none passed


def test_a_stow_whose_held_object_overhangs_but_is_centred_over_the_base_stays_where_no_carry_pose_is_free():
    # as before the whole object was asked for: with its centre over the base and no free carry
    # configuration (a lid over every carry point), the arm stays and the base may drive
    from skills.stow import StowSkill
    robot = FakeRobot()
    long_box = Shape((box((0.7, 0.7, 0.7)),))   # wider than the base whichever way it turns
    h2o = transform_from(np.eye(3), (0, 0, 0.0))   # its centre at the palm, over the base at HOME_Q
    scene = MotionScene([], (long_box, h2o))
    probe = StowSkill(robot, lambda: scene)
    from worlds.bullet.polar import HOME_Q
    robot.arm.q = np.array(HOME_Q, dtype=np.float64)
    assert probe.stowed(robot.arm.q, scene, whole_held=False) and not probe.stowed(robot.arm.q, scene)
    lid = (Shape((box((0.9, 0.9, 0.1)),)), robot.base.odometry() @ transform_from(np.eye(3), (0.1, 0.0, 1.0)))
    _, res = _stow(robot, [lid], (long_box, h2o))
    assert res.ok and not res.data["moved"] and res.data["whole_held"] is False, res.message
    assert res.data["overhang_m"] >= 0.35 - 0.275 - 1e-9     # half the box past the base's half-width
