"""Navigation: footprint map, SE(2) planning, following, reach; the navigate/localise skills."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import invert_transform
from placer_core.shapes import Shape, box
from skills.base import Fault, FaultInjector, FaultKind
from skills.goals import LocaliseGoal, NavigateGoal
from skills.navigate import TOP_DOWN, NavigateConfig, NavigateSkill
from skills.navigation import FootprintMap, PathFollower, plan_se2
from skills.navigation.planner import densify
from skills.navigation.reach import se2_matrix, se2_of, select_base_pose
from skills.result import FailureReason, SkillResult, SkillStatus
from worlds.robot.interface import HandState, IKResult

BOUNDS = np.array([[-2.5, -2.0], [2.5, 2.0]])


def _wall_map() -> FootprintMap:
    """A room with a wall across the middle leaving a 1.2 m gap at y > 0.8."""
    wall = Shape((box((0.1, 2.8, 1.0), at=(0.0, -0.6, 0.5)),))
    rug = Shape((box((1.0, 1.0, 0.01), at=(1.5, 0.0, 0.005)),))
    return FootprintMap.from_geometry([(wall, np.eye(4)), (rug, np.eye(4))], BOUNDS)


def _run(skill: NavigateSkill, max_steps: int = 5000) -> SkillResult:
    for _ in range(max_steps):
        res = skill.step()
        if res.done:
            return res
    raise AssertionError("skill did not finish")


class _Base:
    def __init__(self, pose: tuple[float, float, float], blocked_after_m: float | None = None) -> None:
        self.true = np.array(pose, dtype=np.float64)
        self.odom = self.true.copy()
        self.cmd = np.zeros(3)
        self.travel = 0.0
        self.blocked_after_m = blocked_after_m

    def command_velocity(self, vx: float, vy: float, wz: float) -> None:
        self.cmd = np.array([vx, vy, wz])

    def stop(self) -> None:
        self.cmd = np.zeros(3)

    def odometry(self) -> np.ndarray:
        return se2_matrix(self.odom)

    def reset_odometry(self, T: np.ndarray) -> None:
        self.odom = se2_of(T)

    def is_stalled(self) -> bool:
        return bool(np.any(self.cmd)) and self.blocked_after_m is not None and self.travel >= self.blocked_after_m

    def update(self, dt: float, true_scale: float) -> None:
        for s, k in ((self.odom, 1.0), (self.true, true_scale)):
            c, sn = np.cos(s[2]), np.sin(s[2])
            if s is self.true and self.is_stalled():
                continue
            v = np.array([c * self.cmd[0] - sn * self.cmd[1], sn * self.cmd[0] + c * self.cmd[1], self.cmd[2]])
            s += k * dt * v
        self.travel += dt * float(np.hypot(*self.cmd[:2]))


class _Arm:
    def ik(self, base2hand: np.ndarray, q0: np.ndarray | None = None) -> IKResult:
        ok = float(np.hypot(*base2hand[:2, 3])) < 0.9 and base2hand[0, 3] > 0.3
        return IKResult(np.zeros(7), ok, 0.0, 0.0, 1)

    def joint_positions(self) -> np.ndarray:   # the folded start pose (the line of sight test)
        return np.array([0.0, -1.9, 0.0, 2.9, 0.0, 0.6, 0.0])


class _Hand:
    def state(self) -> HandState:
        return HandState(False, (0.0, 0.0, 0.0), (False, False, False), False)


class FakeRobot:
    """Kinematic base (exact odometry unless told), IK = a reach disc in front of the base."""

    def __init__(self, pose: tuple[float, float, float] = (-1.5, -1.0, 0.0), blocked_after_m: float | None = None,
                 speed_scale: float = 1.0, true_scale: float = 1.0) -> None:
        self.base = _Base(pose, blocked_after_m)
        self.arm = _Arm()
        self.hand = _Hand()
        self._t = 0.0
        self.speed_scale = speed_scale
        self.true_scale = true_scale

    def sim_step(self, n: int = 1) -> None:
        for _ in range(n):
            self.base.update(self.speed_scale / 240.0, self.true_scale)
            self._t += 1 / 240.0

    def time(self) -> float:
        return self._t


class _Localiser:
    """Stands in for LocaliseSkill: writes the true pose back (or fails)."""

    goal_type = LocaliseGoal

    def __init__(self, robot: FakeRobot, fail: bool = False) -> None:
        self.robot, self.fail, self.last_report, self.calls = robot, fail, {"fitness": 1.0}, 0

    def start(self, goal: LocaliseGoal) -> None:
        self.calls += 1

    def step(self) -> SkillResult:
        if self.fail:
            return SkillResult.failure(FailureReason.LOCALISATION_FAILED, "no fit")
        self.robot.base.reset_odometry(se2_matrix(self.robot.base.true))
        return SkillResult.success()

    def cancel(self) -> None:
        pass


def test_footprint_map_marks_walls_not_rugs() -> None:
    fm = _wall_map()
    assert not fm.is_free((0.0, -0.5, 0.0))  # on the wall
    assert fm.is_free((1.5, 0.0, 0.0))  # the rug is traversable
    assert not fm.is_free((2.4, 0.0, 0.0))  # footprint sticks out of the room
    assert fm.is_free((-1.5, -1.0, 0.0))


def test_planner_detours_around_the_wall_and_path_is_collision_free() -> None:
    fm = _wall_map()
    res = plan_se2(fm, np.array([-1.5, -1.0, 0.0]), np.array([1.5, -1.0, np.pi / 2]))
    assert res.ok and len(res.path) > 2
    assert res.length_m > 3.0 + 1.0  # straight line would be 3 m: it must go round through the gap
    dense = densify(res.path, 0.01)
    assert all(fm.is_free(p) for p in dense)
    assert np.max(dense[:, 1]) > 0.8  # went through the gap
    assert plan_se2(fm, np.array([-1.5, -1.0, 0.0]), np.array([0.0, -0.5, 0.0])).status == "goal_invalid"


def test_is_free_is_the_footprint_clearance_test_on_and_off_the_grid() -> None:
    # the shortcut and the padded lookup give the definition's answer: poses near and far
    # from the wall, across the room's edge and off the grid, at two margins
    fm = _wall_map()
    rng = np.random.default_rng(3)
    lo, hi = fm.origin - 0.5, fm._top + 0.5
    poses = np.column_stack([rng.uniform(lo[0], hi[0], 4000), rng.uniform(lo[1], hi[1], 4000),
                             rng.uniform(-np.pi, np.pi, 4000)])
    for extra in (0.0, 0.015):
        got = [fm.is_free(p, extra) for p in poses]
        want = [fm.footprint_clearance(p) >= fm._need + extra for p in poses]
        assert got == want
        assert 0.2 < np.mean(got) < 0.8   # both answers are common


_PLAN_SCRIPT = """
import sys, time, numpy as np
sys.path.insert(0, {root!r})
from tests.skills.test_navigate import _wall_map
from skills.navigation import plan_se2
from skills.navigation.planner import PlannerConfig
fm = _wall_map()
slow = float(sys.argv[1])
if slow:
    free = fm.is_free
    def is_free(p, extra=0.0):
        time.sleep(slow)   # a loaded machine: every test takes longer
        return free(p, extra)
    fm.is_free = is_free
