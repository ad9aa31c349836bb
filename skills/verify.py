"""The ``verify`` skill and the paper's pre-execution placement check.

``verify`` re-perceives a placed object (stable, right orientation); the protocol helper
simulates the top placements and takes the first that passes.

:class:`VerifySkill`: stow the arm (given a :class:`skills.stow.StowSkill`: the hand just
retreated from the placement hides part of it, so the ICP fit has less to explain and slides
off; measured in tidy-small at 19c8d34, a bottle matched 0.38 and a mug standing correct
0.00), look at the planned pose, capture, find the object there
(:func:`skills.perception.verification.compare_placement`: ICP of the object's cloud from the
planned pose to the observation), wait ``settle_s`` (2 s: the labels' stability window) of
simulation, capture again.  Not found -> ``object_lost``; the object's points of the first
view are on average more than ``max_change_m`` from the second view's (or most are gone) ->
``unstable``; the observed orientation is more than the goal's tolerance (15 deg) off the
intended one (the tilt of its up axis; the yaw about it is not judged) ->
``wrong_orientation``.

:func:`first_passing_placement`: with a known object model, check the top-scored placements
with an injected rigid-body test ``check_placement(model_id, world2obj, area_id) -> bool`` (in
the project: :class:`worlds.bullet.stability.StabilityTester` in its own client, wrapped by the
caller so skills stay free of pybullet) and return the first that passes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, rotation_angle
from skills.base import FaultInjector, Skill, SkillBase
from skills.goals import Placement, VerifyGoal
from skills.perception.clouds import nearest_distances
from skills.perception.verification import compare_placement
from skills.result import FailureReason, SkillResult, SkillStatus
from skills.stow import StowGoal
from worlds.robot.interface import Robot

CheckPlacement = Callable[[str, FloatArray, str], bool]


class VerifyConfig(BaseModel):
    """Verification parameters.

    Attributes:
        max_steps_per_tick: physics steps per step().
        physics_hz: physics steps per second.
        head_wait_s: head turn time before the first capture.
        crop_radius: observed points farther than this from the planned position are ignored, m.
        max_change_m: largest mean distance from the object's points in the first view to
            the second view's points (the noise floor of two views of an object at rest is
            ~2 mm at 1 m).
        tolerance: neighbour distance for matching expected and observed points, m.
        min_fraction: matched fraction below which the object counts as lost.
    """

    model_config = ConfigDict(extra="forbid")
    max_steps_per_tick: int = 24
    physics_hz: float = 240.0
    head_wait_s: float = 0.8
    crop_radius: float = 0.3
    max_change_m: float = 0.006
    tolerance: float = 0.012
    min_fraction: float = 0.4


class VerifySkill(SkillBase):
    """Re-perceive a placed object (see the module docstring).

    Args:
        robot: the robot.
        object_cloud: ``object_id -> (M, 3)`` the object's cloud in its own frame (model or
            captured in the hand).
        config: parameters.
        injector: shared fault script.
        stow: a :class:`skills.stow.StowSkill`, bringing the arm in over the base before the
            first capture (None: verify with the arm where the place skill left it). A stow that fails is not a failed
            verification: the object is judged from where the arm is (navigation stows again
            and stops there if it still cannot).

    SUCCESS data: ``world2obj`` (observed), ``stable`` (True), ``angle_deg``, ``shift_m``,
    ``stowed`` (whether the arm was stowed for the views).
    """

    name = "verify"
    goal_type = VerifyGoal

    def __init__(self, robot: Robot, object_cloud: Callable[[str], FloatArray], config: VerifyConfig | None = None,
                 injector: FaultInjector | None = None, stow: Skill | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.object_cloud = object_cloud
        self.config = config or VerifyConfig()
        self.stow = stow
        self._phase = "idle"
        self._stowed = False

    def _start(self, goal: VerifyGoal) -> None:
        self._phase, self._t, self._stowed = "look", 0.0, False
        if self.stow is not None:
            self.stow.start(StowGoal())
            self._phase = "stow"
        self._first: FloatArray | None = None
        self._first_points: FloatArray = np.zeros((0, 3))
        W = goal.placement.world2obj
        if W is None:
            raise ValueError("verify: the placement has no world2obj")
        self._planned = np.asarray(W, dtype=np.float64)

    def _view(self) -> tuple[FloatArray, FloatArray]:
        """A capture's points within ``crop_radius`` of the planned position, and the camera position."""
        frame = self.robot.camera.capture()
        P = frame.points
        return P[np.linalg.norm(P - self._planned[:3, 3], axis=1) <= self.config.crop_radius], \
            frame.world2camera[:3, 3]

    def _observe(self, reference: FloatArray) -> tuple[FloatArray | None, float, FloatArray]:
        """Observed object pose by ICP from ``reference`` (the plan), matched fraction, the cropped cloud."""
        P, eye = self._view()
        chk = compare_placement(P, self.object_cloud(self.goal.object_id), reference, self.config.tolerance,
                                viewpoint_world=eye, min_fraction=self.config.min_fraction)
        return (chk.world2obj_observed if chk.ok else None), chk.matched_fraction, P

    def _tick(self) -> float:
        self.robot.sim_step(self.config.max_steps_per_tick)
        self._t += self.config.max_steps_per_tick / self.config.physics_hz
        return self._t

    def _step(self) -> SkillResult:
        cfg, g = self.config, self.goal
        if self._phase == "stow":
            assert self.stow is not None
            r = self.stow.step()
            if r.status is SkillStatus.RUNNING:
                return SkillResult.running(f"stowing the arm: {r.message}")
            self._stowed, self._phase = r.status is SkillStatus.SUCCESS, "look"
        if self._phase == "look":
            self.robot.camera.look_at(self._planned[:3, 3])
            self._phase, self._t = "first", 0.0
            return SkillResult.running("looking at the placement")
        if self._phase == "first":
            if self._tick() < cfg.head_wait_s:
                return SkillResult.running("turning the head")
            W, frac, P = self._observe(self._planned)
            if W is None:
                return SkillResult.failure(FailureReason.OBJECT_LOST, f"not found at the placement ({frac:.2f})",
                                           stable=False)
            # the object's part of the view: observed points on its model at the observed pose
            cloud = np.asarray(self.object_cloud(g.object_id), dtype=np.float64)
            E = cloud @ W[:3, :3].T + W[:3, 3]
            self._first_points = P[nearest_distances(P, E) <= cfg.tolerance] if len(P) and len(E) else P
            self._first, self._phase, self._t = W, "wait", 0.0
            return SkillResult.running("observed; waiting")
        if self._tick() < g.settle_s:
            return SkillResult.running("waiting for it to settle")
        assert self._first is not None
        P2, _ = self._view()
        # stability from the views themselves, not from two ICP fits: the yaw of a plate or
        # bowl lying flat is unobservable and ICP drifts in it and in tilt (measured: 43 deg and
        # 8 deg "moves" of objects at rest, one fit diverging by metres); what the object's
        # observed points were, the second view must still show
        if len(self._first_points) == 0 or len(P2) == 0:
            return SkillResult.failure(FailureReason.OBJECT_LOST, "gone from the placement", stable=False)
        d = nearest_distances(self._first_points, P2)
        change = float(np.mean(np.minimum(d, cfg.crop_radius)))
        gone = float(np.mean(d > cfg.tolerance))
        W = self._first
        full = float(np.degrees(rotation_angle(W[:3, :3], self._planned[:3, :3])))
        # how it stands (the tilt between the object's up axes) decides the orientation: the yaw
        # of a near-symmetric object is what one view registers worst (measured: a mug placed
        # upright on the table verified at 15.8 deg "off", most of it about its own axis)
        angle = float(np.degrees(np.arccos(np.clip(W[:3, 2] @ self._planned[:3, 2], -1.0, 1.0))))
        data = {"world2obj": W, "shift_m": change, "changed_fraction": gone, "angle_deg": angle,
                "full_angle_deg": full, "stowed": self._stowed}
        if gone >= 1.0 - cfg.min_fraction:
            return SkillResult.failure(FailureReason.OBJECT_LOST if gone > 0.95 else FailureReason.UNSTABLE,
                                       f"{gone:.0%} of its points gone in {g.settle_s:.0f} s", stable=False, **data)
        if change > cfg.max_change_m:
            return SkillResult.failure(FailureReason.UNSTABLE, f"moved: its points {change * 100:.1f} cm from where "
                                       f"they were {g.settle_s:.0f} s before", stable=False, **data)
        if angle > g.orientation_tolerance_deg:
            return SkillResult.failure(FailureReason.WRONG_ORIENTATION, f"{angle:.1f} deg off the intended orientation",
                                       stable=True, **data)
        return SkillResult.success(f"stable, {angle:.1f} deg off", stable=True, **data)

    def _cancel(self) -> None:
        if self._phase == "stow" and self.stow is not None:
            self.stow.cancel()
        self._phase = "idle"


