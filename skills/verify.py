"""The ``verify`` skill and the paper's pre-execution placement check.

``verify`` re-perceives a placed object (stable, right orientation); the protocol helper
simulates the top placements and takes the first that passes.

:class:`VerifySkill`: look at the planned pose, capture, find the object there
(:func:`skills.perception.verification.compare_placement`: ICP of the object's cloud from the
planned pose to the observation), wait ``settle_s`` (2 s: the labels' stability window) of
simulation, capture again.  Not found at first with the arm where the place skill left it
(given a :class:`skills.stow.StowSkill`) -> stow the arm and look again: the hand just
retreated from the placement hides part of it and the ICP fit slides off (measured in
tidy-small at 19c8d34: a bottle matched 0.38, a mug standing correct 0.00). Only then: a
stow costs an arm plan and motion, the first look usually finds the object, and the stowed
arm's shoulder hides low places near the base (``skills.navigation.sight``). Still not found
-> ``object_lost``, unless something nearer the camera hides where it would be seen (the
area's own boards: a glass hanging in a stemware holder, behind its ceiling): then the view
cannot judge it, and the placement stands as planned (SUCCESS, ``observed`` False, reported
as such) rather than be taken back; the object's points of the first
view are on average more than ``max_change_m`` from the second view's (or most are gone) ->
``unstable``; the observed orientation is more than the goal's tolerance (15 deg) off the
intended one (the tilt of its up axis; the yaw about it is not judged) ->
``wrong_orientation``; given ``max_offset_m``, found farther than that from the plan ->
``unstable`` (it slid after the release, before the first view).

:func:`first_passing_placement`: with a known object model, check the top-scored placements
with an injected rigid-body test ``check_placement(model_id, world2obj, area_id) -> bool`` (in
the project: :class:`worlds.bullet.stability.StabilityTester` in its own client, wrapped by the
caller so skills stay free of pybullet) and return the first that passes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from placer_core.geometry import FloatArray, rotation_angle
from skills.base import FaultInjector, Skill, SkillBase
from skills.goals import Placement, VerifyGoal
from skills.perceive import estimate_object_pose
from skills.perception.clouds import nearest_distances
from skills.perception.free_space import depth_margin
from skills.perception.results import Reason
from skills.perception.verification import PlacementCheck, compare_placement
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
        search_radius: not found from the plan, the object is looked for this far around it
            (horizontally), m; 0: no search.
        search_dz: ... at most this far above or below the planned height, m (an object found
            lower has fallen off its support).
        max_offset_m: an object found farther than this from the plan (its frame's origin) slid
            or rolled after the release, before the first view: ``unstable`` (the labels allow
            2 cm from the release; the in-hand estimate adds its own error); None: not judged
            (a tidy mission takes an object standing a few cm off as placed).
        occlusion_tol: planned points of the object with a return this much nearer at their
            pixel are hidden by something else (the area's own boards, the arm) and are not
            counted for or against it, m (:func:`skills.perception.verification.compare_placement`);
            None: every point the object alone would show counts.
        min_visible: fewer of its points left visible than this share of what it alone would
            show: the view cannot judge it. Still so after a stow, the placement is taken as
            planned and reported unjudged (SUCCESS, ``observed`` False), not ``object_lost``.
    """

    model_config = ConfigDict(extra="forbid")
    max_steps_per_tick: int = 24
    physics_hz: float = 240.0
    head_wait_s: float = 0.8
    crop_radius: float = 0.3
    max_change_m: float = 0.006
    tolerance: float = 0.012
    min_fraction: float = 0.4
    search_radius: float = 0.12
    search_dz: float = 0.03
    max_offset_m: float | None = None
    occlusion_tol: float | None = 0.02
    min_visible: float = Field(default=0.2, ge=0.0, le=1.0)


