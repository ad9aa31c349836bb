"""The ``rank_for_grasp`` skill: order the held object's placements by what its grasp allows.

The placer ranks placements of the object alone (before it was picked). Once the robot holds
it at a known grasp (``hand2obj`` from grasp and in-hand perception) many of them are
impossible for the hand: upside down with the palm under the object, the fingers in the
surface (measured in tidy-mini: every plan of a mug held from the top failed as
``collision``, the palm below it). This skill, run before each placement is chosen:

1. turns placements of an object symmetric about an axis (plates, bowls, glasses, cans) about
   that axis to suit the grasp (:func:`skills.motion.hand_clearance.turn_for_grasp`; same
   space, same cloud, same score): the palm highest, and among equally high turns one the
   hand clears, the palm pushing along its approach and away from the robot;
2. keeps the order of those the hand clears (:class:`~skills.motion.hand_clearance.HandClearance`
   against the robot's knowledge of obstacles, straight down or along one of the plan skill's
   slides) and puts the blocked ones last; when none is
   clear it fails with ``no_placement`` (the tree then re-infers the held object, searching
   the strategy's candidates with :meth:`RankForGraspSkill.fitter`).

One step, pure computation (a few fcl queries per candidate), no simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from placer_core.geometry import FloatArray, invert_transform
from skills.base import FaultInjector, SkillBase
from skills.goals import RankForGraspGoal
from skills.motion.approaches import SLIDE_TILT_DEG
from skills.motion.hand_clearance import HandClearance, turn_for_grasp
from skills.perception.symmetry import detect_symmetry
from skills.plan import MotionScene
from skills.result import FailureReason, SkillResult
from worlds.robot.interface import Robot


class RankForGraspSkill(SkillBase):
    """Reorder a held object's placements for its grasp (see the module docstring).

    Args:
        robot: the robot (finger angles are read).
        scene_fn: ``object_id -> MotionScene`` (obstacles and the held object at its grasp).
        cloud_fn: ``object_id -> (M, 3)`` the object's cloud, own frame (symmetry detection).
        injector: shared fault script.
        slide_tilt_deg: the plan skill's slides (:class:`skills.plan.PlanConfig`), None: none.

    SUCCESS data: ``placements`` ({object_id: [Placement, ...]}), ``blocked`` (count), ``turned``.
    """

    name = "rank_for_grasp"
    goal_type = RankForGraspGoal

    def __init__(self, robot: Robot, scene_fn: Callable[[str], MotionScene], cloud_fn: Callable[[str], FloatArray],
                 injector: FaultInjector | None = None, slide_tilt_deg: float | None = SLIDE_TILT_DEG) -> None:
        super().__init__(injector)
        self.robot = robot
        self.slide_tilt_deg = slide_tilt_deg
        self.scene_fn = scene_fn
        self.cloud_fn = cloud_fn
        self._sym: dict[tuple[str, int], tuple[FloatArray | None, FloatArray]] = {}

    def _start(self, goal: RankForGraspGoal) -> None:
        pass

    def _symmetry(self, oid: str) -> tuple[FloatArray | None, FloatArray]:
        P = np.asarray(self.cloud_fn(oid), dtype=np.float64)
        key = (oid, len(P))
        if key not in self._sym:
            # tolerance above the facets of the polygonal models (2 mm misses a 24-gon plate)
            axis = detect_symmetry(P, tol=0.004).axis if len(P) >= 50 else None
            self._sym[key] = (axis, 0.5 * (P.min(axis=0) + P.max(axis=0)) if len(P) else np.zeros(3))
        return self._sym[key]

    def _for_grasp(self, object_id: str
                   ) -> tuple[Callable[[FloatArray], FloatArray], HandClearance, bool] | None:
        """(turn a placement for the grasp, the hand's clearance test, symmetric?), None when not held."""
        scene = self.scene_fn(object_id)
        if scene.held is None:
            return None
        hand2obj = np.asarray(scene.held[1], dtype=np.float64)
        axis, centre = self._symmetry(object_id)
        obj2hand = invert_transform(hand2obj)

        st = self.robot.hand.state()
        check = HandClearance(scene.obstacles, hand2obj, st.finger_angles, distal_angles=st.distal_angles,
                              slide_tilt_deg=self.slide_tilt_deg, held=scene.held[0])
        base_xy = np.asarray(self.robot.base.odometry(), dtype=np.float64)[:2, 3]

        def pick(ties: list[FloatArray]) -> FloatArray | None:
            # best first over (turn, approach): the palm pushing along an approach the hand
            # clears (the arm trails behind the hand, out of a stemware holder's open end), then
            # reaching away from the robot; each pair's clearance is tested only in that order
            away = np.zeros(3)
            away[:2] = ties[0][:2, 3] - base_xy
            away /= max(float(np.linalg.norm(away)), 1e-9)
            palms = [(W @ obj2hand)[:3, 2] for W in ties]
            pairs = sorted(((float(pm @ d) + 0.1 * float(pm @ away), -i, j) for i, pm in enumerate(palms)
                            for j, d in enumerate(check.approaches)), reverse=True)
            free: dict[int, bool] = {}       # the turn's hand at the placement itself, tested once
            for _, i, j in pairs:
                if -i not in free:
                    free[-i] = check.free_at(ties[-i])
                if free[-i] and check.clear_path(ties[-i], j):
                    return ties[-i]
            return None

        def turn(world2obj: FloatArray) -> FloatArray:
            if axis is None:
                return world2obj
            return turn_for_grasp(world2obj, obj2hand, axis, centre, pick=pick)

        return turn, check, axis is not None

    def fitter(self, object_id: str) -> Callable[[FloatArray], FloatArray | None] | None:
        """``world2obj -> world2obj turned for the grasp, or None if the hand is blocked`` for a held object.

        None when ``object_id`` is not held. The same test as :meth:`step`, for one placement at
        a time (the strategy uses it to search past the placements the grasp rules out).
        """
        prepared = self._for_grasp(object_id)
        if prepared is None:
            return None
        turn, check, _ = prepared

        def fit(world2obj: FloatArray) -> FloatArray | None:
            W = turn(world2obj)
            return W if check.clear(W) else None

        return fit

    def _step(self) -> SkillResult:
        g: RankForGraspGoal = self.goal
        prepared = self._for_grasp(g.object_id)
        if prepared is None:
            return SkillResult.failure(FailureReason.OBJECT_LOST, f"{g.object_id} is not held")
        turn, check, turned = prepared
        ranked = [replace(p, world2obj=turn(p.world2obj)) if turned and p.world2obj is not None else p
                  for p in g.placements]
        clear, blocked = check.split(ranked)
        if ranked and not clear:
            # the strategy's placements all need another grasp: the tree re-infers with :meth:`fitter`
            return SkillResult.failure(FailureReason.NO_PLACEMENT,
                                       f"none of {len(ranked)} placements is clear for the grasp",
                                       placements={g.object_id: blocked}, blocked=len(blocked), turned=turned)
        return SkillResult.success(f"{len(clear)} of {len(ranked)} placements clear for the grasp",
                                   placements={g.object_id: clear + blocked}, blocked=len(blocked), turned=turned)

    def _cancel(self) -> None:
        pass


__all__ = ["RankForGraspSkill"]