def first_passing_placement(placements: Sequence[Placement], model_id: str | None,
                            check_placement: CheckPlacement | None,
                            max_checks: int = 10, keep_order: bool = False) -> tuple[Placement | None, list[str]]:
    """The paper's protocol: the best placement that passes the simulated stability check.

    Args:
        placements: candidates.
        model_id: the object's model, None when unmodelled (then no check: the best is returned).
        check_placement: ``(model_id, world2obj (4, 4), area_id) -> bool``, None to skip.
        max_checks: test at most this many.
        keep_order: take ``placements`` in the given order (already ranked by something that
            knows more than the score: the ILP, or the grasp's ``rank_for_grasp``); False sorts
            them by score, best first.

    Returns:
        (the chosen placement or None, ids of the rejected ones in order).
    """
    ranked = list(placements) if keep_order else sorted(placements, key=lambda p: p.score, reverse=True)
    if model_id is None or check_placement is None:
        return (ranked[0] if ranked else None), []
    rejected: list[str] = []
    for p in ranked[:max_checks]:
        if p.world2obj is not None and check_placement(model_id, np.asarray(p.world2obj), p.area_id):
            return p, rejected
        rejected.append(p.id)
    return None, rejected


__all__ = ["CheckPlacement", "VerifyConfig", "VerifySkill", "first_passing_placement"]
