"""The ``stow`` step of navigation: bring the arm (and what it holds) in over the base first.

The base planner tests the base's footprint only (:class:`skills.navigation.footprint.FootprintConfig`:
"the base with the arm folded over it"), so a base that drives with the arm still out where
it placed or picked sweeps the hand through whatever is there (measured in tidy-small seed 0:
a book placed and verified was pushed 1.1 m along the table and off it by the open hand as
the base drove to the next object). :class:`StowSkill`:

1. **check**: nothing to do when the arm from the shoulder on (the link frames, the elbow
   among them) and the hand's parts already lie over the base's footprint (``footprint``,
   base frame XY), and the whole held object over the base itself (``held_footprint``);
2. **ik**: a carry configuration: the palm at the first of ``carry_points`` (base frame;
   ``carry_points_held`` while holding) that has a collision-free IK solution (arm, hand and
   held object against the known obstacles and the robot's body), keeping the hand's current
   orientation (the held object does not turn in the hand), else palm down, and only when no
   carry point has either, (holding) the current orientation turned a quarter or half turn
   about the vertical; when none keeps the whole held object over the base, the first that
   keeps its centre over ``footprint`` (an object longer than the base);
3. **plan**: an OMPL path to it (work-bounded, :func:`skills.motion.ompl_adapter.plan_joint_path`),
   forgiving near the start whatever the arm touches there (:func:`escape_valid`); failing
   that, the palm straight up (up to ``lift_m``) and a path from there; a stow retried from
   where the last one failed (within ``SAME_START``) goes straight up first;
4. **move**: follow it; an arm that lags its set-points is blocked (``collision``), and goes
   back along the way it came to where it started (:func:`skills.motion.trajectory.back_out_path`)
   before the skill fails, rather than staying pressed on what it met.

Failures (``no_ik``, ``planning_timeout``, ``collision``) stop the navigation: driving
with the arm out is what this prevents.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, rot_z, transform_points
from placer_core.shapes import Shape
from skills.base import FaultInjector, SkillBase
from skills.motion.collision import ArmCollisionChecker
from skills.motion.ik import TOP_DOWN, solve_ik, straight_line_ik
from skills.motion.ompl_adapter import plan_joint_path
from skills.motion.trajectory import LagMonitor, TrajectoryFollower, back_out_path, time_parameterise
from skills.plan import MotionScene
from skills.result import FailureReason, SkillResult
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import Robot

#: rad (L-inf) within which two stows start from the same place (a backed-out arm is back within 0.02)
SAME_START = 0.03


class StowGoal(BaseModel):
    """No parameters: stow for the robot's current hand state."""

    model_config = ConfigDict(extra="forbid")


class StowConfig(BaseModel):
    """Stow parameters (base frame, metres).

    Attributes:
        footprint: (length, width) of the rectangle, centred on the base origin, that the arm,
            hand and held object must lie over: the base (0.65 x 0.55) with 7.5 cm more
            front and back (the folded start pose has its elbow 6.4 cm behind the base) and
            the base planner's 5 cm margin at the sides.
        carry_points: palm positions tried for an empty hand, in order. To the right of the
            Kinect's line of sight, so the stowed hand does not hide the floor in front.
        carry_points_held: palm positions tried while holding an object (over the middle, high:
            the object hangs below the palm and must clear the base's top at 0.31 m).
        held_footprint: (length, width) of the rectangle the whole held object (every vertex
            of its believed shape's hull) is kept over when some carry configuration allows:
            the base itself, so the base planner's margin keeps the object off the furniture
            too. When none does, its centre over ``footprint``, as for a long object carried
            across the base.
        margin: clearance of arm and hand from the obstacles, m.
        ik_restarts: random IK restarts per carry point.
        ik_solutions: distinct collision-free solutions per carry point searched for one
            whose elbow is over the base too.
        limit_margin: the carry configuration keeps this far inside the joint limits, rad
            (the arm held there overshoots a little; a start past a limit cannot be planned from).
        max_checks: the planner's budget of validity checks.
        time_limit_s: the planner's wall-clock backstop, s.
        resolution: planner edge-check step, rad.
        check_resolution: dense re-check step of the final path, rad.
        start_escape_rad: collisions present at the start are forgiven this close to it, rad.
        lift_m: when no path is found, the palm goes straight up as far as this (collision-free)
            and the path is planned from there, m.
        velocity_scale: fraction of the joint speed limits used.
        collision_tol: joint lag (rad) behind the set-points that means the arm is blocked: the
            distance to the nearest set-point of the last ``lag_window_s`` (see
            :class:`skills.motion.trajectory.LagMonitor`).
        lag_window_s: how late the arm may follow its set-points, s.
        steps_per_tick: physics steps per :meth:`step`.
        physics_hz: physics steps per second.
        seed: IK restarts and OMPL seed.
    """

    model_config = ConfigDict(extra="forbid")
    footprint: tuple[float, float] = (0.8, 0.65)
    held_footprint: tuple[float, float] = (0.65, 0.55)
    carry_points: tuple[tuple[float, float, float], ...] = ((0.18, -0.2, 0.95), (0.22, -0.12, 1.0),
                                                           (0.2, 0.0, 1.05))
    carry_points_held: tuple[tuple[float, float, float], ...] = ((0.2, 0.0, 1.05), (0.1, 0.0, 1.0),
                                                                (0.25, 0.0, 0.95))
    margin: float = 0.01
    ik_restarts: int = 6
    ik_solutions: int = 4
    limit_margin: float = 0.1
    max_checks: int = 10000
    time_limit_s: float = 20.0
    resolution: float = 0.05
    check_resolution: float = 0.01
    start_escape_rad: float = 0.35
    lift_m: float = 0.3
    velocity_scale: float = 0.6
    collision_tol: float = 0.35
    lag_window_s: float = 0.15
    steps_per_tick: int = 24
    physics_hz: float = 240.0
    seed: int = 0