class VerifySkill(SkillBase):
    """Re-perceive a placed object (see the module docstring).

    Args:
        robot: the robot.
        object_cloud: ``object_id -> (M, 3)`` the object's cloud in its own frame (model or
            captured in the hand).
        config: parameters.
        injector: shared fault script.
        stow: a :class:`skills.stow.StowSkill`, bringing the arm in over the base for a second
            look when the first does not find the object (None: no second look). A stow that
            fails is not a failed verification: the object is judged from where the arm is
            (navigation stows again and stops there if it still cannot).

    SUCCESS data: ``observed`` (False: hidden from the head even with the arm stowed, then
    only ``world2obj`` (the plan), ``stable`` (None), ``stowed`` and ``offset_m``), ``world2obj``
    (observed), ``stable`` (True), ``angle_deg``, ``shift_m``,
    ``stowed`` (whether the arm was stowed, or tried to, for the views), ``offset_m`` (how far
    from the plan it was found, horizontally; 0 when found by the ICP from the plan),
    ``offset_3d_m`` (the observed pose's distance from the plan).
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
        self._offset = 0.0

    def _start(self, goal: VerifyGoal) -> None:
        self._phase, self._t, self._stowed, self._offset = "look", 0.0, False, 0.0
        self._first: FloatArray | None = None
        self._first_points: FloatArray = np.zeros((0, 3))
        W = goal.placement.world2obj
        if W is None:
            raise ValueError("verify: the placement has no world2obj")
        self._planned = np.asarray(W, dtype=np.float64)

    def _view(self) -> tuple[FloatArray, FloatArray, Callable[[FloatArray], FloatArray] | None]:
        """A capture's points near the plan, the camera position and the capture's depth margin.

        The points: within ``crop_radius`` of the planned position; the margin:
        :func:`~skills.perception.free_space.depth_margin` on the capture (None: ``occlusion_tol`` off).
        """
        frame = self.robot.camera.capture()
        P = frame.points
        margin = None
        if self.config.occlusion_tol is not None:
            def margin(E: FloatArray) -> FloatArray:
                return depth_margin(frame.depth, frame.intrinsics, frame.world2camera, E)
        return P[np.linalg.norm(P - self._planned[:3, 3], axis=1) <= self.config.crop_radius], \
            frame.world2camera[:3, 3], margin

    def _compare(self, P: FloatArray, eye: FloatArray, margin: Callable[[FloatArray], FloatArray] | None,
                 reference: FloatArray) -> PlacementCheck:
        cfg = self.config
        return compare_placement(P, self.object_cloud(self.goal.object_id), reference, cfg.tolerance,
                                 viewpoint_world=eye, min_fraction=cfg.min_fraction, margin=margin,
                                 occlusion_tol=cfg.occlusion_tol or 0.0, min_visible=cfg.min_visible)

    def _observe(self, reference: FloatArray) -> tuple[FloatArray | None, float, FloatArray, bool]:
        """Observed pose (ICP from ``reference``, the plan), matched fraction, cloud, hidden or not.

        The last: whether the plan is hidden from this view (``occluded``: not found, not judged).

        Not found from the plan, the object is searched for within ``search_radius`` of it at
        the planned height (:func:`skills.perceive.estimate_object_pose`: crop, centroid and
        yaw hypotheses), and that pose is checked as the plan would have been.
        """
        cfg = self.config
        P, eye, margin = self._view()
        chk = self._compare(P, eye, margin, reference)
        hidden = chk.reason == Reason.OCCLUDED
        if chk.ok or cfg.search_radius <= 0 or len(P) == 0:
            return (chk.world2obj_observed if chk.ok else None), chk.matched_fraction, P, hidden
        # a few centimetres off the plan (the in-hand pose was off, or it slid on release) is
        # beyond the ICP's reach from the plan: measured in tidy-mini seed 0, a mug placed
        # upright on the table 7 cm from its plan "not found" (0.16), taken back and regrasped
        cloud = np.asarray(self.object_cloud(self.goal.object_id), dtype=np.float64)
        est = estimate_object_pose(P, reference, cloud, radius=cfg.search_radius)
        if not est.ok or abs(float(est.world2obj[2, 3] - reference[2, 3])) > cfg.search_dz:
            return None, chk.matched_fraction, P, hidden
        found = self._compare(P, eye, margin, est.world2obj)
        if not found.ok:
            return None, chk.matched_fraction, P, hidden
        self._offset = float(np.linalg.norm(found.world2obj_observed[:2, 3] - reference[:2, 3]))
        return found.world2obj_observed, found.matched_fraction, P, False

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
            self._phase = "look"
        if self._phase == "look":
            self.robot.camera.look_at(self._planned[:3, 3])
            self._phase, self._t = "first", 0.0
            return SkillResult.running("looking at the placement")
        if self._phase == "first":
            if self._tick() < cfg.head_wait_s:
                return SkillResult.running("turning the head")
            W, frac, P, hidden = self._observe(self._planned)
            if W is None and self.stow is not None and not self._stowed:
                # not found with the arm where the place left it: stow it and look again
                self.stow.start(StowGoal())
                self._phase, self._stowed = "stow", True
                what = "hidden" if hidden else f"not found ({frac:.2f})"
                return SkillResult.running(f"{what} with the arm out: stowing it")
            if W is None and hidden:
                # the head cannot see where it was put (nothing there says it is gone either):
                # the placement stands as planned, unjudged, rather than be taken back
                return SkillResult.success("hidden from the head camera at the placement: not judged",
                                           stable=None, observed=False, world2obj=self._planned.copy(),
                                           stowed=self._stowed, offset_m=0.0)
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
        P2, _, _ = self._view()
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
                "full_angle_deg": full, "stowed": self._stowed, "offset_m": self._offset, "observed": True}
        if gone >= 1.0 - cfg.min_fraction:
            return SkillResult.failure(FailureReason.OBJECT_LOST if gone > 0.95 else FailureReason.UNSTABLE,
                                       f"{gone:.0%} of its points gone in {g.settle_s:.0f} s", stable=False, **data)
        if change > cfg.max_change_m:
            return SkillResult.failure(FailureReason.UNSTABLE, f"moved: its points {change * 100:.1f} cm from where "
                                       f"they were {g.settle_s:.0f} s before", stable=False, **data)
        off = float(np.linalg.norm(W[:3, 3] - self._planned[:3, 3]))
        data["offset_3d_m"] = off
        if cfg.max_offset_m is not None and off > cfg.max_offset_m:
            return SkillResult.failure(FailureReason.UNSTABLE, f"found {off * 100:.1f} cm from the plan: it slid after "
                                       "the release", stable=False, **data)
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
