"""The ``put_back`` skill: put the held object down somewhere safe, reusing ``plan`` and ``place``.

Targets, tried in order until one plans: where the object was picked (``world2obj_origin``,
when the arm reaches it from here), then free spots on the floor around the robot (a ring of
positions in front of and beside the base, the object resting in its picked orientation on
the floor, then turned about the vertical so that a top-down hand meets it along, then across,
the line from the base; checked against the robot's knowledge of obstacles by the planner). Each target is
planned with the injected :class:`skills.plan.PlanSkill` and executed with
:class:`skills.place.PlaceSkill`; a failed place goes on to the next target while the object is
still held. Nothing here reads simulator truth: the object's geometry comes from ``geometry``
(the robot's model of it) and the base pose from odometry.

The last resort (``PutBackGoal.set_down``, which the tree asks for only once every planned
put-back failed) plans nothing: the palm goes straight down from where it holds the object,
slowly, until the object touches something (the place skill's contact test on the palm's lag)
or its believed bottom is 1 cm above the floor, the hand opens there and the arm goes back up
the same line. Over the robot's own base (stowed: the object would ride on it), or where the
arm cannot go straight down from where it is, it first moves the object out ahead or beside
the base (:data:`SET_DOWN_OUT`, a planned path). Why:
an arm left where a failed skill stopped it can have no collision-free path anywhere
(measured in apt-1 seed 0 at f8a61ac: a shoe held at a kitchen cabinet, 25 spots without a
plan three times over, no carry configuration for the stow, so no drive back either; the
mission ended holding it and the runner opened the hand in the air).

SUCCESS data: ``holding`` None, ``world2obj`` (the target it was put at; for the set-down
the believed pose at the bottom of the planned descent), ``where`` ("origin", "floor" or
"here").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from placer_core.collision import shapes_collide
from placer_core.geometry import FloatArray, rot_z, transform_points, yaw_of
from placer_core.shapes import Shape
from skills.base import FaultInjector, SkillBase
from skills.goals import PlaceGoal, Placement, PlanGoal, PutBackGoal
from skills.motion.collision import ArmCollisionChecker
from skills.motion.ik import solve_ik, straight_line_ik
from skills.motion.ompl_adapter import plan_joint_path
from skills.motion.trajectory import time_parameterise
from skills.place import PlaceSkill
from skills.plan import PlacePlan, PlanSkill
from skills.result import HAND_EMPTY_REASONS, FailureReason, SkillResult
from skills.stow import escape_valid
from worlds.robot.interface import Robot

#: floor spots in the base frame (x ahead, y left), m, tried in order
FLOOR_SPOTS: tuple[tuple[float, float], ...] = (
    (0.65, 0.0), (0.6, 0.3), (0.6, -0.3), (0.75, 0.15), (0.75, -0.15), (0.5, 0.45), (0.5, -0.45), (0.85, 0.0),
)


ORIGIN_AREA = "origin"
"""``Placement.area_id`` of the put-back's target at the pick pose (the motion scene then keeps it clear)."""

SET_DOWN_AREA = "set_down"
"""``Placement.area_id`` of the last resort: straight down from where the hand holds the object."""

#: (length, width) of the rectangle about the base origin a set-down must not lower the object
#: into (the base, 0.65 x 0.55, and 5 cm around it), m
BASE_KEEP_OUT: tuple[float, float] = (0.75, 0.65)

#: palm positions (base frame x, y, m) a set-down over the base first moves the object out to,
#: in order: ahead, then ahead to either side (the palm at its height now, else 0.9 m)
SET_DOWN_OUT: tuple[tuple[float, float], ...] = ((0.7, 0.0), (0.65, 0.3), (0.65, -0.3), (0.55, 0.45), (0.55, -0.45))