def escape_valid(checker: ArmCollisionChecker, q_start: FloatArray, radius: float) -> Callable[[FloatArray], bool]:
    """Validity for leaving ``q_start``: every contact present there is forgiven near it.

    Unlike :func:`skills.plan.start_tolerant` (which never forgives an arm part touching the
    world), the stow must get the arm out of wherever a failed skill left it: the arm is
    physically there, so a part "inside" an obstacle at the start is the error of a believed
    pose (measured, tidy-small seed 2: after a grasp slipped, the fingers inside the small
    bottle's believed box made every stow ``invalid start`` and the bottle was given up).
    Within ``radius`` rad (L-inf) of the start, the parts touching the world and the pairs in
    self-collision at the start are ignored; farther away everything is checked.
    """
    rep = checker.report(q_start)
    if rep.free:
        return checker.is_valid
    parts = frozenset(name for name, _ in rep.world)
    pairs = frozenset(frozenset(p) for p in rep.self_pairs)
    q_start = np.asarray(q_start, dtype=np.float64)

    def is_valid(q: FloatArray) -> bool:
        if float(np.max(np.abs(np.asarray(q) - q_start))) < radius:
            return checker.is_valid(q, pairs, parts)
        return checker.is_valid(q)

    return is_valid


def over_footprint(points_base: FloatArray, footprint: tuple[float, float]) -> bool:
    """True when every (N, 3) base-frame point lies over the (length, width) base rectangle."""
    hx, hy = footprint[0] / 2, footprint[1] / 2
    p = np.asarray(points_base, dtype=np.float64).reshape(-1, 3)
    return bool(np.all(np.abs(p[:, 0]) <= hx) and np.all(np.abs(p[:, 1]) <= hy))


