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

SUCCESS data: ``holding`` None, ``world2obj`` (the target it was put at), ``where``
("origin" or "floor").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from placer_core.collision import shapes_collide
from placer_core.geometry import FloatArray, rot_z, transform_points
from placer_core.shapes import Shape
from skills.base import FaultInjector, SkillBase
from skills.goals import PlaceGoal, Placement, PlanGoal, PutBackGoal
from skills.place import PlaceSkill
from skills.plan import PlanSkill
from skills.result import HAND_EMPTY_REASONS, FailureReason, SkillResult
from worlds.robot.interface import Robot

#: floor spots in the base frame (x ahead, y left), m, tried in order
FLOOR_SPOTS: tuple[tuple[float, float], ...] = (
    (0.65, 0.0), (0.6, 0.3), (0.6, -0.3), (0.75, 0.15), (0.75, -0.15), (0.5, 0.45), (0.5, -0.45), (0.85, 0.0),
)


ORIGIN_AREA = "origin"
"""``Placement.area_id`` of the put-back's target at the pick pose (the motion scene then keeps it clear)."""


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
    return rot_z(want - float(np.arctan2(Rh[1, 0], Rh[0, 0]))) @ R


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
    """

    name = "put_back"
    goal_type = PutBackGoal

    def __init__(self, robot: Robot, planner: PlanSkill, placer: PlaceSkill, geometry: Callable[[str], Shape | None],
                 held_pose: Callable[[str], FloatArray | None], spots: tuple[tuple[float, float], ...] = FLOOR_SPOTS,
                 injector: FaultInjector | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.planner = planner
        self.placer = placer
        self.geometry = geometry
        self.held_pose = held_pose
        self.spots = spots
        self.tried: list[tuple[str, str]] = []

    def _start(self, goal: PutBackGoal) -> None:
        self._targets = self._make_targets(goal)
        self._phase = "next"
        self._current: tuple[str, Placement] | None = None
        self.tried = []
        self._last_reason: FailureReason = FailureReason.NO_PLACEMENT

    def _make_targets(self, goal: PutBackGoal) -> list[tuple[str, Placement]]:
        oid = goal.object_id
        out: list[tuple[str, Placement]] = []
        if goal.world2obj_origin is not None:
            out.append(("origin", Placement(f"{oid}@{ORIGIN_AREA}", oid, ORIGIN_AREA,
                                            world2obj=np.asarray(goal.world2obj_origin, dtype=np.float64))))
        shape = self.geometry(oid)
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
            obj2hand = self._obj2hand()
            for turn, tag in ((None, ""), (0.0, "a"), (np.pi / 2, "x")):
                for k, p in spots:
                    R = np.asarray(like, dtype=np.float64)[:3, :3] if turn is None else \
                        _facing(like, obj2hand, base, p[:2], turn)
                    W = resting_on_floor(shape, R, (float(p[0]), float(p[1])))
                    out.append(("floor", Placement(f"{oid}@floor#{k}{tag}", oid, "floor", world2obj=W)))
        return out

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
            if not self._targets:
                return SkillResult.failure(self._last_reason, f"no safe spot planned ({len(self.tried)} tried)",
                                           holding=oid, tried=list(self.tried))
            self._current = self._targets.pop(0)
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
                self._phase = "next"
                return SkillResult.running(f"{where} not plannable ({res.reason.value})")
            self.placer.start(PlaceGoal(oid, pl, res.data["trajectory"]))
            self._phase = "place"
            return SkillResult.running(f"putting it down at {where}")
        res = self.placer.step()
        if not res.done:
            return SkillResult.running(res.message)
        if res.ok:
            return SkillResult.success(f"put back at {where}", holding=None, world2obj=pl.world2obj, where=where)
        assert res.reason is not None
        self.tried.append((pl.id, res.reason.value))
        self._last_reason = res.reason
        if res.reason in HAND_EMPTY_REASONS or not self.robot.hand.grasped():
            return SkillResult.failure(res.reason, f"put-back at {where}: {res.message}", holding=None)
        self._phase = "next"
        return SkillResult.running(f"place at {where} failed ({res.reason.value})")

    def _cancel(self) -> None:
        self.planner.cancel()
        self.placer.cancel()


__all__ = ["FLOOR_SPOTS", "ORIGIN_AREA", "PutBackSkill", "clear_of_origin", "resting_on_floor"]
