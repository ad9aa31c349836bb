"""The ``verify`` skill and the paper's pre-execution placement check.

``verify`` re-perceives a placed object (stable, right orientation); the protocol helper
simulates the top placements and takes the first that passes.

:class:`VerifySkill`: look at the planned pose, capture, find the object there
(:func:`skills.perception.verification.compare_placement`: ICP of the object's cloud from the
planned pose to the observation), wait ``settle_s`` (2 s: the labels' stability window) of
simulation, capture again.  Not found -> ``object_lost``; the two observed poses differ by more
than ``max_shift_m`` (surface distance) / ``max_rot_deg`` (tilt) -> ``unstable``; the observed orientation is more than
the goal's tolerance (15 deg) off the intended one (the tilt of its up axis; the yaw about it is
not judged) -> ``wrong_orientation``.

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
from skills.base import FaultInjector, SkillBase
from skills.goals import Placement, VerifyGoal
from skills.perception.clouds import nearest_distances
from skills.perception.verification import compare_placement
from skills.result import FailureReason, SkillResult
from worlds.robot.interface import Robot

CheckPlacement = Callable[[str, FloatArray, str], bool]


class VerifyConfig(BaseModel):
    """Verification parameters.

    Attributes:
        max_steps_per_tick: physics steps per step().
        physics_hz: physics steps per second.
        head_wait_s: head turn time before the first capture.
        crop_radius: observed points farther than this from the planned position are ignored, m.
        max_shift_m: largest move between the two observations of a stable object (the
            symmetric mean surface distance of its cloud, :func:`surface_distance`).
        max_rot_deg: largest tilt of its up axis between them.
        tolerance: neighbour distance for matching expected and observed points, m.
        min_fraction: matched fraction below which the object counts as lost.
    """

    model_config = ConfigDict(extra="forbid")
    max_steps_per_tick: int = 24
    physics_hz: float = 240.0
    head_wait_s: float = 0.8
    crop_radius: float = 0.3
    max_shift_m: float = 0.02
    max_rot_deg: float = 8.0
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

    SUCCESS data: ``world2obj`` (observed), ``stable`` (True), ``angle_deg``, ``shift_m``.
    """

    name = "verify"
    goal_type = VerifyGoal

    def __init__(self, robot: Robot, object_cloud: Callable[[str], FloatArray], config: VerifyConfig | None = None,
                 injector: FaultInjector | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.object_cloud = object_cloud
        self.config = config or VerifyConfig()

    def _start(self, goal: VerifyGoal) -> None:
        self._phase, self._t = "look", 0.0
        self._first: FloatArray | None = None
        W = goal.placement.world2obj
        if W is None:
            raise ValueError("verify: the placement has no world2obj")
        self._planned = np.asarray(W, dtype=np.float64)

    def _observe(self, reference: FloatArray) -> tuple[FloatArray | None, float]:
        """Observed object pose by ICP from ``reference`` (the plan, then the first observation)."""
        frame = self.robot.camera.capture()
        P = frame.points
        P = P[np.linalg.norm(P - self._planned[:3, 3], axis=1) <= self.config.crop_radius]
        chk = compare_placement(P, self.object_cloud(self.goal.object_id), reference, self.config.tolerance,
                                viewpoint_world=frame.world2camera[:3, 3], min_fraction=self.config.min_fraction)
        return (chk.world2obj_observed, chk.matched_fraction) if chk.ok else (None, chk.matched_fraction)

    def _tick(self) -> float:
        self.robot.sim_step(self.config.max_steps_per_tick)
        self._t += self.config.max_steps_per_tick / self.config.physics_hz
        return self._t

    def _step(self) -> SkillResult:
        cfg, g = self.config, self.goal
        if self._phase == "look":
            self.robot.camera.look_at(self._planned[:3, 3])
            self._phase, self._t = "first", 0.0
            return SkillResult.running("looking at the placement")
        if self._phase == "first":
            if self._tick() < cfg.head_wait_s:
                return SkillResult.running("turning the head")
            W, frac = self._observe(self._planned)
            if W is None:
                return SkillResult.failure(FailureReason.OBJECT_LOST, f"not found at the placement ({frac:.2f})",
                                           stable=False)
            self._first, self._phase, self._t = W, "wait", 0.0
            return SkillResult.running("observed; waiting")
        if self._tick() < g.settle_s:
            return SkillResult.running("waiting for it to settle")
        assert self._first is not None
        W, frac = self._observe(self._first)
        if W is None:
            return SkillResult.failure(FailureReason.OBJECT_LOST, f"gone from the placement ({frac:.2f})", stable=False)
        assert self._first is not None
        # motion between the two observations, blind to the object's own symmetries (the yaw of
        # a plate or bowl lying flat is unobservable and ICP drifts in it: measured 43 deg on a
        # plate that had not moved): the larger of the shift of its cloud's centroid (a slide
        # along itself) and the symmetric mean surface distance (ADD-S) of the cloud at the two
        # poses (any other motion), and the tilt between its up axes
        cloud = np.asarray(self.object_cloud(g.object_id), dtype=np.float64)
        c = cloud.mean(axis=0) if len(cloud) else np.zeros(3)
        shift = float(np.linalg.norm(W[:3, :3] @ c + W[:3, 3] - self._first[:3, :3] @ c - self._first[:3, 3]))
        if len(cloud):
            shift = max(shift, surface_distance(cloud, W, self._first))
        rot = float(np.degrees(np.arccos(np.clip(W[:3, 2] @ self._first[:3, 2], -1.0, 1.0))))
        # how it stands (the tilt between the object's up axes) decides the orientation: the yaw
        # of a near-symmetric object is what one view registers worst (measured: a mug placed
        # upright on the table verified at 15.8 deg "off", most of it about its own axis)
        full = float(np.degrees(rotation_angle(W[:3, :3], self._planned[:3, :3])))
        angle = float(np.degrees(np.arccos(np.clip(W[:3, 2] @ self._planned[:3, 2], -1.0, 1.0))))
        data = {"world2obj": W, "shift_m": shift, "angle_deg": angle, "full_angle_deg": full}
        if shift > cfg.max_shift_m or rot > cfg.max_rot_deg:
            return SkillResult.failure(FailureReason.UNSTABLE, f"moved {shift * 100:.1f} cm / {rot:.1f} deg in "
                                       f"{g.settle_s:.0f} s", stable=False, **data)
        if angle > g.orientation_tolerance_deg:
            return SkillResult.failure(FailureReason.WRONG_ORIENTATION, f"{angle:.1f} deg off the intended orientation",
                                       stable=True, **data)
        return SkillResult.success(f"stable, {angle:.1f} deg off", stable=True, **data)

    def _cancel(self) -> None:
        self._phase = "idle"


def surface_distance(cloud_obj: FloatArray, world2obj_a: FloatArray, world2obj_b: FloatArray,
                     max_points: int = 800) -> float:
    """Symmetric mean surface distance (ADD-S) between two poses of one object, m.

    Args:
        cloud_obj: (N, 3) the object's points, object frame.
        world2obj_a: (4, 4) the first pose.
        world2obj_b: (4, 4) the second pose.
        max_points: points used at most (an even subsample).

    The mean over the points at pose a of the distance to the nearest point at pose b: zero
    for any motion that maps the object's surface onto itself.
    """
    P = np.asarray(cloud_obj, dtype=np.float64)
    if len(P) > max_points:
        P = P[np.linspace(0, len(P) - 1, max_points).astype(int)]
    A = P @ world2obj_a[:3, :3].T + world2obj_a[:3, 3]
    B = P @ world2obj_b[:3, :3].T + world2obj_b[:3, 3]
    return float(np.mean(nearest_distances(A, B)))


def first_passing_placement(placements: Sequence[Placement], model_id: str | None,
                            check_placement: CheckPlacement | None,
                            max_checks: int = 10) -> tuple[Placement | None, list[str]]:
    """The paper's protocol: the best-scored placement that passes the simulated stability check.

    Args:
        placements: candidates (any order; sorted here by score, best first).
        model_id: the object's model, None when unmodelled (then no check: the best is returned).
        check_placement: ``(model_id, world2obj (4, 4), area_id) -> bool``, None to skip.
        max_checks: test at most this many.

    Returns:
        (the chosen placement or None, ids of the rejected ones in order).
    """
    ranked = sorted(placements, key=lambda p: p.score, reverse=True)
    if model_id is None or check_placement is None:
        return (ranked[0] if ranked else None), []
    rejected: list[str] = []
    for p in ranked[:max_checks]:
        if p.world2obj is not None and check_placement(model_id, np.asarray(p.world2obj), p.area_id):
            return p, rejected
        rejected.append(p.id)
    return None, rejected


__all__ = ["CheckPlacement", "VerifyConfig", "VerifySkill", "first_passing_placement"]