res = plan_se2(fm, np.array([-1.5, -1.0, 0.0]), np.array([1.5, -1.0, np.pi / 2]), PlannerConfig(max_checks=4000))
print(res.status, repr(np.round(res.path, 12).tolist()))
"""


def test_a_work_bounded_base_plan_is_the_same_on_a_slow_machine(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # OMPL is seeded once per process, so each plan runs in a fresh one: a timed simplification
    # made more shortcuts on a faster machine; a budget of checks makes the same ones
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    script = tmp_path / "plan.py"
    script.write_text(_PLAN_SCRIPT.format(root=str(Path(__file__).resolve().parents[2])))
    outs = [subprocess.run([sys.executable, str(script), slow], capture_output=True, text=True, check=True,
                           timeout=300).stdout.strip().splitlines()[-1] for slow in ("0", "0.0002")]
    assert outs[0].startswith("ok ") and outs[0] == outs[1]


def test_the_check_budget_ends_a_query_that_has_no_path() -> None:
    # a goal walled in on every side: the planner stops at its budget, not at its time limit
    walls = Shape((box((0.1, 1.6, 1.0), at=(1.0, 0.0, 0.5)), box((0.1, 1.6, 1.0), at=(2.4, 0.0, 0.5)),
                   box((1.5, 0.1, 1.0), at=(1.7, 0.8, 0.5)), box((1.5, 0.1, 1.0), at=(1.7, -0.8, 0.5))))
    fm = FootprintMap.from_geometry([(walls, np.eye(4))], BOUNDS)
    calls = [0]
    free = fm.is_free

    def counted(p, extra=0.0):  # type: ignore[no-untyped-def]
        calls[0] += 1
        return free(p, extra)

    fm.is_free = counted  # type: ignore[method-assign]
    from skills.navigation.planner import PlannerConfig  # noqa: PLC0415

    res = plan_se2(fm, np.array([-1.5, -1.0, 0.0]), np.array([1.7, 0.0, 0.0]),
                   PlannerConfig(max_checks=3000, comfort_max_checks=1000, time_limit_s=60.0))
    assert res.status == "timeout" and res.seconds < 30.0
    # the two budgets (the comfortable plan's, then the plain one's), and the few checks of
    # each one's last iteration
    assert 4000 <= calls[0] < 4000 + 400


def _post_map(gap_y: float) -> FootprintMap:
    """A 0.4 m post whose lower face is at ``gap_y`` (the middle of an open room otherwise)."""
    post = Shape((box((0.4, 0.4, 1.0), at=(0.0, gap_y + 0.2, 0.5)),))
    return FootprintMap.from_geometry([(post, np.eye(4))], BOUNDS)


def test_a_base_path_keeps_the_comfort_margin_where_it_can() -> None:
    # the straight line passes the post with 12.5 cm: free by the plain margin (8.3 cm), not
    # by the comfortable one (16.3 cm); without comfort the planner takes it as it is
    from skills.navigation.planner import PlannerConfig  # noqa: PLC0415

    fm = _post_map(0.3)
    start, goal = np.array([-1.5, -0.1, 0.0]), np.array([1.5, -0.1, 0.0])
    plain = plan_se2(fm, start, goal, PlannerConfig(comfort_margin=0.0))
    assert plain.ok and len(plain.path) == 2 and not plain.comfortable
    assert not all(fm.is_free(p, 0.015 + 0.08) for p in densify(plain.path, 0.02))
    cfg = PlannerConfig()
    res = plan_se2(fm, start, goal, cfg)
    assert res.ok and res.comfortable
    dense = densify(res.path, 0.01)
    assert all(fm.is_free(p) for p in dense)
    away = [p for p in dense if min(np.hypot(*(p[:2] - start[:2])), np.hypot(*(p[:2] - goal[:2])))
            > cfg.comfort_exempt_m]
    assert away and all(fm.is_free(p, cfg.plan_extra_margin + cfg.comfort_margin) for p in away)


def test_a_gap_too_tight_for_comfort_still_gets_the_plain_path() -> None:
    # a 0.76 m gap between the post and the room's south wall: the base (0.55 m wide) fits by
    # the plain margin only; the comfortable plan finds nothing and the plain one is returned
    from skills.navigation.planner import PlannerConfig  # noqa: PLC0415

    wall_y = BOUNDS[0, 1]
    post = Shape((box((0.4, 0.4, 1.0), at=(0.0, wall_y + 0.96, 0.5)),))
    north = Shape((box((0.1, 3.0, 1.0), at=(0.0, wall_y + 1.16 + 1.5, 0.5)),))   # no way round the post
    fm = FootprintMap.from_geometry([(post, np.eye(4)), (north, np.eye(4))], BOUNDS)
    start, goal = np.array([-1.5, wall_y + 0.38, 0.0]), np.array([1.5, wall_y + 0.38, 0.0])
    res = plan_se2(fm, start, goal, PlannerConfig(max_checks=20_000, comfort_max_checks=2000))
    assert res.ok and not res.comfortable
    assert all(fm.is_free(p) for p in densify(res.path, 0.01))


def test_follower_converges_on_a_kinematic_base() -> None:
    robot = FakeRobot()
    f = PathFollower(np.array([[-1.5, -1.0, 0.0], [0.0, 1.2, 1.0], [1.5, -1.0, 2.0]]))
    for _ in range(4000):
        pose = se2_of(robot.base.odometry())
        if f.done(pose):
            break
        robot.base.command_velocity(*f.command(pose))
        robot.sim_step(6)
    assert f.done(se2_of(robot.base.odometry()))


def test_reach_selects_free_pose_with_ik() -> None:
    fm = _wall_map()
    calls: list[np.ndarray] = []

    def reachable(T: np.ndarray) -> bool:
        calls.append(T)
        p = invert_transform(T) @ np.array([0.3, -0.5, 0.8, 1.0])
        return 0.45 < p[0] < 0.9 and abs(p[1]) < 0.05

    pose, n = select_base_pose((0.3, -0.5), fm, (1.5, -1.0, 0.0), reachable)
    assert pose is not None and fm.is_free(pose) and pose[0] > 0.3  # on the robot's side of the wall
    assert n == len(calls) >= 1


def test_navigate_to_pose_and_to_point_succeeds() -> None:
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((1.5, -1.0, 1.0))))
    res = _run(nav)
    assert res.ok, res.message
    assert np.linalg.norm(robot.base.true[:2] - [1.5, -1.0]) < 0.02
    nav.start(NavigateGoal(target=(1.0, 1.0, 0.8)))
    res = _run(nav)
    assert res.ok, res.message
    p = invert_transform(se2_matrix(robot.base.true)) @ np.array([1.0, 1.0, 0.8, 1.0])
    assert 0.3 < p[0] < 0.9 and np.hypot(p[0], p[1]) < 0.9


def test_navigate_corrects_after_relocalisation() -> None:
    robot = FakeRobot(true_scale=1.05)  # the base really goes 5 % further than odometry says
    loc = _Localiser(robot)
    nav = NavigateSkill(robot, _wall_map(), loc)  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.5, 1.4, 0.0))))
    res = _run(nav)
    assert res.ok and res.data["corrections"] >= 1 and loc.calls >= 2
    assert np.linalg.norm(robot.base.true[:2] - [-1.5, 1.4]) < 0.02


@pytest.mark.parametrize(("case", "reason"), [
    ("blocked", FailureReason.BLOCKED_PATH), ("unreachable_pose", FailureReason.UNREACHABLE),
    ("unreachable_point", FailureReason.UNREACHABLE), ("localisation", FailureReason.LOCALISATION_FAILED),
    ("timeout", FailureReason.TIMEOUT), ("injected", FailureReason.BLOCKED_PATH),
])
def test_navigate_failure_reasons(case: str, reason: FailureReason) -> None:
    robot = FakeRobot(blocked_after_m=0.5 if case == "blocked" else None,
                      speed_scale=0.02 if case == "timeout" else 1.0)
    inj = FaultInjector([Fault("navigate", FaultKind.BLOCKED_PATH, at_step=3)]) if case == "injected" else None
    cfg = NavigateConfig(time_slack_s=1.0, time_factor=1.0) if case == "timeout" else NavigateConfig()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot, fail=case == "localisation"), config=cfg,  # type: ignore[arg-type]
                        injector=inj)
    target = {"unreachable_pose": (0.0, -0.5, 0.0)}.get(case, (1.5, -1.0, 0.0))
    goal = NavigateGoal(world2base_target=se2_matrix(target))
    if case == "unreachable_point":
        goal = NavigateGoal(target=(0.0, -3.5, 0.8))  # outside the room
    nav.start(goal)
    res = _run(nav)
    assert res.status is SkillStatus.FAILURE and res.reason is reason
    assert not np.any(robot.base.cmd)  # left stopped


def test_navigate_cancel_is_idempotent_and_stops() -> None:
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((1.5, -1.0, 0.0))))
    for _ in range(10):
        nav.step()
    assert np.any(robot.base.cmd)
    nav.cancel()
    nav.cancel()
    assert not np.any(robot.base.cmd) and nav.last is not None and nav.last.reason is FailureReason.CANCELLED


# --- pybullet ---------------------------------------------------------------------------------


@pytest.mark.sim
def test_navigate_reaches_goal_in_office2_after_relocalisation() -> None:
    from skills.localise import LocaliseSkill, room_map_from_geometry  # noqa: PLC0415
    from skills.perception.localisation import pose_error  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    scene = load_scene("office-2")
    with BulletClient() as c:
        room = build_room(c, scene, 0)
        sx, sy = scene.room.size
        b = np.array([[-sx / 2, -sy / 2], [sx / 2, sy / 2]])
        pieces = [(p.shape, p.world2shape) for p in room.static]
        robot = PolarRobot(c, scene.world2robot(), PolarConfig(seed=3, kinect=KinectConfig(resolution_scale=0.5)))
        nav = NavigateSkill(robot, FootprintMap.from_geometry(pieces, b),
                            LocaliseSkill(robot, room_map_from_geometry(pieces, b)))
        goal = se2_matrix((1.0, 0.1, 2.7))
        nav.start(NavigateGoal(world2base_target=goal))
        res = _run(nav)
        assert res.ok, res.message
        t, r = pose_error(goal, robot.true_world2base())  # ground truth: scoring only
        assert t < 0.03 and r < 2.0


def test_footprint_with_obstacles_blocks_even_flat_objects_with_a_margin() -> None:
    fmap = _wall_map()
    book = Shape((box((0.18, 0.11, 0.022), at=(0.0, 0.0, 0.011)),))  # lying flat: below min_height
    T = np.eye(4)
    T[:3, 3] = (1.5, -1.0, 0.0)
    assert fmap.is_free((1.5, -1.0, 0.0))
    m = fmap.with_obstacles([(book, T)], margin=0.05)
    assert not m.is_free((1.5, -1.0, 0.0)) and fmap.is_free((1.5, -1.0, 0.0))  # the static map is untouched
    # clearance to the book's edge (0.09 m from its centre along x) grows by the margin
    assert m.clearance_at(np.array([[1.5 + 0.09 + 0.2, -1.0]]))[0] == pytest.approx(0.2 - 0.05, abs=0.03)
    assert fmap.with_obstacles([]).occupied.sum() == fmap.occupied.sum()


def test_navigate_keeps_clear_of_perceived_objects_but_not_the_goal_one() -> None:
    mug = Shape((box((0.08, 0.08, 0.1), at=(0.0, 0.0, 0.05)),))
    T = np.eye(4)
    T[:3, 3] = (1.4, -1.0, 0.0)  # right on the straight line to the goal
    seen: list[NavigateGoal] = []

    def obstacles(goal: NavigateGoal) -> list:  # type: ignore[type-arg]
        seen.append(goal)
        return [] if goal.object_id == "mug" else [(mug, T)]

    robot = FakeRobot()
    robot.base.true[:] = robot.base.odom[:] = (0.7, -1.0, 0.0)
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=obstacles)  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((2.0, -1.0, 0.0))))
    res = _run(nav)
    assert res.ok, res.message
    assert res.data["object_obstacles"] == 1 and seen and "object_obstacles_ignored" not in res.data
    # the base never came within its half-width + margin of the mug on the way
    assert nav._follower is not None
    path = nav._follower.path
    fm = _wall_map().with_obstacles([(mug, T)], 0.05)
    assert all(fm.is_free(p) for p in path[1:])
    assert np.max(np.abs(path[:, 1] + 1.0)) > 0.3  # detoured around it
    assert np.linalg.norm(robot.base.true[:2] - [2.0, -1.0]) < 0.03
    # approaching the mug itself: it is not an obstacle to its own approach
    nav.start(NavigateGoal(target=(2.0, 0.5, 0.05), object_id="mug"))
    assert _run(nav).data["object_obstacles"] == 0


def test_navigate_avoids_the_base_poses_it_is_told_to() -> None:
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(target=(1.0, 1.0, 0.8)))
    res = _run(nav)
    assert res.ok, res.message
    first = se2_of(res.data["goal"])
    nav.start(NavigateGoal(target=(1.0, 1.0, 0.8), avoid=(tuple(first),)))
    res = _run(nav)
    assert res.ok, res.message
    second = se2_of(res.data["goal"])
    assert np.hypot(*(second[:2] - first[:2])) >= 0.08 or abs(np.arctan2(np.sin(second[2] - first[2]),
                                                                         np.cos(second[2] - first[2]))) >= 0.35
    p = invert_transform(se2_matrix(robot.base.true)) @ np.array([1.0, 1.0, 0.8, 1.0])
    assert 0.3 < p[0] < 0.9 and np.hypot(p[0], p[1]) < 0.9   # and still reaches the point


def test_a_base_pose_walled_in_from_the_robot_is_given_up_for_the_next_one() -> None:
    # the candidates nearest the robot stand in a closed pocket (walls all round, as in
    # office-1, where one such pose was chosen 13 times for one placement): after the planner
    # spends its budget on one, the next pose away from it is chosen and reached
    fm, (x0, x1, y0, y1) = _pocket_map(), _POCKET
    robot = FakeRobot((-2.0, 0.8, 0.0))
    # without the connectivity test (it rules the pocket out before any plan: the next test)
    cfg = NavigateConfig(connectivity=None)
    cfg.planner.max_checks = 4000   # the pocket is closed: any budget is spent; a small one is quick
    nav = NavigateSkill(robot, fm, _Localiser(robot), config=cfg)  # type: ignore[arg-type]
    nav.start(NavigateGoal(target=(0.05, 0.8, 0.8)))
    res = _run(nav)
    assert res.ok, res.message
    tried = res.data["unreachable_goals"]
    assert 1 <= len(tried) < cfg.goal_tries
    assert all(x0 < p[0] < x1 and y0 < p[1] < y1 for p in tried)   # each given up was in the pocket
    end = robot.base.true
    assert not (x0 < end[0] < x1 and y0 < end[1] < y1)
    assert np.linalg.norm(end[:2] - se2_of(res.data["goal"])[:2]) < 0.03
    # with one try only, the old behaviour: the pocket's pose, and no path
    one = NavigateSkill(robot := FakeRobot((-2.0, 0.8, 0.0)), fm, _Localiser(robot),  # type: ignore[arg-type]
                        config=cfg.model_copy(update={"goal_tries": 1}))
    one.start(NavigateGoal(target=(0.05, 0.8, 0.8)))
    res = _run(one)
    assert not res.ok and "no base path (timeout)" in res.message


def test_a_point_reached_only_from_about_a_pose_with_no_path_says_so_and_names_the_pose() -> None:
    # a point inside the closed pocket: its free candidates all lie inside, within the
    # unreachable radius of the first one the planner spent its budget on
    fm, (x0, x1, y0, y1) = _pocket_map(), _POCKET
    robot = FakeRobot((-2.0, 0.8, 0.0))
    cfg = NavigateConfig(connectivity=None)
    cfg.planner.max_checks = 4000
    nav = NavigateSkill(robot, fm, _Localiser(robot), config=cfg)  # type: ignore[arg-type]
    nav.start(NavigateGoal(target=(-0.85, 0.5, 0.8)))
    res = _run(nav)
    assert res.reason is FailureReason.UNREACHABLE and "no base path to 1 of them" in res.message, res.message
    (p,) = res.data["no_path_poses"]
    assert x0 < p[0] < x1 and y0 < p[1] < y1 and np.allclose(robot.base.true, (-2.0, 0.8, 0.0))


_POCKET = (-1.4, -0.3, 0.1, 1.5)   # a closed pocket's inside: x0, x1, y0, y1


def _pocket_map(closed: bool = True) -> FootprintMap:
    """Walls round :data:`_POCKET`; not ``closed``: its wall at x1 is left out (a way in)."""
    t = 0.05
    x0, x1, y0, y1 = _POCKET
    walls = [box((x1 - x0 + 2 * t, t, 1.0), at=((x0 + x1) / 2, y0 - t / 2, 0.5)),
             box((x1 - x0 + 2 * t, t, 1.0), at=((x0 + x1) / 2, y1 + t / 2, 0.5)),
             box((t, y1 - y0, 1.0), at=(x0 - t / 2, (y0 + y1) / 2, 0.5))]
    if closed:
        walls.append(box((t, y1 - y0, 1.0), at=(x1 + t / 2, (y0 + y1) / 2, 0.5)))
    return FootprintMap.from_geometry([(Shape(tuple(walls)), np.eye(4))], BOUNDS)


def test_base_poses_not_connected_to_the_base_are_ruled_out_before_any_plan() -> None:
    # the same closed pocket: its candidates are not chosen (no planner budget spent on them),
    # and a goal pose inside it fails at once, with no plan made
    fm, (x0, x1, y0, y1) = _pocket_map(), _POCKET
    robot = FakeRobot((-2.0, 0.8, 0.0))
    cfg = NavigateConfig()
    cfg.planner.max_checks = 4000
    nav = NavigateSkill(robot, fm, _Localiser(robot), config=cfg)  # type: ignore[arg-type]
    nav.start(NavigateGoal(target=(0.05, 0.8, 0.8)))
    res = _run(nav)
    assert res.ok, res.message
    assert "unreachable_goals" not in res.data
    goal = se2_of(res.data["goal"])
    assert not (x0 < goal[0] < x1 and y0 < goal[1] < y1)
    assert res.data["reachable_fraction"] < 1.0     # the pocket is free floor it cannot reach
    inside = NavigateSkill(robot := FakeRobot((-2.0, 0.8, 0.0)), fm, _Localiser(robot),  # type: ignore[arg-type]
                           config=cfg)
    inside.start(NavigateGoal(world2base_target=se2_matrix((-0.85, 0.8, 0.0))))
    res = _run(inside)
    assert not res.ok and res.reason == FailureReason.UNREACHABLE and "not connected" in res.message
    assert res.data["plan_seconds"] == 0.0
    assert np.linalg.norm(robot.base.true[:2] - [-2.0, 0.8]) < 1e-9
    # shut in the pocket, a point outside it: every pose that reaches it stands where the base
    # cannot get to, and the navigation fails at once too, no plan made
    deep = NavigateSkill(robot := FakeRobot((-0.85, 0.8, np.pi / 2)), fm, _Localiser(robot),  # type: ignore[arg-type]
                         config=cfg)
    deep.start(NavigateGoal(target=(1.0, 0.8, 0.05)))
    res = _run(deep)
    assert not res.ok and res.reason == FailureReason.UNREACHABLE and "can get to" in res.message, res.message
    assert res.data["plan_seconds"] == 0.0 and "unreachable_goals" not in res.data
    # the pocket opened (its wall towards +x gone): the same goal is reached (with the default
    # planner budget: the path threads the pocket's mouth, and 4000 checks failed it for some
    # of OMPL's draws, one global sequence, when the whole skills suite ran in one process)
    robot = FakeRobot((-2.0, 0.8, 0.0))
    nav = NavigateSkill(robot, _pocket_map(closed=False), _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((-0.85, 0.8, 0.0))))
    res = _run(nav)
    assert res.ok, res.message


def _ring_of_boxes(centre: tuple[float, float], radius: float) -> list:  # type: ignore[type-arg]
    """Boxes all round ``centre``: a base standing there is boxed in."""
    cube = Shape((box((0.12, 0.12, 0.1), at=(0.0, 0.0, 0.05)),))
    out = []
    for a in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        T = np.eye(4)
        T[:3, 3] = (centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a), 0.0)
        out.append((cube, T))
    return out


def test_navigate_never_drives_through_objects_unless_told_to() -> None:
    # the goal is inside a ring of boxes: no path keeps clear of them
    ring = _ring_of_boxes((1.5, -1.0), 0.75)
    robot = FakeRobot()
    robot.base.true[:] = robot.base.odom[:] = (-1.5, -1.0, 0.0)
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=lambda g: ring)  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((1.5, -1.0, 0.0))))
    res = _run(nav)
    assert not res.ok and res.reason == FailureReason.UNREACHABLE
    assert [f.split(":")[0] for f in res.data["object_fallbacks"]] == ["no_margin"]
    assert np.linalg.norm(robot.base.true[:2] - [-1.5, -1.0]) < 1e-9     # it did not move
    # configured to, it plans on the static map alone (and says so)
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=lambda g: ring,  # type: ignore[arg-type]
                        config=NavigateConfig(static_fallback=True))
    nav.start(NavigateGoal(world2base_target=se2_matrix((1.5, -1.0, 0.0))))
    res = _run(nav)
    assert res.ok and "object_obstacles_ignored" in res.data


def test_navigate_drops_the_margin_before_giving_up() -> None:
    # two boxes 0.74 m apart (inner edges) across the only way: the base (0.55 m wide + margins) fits only
    # without the 5 cm object margin
    cube = Shape((box((0.1, 0.1, 0.1), at=(0.0, 0.0, 0.05)),))
    pieces = []
    for y in (-1.0 + 0.42, -1.0 - 0.42):
        T = np.eye(4)
        T[:3, 3] = (1.2, y, 0.0)
        pieces.append((cube, T))
    walls = [(Shape((box((0.1, 3.0, 1.0), at=(0.0, 0.0, 0.5)),)), se2_matrix((1.2, y, 0.0))) for y in (1.0, -2.95)]
    robot = FakeRobot()
    robot.base.true[:] = robot.base.odom[:] = (0.6, -1.0, 0.0)
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=lambda g: pieces + walls)  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((2.0, -1.0, 0.0))))
    res = _run(nav)
    assert res.ok, res.message
    assert [f.split(":")[0] for f in res.data["object_fallbacks"]] == ["no_margin"]
    fm = _wall_map().with_obstacles(pieces + walls, 0.0)
    assert nav._follower is not None and all(fm.is_free(p) for p in nav._follower.path[1:])


def test_objects_under_the_base_do_not_box_it_in() -> None:
    cube = Shape((box((0.1, 0.1, 0.1), at=(0.0, 0.0, 0.05)),))
    T = np.eye(4)
    T[:3, 3] = (-1.4, -1.0, 0.0)   # under the base at the start (already pushed against it)
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=lambda g: [(cube, T)])  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
    res = _run(nav)
    assert res.ok, res.message
    assert res.data["objects_under_base"] == 1 and res.data["object_obstacles"] == 0


def test_objects_the_base_stands_against_do_not_box_it_in() -> None:
    # two cubes just beside the base (centres outside its footprint, inside the object margin)
    cube = Shape((box((0.1, 0.1, 0.1), at=(0.0, 0.0, 0.05)),))
    beside = []
    for y in (-1.0 + 0.39, -1.0 - 0.39):
        T = np.eye(4)
        T[:3, 3] = (-1.5, y, 0.0)
        beside.append((cube, T))
    far = np.eye(4)
    far[:3, 3] = (-0.6, -1.6, 0.0)
    robot = FakeRobot()
    assert not _wall_map().with_obstacles(beside, 0.0).is_free((-1.5, -1.0, 0.0))
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot),  # type: ignore[arg-type]
                        obstacles=lambda g: [*beside, (cube, far)])
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.4, 0.0))))
    res = _run(nav)
    assert res.ok, res.message
    assert res.data["objects_under_base"] == 2 and res.data["object_obstacles"] == 1   # the far one kept


def test_reach_tries_the_preferred_poses_first_and_falls_back_to_the_others() -> None:
    fm = _wall_map()

    def reachable(T: np.ndarray) -> bool:
        p = invert_transform(T) @ np.array([0.3, -0.5, 0.8, 1.0])
        return 0.45 < p[0] < 0.9 and abs(p[1]) < 0.3

    def facing(T: np.ndarray) -> bool:   # the target straight ahead
        p = invert_transform(T) @ np.array([0.3, -0.5, 0.8, 1.0])
        return abs(float(np.arctan2(p[1], p[0]))) < 0.1

    plain, _ = select_base_pose((0.3, -0.5), fm, (1.5, -1.0, 0.0), reachable)
    wished, _ = select_base_pose((0.3, -0.5), fm, (1.5, -1.0, 0.0), reachable,
                                 prefer=lambda T: not facing(T))
    never, _ = select_base_pose((0.3, -0.5), fm, (1.5, -1.0, 0.0), reachable, prefer=lambda T: False)
    assert plain is not None and wished is not None and never is not None
    assert facing(se2_matrix(plain)) and not facing(se2_matrix(wished))   # the plain best faces it
    assert np.allclose(never, plain)   # nothing meets the wish: the same order as without one


def test_navigate_chooses_the_base_pose_for_the_given_hand_poses_not_the_point() -> None:
    # placing a held object: its palm pose lies 45 cm beside the placement's point (a long
    # object held at one end); the base must reach the palm pose, not the point
    palm = np.eye(4)
    palm[:3, 3] = (1.0, 1.45, 0.8)
    asked: list[NavigateGoal] = []

    def hands(goal: NavigateGoal) -> list[np.ndarray]:
        asked.append(goal)
        return [palm] if goal.world2obj is not None else []

    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), hand_targets=hands)  # type: ignore[arg-type]
    W = np.eye(4)
    W[:3, 3] = (1.0, 1.0, 0.8)
    nav.start(NavigateGoal(target=(1.0, 1.0, 0.8), world2obj=W))
    res = _run(nav)
    assert res.ok, res.message
    T = se2_matrix(robot.base.true)
    p = invert_transform(T) @ np.append(palm[:3, 3], 1.0)
    assert 0.3 < p[0] < 0.9 and np.hypot(p[0], p[1]) < 0.9            # the fake arm's reach
    assert len(asked) == 1 and asked[0].world2obj is W
    # the palm pose's IK solution from the chosen base pose, for the plan to start from
    q = np.asarray(res.data["place_q"])
    assert q.shape == (7,) and robot.arm.ik(invert_transform(se2_matrix(nav._goal_pose)) @ palm).success
    # the same point without a placement: the top-down test above the point
    nav.start(NavigateGoal(target=(1.0, 1.0, 0.8)))
    assert _run(nav).ok
    q = invert_transform(se2_matrix(robot.base.true)) @ np.array([1.0, 1.0, 0.8, 1.0])
    assert 0.3 < q[0] < 0.9


def test_navigate_passes_over_base_poses_whose_arm_collides_at_the_place() -> None:
    # the arm's IK solution at the place hits something from base poses south of the palm (a
    # shelf board there, say): the base stands north of it; when every pose collides, it takes
    # the one it would have taken without the test
    palm = np.eye(4)
    palm[:3, 3] = (1.0, 1.45, 0.8)
    W = np.eye(4)
    W[:3, 3] = (1.0, 1.45, 0.8)
    seen: list[np.ndarray] = []

    def valid(world2base: np.ndarray, q: np.ndarray) -> bool:
        assert q.shape == (7,)
        seen.append(world2base)
        return bool(world2base[1, 3] > palm[1, 3])

    def run(check: object) -> tuple[np.ndarray, dict[str, object]]:
        robot = FakeRobot()
        nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), hand_targets=lambda g: [palm],  # type: ignore[arg-type]
                            hand_valid=check)  # type: ignore[arg-type]
        nav.start(NavigateGoal(target=(1.0, 1.45, 0.8), world2obj=W))
        res = _run(nav)
        assert res.ok, res.message
        return np.asarray(nav._goal_pose, dtype=np.float64), dict(nav.stats)   # the base pose it chose

    plain, _ = run(None)
    assert plain[1] < palm[1, 3]   # nearest to the start (south-west): south of the palm
    north, stats = run(lambda g: valid)
    assert north[1] > palm[1, 3] and seen and stats["place_collision_skipped"] == len(seen) - 1
    fallback, stats = run(lambda g: (lambda T, q: False))
    assert stats["place_collides"] is True and np.allclose(fallback, plain)


def test_an_object_the_base_came_to_stand_over_since_the_start_does_not_strand_it() -> None:
    # the map is made where the navigation starts; the base then stands over a small object (it
    # ended a leg short of its goal over a USB stick): the next plan clears it again from there
    stick = Shape((box((0.06, 0.02, 0.02), at=(0.0, 0.0, 0.01)),))
    T = np.eye(4)
    T[:3, 3] = (-1.2, 1.0, 0.0)
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=lambda g: [(stick, T)])  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
    assert nav.stats["object_obstacles"] == 1            # far from the start: an obstacle
    robot.base.true[:] = robot.base.odom[:] = (-1.3, 1.05, 0.0)   # now over it
    res = _run(nav)
    assert res.ok, res.message
    assert res.data["objects_under_base"] == 1
    assert np.linalg.norm(robot.base.true[:2] - [-1.6, 0.2]) < 0.02


def test_a_base_believed_inside_the_furniture_asks_for_relocalisation() -> None:
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
    robot.base.odom[:] = (0.0, -0.6, 0.0)   # the odometry says: in the middle of the wall
    res = _run(nav)
    assert res.reason is FailureReason.LOCALISATION_FAILED and "inside the static map" in res.message


def test_a_base_still_believed_inside_the_furniture_after_relocalising_backs_out() -> None:
    # pushed in under a table top: the re-localisation the first failure asked for says so again
    robot = FakeRobot()
    robot.base.true[:] = robot.base.odom[:] = (0.0, -0.6, 0.0)   # its footprint over the wall
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
    assert _run(nav).reason is FailureReason.LOCALISATION_FAILED
    assert np.allclose(robot.base.true[:2], (0.0, -0.6))          # nothing moved
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
    res = _run(nav)
    assert res.ok, res.message
    assert 0.0 < res.data["escaped_m"] <= 0.6
    assert np.linalg.norm(robot.base.true[:2] - [-1.6, 0.2]) < 0.02
    # among objects all around, no pose within 0.6 m is free of them: it backs out on the
    # furniture's map alone, then plans among them from there
    mats = []
    for x in (0.65, -0.65):   # flat things on the floor either side, clear of the base's footprint
        T = np.eye(4)
        T[:3, 3] = (x, -0.6, 0.0)
        mats.append((Shape((box((0.6, 1.4, 0.02), at=(0.0, 0.0, 0.01)),)), T))
    robot.base.true[:] = robot.base.odom[:] = (0.0, -0.6, 0.0)
    nav2 = NavigateSkill(robot, _wall_map(), _Localiser(robot), obstacles=lambda g: mats)  # type: ignore[arg-type]
    for expect_ok in (False, True):
        nav2.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
        res = _run(nav2)
        assert res.ok is expect_ok, res.message
    assert 0.3 < res.data["escaped_m"] <= 0.6
    assert np.linalg.norm(robot.base.true[:2] - [-1.6, 0.2]) < 0.02
    # elsewhere inside again: a new report first (it may be the estimate)
    robot.base.true[:] = robot.base.odom[:] = (0.0, -1.2, 0.0)
    nav.start(NavigateGoal(world2base_target=se2_matrix((-1.6, 0.2, 0.0))))
    assert _run(nav).reason is FailureReason.LOCALISATION_FAILED


def test_a_base_held_at_a_slant_in_a_gap_turns_out_of_it() -> None:
    # a 0.92 m gap between two walls; the base stands in it at -135 deg (0.85 m across): no
    # pose at its own heading within 30 cm keeps the margins, a turned one does, and the
    # navigation starts from there
    walls = Shape((box((0.1, 3.0, 1.0), at=(-0.51, 0.0, 0.5)), box((0.1, 3.0, 1.0), at=(0.51, 0.0, 0.5))))
    fm = FootprintMap.from_geometry([(walls, np.eye(4))], BOUNDS)
    start = (0.0, 0.0, np.radians(-135.0))
    assert fm.footprint_clearance(start) > 0.0 and not fm.is_free(start)
    robot = FakeRobot(pose=start)
    nav = NavigateSkill(robot, fm, _Localiser(robot))  # type: ignore[arg-type]
    nav.start(NavigateGoal(world2base_target=se2_matrix((0.0, 1.0, -np.pi / 2))))
    res = _run(nav)
    assert res.ok, res.message
    assert np.linalg.norm(robot.base.true[:2] - [0.0, 1.0]) < 0.02


def _row_of_boxes(x: float, ys: tuple[float, ...], size: float) -> list[tuple[Shape, np.ndarray]]:
    out = []
    for y in ys:
        T = np.eye(4)
        T[:3, 3] = (x, y, 0.0)
        out.append((Shape((box((size, size, 0.1), at=(0.0, 0.0, 0.05)),)), T))
    return out


def test_a_base_walled_in_by_the_objects_around_it_is_told_which_are_in_the_way() -> None:
    # apt-1 seed 0 at d0e5aef: 1.4 % of the floor reachable among the objects, 100 % on the
    # furniture's map; every navigation failed and 38 objects were given up
    fm = FootprintMap.from_geometry([], BOUNDS)
    ring = []
    for a in np.arange(0.0, 2 * np.pi, np.pi / 6):
        T = np.eye(4)
        T[:3, 3] = (-1.0 + 0.8 * np.cos(a), 0.8 * np.sin(a), 0.0)
        ring.append((Shape((box((0.45, 0.45, 0.1), at=(0.0, 0.0, 0.05)),)), T))
    ids = [f"obj-{k}" for k in range(len(ring))]
    robot = FakeRobot(pose=(-1.0, 0.0, 0.0))
    nav = NavigateSkill(robot, fm, _Localiser(robot), obstacles=lambda g: ring,  # type: ignore[arg-type]
                        obstacle_ids=lambda g: ids)
    nav.start(NavigateGoal(world2base_target=se2_matrix((1.5, 0.0, 0.0))))
    res = _run(nav)
    assert res.reason is FailureReason.UNREACHABLE and res.data["reachable_fraction"] < 0.1, res.message
    assert res.data["blockers"] and set(res.data["blockers"]) <= {"obj-0", "obj-1", "obj-11"}, res.data["blockers"]
    assert "in the way" in res.message and np.allclose(robot.base.true, (-1.0, 0.0, 0.0))
    # what it can reach from where it stands, it reaches from there (the fake arm reaches 0.3-0.9 m
    # ahead): an object 0.6 m away at 10 deg, between the base-pose ring's angles
    a = np.radians(10.0)
    nav.start(NavigateGoal(target=(-1.0 + 0.6 * np.cos(a), 0.6 * np.sin(a), 0.05), object_id="mug"))
    res = _run(nav)
    assert res.ok and res.data["from_here"], res.message
    assert np.allclose(robot.base.true, (-1.0, 0.0, 0.0), atol=0.03)
    # a re-approach told to avoid where it stands (a grasp failed from there) goes elsewhere
    nav.start(NavigateGoal(target=(-1.0 + 0.6 * np.cos(a), 0.6 * np.sin(a), 0.05), object_id="mug",
                           avoid=((-1.0, 0.0, 0.0),)))
    res = _run(nav)
    moved = float(np.hypot(robot.base.true[0] + 1.0, robot.base.true[1]))
    assert res.ok and (moved > nav.config.avoid_xy or abs(robot.base.true[2]) > nav.config.avoid_yaw), \
        (res.message, robot.base.true)
    robot.base.true[:] = robot.base.odom[:] = (-1.0, 0.0, 0.0)
    # one it cannot reach from there without turning, where it cannot turn: the failure as before
    nav.start(NavigateGoal(target=(-1.0, 0.6, 0.05), object_id="mug"))
    res = _run(nav)
    assert res.reason is FailureReason.UNREACHABLE and "from_here" not in res.data, res.message


def test_the_pieces_in_the_way_of_a_path_are_those_the_footprint_would_touch() -> None:
    from skills.navigation.blockers import blocking_pieces  # noqa: PLC0415

    fm = FootprintMap.from_geometry([], BOUNDS)
    path = np.array([[-1.5, 0.0, 0.0], [1.5, 0.0, 0.0]])
    # centres 0, 0.55 and 0.9 m off the line; the footprint reaches 0.275 m, its clearance
    # (margins and test point spacing) about 0.09 m more: the box edge 0.4 m off is touched
    # only with 5 cm of object margin, 0.75 m off never
    pieces = _row_of_boxes(0.0, (0.0, 0.55, 0.9), 0.3)
    assert blocking_pieces(fm, pieces, path, 0.0, 0.015) == [0]
    assert blocking_pieces(fm, pieces, path, 0.05, 0.015) == [0, 1]
    assert blocking_pieces(fm, pieces, path[:1], 0.0, 0.015) == []   # one pose, 1.5 m away
    with pytest.raises(ValueError, match="path"):
        blocking_pieces(fm, pieces, np.zeros((2, 2)), 0.0, 0.0)
    # ordered by where the path first meets them, from its start
    ahead = [*_row_of_boxes(1.0, (0.0,), 0.3), *_row_of_boxes(-0.8, (0.0,), 0.3)]
    assert blocking_pieces(fm, ahead, path, 0.0, 0.015) == [1, 0]
    assert blocking_pieces(fm, ahead, path[::-1], 0.0, 0.015) == [0, 1]


def test_an_unreachable_goal_names_the_objects_in_the_way() -> None:
    # a row of boxes across the room cuts the base off from the goal (the furniture alone does
    # not): the failure names those a path past the furniture would touch
    fm = FootprintMap.from_geometry([], BOUNDS)
    row = _row_of_boxes(0.0, tuple(np.arange(-1.8, 1.81, 0.4)), 0.42)
    ids = [f"box-{k}" for k in range(len(row))]
    robot = FakeRobot(pose=(-1.5, 0.0, 0.0))
    always = NavigateConfig(blockers_below=1.0)
    nav = NavigateSkill(robot, fm, _Localiser(robot), config=always, obstacles=lambda g: row,  # type: ignore[arg-type]
                        obstacle_ids=lambda g: ids)
    nav.start(NavigateGoal(world2base_target=se2_matrix((1.5, 0.0, 0.0))))
    res = _run(nav)
    assert res.reason is FailureReason.UNREACHABLE
    assert res.data["blockers"] == ["box-4", "box-5"]   # the two the straight line's footprint meets (y -0.2, 0.2)
    # by default only a base walled in is told: here half the floor is its own
    dflt = NavigateSkill(robot, fm, _Localiser(robot), obstacles=lambda g: row,  # type: ignore[arg-type]
                         obstacle_ids=lambda g: ids)
    dflt.start(NavigateGoal(world2base_target=se2_matrix((1.5, 0.0, 0.0))))
    res = _run(dflt)
    assert res.reason is FailureReason.UNREACHABLE and "blockers" not in res.data
    assert res.data["reachable_fraction"] > 0.3
    one = NavigateSkill(robot, fm, _Localiser(robot), config=always.model_copy(update={"max_blockers": 1}),
                        obstacles=lambda g: row, obstacle_ids=lambda g: ids)  # type: ignore[arg-type]
    one.start(NavigateGoal(world2base_target=se2_matrix((1.5, 0.0, 0.0))))
    assert _run(one).data["blockers"] == ["box-4"]
    assert np.allclose(robot.base.true, (-1.5, 0.0, 0.0))   # nothing moved
    # without ids: the plain failure
    plain = NavigateSkill(robot, fm, _Localiser(robot), obstacles=lambda g: row)  # type: ignore[arg-type]
    plain.start(NavigateGoal(world2base_target=se2_matrix((1.5, 0.0, 0.0))))
    res = _run(plain)
    assert res.reason is FailureReason.UNREACHABLE and "blockers" not in res.data


class _Stow:
    """Stands in for StowSkill: already stowed, holding an object that reaches ``overhang_m`` past the base."""

    goal_type = type(None)

    def __init__(self, overhang_m: float) -> None:
        self.overhang_m = overhang_m

    def start(self, goal: object) -> None:
        pass

    def step(self) -> SkillResult:
        return SkillResult.success("already stowed", moved=False, whole_held=self.overhang_m == 0.0,
                                   overhang_m=self.overhang_m)

    def cancel(self) -> None:
        pass


def test_holding_what_reaches_past_the_base_it_stands_that_much_farther_from_the_furniture() -> None:
    # a garment 0.5 m wide held over a 0.55 m base reaches past it: in the corner between the
    # wall and the room's edge, the goal pose keeps that much more clearance where one that
    # does reaches the target, and where none does the best one is still taken
    goals = {}
    for overhang in (0.0, 0.1, 0.2):
        robot = FakeRobot()
        nav = NavigateSkill(robot, _wall_map(), _Localiser(robot), stow=_Stow(overhang))  # type: ignore[arg-type]
        nav.start(NavigateGoal(target=(-0.3, -1.8, 0.8), reach=0.6))
        res = _run(nav)
        assert res.ok, res.message
        goals[overhang] = (_wall_map().footprint_clearance(se2_of(res.data["goal"])), res.data.get("held_overhang_m"))
    need = _wall_map().need
    assert goals[0.0][0] < need + 0.1 <= goals[0.1][0]
    assert goals[0.2][0] < need + 0.2 and goals[0.2][0] == pytest.approx(goals[0.0][0])
    assert goals[0.0][1] is None and goals[0.1][1] == 0.1


class _WristArm(_Arm):
    """The reach disc, and a wrist that turns the palm at most 20 deg from the base's heading."""

    def ik(self, base2hand: np.ndarray, q0: np.ndarray | None = None) -> IKResult:
        x = base2hand[:3, 0]
        ok = self._reach(base2hand) and abs(float(np.arctan2(x[1], x[0]))) < np.radians(20.0)
        return IKResult(np.zeros(7), ok, 0.0, 0.0, 1)

    @staticmethod
    def _reach(base2hand: np.ndarray) -> bool:
        return float(np.hypot(*base2hand[:2, 3])) < 0.9 and base2hand[0, 3] > 0.3


