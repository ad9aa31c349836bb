"""The ``navigate`` skill: choose a base pose, plan in SE(2), follow with velocity control, re-localise.

Phases, each :meth:`step` advancing the simulation at most ``max_steps_per_tick`` physics steps:

0. **stow** (with an injected :class:`skills.stow.StowSkill`): the arm and what it holds in
   over the base first, since the footprint map tests the base alone; failure stops here;
1. **goal**: a given ``world2base_target``, or for a ``target`` point (or an object/area the
   injected ``resolve_target`` turns into a point) a base pose from which the arm reaches it
   (:func:`skills.navigation.reach.select_base_pose`: free footprint + IK of a top-down hand
   pose above the point; holding an object the stow says reaches past the base, the poses
   that keep that much more clearance come first); none -> ``unreachable``;
2. **plan**: OMPL RRTConnect in ``SE2StateSpace`` against the footprint map (straight line
   first); no path -> ``unreachable``; a start believed inside the furniture ->
   ``localisation_failed``, and believed there again after re-localising, a straight back-out
   to the nearest free pose first (``escape_radius``);
3. **follow**: holonomic pure pursuit on the believed (odometry) pose; a base that stays
   stalled -> ``blocked_path``; over the time budget -> ``timeout``;
4. **re-localise** (look-around scan registration, :class:`skills.localise.LocaliseSkill`);
   failure -> ``localisation_failed``.  If the corrected pose is still off the goal by more
   than the tolerance, a short corrective segment (re-planned) follows and the robot
   re-localises again, up to ``max_corrections`` times.

SUCCESS data: ``world2base`` (the corrected estimate), ``goal`` (4, 4), ``plan_seconds``,
``path_length_m``, ``corrections``, ``error_m``/``error_deg`` (believed distance to the goal).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from placer_core.geometry import FloatArray, invert_transform
from placer_core.shapes import Shape
from skills.base import Fault, FaultInjector, SkillBase
from skills.goals import NavigateGoal
from skills.localise import LocaliseSkill
from skills.motion.ik import TOP_DOWN
from skills.navigation.blockers import blocking_pieces
from skills.navigation.connectivity import ConnectivityConfig, Reachable
from skills.navigation.follower import FollowerConfig, PathFollower
from skills.navigation.footprint import FootprintMap, clear_of_base
from skills.navigation.planner import PlannerConfig, plan_se2, wrap
from skills.navigation.reach import ReachConfig, near_no_path, se2_matrix, se2_of, select_base_pose
from skills.navigation.reach_table import REACH_HEIGHTS, ReachTable, topdown_targets
from skills.navigation.sight import SelfOcclusion
from skills.result import FailureReason, SkillResult
from skills.stow import StowGoal, StowSkill
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import Robot


class NavigateConfig(BaseModel):
    """Navigation parameters.

    Attributes:
        max_steps_per_tick: physics steps per :meth:`step`.
        physics_hz: physics steps per second.
        relocalise: re-localise at the end (and correct).
        goal_tol_m: believed position error accepted after re-localisation, m.
        goal_tol_deg: believed heading error accepted, deg.
        max_corrections: corrective segments at most.
        stall_ticks: consecutive stalled ticks that mean a blocked path.
        settle_s: wait after stopping before scanning, s.
        time_factor: time budget = time_factor * path length / max speed + time_slack_s.
        time_slack_s: see above.
        reach_heights: heights above the target point whose top-down hand pose must have IK, m.
        avoid_xy: a goal's ``avoid`` poses exclude candidates within this distance, m ...
        avoid_yaw: ... and this heading difference, rad.
        goal_tries: base poses tried for a target point when the planner finds no path to
            the chosen one (its budget of checks spent: the pose is in a pocket the base cannot
            drive into). Measured in office-1 at b93ba5b: the same pose, walled in by furniture
            even without the objects' margins, was chosen 13 times for one placement, and the
            object was given up as unreachable.
        unreachable_radius: a pose the planner found no path to excludes candidates within
            this distance (any heading: the pocket is a place), m.
        object_margin: clearance kept from perceived objects (``obstacles``), m. When no
            path or goal pose keeps it, the objects are tried without the margin (their own
            footprints); objects already under the base's footprint at the start are left out
            (it can only drive away from them).
        static_fallback: when the objects' own footprints still block every path, plan on the
            static map alone (the base then pushes objects aside: measured in office-1, one
            such drive moved 8 objects up to 1.7 m, so off by default: the goal is unreachable).
        see_target: base poses from which the head camera sees a target point past the
            robot's own arm and pedestal are tried first (:mod:`skills.navigation.sight`;
            measured: an object on the floor 0.65 m straight ahead, the pose preferred before,
            is wholly hidden behind the shoulder, so the grasp's close look saw nothing of it).
        sight_clearance: a line of sight this close to the robot's parts counts as blocked, m.
        planner: SE(2) planner settings.
        follower: path follower settings.
        reach: base pose candidate settings.
        connectivity: base poses around a target connected to the base's pose on this
            lattice (:mod:`skills.navigation.connectivity`) are tried first, and a given goal
            pose not connected, or a target whose best pose left stands where no heading of
            the base's component comes near, fails at once, before the planner spends its
            budget timing out on it
            (measured in apt-1 seed 0 at 142c1ed: 815 s of the mission's 1318 s navigating,
            13.4 s a start, 8 survey views each a 20,000-check timeout); None to skip the test.
        escape_radius: a start believed inside the static map fails ``localisation_failed``
            (re-localise); believed so again within ``escape_repeat_m`` of a start reported so
            before, the estimate stands and the base backs out straight to the nearest free
            pose within this distance, m (at most 0.3: never).
        escape_repeat_m: see ``escape_radius``, m.
        blockers_below: the objects in the way are named only while the base's part of the free
            floor (among the perceived objects) is smaller than this fraction of it (1: always).
            Why: naming them measured worse in office-2 and office-3 (registry
            ``name_blockers``), but a base walled in by the objects around it has nothing else
            to do (measured in apt-1 seed 0 at d0e5aef: 1.4 % of the floor reachable among
            the objects, 100 % on the furniture's map, and 38 objects given up unreachable);
            picking up the one in the way opens it (a held object is no obstacle).
        max_blockers: an unreachable failure names at most this many objects in the way (with
            ``obstacle_ids``), the first ones a path past the furniture meets from the base:
            they stand at the edge of the base's part of the floor, where it can reach them.
            Why: naming all of them reordered the whole queue (office-2 seed 0 at 47eada6:
            10 and more named a time, the mission ran out of time with 5 objects not tried,
            St 24.1 %, 41.4 % at 0f82c5b without names; one run each).
    """

    model_config = ConfigDict(extra="forbid")
    max_steps_per_tick: int = 24
    physics_hz: float = 240.0
    relocalise: bool = True
    goal_tol_m: float = 0.015
    goal_tol_deg: float = 1.0
    max_corrections: int = 4
    stall_ticks: int = 4
    settle_s: float = 0.3
    time_factor: float = 3.0
    time_slack_s: float = 8.0
    reach_heights: tuple[float, ...] = REACH_HEIGHTS
    avoid_xy: float = 0.08
    avoid_yaw: float = 0.35
    goal_tries: int = Field(default=4, ge=1)
    unreachable_radius: float = 0.3
    object_margin: float = 0.05
    static_fallback: bool = False
    see_target: bool = True
    sight_clearance: float = 0.01
    planner: PlannerConfig = PlannerConfig()
    follower: FollowerConfig = FollowerConfig()
    reach: ReachConfig = ReachConfig()
    connectivity: ConnectivityConfig | None = ConnectivityConfig(slack=0.035)
    escape_radius: float = Field(default=0.6, ge=0.0)
    escape_repeat_m: float = Field(default=0.1, ge=0.0)
    blockers_below: float = Field(default=0.1, ge=0.0, le=1.0)
    max_blockers: int = Field(default=2, ge=1)


def arm_reaches(robot: Robot, world_point: FloatArray, heights: tuple[float, ...] = REACH_HEIGHTS,
                ) -> Callable[[FloatArray], bool]:
    """An IK reachability test ``world2base -> bool`` for top-down hand poses above ``world_point``.

    The poses of :func:`skills.navigation.reach_table.topdown_targets` (the tabulated reach
    is the same test): two hand yaws, every height of one of them must have IK.
    """
    p = np.append(np.asarray(world_point, dtype=np.float64), 1.0)

    def test(world2base: FloatArray) -> bool:
        pb = (invert_transform(world2base) @ p)[:3]
        return any(all(robot.arm.ik(T).success for T in poses) for poses in topdown_targets(pb, heights))

    return test


def grasps_reach(robot: Robot, pairs: Sequence[tuple[FloatArray, FloatArray]]) -> Callable[[FloatArray], bool]:
    """An IK reachability test ``world2base -> bool``: both palm poses (4, 4, world) of one pair have IK.

    ``pairs``: a grasp's pose above its pre-grasp and the grasp itself, in the grasp skill's
    order (:meth:`skills.grasp.GraspSkill.palm_targets`); the first pair with IK ends the test.
    """
    P = [(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)) for a, b in pairs]

    def test(world2base: FloatArray) -> bool:
        base2world = invert_transform(world2base)
        for above, grasp in P:
            first = robot.arm.ik(base2world @ above)
            if first.success and robot.arm.ik(base2world @ grasp, first.q).success:
                return True
        return False

    return test


#: ``(world2base (4, 4), q (7,)) -> bool``: the arm at ``q`` from that base pose is clear of what
#: the robot knows is there (arm, hand and held object), :class:`skills.motion.collision.ArmCollisionChecker`
ArmValid = Callable[[FloatArray, FloatArray], bool]


#: a base pose every palm pose had IK from: (world2base (4, 4), the first palm pose's solution
#: (7,), whether that solution passed the collision test)
ReachedPose = tuple[FloatArray, FloatArray, bool]


def poses_reach(robot: Robot, world2hands: list[FloatArray], valid: ArmValid | None = None,
                reached: list[ReachedPose] | None = None) -> Callable[[FloatArray], bool]:
    """An IK reachability test ``world2base -> bool``: every palm pose (4, 4, world) has IK from there.

    With ``valid``, the first palm pose's IK solution must also be collision-free. Every base
    pose whose palm poses all have IK is appended to ``reached``, with that solution and the
    test's verdict: the caller takes the solution for the plan to start from, and falls back on
    the first colliding pose (the one it would have taken without the test) when none is clear.
    """
    poses = [np.asarray(H, dtype=np.float64) for H in world2hands]

    def test(world2base: FloatArray) -> bool:
        base2world = invert_transform(world2base)
        sols = []
        for H in poses:
            res = robot.arm.ik(base2world @ H)
            if not res.success:
                return False
            sols.append(np.asarray(res.q, dtype=np.float64))
        clear = valid is None or not sols or valid(world2base, sols[0])
        if reached is not None and sols:
            reached.append((np.asarray(world2base, dtype=np.float64), sols[0], clear))
        return clear

    return test


class NavigateSkill(SkillBase):
    """Drive the base to a goal pose or to where the arm reaches a point (see the module docstring).

    Args:
        robot: the robot.
        footprint_map: the room's footprint occupancy map.
        localiser: the look-around localisation used at the end (its own attempts are not
            counted by the injector), None to skip re-localisation.
        resolve_target: ``goal -> (3,) world point`` for goals given by ``object_id`` or
            ``area_id`` only (from the executive's belief), None if unsupported.
        config: parameters.
        injector: shared fault script.
        obstacles: ``goal -> [(Shape, world2shape)]`` perceived objects to keep clear of (the
            caller leaves out the goal's own object and the held one); they are added to the
            static footprint map, grown by ``config.object_margin``, for this goal.
        stow: the arm-stowing skill run before any base motion, None for none.
        reach_table: the arm's tabulated reach (:mod:`skills.navigation.reach_table`, for
            ``config.reach_heights``): candidate base poses it rules out for a target point are
            skipped without running IK (a failing IK test costs about 2.3 s), None to test all.
        hand_targets: ``goal -> [(4, 4) world2hand]``, the palm poses the arm must reach from
            the chosen base pose, when the goal needs particular ones (placing the held object
            at ``goal.world2obj``: its place and pre-place palm poses, from its grasp); [] or
            None: the top-down poses above the target point. Why: the top-down test passed
            base poses from which the place pose itself had no IK (measured in tidy-small seed 1
            at 3b17a58: 12 "no IK solution for the place pose" plans, two objects given up).
        hand_valid: ``goal -> ArmValid or None``, with ``hand_targets``: whether the arm's IK
            solution for the first palm pose (the place) is clear of the known obstacles from a
            candidate base pose; candidates whose solution collides are passed over (the first is
            still taken when no candidate is clear). Why: base poses were chosen by IK alone and
            the plan then found the place pose colliding (office-1, office-2, apt-1 seed 0 at
            47eada6 / ff75adc: 6, 3 and 7 plans "every IK solution of the place pose collides").
        obstacle_ids: ``goal -> [object id]``, the ids of ``obstacles(goal)`` in its order. With
            them an ``unreachable`` failure whose goal pose the furniture alone leaves open
            names the objects in the way (``blockers``: those a path planned on the static map
            would touch, :mod:`skills.navigation.blockers`), for the executive to move first.
            Why: measured in office-2 seed 0 at 0f82c5b, the floor's objects cut the base off
            from a quarter of the floor and 7 objects were given up unreachable.
        grasp_targets: ``goal -> [(above, grasp)]``, world palm pose pairs of the grasps the
            grasp skill would try on the goal's object ([] or None: none known). Without
            ``hand_targets``, a base pose must then have IK for both poses of one pair, and only
            where no candidate has does the top-down test decide, as without them. Why: the
            top-down palms (two yaws) passed base poses from which the object's own grasp had
            no IK (office-2 seed 0 at c179a4c: a toy 66 cm ahead on a table, its two top grasps
            across the base's heading; 7 grasps "no IK for any of 2 grasps", one object given up).
    """

    name = "navigate"
    goal_type = NavigateGoal

    def __init__(self, robot: Robot, footprint_map: FootprintMap, localiser: LocaliseSkill | None = None,
                 resolve_target: Callable[[NavigateGoal], FloatArray | None] | None = None,
                 config: NavigateConfig | None = None, injector: FaultInjector | None = None,
                 obstacles: Callable[[NavigateGoal], list[tuple[Shape, FloatArray]]] | None = None,
                 stow: StowSkill | None = None, reach_table: ReachTable | None = None,
                 hand_targets: Callable[[NavigateGoal], list[FloatArray]] | None = None,
                 obstacle_ids: Callable[[NavigateGoal], list[str]] | None = None,
                 hand_valid: Callable[[NavigateGoal], ArmValid | None] | None = None,
                 grasp_targets: Callable[[NavigateGoal], list[tuple[FloatArray, FloatArray]]] | None = None
                 ) -> None:
        super().__init__(injector)
        cfg = config or NavigateConfig()
        if reach_table is not None and tuple(reach_table.hand_heights) != tuple(cfg.reach_heights):
            raise ValueError(f"NavigateSkill: the reach table is for hand heights {reach_table.hand_heights}, "
                             f"the config tests {cfg.reach_heights}")
        self.reach_table = reach_table
        self.hand_targets = hand_targets
        self.hand_valid = hand_valid
        self.grasp_targets = grasp_targets
        self.arm_model = ArmModel()
        self.robot = robot
        self.stow = stow
        self.static_map = footprint_map
        self.map = footprint_map
        self.obstacles = obstacles
        self.obstacle_ids = obstacle_ids
        self.localiser = localiser
        self.resolve_target = resolve_target
        self.config = cfg
        self._phase = "idle"
        self._goal_pose = np.zeros(3)
        self._follower: PathFollower | None = None
        self.stats: dict[str, Any] = {}
        #: believed start poses this skill reported inside the static map (every goal's): from
        #: near one again, after the re-localisation that report calls for, the estimate stands
        #: and the base backs out (``escape_radius``)
        self._inside: list[FloatArray] = []

    # --- skill ---------------------------------------------------------------------------
    def _start(self, goal: NavigateGoal) -> None:
        self._phase = "goal"
        if self.stow is not None:   # the arm in over the base before the base moves
            self.stow.start(StowGoal())
            self._phase = "stow"
        self._follower = None
        self._overhang = 0.0   # how far the held object reaches past the base (the stow says)
        self._stalled = 0
        self._wait = 0
        self._corrections = 0
        self._sim_budget = 0.0
        self._sim_t0 = self.robot.time()
        self.stats = {"plan_seconds": 0.0, "path_length_m": 0.0, "corrections": 0, "ik_checks": 0,
                      "localisations": [], "object_obstacles": 0}
        self.map = self.static_map
        self._unreachable: list[FloatArray] = []   # chosen poses the planner found no path to
        self._backing_out = False
        self._fallbacks: list[tuple[str, Callable[[], FootprintMap]]] = []
        self._reach: tuple[FootprintMap, tuple[float, ...], Reachable] | None = None   # map, start, lattice
        self._pieces: list[tuple[Shape, FloatArray]] = []
        self._piece_ids: list[str] = []
        self._cut_off: FloatArray | None = None   # a goal pose the objects (not the furniture) may cut off
        if self.obstacles is not None:
            given = list(self.obstacles(goal))
            pieces, fmap = self._clear_of_base(given)
            if self.obstacle_ids is not None:
                ids = list(self.obstacle_ids(goal))
                if len(ids) != len(given):
                    raise ValueError(f"navigate: obstacle_ids gave {len(ids)} ids for {len(given)} obstacles")
                kept = {id(T) for _, T in pieces}   # clear_of_base keeps the given poses (new tuples)
                self._pieces = [p for p in given if id(p[1]) in kept]
                self._piece_ids = [i for i, p in zip(ids, given, strict=True) if id(p[1]) in kept]
            if pieces:
                self.map = fmap if fmap is not None else self.static_map.with_obstacles(pieces,
                                                                                       self.config.object_margin)
                self.stats["object_obstacles"] = len(pieces)
                self._fallbacks.append(("no_margin", lambda: self.static_map.with_obstacles(pieces, 0.0)))
                if self.config.static_fallback:
                    self._fallbacks.append(("static_map", lambda: self.static_map))

    def _step(self) -> SkillResult:
        r, cfg = self.robot, self.config
        if self._phase == "stow":
            assert self.stow is not None
            res = self.stow.step()
            if not res.done:
                return res
            if not res.ok:
                return SkillResult.failure(res.reason or FailureReason.COLLISION,
                                           f"cannot stow the arm before driving: {res.message}", **self.stats)
            self.stats["stowed"] = bool(res.data.get("moved", False))
            self._overhang = float(res.data.get("overhang_m", 0.0))
            if self._overhang > 0.0:
                self.stats["held_overhang_m"] = round(self._overhang, 3)
            self._phase = "goal"
            return SkillResult.running(res.message)
        if self._phase in ("goal", "plan"):
            res = self._choose_goal() if self._phase == "goal" else self._plan()
            if res.done and not res.ok and self._fallbacks and res.reason in (
                    FailureReason.UNREACHABLE, FailureReason.PLANNING_TIMEOUT):
                # boxed in by perceived objects: closer to them (their own footprints), then
                # (only if configured) the static map alone; each step is reported
                kind, make = self._fallbacks.pop(0)
                self.map = make()
                self._cut_off = None
                if self._unreachable:
                    # the poses were unreachable on the other map: choose again on this one
                    self._unreachable, self._phase = [], "goal"
                self.stats.setdefault("object_fallbacks", []).append(f"{kind}: {res.message}")
                if kind == "static_map":
                    self.stats["object_obstacles_ignored"] = res.message
                return SkillResult.running(f"{res.message} among the objects: trying {kind}")
            if res.done and res.reason is FailureReason.UNREACHABLE and self._cut_off is not None:
                return self._with_blockers(res)
            return res
        if self._phase == "follow":
            if r.time() - self._sim_t0 > self._sim_budget:
                r.base.stop()
                return SkillResult.failure(FailureReason.TIMEOUT, "navigation ran out of time", **self.stats)
            assert self._follower is not None
            pose = se2_of(r.base.odometry())
            if self._follower.done(pose):
                r.base.stop()
                self._phase, self._wait = "settle", int(cfg.settle_s * cfg.physics_hz)
                return SkillResult.running("arrived (believed)")
            r.base.command_velocity(*self._follower.command(pose))
            r.sim_step(cfg.max_steps_per_tick)
            self._stalled = self._stalled + 1 if r.base.is_stalled() else 0
            if self._stalled >= cfg.stall_ticks:
                r.base.stop()
                return SkillResult.failure(FailureReason.BLOCKED_PATH, "the base is stalled: path blocked",
                                           world2base=r.base.odometry(), **self.stats)
            return SkillResult.running("driving")
        if self._phase == "settle":
            n = min(self._wait, cfg.max_steps_per_tick)
            r.sim_step(max(n, 0))
            self._wait -= n
            if self._wait > 0:
                return SkillResult.running("settling")
            if self.localiser is None or not cfg.relocalise:
                return self._finish()
            self.localiser.start(self.localiser.goal_type())
            self._phase = "localise"
            return SkillResult.running("re-localising")
        if self._phase == "localise":
            assert self.localiser is not None
            res = self.localiser.step()
            if not res.done:
                return res
            self.stats["localisations"].append(dict(self.localiser.last_report))
            if not res.ok:
                return SkillResult.failure(FailureReason.LOCALISATION_FAILED, res.message,
                                           world2base=r.base.odometry(), **self.stats)
            return self._finish()
        raise RuntimeError(f"navigate: unknown phase {self._phase}")

    def _cancel(self) -> None:
        self.robot.base.stop()
        if self.stow is not None:
            self.stow.cancel()
        if self.localiser is not None:
            self.localiser.cancel()
        self._phase = "idle"

    def _on_fault(self, fault: Fault) -> None:
        self.robot.base.stop()

    # --- phases --------------------------------------------------------------------------
    def _choose_goal(self) -> SkillResult:
        g: NavigateGoal = self.goal
        cfg = self.config
        current = se2_of(self.robot.base.odometry())
        reach = self._reachable(current)
        if reach is not None:
            self.stats["reachable_fraction"] = round(reach.fraction(), 3)
        if g.world2base_target is not None:
            pose = se2_of(np.asarray(g.world2base_target, dtype=np.float64))
            if not self.map.is_free(pose, cfg.planner.plan_extra_margin):
                return SkillResult.failure(FailureReason.UNREACHABLE, "goal pose is in collision or outside the map")
            if reach is not None and not reach.contains(pose):
                self._cut_off = pose
                return SkillResult.failure(FailureReason.UNREACHABLE, "no base path (the goal pose is not connected "
                                           f"to the base's: {reach.fraction():.0%} of the free floor reachable)",
                                           **self.stats)
        else:
            point = np.asarray(g.target, dtype=np.float64) if g.target is not None else (
                self.resolve_target(g) if self.resolve_target is not None else None)
            if point is None:
                return SkillResult.failure(FailureReason.INVALID_GOAL, "no target point for this goal")
            dists = tuple(d for d in cfg.reach.distances if d <= g.reach + 0.1) or cfg.reach.distances
            rc = cfg.reach.model_copy(update={"distances": dists})
            hands = list(self.hand_targets(g)) if self.hand_targets is not None else []
            ring = point[:2]   # base poses are drawn on rings around what the arm must reach
            reached: list[ReachedPose] = []
            if hands:
                ring = np.asarray(hands[0], dtype=np.float64)[:2, 3]
                valid = self.hand_valid(g) if self.hand_valid is not None else None
                reaches = poses_reach(self.robot, hands, valid, reached)
                # the table (top-down palms 5-15 cm above a point) rules out only for a top-down hand
                down = all(float(np.asarray(H)[2, 2]) < -0.9 for H in hands)
                palm = np.asarray(hands[0], dtype=np.float64)[:3, 3] - (0.0, 0.0, min(cfg.reach_heights))
                table_ok = _table_reaches(self.reach_table, palm) if self.reach_table is not None and down else None
            else:
                reaches = arm_reaches(self.robot, point, cfg.reach_heights)
                table_ok = None if self.reach_table is None else _table_reaches(self.reach_table, point)
            grasps = list(self.grasp_targets(g)) if not hands and self.grasp_targets is not None else []
            top_down = reaches
            if grasps:
                reaches = grasps_reach(self.robot, grasps)
            avoid = np.asarray(g.avoid, dtype=np.float64).reshape(-1, 3)

            pockets = np.asarray(self._unreachable, dtype=np.float64).reshape(-1, 3)

            def fresh(world2base: FloatArray) -> bool:
                # not a pose the goal asks to avoid (a grasp failed from there)
                p = se2_of(world2base)
                near = (np.hypot(*(avoid[:, :2] - p[:2]).T) < cfg.avoid_xy) & \
                    (np.abs(wrap(avoid[:, 2] - p[2])) < cfg.avoid_yaw)
                return not bool(np.any(near))

            walled = near_no_path(pockets, cfg.unreachable_radius)

            sight = None
            if cfg.see_target:   # the arm is stowed by now: as it will be while the head looks
                sight = SelfOcclusion(self.arm_model, self.robot.arm.joint_positions(),
                                      self.robot.hand.state().finger_angles, cfg.sight_clearance)

            held_extra = cfg.planner.plan_extra_margin + self._overhang

            def prefer(world2base: FloatArray) -> int:
                # first the poses the base can drive to (by the lattice: a pose it rules out
                # is still tried, last, as the planner has the last word, unless no heading
                # reaches its place: below), then, holding something that reaches past the
                # base, those that keep that much farther from everything (a garment 0.5 m wide
                # met the dining table as the base came to stand at it and swept a placed glass
                # and mug off it: apt-1 seed 0 at 4d6a636), then those the camera sees the target from
                at = se2_of(world2base)
                connected = reach is None or reach.contains(at)
                clear = self._overhang <= 0.0 or self.map.is_free(at, held_extra)
                sees = sight is not None and sight.sees_from(world2base, point)
                return 4 * int(connected) + 2 * int(clear) + int(sees)

            def select(test: Callable[[FloatArray], bool]) -> tuple[FloatArray | None, int]:
                # the best pose passing ``test`` that is not one to avoid, nor near one the
                # planner found no path to
                checked = test if not (len(avoid) or len(pockets)) else (
                    lambda T: fresh(T) and not walled(se2_of(T)) and test(T))
                return select_base_pose(ring, self.map, current, checked, rc, prefilter=table_ok, prefer=prefer)

            found, checks = select(reaches)
            if found is None and grasps:
                # no candidate has IK for a grasp of the belief (which the close view may still
                # change): the top-down palms decide, as without the grasps
                self.stats["grasp_reach"] = False
                reaches = top_down
                found, more = select(reaches)
                checks += more
            elif grasps:
                self.stats["grasp_reach"] = True
            self.stats["ik_checks"] = checks
            colliding = [r for r in reached if not r[2]]
            taken = reached[-1] if found is not None and reached else None   # the search stops at the pose it takes
            if found is None and colliding:
                # every pose with IK has the arm in something at the place: take the first, as
                # without the test; the plan searches more IK solutions than the one tried here
                taken = colliding[0]
                found = se2_of(taken[0])
                self.stats["place_collides"] = True
            elif colliding:
                self.stats["place_collision_skipped"] = len(colliding)
            if taken is not None:   # the place pose's IK solution from there (for the plan to start from)
                self.stats["place_q"] = [round(float(v), 6) for v in taken[1]]
            here_taken = False
            if reach is not None and reach.fraction() < cfg.blockers_below and (
                    found is None or not reach.place_reachable(np.asarray(found, dtype=np.float64))):
                # walled in by the objects around it, the base reaches what it can from where it
                # stands, turning in place (the ring's poses all lie outside its pocket: measured
                # in apt-1 seed 0 at dce2f2b, the two objects in its way 0.5-0.65 m from it named,
                # and every navigation to them "no base pose ... stands where the base can get to")
                # the poses to avoid still count (a re-approach after a grasp failed from where
                # it stands turns first); the planner's pockets do not: a turn in place needs no path
                here = self._reach_from_here(current, lambda T: fresh(T) and reaches(T))
                if here is not None:
                    found, here_taken = here, True
                    self.stats["from_here"] = True
                    self.stats.pop("place_q", None)
                    last = reached[-1] if reached else None   # the arm's solution there (hand targets)
                    if last is not None and np.allclose(se2_of(last[0]), here, atol=1e-6):
                        self.stats["place_q"] = [round(float(v), 6) for v in last[1]]
            if found is None:
                where = "" if reach is None else f" from here ({reach.fraction():.0%} of the free floor reachable)"
                if len(pockets):
                    # the poses that reach it lie about ones the planner found no path to (measured
                    # in a replay of apt-1 seed 0 at 9059cbb: in each of the 16 such failures printed,
                    # every free candidate had IK, all within unreachable_radius of 1-3 timed-out goals)
                    where += f"; no base path to {len(pockets)} of them, the others near those"
                    self.stats["no_path_poses"] = [p.round(3).tolist() for p in pockets]
                return SkillResult.failure(FailureReason.UNREACHABLE,
                                           f"no free base pose reaches {point.round(2)}{where}", **self.stats)
            if reach is not None and not here_taken and not reach.place_reachable(np.asarray(found, dtype=np.float64)):
                # the best pose left stands where no heading of the base's component comes near
                # (connected poses come first): the planner would spend its budget, and the next
                # ``goal_tries`` poses theirs, to say so (apt-1 seed 0 at aef71dc: 100 of 195
                # failed navigations were "no base path (timeout)"). Only the place is tested:
                # the pose's own heading can fall between the lattice's next to furniture
                self._cut_off = np.asarray(found, dtype=np.float64)
                return SkillResult.failure(FailureReason.UNREACHABLE,
                                           f"no base pose that reaches {point.round(2)} stands where the base can "
                                           f"get to ({reach.fraction():.0%} of the free floor reachable)", **self.stats)
            pose = found
        self._goal_pose = np.asarray(pose, dtype=np.float64)
        self._phase = "plan"
        return SkillResult.running("goal chosen", goal=se2_matrix(self._goal_pose))

    def _reach_from_here(self, current: FloatArray, reaches: Callable[[FloatArray], bool]) -> FloatArray | None:
        """(3,) the base where it stands, turned in place (0, then +-45 ... 180 deg), from which ``reaches``; None.

        Only a turn whose every heading on the way (5 deg apart) is free on the map counts.
        """
        extra = self.config.planner.plan_extra_margin
        for turn in (0.0, np.pi / 4, -np.pi / 4, np.pi / 2, -np.pi / 2, 3 * np.pi / 4, -3 * np.pi / 4, np.pi):
            pose = np.array([current[0], current[1], float(wrap(current[2] + turn))])
            if self._turn_is_free(current, pose, extra) and reaches(se2_matrix(pose)):
                return pose
        return None

    def _turn_is_free(self, start: FloatArray, goal: FloatArray, extra: float) -> bool:
        """The base turning in place from ``start`` to ``goal`` (same x, y) stays free on the map."""
        turn = float(wrap(goal[2] - start[2]))
        steps = max(1, int(np.ceil(abs(turn) / np.radians(5.0))))
        return all(self.map.is_free(np.array([start[0], start[1], float(wrap(start[2] + turn * k / steps))]), extra)
                   for k in range(steps + 1))

    def _reachable(self, current: FloatArray) -> Reachable | None:
        """The lattice of poses connected to ``current`` on the map now (None when not configured).

        Built once per map and start: a goal chosen again after a planner timeout, on the same
        map from the same pose, reuses it (about 0.9 s a build in apt-1).
        """
        cfg = self.config
        if cfg.connectivity is None:
            return None
        start = tuple(float(v) for v in current)
        if self._reach is not None and self._reach[0] is self.map and self._reach[1] == start:
            return self._reach[2]
        # the lattice is looser than the planner (``slack``): a passage the planner threads
        # with millimetres to spare falls between lattice poses (measured: two boxes 0.74 m
        # apart, free only within 5 mm of the middle), and "not connected" must mean no path
        reach = Reachable(self.map, current, cfg.planner.plan_extra_margin - cfg.connectivity.slack,
                          cfg.connectivity)
        self._reach = (self.map, start, reach)
        return reach

    def _plan(self) -> SkillResult:
        cfg = self.config
        start = se2_of(self.robot.base.odometry())
        extra = cfg.planner.plan_extra_margin
        if not self.map.is_free(start, extra) and self.obstacles is not None and self.static_map.is_free(start, extra):
            # the base has come to stand against or over a perceived object since the map was
            # made (a correction leg from where the last one ended; a USB stick 2 cm tall under
            # the base's corner: measured in office-1 seed 0 at df5c97f, the base ended 16 cm
            # short of its goal over one, and every navigation after failed "in collision", 19
            # objects given up): what it stands on is cleared again, from here
            pieces, fmap = self._clear_of_base(list(self.obstacles(self.goal)))
            self.map = fmap if fmap is not None else (
                self.static_map.with_obstacles(pieces, cfg.object_margin) if pieces else self.static_map)
        if not self.map.is_free(start, extra):
            free = self._free_start(start)
            if free is None:
                if self.static_map.footprint_clearance(start) > 0.0:
                    return SkillResult.failure(FailureReason.UNREACHABLE, "the base is in collision in the map")
                # inside the furniture by its own belief: the pose estimate is off, not the map
                # (within the footprint's margin of it is only close: measured in office-1 at
                # 5fe0245 less 61266e6, treating that as lost re-localised 132 times, in vain)
                seen = any(np.hypot(*(start[:2] - p[:2])) <= cfg.escape_repeat_m for p in self._inside)
                if not seen or cfg.escape_radius <= 0.3:
                    self._inside.append(start.copy())
                    return SkillResult.failure(FailureReason.LOCALISATION_FAILED,
                                               "the believed base pose is inside the static map", **self.stats)
                # ... unless a re-localisation since said so again: the base has pushed in under
                # or against the furniture (measured in office-3 seed 0 at df1e4e7: stalled 4
                # times against the coffee table, corrected 7, 12 and 18 cm, then 207 navigations
                # failed "inside the static map" one after the other, 23 objects given up). It
                # backs out, straight, to the nearest free pose within escape_radius
                # (among the perceived objects if it can, else on the furniture's map alone: in
                # the same run the base stood in a corner among objects, no pose within 0.6 m free
                # of them, 202 failures more)
                free = self._free_start(start, cfg.escape_radius)
                only_static = free is None
                if only_static:
                    free = self._free_start(start, cfg.escape_radius, self.static_map)
                if free is None:
                    return SkillResult.failure(FailureReason.LOCALISATION_FAILED, "the believed base pose is inside "
                                               f"the static map, no free pose within {cfg.escape_radius:.2f} m",
                                               **self.stats)
                self.stats["escaped_m"] = escaped = float(np.hypot(*(free[:2] - start[:2])))
                if only_static:
                    # free of the furniture only: this leg ends there (the objects' map may not let
                    # a plan start from it); the next plan, from there, is among them again
                    self._backing_out = True
                    return self._drive(np.vstack([start, free]), escaped, "backing out")
            start = free
        if float(np.hypot(*(self._goal_pose[:2] - start[:2]))) < 1e-3 and \
                self._turn_is_free(start, self._goal_pose, extra):
            # a turn in place (a walled-in base reaching from where it stands): the lattice
            # planner has no room to plan it in the pocket, and needs none
            return self._drive(np.vstack([start, self._goal_pose]), 0.0, "turning in place")
        res = plan_se2(self.map, start, self._goal_pose, cfg.planner)
        self.stats["plan_seconds"] += res.seconds
        if res.status == "timeout" and self.goal.world2base_target is None \
                and len(self._unreachable) + 1 < cfg.goal_tries:
            # no path within the budget: another pose around the target, away from this one
            self._unreachable.append(self._goal_pose.copy())
            self.stats["unreachable_goals"] = [p.round(3).tolist() for p in self._unreachable]
            self._phase = "goal"
            return SkillResult.running(f"no base path to {self._goal_pose.round(2)}: choosing another pose")
        if not res.ok:
            reason = FailureReason.PLANNING_TIMEOUT if res.status == "timeout" else FailureReason.UNREACHABLE
            if res.status == "timeout":
                reason = FailureReason.UNREACHABLE  # no path within the limit: the goal cannot be reached
                self._cut_off = self._goal_pose.copy()
            return SkillResult.failure(reason, f"no base path ({res.status})", **self.stats)
        return self._drive(res.path, res.length_m, f"planned {res.length_m:.2f} m in {res.seconds * 1000:.0f} ms")

    def _with_blockers(self, res: SkillResult) -> SkillResult:
        """``res`` with ``blockers``: the perceived objects on a path to the cut-off goal past the furniture alone."""
        assert self._cut_off is not None
        walled_in = float(self.stats.get("reachable_fraction", 0.0)) < self.config.blockers_below
        if not self._pieces or not (walled_in or self.config.blockers_below >= 1.0):
            return res
        cfg = self.config
        start = se2_of(self.robot.base.odometry())
        path = plan_se2(self.static_map, start, self._cut_off, cfg.planner)
        self.stats["plan_seconds"] += path.seconds
        if not path.ok:   # the furniture alone cuts it off (or the start is not free of it)
            return res
        # their own footprints: the last map the navigation tried was the objects' without margin
        hit = blocking_pieces(self.static_map, self._pieces, path.path, 0.0, cfg.planner.plan_extra_margin)
        blockers = [self._piece_ids[k] for k in hit[:cfg.max_blockers]]
        if not blockers:
            return res
        return SkillResult.failure(FailureReason.UNREACHABLE, f"{res.message}; in the way: {', '.join(blockers)}",
                                   **{**res.data, "blockers": blockers})

    def _drive(self, path: FloatArray, length_m: float, message: str) -> SkillResult:
        """Follow ``path`` ((K, 3) SE(2) poses) from where the base is believed to be."""
        cfg = self.config
        if np.linalg.norm(path[0, :2] - se2_of(self.robot.base.odometry())[:2]) > 1e-6:
            path = np.vstack([se2_of(self.robot.base.odometry()), path])
        self.stats["path_length_m"] += length_m
        self._follower = PathFollower(path, cfg.follower)
        yaw_travel = float(np.sum(np.abs(wrap(np.diff(path[:, 2])))))
        self._sim_budget = (self.robot.time() - self._sim_t0) + cfg.time_factor * (
            length_m / cfg.follower.max_speed + yaw_travel / cfg.follower.max_yaw_rate) + cfg.time_slack_s
        self._stalled = 0
        self._phase = "follow"
        return SkillResult.running(message)

    def _clear_of_base(self, pieces: list[tuple[Shape, FloatArray]]
                       ) -> tuple[list[tuple[Shape, FloatArray]], FootprintMap | None]:
        """:func:`~skills.navigation.footprint.clear_of_base` at the base's pose now (object margin)."""
        keep, fmap = clear_of_base(self.static_map, pieces, self.robot.base.odometry(), self.config.object_margin,
                                   self.config.planner.plan_extra_margin)
        if len(keep) < len(pieces):
            self.stats["objects_under_base"] = len(pieces) - len(keep)
        return keep, fmap

    def _free_start(self, start: FloatArray, out_to: float = 0.3, fmap: FootprintMap | None = None,
                    ) -> FloatArray | None:
        """The free pose nearest ``start`` (out to ``out_to``, m), the roomiest of the nearest.

        Poses on rings around ``start`` (out to 30 cm: a base within the footprint's margin of
        the furniture, office-1 at 5fe0245 less 61266e6, had no free pose within 15 cm; the
        follower drives the short step straight), each at the start's heading and turned a
        little. Of a ring's free poses the one farthest from every obstacle is taken, not the
        first found: the first at the smallest ring was as often along the furniture the base
        stood against as away from it (office-3 seed 0 at 25fa02e: a base with a corner on the
        coffee table told to slide along it stalled 14 times), and a base held at a slant in a
        gap has no free pose at its own heading (the same run: 0.85 m wide at -135 deg in a
        0.92 m gap, 13 cm of margins).
        """
        m = fmap or self.map
        extra = self.config.planner.plan_extra_margin
        radii = [0.0, 0.03, 0.06, 0.1, 0.15, 0.2, 0.25, 0.3]
        radii += [float(r) for r in np.arange(0.35, out_to + 1e-9, 0.05)]
        turns = (0.0, 0.25, -0.25, 0.5, -0.5, 0.8, -0.8)
        for r in radii:
            ring = [start + (r * np.cos(a), r * np.sin(a), 0.0)
                    for a in (np.linspace(-np.pi, np.pi, 12 if r <= 0.3 else 24, endpoint=False) if r > 0 else [0.0])]
            free = [p + (0.0, 0.0, t) for p in ring for t in turns if (r > 0 or t != 0.0)
                    and m.is_free(p + (0.0, 0.0, t), extra)]
            if free:
                best = max(free, key=m.footprint_clearance)   # max: the first of equals (ring order)
                best[2] = float(wrap(best[2]))
                return np.asarray(best, dtype=np.float64)
        return None

    def _finish(self) -> SkillResult:
        cfg = self.config
        if self._backing_out:   # a leg to the nearest free pose, not to the goal: plan from there
            self._backing_out = False
            self._phase = "plan"
            return SkillResult.running("backed out: planning from here")
        now = se2_of(self.robot.base.odometry())
        err = float(np.hypot(*(now[:2] - self._goal_pose[:2])))
        err_deg = abs(float(np.degrees(wrap(now[2] - self._goal_pose[2]))))
        self.stats.update(corrections=self._corrections, error_m=err, error_deg=err_deg)
        if (err <= cfg.goal_tol_m and err_deg <= cfg.goal_tol_deg) or not cfg.relocalise \
                or self._corrections >= cfg.max_corrections or self.localiser is None:
            return SkillResult.success(f"at goal ({err * 100:.1f} cm, {err_deg:.1f} deg believed)",
                                       world2base=self.robot.base.odometry(), goal=se2_matrix(self._goal_pose),
                                       **self.stats)
        self._corrections += 1
        self._phase = "plan"
        return SkillResult.running(f"correcting {err * 100:.1f} cm")


def _table_reaches(table: ReachTable, world_point: FloatArray) -> Callable[[FloatArray], bool]:
    """``world2base -> bool``: the table does not rule out the point's distance and height from the base."""
    p = np.asarray(world_point, dtype=np.float64)

    def test(world2base: FloatArray) -> bool:
        d = float(np.hypot(p[0] - world2base[0, 3], p[1] - world2base[1, 3]))
        return table.reaches(d, float(p[2] - world2base[2, 3]))

    return test


__all__ = ["NavigateConfig", "NavigateSkill", "TOP_DOWN", "arm_reaches", "grasps_reach", "poses_reach"]
