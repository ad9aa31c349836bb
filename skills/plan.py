"""The ``plan`` skill: IK for pre-place, place and retreat poses, then an OMPL path to pre-place.

Given a placement ``world2obj`` for the held object and an approach direction, the skill

1. computes the palm pose at the placement (``world2obj @ inv(hand2obj)``), solves
   collision-free IK for it (several seeded restarts, closest to the current arm
   configuration first) and, from each solution, the straight descent (reversed: a lift of
   ``preplace_distance`` against the approach) and the straight retreat after release;
2. plans a joint path from the current configuration to pre-place with OMPL (planner and
   time limit from the goal), simplified and re-checked densely;
3. time-parameterises the transit, descent and retreat within the joint limits.

Every step is pure computation (no simulation steps): IK on the first step, OMPL on the
second, timing on the third. The obstacles come from the robot's knowledge, through a
``scene_fn`` the executive supplies (static map + perceived objects), never from the
simulator.

Frames: ``world`` is the robot's believed world frame (odometry / localisation); everything is
converted to the base frame with ``robot.base.odometry()`` at the start of planning.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform
from placer_core.shapes import Shape
from skills.base import FaultInjector, SkillBase
from skills.goals import PlanGoal
from skills.motion.approaches import SLIDE_TILT_DEG, slide_approaches
from skills.motion.collision import ArmCollisionChecker, CollisionReport
from skills.motion.ik import solve_ik, straight_line_ik
from skills.motion.ompl_adapter import PlanOutcome, plan_joint_path
from skills.motion.trajectory import Trajectory, time_parameterise
from skills.result import FailureReason, SkillResult
from worlds.robot import kinematics as kin
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import Robot


@dataclass(frozen=True)
class MotionScene:
    """What the robot knows when it plans a place motion.

    Attributes:
        obstacles: (shape, world2shape) in the believed world frame: the static map of
            furniture and the perceived objects (boxes/hulls of their clouds). The held
            object must not be among them.
        held: (shape, hand2obj) of the object in the hand (from grasp/perceive_object).
        finger_angles: proximal finger angles (rad) to model the closed hand with; None: the
            hand's measured angles.
        ik_seeds: (7,) configurations the place pose's IK starts from first (after the arm's
            own): the solution the navigation found for it from the base pose it chose.
    """

    obstacles: Sequence[tuple[Shape, FloatArray]] = ()
    held: tuple[Shape, FloatArray] | None = None
    finger_angles: tuple[float, float, float] | None = None
    ik_seeds: Sequence[FloatArray] = ()


class PlanConfig(BaseModel):
    """Settings of the plan skill.

    Attributes:
        preplace_distance: pre-place is this far back along the approach, m.
        retreat_distance: retreat at least this far after release, back out of the palm's
            direction, m.
        max_retreat_distance: the retreat goes on (in ``retreat_step`` steps) until the open
            hand is ``retreat_clearance`` clear of the released object at its placed pose, up
            to this far, m. Why: the open fingers reach 0.132 m past the palm, so a 0.10 m
            retreat left them around the object (measured in tidy-small seed 0: a book placed
            with a side approach was hooked by a fingertip and dragged 1.1 m off the table
            when the base drove away).
        retreat_step: see ``max_retreat_distance``, m.
        retreat_clearance: see ``max_retreat_distance``, m.
        margin: clearance of arm and hand from obstacles during transit, m.
        descent_margin: clearance of arm and hand during the descent and retreat, m.
        held_margin: clearance of the held object from obstacles, m.
        corridor_margin: clearance of the held object from obstacles in the descent more than
            ``corridor_from`` above the place pose, m (0: none). Why: the descent stops at the
            first contact and the hand opens there, so an object that brushes a tine on the
            way down is released above its support and falls (measured: plates in rack1
            with models, seeds 7 and 9, touched a tine half-way down and were let go 4-5 cm
            high; both slid 6-9 cm), and the held pose is known to 1-2 mm only.
        corridor_from: where the corridor's clearance starts above the place pose, m (below
            it the object meets its support and its neighbours); measured as height, so a
            slide (``slide_tilt_deg``) is checked only where it has risen that far.
        slide_tilt_deg: when a placement names no approach and the straight vertical descent
            is blocked, slides in along the four horizontal axes of the world, tilted this far
            down, are tried next, the one pushing away from the robot first (None: none). Why:
            a glass hangs upside down in a stemware holder with its foot on two rails under a
            ceiling (30 mm of head room), reachable only along the rails: measured, every
            hanging placement failed the vertical descent, and the stable martini placements
            there were all glasses laid on their side. See :mod:`skills.motion.approaches`.
        ik_restarts: random IK restarts per pose.
        ik_solutions: distinct collision-free place solutions tried.
        resolution: planner edge-check step, rad.
        check_resolution: dense re-check step of the final path, rad.
        max_reach: shoulder-to-palm distance beyond which a target is unreachable, m.
        start_escape_rad: self-collisions present at the start are ignored within this
            joint distance (L-inf) of the start (e.g. leaving a stowed pose), rad.
        velocity_scale: fraction of the joint limits used in transit.
        descent_velocity_scale: fraction used in the descent and retreat.
        seed: IK restarts and OMPL seed.
    """

    model_config = ConfigDict(extra="forbid")
    preplace_distance: float = 0.10
    retreat_distance: float = 0.10
    max_retreat_distance: float = 0.26
    retreat_step: float = 0.02
    retreat_clearance: float = 0.01
    margin: float = 0.01
    descent_margin: float = 0.0
    held_margin: float = 0.0
    corridor_margin: float = 0.003
    corridor_from: float = 0.015
    slide_tilt_deg: float | None = SLIDE_TILT_DEG
    ik_restarts: int = 10
    ik_solutions: int = 3
    resolution: float = 0.05
    check_resolution: float = 0.01
    max_reach: float = 1.10
    start_escape_rad: float = 0.35
    velocity_scale: float = 0.8
    descent_velocity_scale: float = 0.25
    seed: int = 0


@dataclass(frozen=True)
class PlacePlan:
    """The ``trajectory`` a successful plan hands to ``place``.

    Attributes:
        world2base: (4, 4) believed base pose the plan was made at.
        world2obj: (4, 4) target object pose (world).
        hand2obj: (4, 4) the grasp it assumes.
        approach_base: (3,) unit direction of the descent in the base frame.
        q_start: (7,) configuration at planning time.
        transit: timed path q_start -> pre-place.
        descent: timed straight path pre-place -> place.
        retreat: timed straight path place -> retreat (hand open).
        stats: planning figures (ik_s, plan_s, path_length, checks, ...).
    """

    world2base: FloatArray
    world2obj: FloatArray
    hand2obj: FloatArray
    approach_base: FloatArray
    q_start: FloatArray
    transit: Trajectory
    descent: Trajectory
    retreat: Trajectory
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def q_preplace(self) -> FloatArray:
        """(7,) pre-place configuration."""
        return self.descent.waypoints[0]

    @property
    def q_place(self) -> FloatArray:
        """(7,) place configuration."""
        return self.descent.waypoints[-1]


@dataclass
class _Poses:
    q_place: FloatArray
    descent: FloatArray      # (N, 7) pre-place -> place
    retreat: FloatArray      # (M, 7) place -> retreat
    approach: FloatArray     # (3,) unit direction of the descent, base frame


def retreat_path(q_place: FloatArray, base2hand_place: FloatArray, retreat_valid: Callable[[FloatArray], bool],
                 released_clear: Callable[[FloatArray], bool] | None, cfg: PlanConfig,
                 lower: FloatArray = kin.WAM_LOWER, upper: FloatArray = kin.WAM_UPPER) -> FloatArray | None:
    """(M, 7) straight retreat of the open hand from ``q_place``, back out of the palm's direction.

    At least ``cfg.retreat_distance``; then on in ``cfg.retreat_step`` steps until
    ``released_clear`` (the open hand clear of the object just released) holds at the end, up
    to ``cfg.max_retreat_distance``. None when a waypoint has no IK or collides
    (``retreat_valid``), or the hand is still around the object at the longest retreat.
    """
    back = -base2hand_place[:3, 2]
    path = straight_line_ik(q_place, base2hand_place, back, cfg.retreat_distance, retreat_valid,
                            lower=lower, upper=upper)
    done = cfg.retreat_distance
    while path is not None and released_clear is not None and not released_clear(path[-1]):
        if done + 1e-9 >= cfg.max_retreat_distance:
            return None
        step = min(cfg.retreat_step, cfg.max_retreat_distance - done)
        T = np.array(base2hand_place, dtype=np.float64)
        T[:3, 3] += back * done
        more = straight_line_ik(path[-1], T, back, step, retreat_valid, lower=lower, upper=upper)
        path = None if more is None else np.vstack([path, more[1:]])
        done += step
    return path


def place_poses(arm_model: ArmModel, base2hand_place: FloatArray, approach_base: FloatArray | Sequence[FloatArray],
                q_ref: FloatArray,
                descend_valid: Callable[[FloatArray], bool], transit_valid: Callable[[FloatArray], bool],
                retreat_valid: Callable[[FloatArray], bool], cfg: PlanConfig,
                lower: FloatArray, upper: FloatArray,
                released_clear: Callable[[FloatArray], bool] | None = None,
                corridor_valid: Callable[[FloatArray], bool] | None = None,
                up_base: FloatArray | None = None,
                explain: Callable[[FloatArray], str] | None = None,
                seeds: Sequence[FloatArray] = ()
                ) -> tuple[_Poses | None, FailureReason | None, str]:
    """Place, pre-place and retreat configurations (and the straight paths between them).

    ``approach_base``: (3,) unit descent direction (base frame), or several: the later ones are
    tried (each on every IK solution before the next) only when the first has no collision-free
    straight path on any solution; the poses record the one taken.
    ``up_base``: (3,) the world's up in the base frame (default the base's z), for the corridor.

    ``released_clear``: the open hand is clear of the released object at its placed pose
    (see :func:`retreat_path`); None: the retreat is ``cfg.retreat_distance`` long.
    ``explain``: ``q -> str``, what collides at ``q`` (for the message when every solution does).
    ``seeds``: (7,) configurations the place pose's IK starts from after ``q_ref``.
    ``corridor_valid``: the stricter check of the descent's waypoints more than
    ``cfg.corridor_from`` above the place pose (see :class:`PlanConfig`); None: none.

    Returns:
        (poses, None, "") or (None, reason, message): NO_IK when no IK solution exists for the
        place pose (or none has a feasible descent/retreat), COLLISION when every IK solution
        of the place pose collides.
    """
    sols = solve_ik(base2hand_place, q_ref, descend_valid, lower, upper, restarts=cfg.ik_restarts, seed=cfg.seed,
                    max_solutions=cfg.ik_solutions, seeds=[np.asarray(q, dtype=np.float64) for q in seeds])
    if not sols.reachable:
        return None, FailureReason.NO_IK, "no IK solution for the place pose"
    if sols.q is None:
        what = f" ({explain(sols.colliding)})" if explain is not None and sols.colliding is not None else ""
        return None, FailureReason.COLLISION, f"every IK solution of the place pose collides{what}"
    why = "no collision-free straight descent from pre-place"
    approaches = [np.asarray(approach_base, dtype=np.float64)] if np.ndim(approach_base) == 1 else \
        [np.asarray(a, dtype=np.float64) for a in approach_base]
    up = np.array([0.0, 0.0, 1.0]) if up_base is None else np.asarray(up_base, dtype=np.float64)
    passable = False        # the first approach has a collision-free straight path on some solution
    for k, approach in enumerate(approaches):
        if k > 0 and passable:
            # the others are for a first approach that is blocked, not for one that is only tight
            # (the corridor) or has no retreat: a plate slid sideways into a rack slot the
            # corridor had turned down brushed the tines and was let go tilted (rack1 seed 7)
            break
        for q_place in sols.solutions:
            lift = straight_line_ik(q_place, base2hand_place, -approach, cfg.preplace_distance, descend_valid,
                                    lower=lower, upper=upper)
            if lift is None or not transit_valid(lift[-1]):
                continue
            passable = passable or k == 0
            if corridor_valid is not None:
                # lift[i] is i / (len - 1) of the way back from the place pose; the corridor
                # starts at a height above it
                rise = np.linspace(0.0, cfg.preplace_distance, len(lift)) * float(-approach @ up)
                if not all(corridor_valid(q) for q, h in zip(lift, rise, strict=True)
                           if h >= cfg.corridor_from - 1e-9):
                    why = f"the descent passes within {1000 * cfg.corridor_margin:.0f} mm of an obstacle"
                    continue
            # the open hand backs out of the palm's direction (up for a top-down grasp): lifted
            # straight up, fingers open around a side-gripped glass catch its widening bowl and
            # topple it (measured: every martini glass placed that way moved)
            retreat = retreat_path(q_place, base2hand_place, retreat_valid, released_clear, cfg, lower, upper)
            if retreat is None:
                why = "no collision-free straight retreat"
                continue
            return _Poses(q_place, lift[::-1].copy(), retreat, approach), None, ""
    return None, FailureReason.NO_IK, why


class PlanSkill(SkillBase):
    """Plan a placement of the held object (see the module docstring).

    Args:
        robot: the robot (arm, hand, base odometry are read; nothing is moved).
        scene_fn: ``goal -> MotionScene``, the robot's knowledge of obstacles and the grasp.
        config: settings.
        injector: shared fault script.
        arm_model: link geometry (default :class:`ArmModel`).
    """

    name = "plan"
    goal_type = PlanGoal

    def __init__(self, robot: Robot, scene_fn: Callable[[PlanGoal], MotionScene], config: PlanConfig | None = None,
                 injector: FaultInjector | None = None, arm_model: ArmModel | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.scene_fn = scene_fn
        self.config = config if config is not None else PlanConfig()
        self.arm_model = arm_model if arm_model is not None else ArmModel()
        self._phase = "ik"
        self._ctx: dict[str, Any] = {}

    # -- SkillBase ------------------------------------------------------------------------
    def _start(self, goal: PlanGoal) -> None:
        self._phase = "ik"
        self._ctx = {}

    def _step(self) -> SkillResult:
        if self._phase == "ik":
            return self._step_ik()
        if self._phase == "ompl":
            return self._step_ompl()
        return self._step_time()

    def _cancel(self) -> None:
        self._phase = "ik"
        self._ctx = {}

    # -- phases ---------------------------------------------------------------------------
    def _step_ik(self) -> SkillResult:
        import time  # noqa: PLC0415

        goal: PlanGoal = self.goal
        cfg = self.config
        pl = goal.placement
        if pl.world2obj is None:
            return SkillResult.failure(FailureReason.INVALID_GOAL, f"placement {pl.id} has no world2obj")
        scene = self.scene_fn(goal)
        if scene.held is None:
            return SkillResult.failure(FailureReason.OBJECT_LOST, "no held object to place")
        arm = self.robot.arm
        world2base = np.asarray(self.robot.base.odometry(), dtype=np.float64)
        base2world = invert_transform(world2base)
        hand2obj = np.asarray(scene.held[1], dtype=np.float64)
        base2obj = base2world @ np.asarray(pl.world2obj, dtype=np.float64)
        base2hand = base2obj @ invert_transform(hand2obj)
        approach_w = np.asarray(pl.extra.get("approach", (0.0, 0.0, -1.0)), dtype=np.float64)
        approach = base2world[:3, :3] @ (approach_w / np.linalg.norm(approach_w))
        shoulder = arm.base2shoulder[:3, 3]
        far = [float(np.linalg.norm(base2hand[:3, 3] - k * approach * d - shoulder))
               for k, d in ((0, 0.0), (1, cfg.preplace_distance))]
        if max(far) > cfg.max_reach:
            return SkillResult.failure(FailureReason.UNREACHABLE,
                                       f"target {max(far):.2f} m from the shoulder (reach {cfg.max_reach} m)")
        fingers, distal = self._hand(scene)
        obstacles = list(scene.obstacles)
        mk = ArmCollisionChecker
        transit = mk(self.arm_model, obstacles, scene.held, cfg.margin, cfg.held_margin, world2base, fingers,
                     distal_angles=distal)
        descend = self.descent_checker(scene, world2base)
        # the hand opens to straight, and on to its splay when it has one: the retreat and the
        # release are checked with the fingers at both (a splayed hand's fingers reach wider)
        opened = self._open_hands()
        retreat = _all_valid([mk(self.arm_model, obstacles, None, cfg.descent_margin, 0.0, world2base, f,
                                 distal_angles=d) for f, d in opened])
        corridor = (mk(self.arm_model, obstacles, scene.held, cfg.descent_margin, cfg.corridor_margin, world2base,
                       fingers, distal_angles=distal) if cfg.corridor_margin > 0 else None)
        # the object itself, released at its target: the open hand must end clear of it
        released = _all_valid([mk(self.arm_model, [(scene.held[0], np.asarray(pl.world2obj, dtype=np.float64))], None,
                                  cfg.retreat_clearance, 0.0, world2base, f, self_collision=False, check_body=False,
                                  distal_angles=d) for f, d in opened])
        q0 = arm.joint_positions()
        t0 = time.perf_counter()
        approaches = [approach]
        if "approach" not in pl.extra and cfg.slide_tilt_deg is not None:
            # along the world's axes (a holder's rails are laid out in the world, and the grasp
            # filter tests these same ones), whatever the base's heading
            away_w = world2base[:3, :3] @ (base2hand[:3, 3] - shoulder)
            approaches += [base2world[:3, :3] @ d for d in
                           slide_approaches(np.array([0.0, 0.0, -1.0]), away_w, cfg.slide_tilt_deg)]
        poses, reason, msg = place_poses(self.arm_model, base2hand, approaches, q0, descend.is_valid,
                                         transit.is_valid, retreat, cfg, arm.lower, arm.upper,
                                         released, corridor.is_valid if corridor is not None else None,
                                         up_base=base2world[:3, :3] @ np.array([0.0, 0.0, 1.0]),
                                         explain=lambda q: collision_summary(descend.report(q)),
                                         seeds=scene.ik_seeds)
        ik_s = time.perf_counter() - t0
        if poses is None:
            assert reason is not None
            return SkillResult.failure(reason, msg, ik_s=ik_s)
        self._ctx = dict(world2base=world2base, hand2obj=hand2obj, approach=poses.approach, q0=q0, poses=poses,
                         slide=not bool(np.allclose(poses.approach, approach)), transit=transit, ik_s=ik_s,
                         world2obj=np.asarray(pl.world2obj, dtype=np.float64))
        self._phase = "ompl"
        return SkillResult.running("IK done", ik_s=ik_s)

    def _step_ompl(self) -> SkillResult:
        goal: PlanGoal = self.goal
        cfg, c = self.config, self._ctx
        checker: ArmCollisionChecker = c["transit"]
        q0: FloatArray = c["q0"]
        is_valid = start_tolerant(checker, q0, cfg.start_escape_rad)
        out: PlanOutcome = plan_joint_path(q0, c["poses"].descent[0], is_valid, self.robot.arm.lower,
                                           self.robot.arm.upper, goal.planner, goal.time_limit_s, cfg.resolution,
                                           cfg.check_resolution, cfg.seed, max_checks=goal.max_checks)
        c["ompl"] = out
        if not out.ok:
            assert out.reason is not None
            return SkillResult.failure(out.reason, f"OMPL {goal.planner}: {out.status}", plan_s=out.plan_s)
        self._phase = "time"
        return SkillResult.running("path found", plan_s=out.plan_s)

    def _step_time(self) -> SkillResult:
        cfg, c = self.config, self._ctx
        out: PlanOutcome = c["ompl"]
        poses: _Poses = c["poses"]
        assert out.path is not None
        vmax = self.robot.arm.max_velocity
        plan = PlacePlan(
            world2base=c["world2base"], world2obj=c["world2obj"], hand2obj=c["hand2obj"], approach_base=c["approach"],
            q_start=c["q0"], transit=time_parameterise(out.path, vmax, velocity_scale=cfg.velocity_scale),
            descent=time_parameterise(poses.descent, vmax, velocity_scale=cfg.descent_velocity_scale),
            retreat=time_parameterise(poses.retreat, vmax, velocity_scale=cfg.descent_velocity_scale),
            stats={"ik_s": c["ik_s"], "plan_s": out.plan_s, "slide": c["slide"], "simplify_s": out.simplify_s,
                   "checks": out.checks, "path_length": out.length, "waypoints": len(out.path), "status": out.status})
        return SkillResult.success("planned", trajectory=plan, **plan.stats)


    def _hand(self, scene: MotionScene) -> tuple[tuple[float, float, float], tuple[float, float, float] | None]:
        """(proximal, distal angles) to model the hand with: the scene's, else the hand as it is.

        As it is: its distal links curl on after the breakaway (None distal: coupled).
        """
        if scene.finger_angles is not None:
            return scene.finger_angles, None
        st = self.robot.hand.state()
        return st.finger_angles, st.distal_angles

    def _open_hands(self) -> list[tuple[tuple[float, float, float], tuple[float, float, float] | None]]:
        """(proximal, distal angles) of the open hand: straight, and splayed when the hand keeps a splay."""
        splay = float(getattr(self.robot.hand, "splay", 0.0))
        out: list[tuple[tuple[float, float, float], tuple[float, float, float] | None]] = [((0.0, 0.0, 0.0), None)]
        if splay > 0.0:
            out.append(((-splay,) * 3, (0.0, 0.0, 0.0)))
        return out

    def descent_checker(self, scene: MotionScene, world2base: FloatArray) -> ArmCollisionChecker:
        """The check of the arm, hand and held object at and near the place from base pose ``world2base`` (4, 4)."""
        cfg = self.config
        fingers, distal = self._hand(scene)
        return ArmCollisionChecker(self.arm_model, list(scene.obstacles), scene.held, cfg.descent_margin,
                                   cfg.held_margin, world2base, fingers, distal_angles=distal)


def _all_valid(checkers: Sequence[ArmCollisionChecker]) -> Callable[[FloatArray], bool]:
    """``q -> bool``: valid for every checker."""
    return lambda q: all(c.is_valid(q) for c in checkers)


def collision_summary(rep: CollisionReport) -> str:
    """``"held, palm on obstacles 3, 7; link4-link7"``: the parts that touch obstacles, and self-collisions."""
    parts = sorted({name for name, _ in rep.world})
    hit = sorted({k for _, k in rep.world})
    out = [f"{', '.join(parts)} on obstacle{'s' if len(hit) > 1 else ''} {', '.join(map(str, hit))}"] if parts else []
    out += [f"{a}-{b}" for a, b in rep.self_pairs]
    return "; ".join(out) or "nothing at the exact check"


def start_tolerant(checker: ArmCollisionChecker, q_start: FloatArray, radius: float) -> Callable[[FloatArray], bool]:
    """A validity function that forgives the collisions present at ``q_start`` near it.

    Leaving a stowed pose whose links already touch (pybullet does not simulate self-collision)
    must not make every plan fail: within ``radius`` rad (L-inf) of the start, the pairs in
    self-collision at the start are ignored. Likewise the held object's contact with the world
    at the start: the arm is physically there, so the overlap is the error of the object's
    perceived pose or model (measured: a book held in the carry pose "inside" the table edge
    made every plan and every put-back fail as ``invalid start``, ending the mission holding
    it). An arm part that is only within the safety margin of an obstacle at the start (its
    exact geometry clear) is checked without the margin near the start: it has to leave
    through it (tidy-small seed 0: the elbow 1 cm from the mug placed before, two plans
    ``invalid start``). An arm part really touching the world is never forgiven.
    """
    rep = checker.report(q_start)
    held_world = frozenset(name for name, _ in rep.world if name == "held")
    arm_margin = frozenset(name for name, _ in rep.world if name != "held")
    if arm_margin:
        touching = {name for name, _ in checker.report(q_start, exact=True).world if name != "held"}
        if touching:
            return checker.is_valid
    if not rep.self_pairs and not held_world and not arm_margin:
        return checker.is_valid
    ignore = frozenset(frozenset(p) for p in rep.self_pairs)

    def is_valid(q: FloatArray) -> bool:
        if float(np.max(np.abs(np.asarray(q) - q_start))) < radius:
            return checker.is_valid(q, ignore, held_world, arm_margin)
        return checker.is_valid(q)

    return is_valid


__all__ = ["MotionScene", "PlacePlan", "PlanConfig", "PlanSkill", "place_poses", "start_tolerant"]