class StowSkill(SkillBase):
    """Move the arm to a carry configuration over the base (see the module docstring).

    Args:
        robot: the robot (arm, hand, base odometry).
        scene_fn: ``() -> MotionScene``: the known obstacles and the held object, if any.
        config: parameters.
        injector: shared fault script.
        arm_model: link geometry.

    SUCCESS data: ``moved`` (False when already stowed), ``q`` (7,), ``checks``, ``whole_held``
    (False: only the held object's centre is over the base) and ``overhang_m`` (how far the held
    object then reaches past the base, :meth:`overhang`).
    """

    name = "stow"
    goal_type = StowGoal

    def __init__(self, robot: Robot, scene_fn: Callable[[], MotionScene], config: StowConfig | None = None,
                 injector: FaultInjector | None = None, arm_model: ArmModel | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.scene_fn = scene_fn
        self.config = config or StowConfig()
        self.arm_model = arm_model if arm_model is not None else ArmModel()
        self._follower: TrajectoryFollower | None = None
        self._cmd = np.zeros(7)
        self._lag = LagMonitor(self.config.lag_window_s, 1.0 / self.config.physics_hz)
        self._failed_from: tuple[FloatArray, int] | None = None   # where the last stow failed, and how often
        self._q0: FloatArray = np.zeros(7)
        self._overhang = 0.0
        self._hull: tuple[Shape, FloatArray] | None = None

    def _seed(self, q0: FloatArray) -> int:
        """The IK seed of a stow from ``q0``: ``config.seed``, plus one per failed stow from the same place just before.

        Failed: no plan, or blocked on the way (backed out to ``q0``, within ``SAME_START``).
        The carry configuration comes from seeded IK, so a stow retried from where it failed
        aims at the same one (measured in apt-1 seed 0 at 088057a: 14 stows from one
        configuration, each "no arm path to the carry configuration (Timeout)"); a retry
        there draws another. (OMPL's own draws differ from query to query anyway: one global
        sequence, :func:`skills.motion.ompl_adapter.seed_ompl_once`.)
        """
        return self.config.seed + self._failures_from(q0)

    def _failures_from(self, q0: FloatArray) -> int:
        """How many stows in a row failed from within ``SAME_START`` of ``q0`` just before."""
        last = self._failed_from
        return last[1] if last is not None and float(np.max(np.abs(last[0] - q0))) < SAME_START else 0

    def _plan_failed(self, q0: FloatArray) -> None:
        self._failed_from = (q0.copy(), self._failures_from(q0) + 1)

    def stowed(self, q: FloatArray, scene: MotionScene, whole_held: bool = True) -> bool:
        """Arm links 3-7 and hand parts over ``footprint`` at ``q``, and the held object over the base.

        ``whole_held``: every hull vertex of the held object over ``held_footprint``; else only
        its centre, over ``footprint``.
        """
        # link frames 3-7 (the elbow is frame 4: a folded arm can still point it out forward), palm, fingers
        poses = self.arm_model.moving_poses(q, self._fingers(scene))[2:]
        if not over_footprint(poses[:, :3, 3], self.config.footprint):
            return False
        if scene.held is None:
            return True
        if not whole_held:
            base2obj = self.arm_model.base2hand(q) @ np.asarray(scene.held[1])
            return over_footprint(transform_points(base2obj, np.zeros((1, 3))), self.config.footprint)
        # the whole object: a garment (0.5 m wide) carried with only its centre over the base
        # stuck out 7 cm past the planner's margin, met the dining table on the approach and swept
        # a placed glass and mug off it (measured in apt-1 seed 0 at 4d6a636)
        return self.overhang(q, scene) == 0.0

    def overhang(self, q: FloatArray, scene: MotionScene) -> float:
        """How far (m) the held object's hull reaches past the base's rectangle (``held_footprint``) at q, else 0.

        0 exactly when every hull vertex lies over the rectangle (:func:`over_footprint`'s test).
        """
        if scene.held is None:
            return 0.0
        pts = transform_points(self.arm_model.base2hand(q) @ np.asarray(scene.held[1]), self._hull_of(scene.held[0]))
        hx, hy = self.config.held_footprint[0] / 2, self.config.held_footprint[1] / 2
        return float(max(0.0, np.max(np.abs(pts[:, 0])) - hx, np.max(np.abs(pts[:, 1])) - hy))

    def _hull_of(self, shape: Shape) -> FloatArray:
        """(K, 3) hull vertices of ``shape`` (its frame), kept for the shape last asked about."""
        if self._hull is None or self._hull[0] is not shape:
            self._hull = (shape, np.asarray(shape.mesh().convex_hull.vertices, dtype=np.float64))
        return self._hull[1]

    def _fingers(self, scene: MotionScene) -> tuple[float, float, float]:
        """The scene's finger angles, else the hand's own; open (0) when the hand is told to open.

        The fingers of a hand commanded open are still on their way out when the stow plans
        (measured in tidy-small seed 0: after a grasp closed on nothing, the stow planned with
        the fingers curled, they opened on the way, and the open F2 fingertip swept a placed mug
        off the table; the checker flags that configuration with open fingers, not with closed).
        """
        if scene.finger_angles is not None:
            return scene.finger_angles
        state = self.robot.hand.state()
        # a splayed pre-shape (skills.grasps.splay_for) opens the fingers past straight
        open_at = -float(getattr(self.robot.hand, "splay", 0.0))
        return state.finger_angles if state.closed else (open_at, open_at, open_at)

    def _start(self, goal: StowGoal) -> None:
        self._phase = "check"
        self._follower = None
        self._t = 0.0
        self._blocked = ""

    def _step(self) -> SkillResult:
        if self._phase == "check":
            return self._plan()
        if self._phase == "back_out":
            return self._back_out()
        return self._move()

    def _plan(self) -> SkillResult:
        cfg, arm = self.config, self.robot.arm
        q0 = np.asarray(arm.joint_positions(), dtype=np.float64)
        self._q0 = q0
        scene = self.scene_fn()
        if self.stowed(q0, scene):
            return SkillResult.success("already stowed", moved=False, q=q0, checks=0, whole_held=True, overhang_m=0.0)
        checker = ArmCollisionChecker(self.arm_model, list(scene.obstacles), scene.held, cfg.margin, 0.0,
                                      np.asarray(self.robot.base.odometry(), dtype=np.float64), self._fingers(scene))
        R_now = self.arm_model.base2hand(q0)[:3, :3]
        # the hand's orientation now, then palm down; holding, also the hand's orientation turned
        # about the vertical (the held object keeps its way up): a shoe held over a kitchen
        # cabinet had no carry configuration in either (measured in apt-1 seed 0 at f8a61ac)
        # The turned ones come only after every carry point failed in the other two: they are a
        # fallback, and trying them at the first point before the second changed office-1's
        # course from its first carry on (seed 0 at 5e5139e: 13 on an area instead of 17)
        points = cfg.carry_points_held if scene.held is not None else cfg.carry_points
        tries = [(p, R) for p in points for R in (R_now, TOP_DOWN)]
        if scene.held is not None:
            tries += [(p, rot_z(a) @ R_now) for p in points for a in (np.pi / 2, -np.pi / 2, np.pi)]
        goal_q = centred = None
        seed = self._seed(q0)
        for point, R in tries:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, point
            sols = solve_ik(T, q0, checker.is_valid, np.asarray(arm.lower) + cfg.limit_margin,
                            np.asarray(arm.upper) - cfg.limit_margin, restarts=cfg.ik_restarts,
                            seed=seed, max_solutions=cfg.ik_solutions)
            goal_q = next((q for q in sols.solutions if self.stowed(q, scene)), None)
            if goal_q is not None:
                break
            if centred is None and scene.held is not None:
                centred = next((q for q in sols.solutions if self.stowed(q, scene, whole_held=False)), None)
        if goal_q is None and scene.held is not None and self.stowed(q0, scene, whole_held=False):
            # no carry configuration keeps the whole object over the base, and its centre already
            # is: the arm stays, as it did before the whole object was asked for (moving gains
            # nothing, and where no carry configuration is free at all the base may still drive)
            return SkillResult.success("already stowed (the held object overhangs the base)", moved=False,
                                       q=q0, checks=0, whole_held=False, overhang_m=self.overhang(q0, scene))
        if goal_q is None:
            goal_q = centred
        if goal_q is None:
            self._plan_failed(q0)
            return SkillResult.failure(FailureReason.NO_IK, "no collision-free carry configuration over the base")
        leave = escape_valid(checker, q0, cfg.start_escape_rad)
        path: FloatArray | None = None
        checks = 0
        # a stow retried from where the last one failed or was blocked leaves straight up first:
        # what stopped it is not in the robot's knowledge (measured in apt-1 seed 0 at 9f88609: a
        # garment held by a truncated box, pressed between the dining table and the shoulder,
        # blocked 8 stows in a row from the same configuration, each back out and re-plan)
        retry = self._failures_from(q0) > 0
        if retry:
            path, checks = self._via_lift(q0, goal_q, leave, checker)
        out = None
        if path is None:
            out = plan_joint_path(q0, goal_q, leave, arm.lower, arm.upper, "RRTConnect", cfg.time_limit_s,
                                  cfg.resolution, cfg.check_resolution, cfg.seed, max_checks=cfg.max_checks)
            checks += out.checks
            path = out.path if out.ok else None
            if path is None and out.status != "invalid start" and not retry:
                # a hand low among things (just after a put-back on the floor) leaves a narrow way
                # out, which the sampling planner misses (measured in apt-1 seed 0 at 088057a: 14
                # stows from the floor, each out of checks): straight up first, then plan from there
                path, more = self._via_lift(q0, goal_q, leave, checker)
                checks += more
        if path is None:
            self._plan_failed(q0)
            assert out is not None
            reason = out.reason if out.reason is not None else FailureReason.PLANNING_TIMEOUT
            return SkillResult.failure(reason, f"no arm path to the carry configuration ({out.status})",
                                       checks=checks)
        self._follow(np.asarray(path, dtype=np.float64), cfg.velocity_scale)
        self._checks = checks
        self._overhang = self.overhang(goal_q, scene)
        self._phase = "move"
        return SkillResult.running("stowing the arm", checks=checks)

    def _via_lift(self, q0: FloatArray, goal_q: FloatArray, leave: Callable[[FloatArray], bool],
                  checker: ArmCollisionChecker) -> tuple[FloatArray | None, int]:
        """(path or None, validity checks spent): the palm straight up first, then a plan to ``goal_q``.

        Up to ``lift_m``, as far as ``leave`` allows; None when there is no lift or no plan from its top.
        """
        cfg, arm = self.config, self.robot.arm
        lift = straight_line_ik(q0, self.arm_model.base2hand(q0), np.array([0.0, 0.0, 1.0]), cfg.lift_m,
                                leave, lower=np.asarray(arm.lower), upper=np.asarray(arm.upper), partial=True)
        if lift is None or len(lift) < 2:
            return None, 0
        again = plan_joint_path(lift[-1], goal_q, checker.is_valid, arm.lower, arm.upper, "RRTConnect",
                                cfg.time_limit_s, cfg.resolution, cfg.check_resolution, cfg.seed,
                                max_checks=cfg.max_checks)
        if not again.ok or again.path is None:
            return None, again.checks
        return np.vstack([lift, np.asarray(again.path)[1:]]), again.checks

    def _follow(self, path: FloatArray, velocity_scale: float) -> None:
        cfg, arm = self.config, self.robot.arm
        traj = time_parameterise(path, arm.max_velocity, velocity_scale=velocity_scale)

        def set_targets(q: FloatArray) -> None:
            self._cmd = np.asarray(q, dtype=np.float64)
            self._lag.sent(self._cmd)
            arm.set_joint_targets(self._cmd)

        self._follower = TrajectoryFollower(traj, set_targets, self.robot.sim_step, 1.0 / cfg.physics_hz)
        self._lag = LagMonitor(cfg.lag_window_s, 1.0 / cfg.physics_hz, self._follower.stride)
        self._t = 0.0

    def _advance(self) -> tuple[TrajectoryFollower, float]:
        """Follow on for a tick; the follower and the arm's lag behind its set-points, rad."""
        f = self._follower
        assert f is not None
        f.step(self.config.steps_per_tick)
        return f, self._lag.lag(self.robot.arm.joint_positions())

    def _move(self) -> SkillResult:
        cfg, arm = self.config, self.robot.arm
        f, lag = self._advance()
        if lag > cfg.collision_tol:
            # blocked on the way to this carry configuration: a retry from here aims at another
            # (measured in apt-1 seed 0 at 151147e: six stows in a row blocked the same way)
            self._plan_failed(self._q0)
            self._blocked = f"arm blocked while stowing (lag {lag:.2f} rad)"
            self._follow(back_out_path(f.trajectory, f.t, arm.joint_positions()), cfg.velocity_scale / 2)
            self._phase = "back_out"
            return SkillResult.running(f"{self._blocked}: backing out")
        if f.done and (arm.at_target(0.02) or self._t > 2.0):
            return SkillResult.success("arm stowed", moved=True, q=arm.joint_positions(), checks=self._checks,
                                       whole_held=self._overhang == 0.0, overhang_m=self._overhang)
        if f.done:
            self._t += cfg.steps_per_tick / cfg.physics_hz
        return SkillResult.running("stowing the arm")

    def _back_out(self) -> SkillResult:
        cfg, arm = self.config, self.robot.arm
        f, lag = self._advance()
        if lag > cfg.collision_tol or (f.done and self._t > 2.0):
            self._halt_arm()
            return SkillResult.failure(FailureReason.COLLISION, f"{self._blocked}; blocked backing out too",
                                       backed_out=False)
        if f.done and arm.at_target(0.02):
            return SkillResult.failure(FailureReason.COLLISION, f"{self._blocked}; backed out to where it started",
                                       backed_out=True)
        if f.done:
            self._t += cfg.steps_per_tick / cfg.physics_hz
        return SkillResult.running("backing out")

    def _halt_arm(self) -> None:
        q = self.robot.arm.joint_positions()
        self._cmd = np.asarray(q, dtype=np.float64)
        self.robot.arm.set_joint_targets(q)

    def _cancel(self) -> None:
        if self._follower is not None:
            self._halt_arm()
        self._follower = None
        self._phase = "check"


__all__ = ["StowConfig", "StowGoal", "StowSkill", "escape_valid", "over_footprint"]