def resting_on_floor(shape: Shape, world2obj_like: FloatArray, xy: tuple[float, float],
                     gap: float = 0.004) -> FloatArray:
    """world2obj (4, 4) of ``shape`` with the rotation of ``world2obj_like`` resting on z = 0 at ``xy``."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(world2obj_like, dtype=np.float64)[:3, :3]
    verts = np.concatenate([p.mesh().vertices for p in shape.parts])
    P = transform_points(T, verts)
    T[0, 3] = xy[0] - float((P[:, 0].min() + P[:, 0].max()) / 2)
    T[1, 3] = xy[1] - float((P[:, 1].min() + P[:, 1].max()) / 2)
    T[2, 3] = gap - float(P[:, 2].min())
    return T


def clear_of_origin(obstacles: Sequence[tuple[Shape, FloatArray]], held: Shape, world2obj_origin: FloatArray
                    ) -> list[tuple[Shape, FloatArray]]:
    """The perceived obstacles but those the held object, back at its pick pose, would intersect.

    The space an object was picked from was free when it was picked: a perceived object there
    is what it rested on (a book under a box) or a stale belief of a neighbour it was pushed
    against, not something the put-back must avoid (measured in office-1: box-02, picked from
    where the map also had a flat object, found its origin "in collision" from every pose and
    the mission ended holding it).

    Args:
        obstacles: [(shape, world2shape (4, 4))] the perceived objects.
        held: the held object's shape (its canonical frame).
        world2obj_origin: (4, 4) its pick pose.
    """
    return [(sh, T) for sh, T in obstacles if not shapes_collide(held, world2obj_origin, sh, T)]


def _over_base(points_base: FloatArray) -> bool:
    """True when any (N, 3) base-frame point lies over :data:`BASE_KEEP_OUT`."""
    p = np.asarray(points_base, dtype=np.float64).reshape(-1, 3)
    return bool(np.any((np.abs(p[:, 0]) < BASE_KEEP_OUT[0] / 2) & (np.abs(p[:, 1]) < BASE_KEEP_OUT[1] / 2)))


def _facing(like: FloatArray, obj2hand: FloatArray | None, world2base: FloatArray, xy: FloatArray,
            turn: float) -> FloatArray:
    """``like``'s rotation turned about the world's z so the hand's x lies along base -> ``xy`` (+ ``turn``).

    ``obj2hand``: the grasp; a hand not pointing down (a side grasp), or no grasp known, keeps ``like``.
    """
    R = np.asarray(like, dtype=np.float64)[:3, :3]
    if obj2hand is None:
        return R
    Rh = R @ obj2hand[:3, :3]   # the hand's rotation when the object rests with rotation R
    if Rh[2, 2] > -0.9:          # not a top-down hand
        return R
    want = float(np.arctan2(xy[1] - world2base[1, 3], xy[0] - world2base[0, 3])) + turn
    return rot_z(want - yaw_of(Rh)) @ R


class PutBackSkill(SkillBase):
    """Put the held object down safely (see the module docstring).

    Args:
        robot: the robot (base odometry, hand sensing).
        planner: the plan skill (its own attempts are not counted by the injector).
        placer: the place skill.
        geometry: ``object_id -> Shape`` the robot's model of the object (canonical frame).
        held_pose: ``object_id -> (4, 4) believed world2obj now`` (odometry @ fk @ hand2obj), for
            the floor orientation when the origin is unknown.
        spots: floor spots in the base frame.
        injector: shared fault script.
        floor_gap: the set-down's descent ends with the object's believed bottom this high, m.
        descent_speed: fraction of the joint speed limits the set-down descends at.
        finger_clearance, max_lift: a target where the hand, closed or opening, would reach
            lower than ``finger_clearance`` above the object's bottom is raised until it does
            not, by at most ``max_lift`` (:meth:`_fingers_clear`), m.
    """

    name = "put_back"
    goal_type = PutBackGoal

    def __init__(self, robot: Robot, planner: PlanSkill, placer: PlaceSkill, geometry: Callable[[str], Shape | None],
                 held_pose: Callable[[str], FloatArray | None], spots: tuple[tuple[float, float], ...] = FLOOR_SPOTS,
                 injector: FaultInjector | None = None, floor_gap: float = 0.01, descent_speed: float = 0.1,
                 finger_clearance: float = 0.005, max_lift: float = 0.06) -> None:
        super().__init__(injector)
        self.finger_clearance = finger_clearance
        self.max_lift = max_lift
        self.robot = robot
        self.planner = planner
        self.placer = placer
        self.floor_gap = floor_gap
        self.descent_speed = descent_speed
        # the set-down's descent starts next to whatever the object may touch: contact counts
        # from its first centimetre (the place skill's default ignores the first 30 %)
        self.setter = PlaceSkill(robot, placer.config.model_copy(update={"contact_after": 0.0,
                                                                         "retreat_from_nearest": True}),
                                 arm_model=placer.arm_model) if placer is not None else None
        self.geometry = geometry
        self.held_pose = held_pose
        self.spots = spots
        self.tried: list[tuple[str, str]] = []
        # the targets that did not plan, and the state (object, base pose, arm) they failed from
        self._unplanned: dict[str, FailureReason] = {}
        self._unplanned_from: tuple[str, FloatArray, FloatArray] | None = None

    def _start(self, goal: PutBackGoal) -> None:
        self._targets = self._make_targets(goal)
        self._phase = "next"
        self._current: tuple[str, Placement] | None = None
        self.tried = []
        self._skipped = 0
        self._last_reason: FailureReason = FailureReason.NO_PLACEMENT
        # a put-back retried from where it stands, holding the same object with the arm where
        # it was, plans the same targets from the same start: those that did not plan are not
        # planned again (measured in apt-1 seed 0 at 151147e: three tries of 25 unplannable
        # spots each, 3500 ticks and about 100 s of wall time apiece, twice in the mission)
        now = (goal.object_id, np.asarray(self.robot.base.odometry(), dtype=np.float64),
               np.asarray(self.robot.arm.joint_positions(), dtype=np.float64))
        if not self._same_state(now):
            self._unplanned = {}
        self._unplanned_from = now

    def _same_state(self, now: tuple[str, FloatArray, FloatArray]) -> bool:
        """The put-back starts as the last one did: same object, base within 1 cm / 0.01 rad, arm within 0.03 rad."""
        last = self._unplanned_from
        if last is None or last[0] != now[0]:
            return False
        moved = float(np.linalg.norm(last[1][:3, 3] - now[1][:3, 3]))
        d = yaw_of(last[1]) - yaw_of(now[1])
        turned = abs(float(np.arctan2(np.sin(d), np.cos(d))))
        return moved < 0.01 and turned < 0.01 and float(np.max(np.abs(last[2] - now[2]))) < 0.03

    def _make_targets(self, goal: PutBackGoal) -> list[tuple[str, Placement]]:
        oid = goal.object_id
        out: list[tuple[str, Placement]] = []
        if goal.set_down:
            return [("here", Placement(f"{oid}@{SET_DOWN_AREA}", oid, SET_DOWN_AREA))]
        if goal.world2obj_origin is not None:
            out.append(("origin", Placement(f"{oid}@{ORIGIN_AREA}", oid, ORIGIN_AREA,
                                            world2obj=np.asarray(goal.world2obj_origin, dtype=np.float64))))
        shape = self.geometry(oid)
        obj2hand = self._obj2hand()
        like = goal.world2obj_origin if goal.world2obj_origin is not None else self.held_pose(oid)
        if goal.allow_floor and shape is not None and like is not None:
            base = self.robot.base.odometry()
            spots = [(k, base @ np.array([x, y, 0.0, 1.0])) for k, (x, y) in enumerate(self.spots)]
            # every spot in the picked yaw, then with the object turned about the vertical so
            # that the hand meets it along, then across, the line from the base (the reach test's
            # two hand yaws): from where the robot stood, the picked yaw had no IK at any of the
            # 8 spots (measured in tidy-small seed 0 at 3b17a58: a bottle picked lying, every
            # put-back no_ik, the mission ended holding it); the picked yaw stays first, since
            # without it tidy-mini's mug found no spot (make test at beb7fa3)
            for turn, tag in ((None, ""), (0.0, "a"), (np.pi / 2, "x")):
                for k, p in spots:
                    R = np.asarray(like, dtype=np.float64)[:3, :3] if turn is None else \
                        _facing(like, obj2hand, base, p[:2], turn)
                    W = resting_on_floor(shape, R, (float(p[0]), float(p[1])))
                    out.append(("floor", Placement(f"{oid}@floor#{k}{tag}", oid, "floor", world2obj=W)))
        if shape is not None and obj2hand is not None and self.placer is not None:
            st = self.robot.hand.state()
            # the hand's vertices (hand frame) as it holds the object and as it opens to let go
            hand = np.vstack([transform_points(h2s, np.asarray(sh.mesh().vertices))
                              for fingers, distal in ((st.finger_angles, st.distal_angles), ((0.0, 0.0, 0.0), None))
                              for sh, h2s in self.placer.arm_model.parts_in_hand(
                                  np.zeros(7), fingers, first_link=7, distal_angles=distal)])
            bottom = np.asarray(shape.mesh().vertices, dtype=np.float64)   # the object's, its frame
            out = [(where, self._fingers_clear(pl, obj2hand, hand, bottom)) for where, pl in out]
        return out

    def _fingers_clear(self, pl: Placement, obj2hand: FloatArray, hand: FloatArray, obj: FloatArray) -> Placement:
        """``pl`` raised so that the hand, closed and opened, stays ``finger_clearance`` above the object's bottom.

        An object lifted from the floor can sit lower in the hand than it was grasped (it slips
        until the fingers hold it), and put back at its own pick pose the fingers then reach
        into the floor: measured in tidy-mini seed 0 at 0f82c5b, the mug's closed fingers 2.4 cm
        below its bottom, its origin and 24 floor spots "every IK solution of the place pose
        collides" on the fingers, 3 times over, and the set-down left it 27 cm away; raised
        clear of the closed fingers, the open hand's retreat still started in the floor. Raised
        at most ``max_lift`` (the object then drops that far); more is left to the planner to
        refuse. ``hand``: (N, 3) the hand's vertices (hand frame); ``obj``: (M, 3) the object's
        (its frame); ``obj2hand``: the grasp.
        """
        if pl.world2obj is None:
            return pl
        W = np.asarray(pl.world2obj, dtype=np.float64)
        low_hand = float(transform_points(W @ obj2hand, hand)[:, 2].min())
        low_obj = float(transform_points(W, obj)[:, 2].min())
        lift = low_obj + self.finger_clearance - low_hand
        if lift <= 0.0 or lift > self.max_lift:
            return pl
        W = W.copy()
        W[2, 3] += lift
        return replace(pl, world2obj=W, extra={**pl.extra, "lifted_m": round(lift, 4)})

    def _obj2hand(self) -> FloatArray | None:
        """(4, 4) the held hand in the held object's frame now (odometry, forward kinematics, belief)."""
        now = self.held_pose(self.goal.object_id)
        if now is None:
            return None
        world2hand = np.asarray(self.robot.base.odometry(), dtype=np.float64) @ self.robot.arm.fk()
        return np.linalg.inv(np.asarray(now, dtype=np.float64)) @ world2hand

    def _step(self) -> SkillResult:
        oid = self.goal.object_id
        # an empty hand ends the put-back, except while placing: the place skill opens the hand
        # itself and must finish its retreat (measured, office-1: every put-back reported "the
        # hand is empty" the step after the release, leaving the open hand where it let go)
        if self._phase != "place" and not self.robot.hand.grasped():
            return SkillResult.success("the hand is empty", holding=None, world2obj=None, where="none")
        if self._phase == "next":
            while self._targets and self._targets[0][0] != "here" and self._targets[0][1].id in self._unplanned:
                pl_skip = self._targets.pop(0)[1]
                self.tried.append((pl_skip.id, self._unplanned[pl_skip.id].value))
                self._last_reason = self._unplanned[pl_skip.id]
                self._skipped += 1
            if not self._targets:
                again = f", {self._skipped} of them not planned again from here" if self._skipped else ""
                return SkillResult.failure(self._last_reason,
                                           f"no safe spot planned ({len(self.tried)} tried{again})",
                                           holding=oid, tried=list(self.tried), skipped=self._skipped)
            self._current = self._targets.pop(0)
            if self._current[0] == "here":
                return self._start_set_down()
            # half the usual budget: several spots are tried in turn, and a near one is quick
            self.planner.start(PlanGoal(oid, self._current[1], max_checks=10_000))
            self._phase = "plan"
            return SkillResult.running(f"planning put-back at {self._current[0]}")
        assert self._current is not None
        where, pl = self._current
        if self._phase == "plan":
            res = self.planner.step()
            if not res.done:
                return SkillResult.running(res.message)
            if not res.ok:
                assert res.reason is not None
                self.tried.append((pl.id, res.reason.value))
                self._last_reason = res.reason
                self._unplanned[pl.id] = res.reason
                self._phase = "next"
                return SkillResult.running(f"{where} not plannable ({res.reason.value})")
            self.placer.start(PlaceGoal(oid, pl, res.data["trajectory"]))
            self._phase = "place"
            return SkillResult.running(f"putting it down at {where}")
        res = (self.setter if where == "here" else self.placer).step()   # type: ignore[union-attr]
        if not res.done:
            return SkillResult.running(res.message)
        if res.ok:
            msg = f"put back at {where}" if where != "here" else \
                f"set down where it was held ({'on contact' if res.data.get('contact') else 'at the floor'})"
            return SkillResult.success(msg, holding=None, world2obj=pl.world2obj, where=where)
        assert res.reason is not None
        self.tried.append((pl.id, res.reason.value))
        self._last_reason = res.reason
        if res.reason in HAND_EMPTY_REASONS or not self.robot.hand.grasped():
            return SkillResult.failure(res.reason, f"put-back at {where}: {res.message}", holding=None)
        self._phase = "next"
        return SkillResult.running(f"place at {where} failed ({res.reason.value})")

    def _start_set_down(self) -> SkillResult:
        """Plan the straight descent from here and start it (the set-down; see the module docstring)."""
        oid = self.goal.object_id
        plan = self._set_down_plan(oid)
        if isinstance(plan, str):
            return SkillResult.failure(FailureReason.NO_IK, f"cannot set it down here: {plan}", holding=oid)
        assert self.setter is not None and self._current is not None
        self._current = ("here", Placement(f"{oid}@{SET_DOWN_AREA}", oid, SET_DOWN_AREA, world2obj=plan.world2obj))
        self.setter.start(PlaceGoal(oid, self._current[1], plan))
        self._phase = "place"
        return SkillResult.running(f"setting it down: {plan.stats['descent_m']:.2f} m straight down at most")

    def _set_down_plan(self, oid: str) -> PlacePlan | str:
        """The set-down's :class:`PlacePlan`, else why not.

        No transit (or, over the base, the move out beside it), the descent straight down, the
        retreat back up it.
        """
        arm = self.robot.arm
        shape, world2obj = self.geometry(oid), self.held_pose(oid)
        if shape is None or world2obj is None:
            return "the held object's shape or pose is unknown"
        world2base = np.asarray(self.robot.base.odometry(), dtype=np.float64)
        verts = transform_points(np.asarray(world2obj, dtype=np.float64),
                                 np.concatenate([p.mesh().vertices for p in shape.parts]))
        in_base = transform_points(np.linalg.inv(world2base), verts)
        q0 = np.asarray(arm.joint_positions(), dtype=np.float64)
        hand2obj = np.asarray(np.linalg.inv(world2base @ arm.fk()) @ world2obj, dtype=np.float64)
        vmax = np.asarray(arm.max_velocity, dtype=np.float64)
        transit = time_parameterise(q0[None, :], vmax)
        q_down, obj_now = q0, np.asarray(world2obj, dtype=np.float64)
        over = _over_base(in_base)
        found = None if over else self._descent(q0, float(verts[:, 2].min()))
        if found is not None:
            path = found
        else:
            # stowed over the base (measured in office-1 seed 0 at 5e5139e with theta_p trees: a
            # small bottle no floor spot had IK for, from three base poses), or where the arm
            # cannot go straight down (measured in apt-1 seed 0 at 088057a: the arm stopped by
            # a kitchen cabinet, "no straight descent from the arm's configuration", and the
            # mission ended holding clothes): out ahead or beside the base first
            out = self._move_out(oid, q0, hand2obj, verts, world2obj)
            if isinstance(out, str):
                return out if over else f"no straight descent from the arm's configuration, and {out}"
            path_out, path = out
            q_down = path[0]
            transit = time_parameterise(path_out, vmax, velocity_scale=0.5)
            obj_now = world2base @ arm.fk(q_down) @ hand2obj
        lowered = arm.fk(path[-1])[2, 3] - arm.fk(q_down)[2, 3]
        target = np.array(obj_now, dtype=np.float64)
        target[2, 3] += lowered
        return PlacePlan(world2base=world2base, world2obj=target, hand2obj=hand2obj,
                         approach_base=np.array([0.0, 0.0, -1.0]), q_start=q0, transit=transit,
                         descent=time_parameterise(path, vmax, velocity_scale=self.descent_speed),
                         retreat=time_parameterise(path[::-1], vmax, velocity_scale=self.descent_speed),
                         stats={"descent_m": -float(lowered), "moved_out": q_down is not q0})

    def _move_out(self, oid: str, q0: FloatArray, hand2obj: FloatArray, verts: FloatArray, world2obj: FloatArray
                  ) -> tuple[FloatArray, FloatArray] | str:
        """A collision-free joint path taking the held object out ahead of or beside the base, else why not.

        The palm keeps its orientation (the object its way up), or is turned about the vertical,
        and goes to the first of :data:`SET_DOWN_OUT` with a collision-free IK solution that
        leaves the object clear of :data:`BASE_KEEP_OUT`; an OMPL path leads there.
        """
        if self.planner is None:
            return "no planner to move it out beside the base"
        arm = self.robot.arm
        world2base = np.asarray(self.robot.base.odometry(), dtype=np.float64)
        scene = self.planner.scene_fn(PlanGoal(oid, Placement(f"{oid}@{SET_DOWN_AREA}", oid, SET_DOWN_AREA,
                                                              world2obj=np.asarray(world2obj, dtype=np.float64))))
        held = (scene.held[0], hand2obj) if scene.held is not None else None
        fingers = scene.finger_angles if scene.finger_angles is not None else self.robot.hand.state().finger_angles
        checker = ArmCollisionChecker(self.planner.arm_model, list(scene.obstacles), held, 0.01, 0.0, world2base,
                                      fingers)
        lower, upper = np.asarray(arm.lower), np.asarray(arm.upper)
        T0 = arm.fk(q0)
        local = transform_points(np.linalg.inv(world2base @ T0), verts)   # the object's vertices, hand frame
        leave = escape_valid(checker, q0, 0.35)   # one collision report at the start for every plan below
        # the out pose whose straight descent gets lowest (within 2 cm of the floor gap: the first)
        best: tuple[float, FloatArray, FloatArray] | None = None
        for x, y in SET_DOWN_OUT:
            for z in (float(T0[2, 3]), 0.9):
                for a in (0.0, np.pi / 2, -np.pi / 2, np.pi):
                    T = np.eye(4)
                    T[:3, :3], T[:3, 3] = rot_z(a) @ T0[:3, :3], (x, y, z)
                    P = transform_points(T, local)
                    if _over_base(P):
                        continue
                    bottom = float((world2base @ np.append(P[np.argmin(P[:, 2])], 1.0))[2])
                    sols = solve_ik(T, q0, checker.is_valid, lower + 0.05, upper - 0.05, restarts=4, seed=0,
                                    max_solutions=2)
                    for q in sols.solutions:
                        down = self._descent(np.asarray(q, dtype=np.float64), bottom)
                        if down is None:
                            continue
                        left = bottom - self.floor_gap - (T[2, 3] - arm.fk(down[-1])[2, 3])
                        if best is not None and left >= best[0]:
                            continue
                        out = plan_joint_path(q0, q, leave, lower, upper, "RRTConnect", 10.0, 0.05, 0.01, 0,
                                              max_checks=10_000)
                        if out.ok and out.path is not None:
                            best = (left, np.asarray(out.path, dtype=np.float64), down)
                            if left < 0.02:
                                return best[1], best[2]
        if best is not None:
            return best[1], best[2]
        return "no collision-free move takes it out ahead of or beside the base"

    def _descent(self, q: FloatArray, bottom_z: float) -> FloatArray | None:
        """(K, 7) the palm straight down from ``q`` until the bottom (world z ``bottom_z``) is at the floor gap.

        As far as the arm goes straight down (``partial``); None when it cannot go at all. No
        collision test: the descent is guarded (it stops on contact), and whatever the object
        meets on the way down is what it will rest on.
        """
        arm = self.robot.arm
        drop = bottom_z - self.floor_gap
        if drop < 0.005:   # on (or below) the floor already: let go where it is
            return np.vstack([q, q])
        down = np.linalg.inv(np.asarray(self.robot.base.odometry(), dtype=np.float64))[:3, :3] @ (0.0, 0.0, -1.0)
        return straight_line_ik(q, arm.fk(q), down, drop, None, lower=np.asarray(arm.lower),
                                upper=np.asarray(arm.upper), partial=True)

    def _cancel(self) -> None:
        if self.planner is not None:
            self.planner.cancel()
        self.placer.cancel()
        if self.setter is not None:
            self.setter.cancel()


__all__ = ["BASE_KEEP_OUT", "FLOOR_SPOTS", "ORIGIN_AREA", "SET_DOWN_AREA", "PutBackSkill", "clear_of_origin",
           "resting_on_floor"]