def test_navigate_to_an_object_stands_where_one_of_its_grasps_has_ik() -> None:
    # an object's only grasp turns the palm across the line from the robot (hand x along world
    # y): the top-down palms pass the near side of the object, from where it has no IK
    palm = np.eye(4)
    palm[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]) @ TOP_DOWN
    palm[:3, 3] = (1.0, 1.0, 0.85)
    above = palm.copy()
    above[2, 3] += 0.2
    asked: list[NavigateGoal] = []

    def grasps(goal: NavigateGoal) -> list[tuple[np.ndarray, np.ndarray]]:
        asked.append(goal)
        return [(above, palm)]

    def chosen(with_grasps: bool) -> np.ndarray:
        robot = FakeRobot()
        robot.arm = _WristArm()
        nav = NavigateSkill(robot, _wall_map(), _Localiser(robot),  # type: ignore[arg-type]
                            grasp_targets=grasps if with_grasps else None)
        nav.start(NavigateGoal(object_id="toy-1", target=(1.0, 1.0, 0.8)))
        res = _run(nav)
        assert res.ok, res.message
        assert res.data.get("grasp_reach") is (True if with_grasps else None)
        return invert_transform(se2_matrix(robot.base.true))

    base2world = chosen(True)
    assert asked and asked[0].object_id == "toy-1"
    assert all(_WristArm().ik(base2world @ T).success for T in (above, palm))
    assert not _WristArm().ik(chosen(False) @ palm).success   # what the top-down test alone chose


def test_navigate_to_an_object_no_grasp_reaches_falls_back_on_the_top_down_test() -> None:
    palm = np.eye(4)
    palm[:3, :3] = TOP_DOWN
    palm[:3, 3] = (1.0, 3.5, 0.8)   # out of reach from anywhere near the object
    robot = FakeRobot()
    nav = NavigateSkill(robot, _wall_map(), _Localiser(robot),  # type: ignore[arg-type]
                        grasp_targets=lambda g: [(palm, palm)])
    nav.start(NavigateGoal(object_id="toy-1", target=(1.0, 1.0, 0.8)))
    res = _run(nav)
    assert res.ok, res.message
    assert res.data.get("grasp_reach") is False
    q = invert_transform(se2_matrix(robot.base.true)) @ np.array([1.0, 1.0, 0.8, 1.0])
    assert 0.3 < q[0] < 0.9
