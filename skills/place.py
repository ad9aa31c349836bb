"""The ``place`` skill: execute a :class:`skills.plan.PlacePlan`.

Phases, each stepped a bounded number of physics steps (``PlaceConfig.steps_per_tick``):

1. ``transit``: follow the planned path to pre-place;
2. ``descend``: follow the straight descent along the approach, slowly, until contact (the
   palm lags its set-point by more than ``contact_tol``: the held object is pushing on the
   support) or the place pose is reached;
3. ``release``: hold the arm where it is and open the hand;
4. ``retreat``: follow the straight retreat with the open hand.

An arm blocked in transit first backs out (``back_out``): it follows the transit it came
along back to the plan's start, slowly, and the skill then fails with ``collision``, the
object still held and the arm where the next plan can start from.

Failures: OBJECT_LOST (nothing in the hand at the start), DROPPED (the fingers lose the
object before release), COLLISION (the arm lags its set-point in transit: something the
robot did not know about is in the way), INVALID_GOAL (no plan, or the arm/base moved since
planning), TIMEOUT. Cancel stops the arm where it is and keeps the hand as it is (it opens
only with ``open_on_cancel``), so nothing is dropped mid-air.

Sensing: only the arm's encoders and the hand's finger sensing (``Robot`` interface).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray
from skills.base import Fault, FaultInjector, FaultKind, SkillBase
from skills.goals import PlaceGoal
from skills.motion.trajectory import LagMonitor, Trajectory, TrajectoryFollower, back_out_path, time_parameterise
from skills.plan import PlacePlan
from skills.result import FailureReason, SkillResult
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import Robot


class PlaceConfig(BaseModel):
    """Settings of the place skill.

    Attributes:
        steps_per_tick: physics steps per ``step()``.
        dt: physics step, s.
        start_tol: largest joint difference from the plan's start configuration, rad.
        base_tol: largest base displacement since planning (odometry), m.
        collision_tol: joint tracking error in transit that counts as a collision, rad: the
            distance from the arm to the nearest of the set-points sent in the last
            ``lag_window_s`` (a position-controlled joint follows a fast segment late: measured,
            the wrist 0.20 rad behind at 2.4 rad/s, moving at 1.95 rad/s, blocked by nothing).
        lag_window_s: how late the arm may follow its set-points, s.
        contact_tol: palm lag behind its set-point in the descent that counts as contact, m.
        contact_after: fraction of the descent before which lag is not taken as contact.
        settle_s: at most this long to settle at pre-place and after the descent, s.
        release_s: time given to the fingers to open, s.
        open_on_cancel: open the hand when cancelled (default: keep holding).
        check_grasp: watch the finger sensing for a drop.
        timeout_s: simulated-time budget of the whole skill, s.
        retreat_velocity_scale: fraction of the joint speed limits used in the retreat.
        retreat_from_nearest: start the retreat at its waypoint nearest to where the descent
            stopped (a retreat that goes back up the descent's own line, stopped on contact far
            above its end: the put-back's set-down), rather than at its first.
    """

    model_config = ConfigDict(extra="forbid")
    steps_per_tick: int = 24
    dt: float = 1.0 / 240.0
    start_tol: float = 0.05
    base_tol: float = 0.02
    collision_tol: float = 0.2
    lag_window_s: float = 0.15
    contact_tol: float = 0.008
    contact_after: float = 0.3
    settle_s: float = 1.5
    release_s: float = 0.8
    open_on_cancel: bool = False
    check_grasp: bool = True
    timeout_s: float = 60.0
    retreat_velocity_scale: float = 0.25
    retreat_from_nearest: bool = False
    back_out: bool = True


class PlaceSkill(SkillBase):
    """Execute a planned placement (see the module docstring).

    Args:
        robot: the robot.
        config: settings.
        injector: shared fault script (a DROP fault opens the hand).
        arm_model: kinematics used for the palm lag (default :class:`ArmModel`).
    """

    name = "place"
    goal_type = PlaceGoal

    def __init__(self, robot: Robot, config: PlaceConfig | None = None, injector: FaultInjector | None = None,
                 arm_model: ArmModel | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.config = config if config is not None else PlaceConfig()
        self.arm_model = arm_model if arm_model is not None else ArmModel()
        self.phase = "idle"
        self._follower: TrajectoryFollower | None = None
        self._plan: PlacePlan | None = None
        self._steps = 0
        self._phase_steps = 0
        self._contact = False
        self._cmd: FloatArray = np.zeros(7)
        self._lag = LagMonitor(self.config.lag_window_s, self.config.dt)
        self._blocked: SkillResult | None = None   # the transit's collision, reported after backing out

    # -- SkillBase ------------------------------------------------------------------------
    def _start(self, goal: PlaceGoal) -> None:
        self._plan = goal.trajectory if isinstance(goal.trajectory, PlacePlan) else None
        self.phase = "check"
        self._steps = 0
        self._phase_steps = 0
        self._contact = False
        self._follower = None
        self._blocked = None

    def _cancel(self) -> None:
        self._hold()
        if self.config.open_on_cancel:
            self.robot.hand.open()
        self.phase = "cancelled"

    def _on_fault(self, fault: Fault) -> None:
        if fault.kind in (FaultKind.DROP, FaultKind.GRASP_SLIP):
            self.robot.hand.open()
        self._hold()

    def _step(self) -> SkillResult:
        cfg = self.config
        if self.phase == "check":
            return self._check()
        if self._steps * cfg.dt > cfg.timeout_s:
            self._hold()
            return self._fail(FailureReason.TIMEOUT, f"place took longer than {cfg.timeout_s} s (phase {self.phase})")
        handler = {"transit": self._transit, "settle": self._settle, "descend": self._descend,
                   "release": self._release, "retreat": self._retreat, "back_out": self._back_out}[self.phase]
        return handler()

    # -- phases ---------------------------------------------------------------------------
    def _check(self) -> SkillResult:
        plan, cfg = self._plan, self.config
        if plan is None:
            return self._fail(FailureReason.INVALID_GOAL, "no PlacePlan given as the trajectory")
        if cfg.check_grasp and not self.robot.hand.grasped():
            return self._fail(FailureReason.OBJECT_LOST, "nothing in the hand", holding=None)
        q = self.robot.arm.joint_positions()
        if float(np.max(np.abs(q - plan.q_start))) > cfg.start_tol:
            return self._fail(FailureReason.INVALID_GOAL, "the arm moved since planning: re-plan")
        moved = float(np.linalg.norm(self.robot.base.odometry()[:3, 3] - plan.world2base[:3, 3]))
        if moved > cfg.base_tol:
            return self._fail(FailureReason.INVALID_GOAL, f"the base moved {moved:.3f} m since planning: re-plan")
        self._begin("transit", plan.transit)
        return SkillResult.running("transit")

    def _transit(self) -> SkillResult:
        assert self._follower is not None and self._plan is not None
        bad = self._advance(watch_collision=True)
        if bad is not None:
            if bad.reason is FailureReason.COLLISION and self.config.back_out:
                return self._start_back_out(bad)
            return bad
        if self._follower.done:
            self.phase, self._phase_steps = "settle", 0
        return SkillResult.running("transit")

    def _settle(self) -> SkillResult:
        assert self._plan is not None
        arm = self.robot.arm
        self.robot.sim_step(self.config.steps_per_tick)
        self._count(self.config.steps_per_tick)
        if (bad := self._grasp_lost()) is not None:
            return bad
        if arm.at_target(0.01) or self._phase_steps * self.config.dt > self.config.settle_s:
            self._begin("descend", self._plan.descent)
        return SkillResult.running("settle")

    def _descend(self) -> SkillResult:
        assert self._follower is not None
        cfg = self.config
        f = self._follower
        for _ in range(max(1, cfg.steps_per_tick // f.stride)):
            f.step(f.stride)
            self._count(f.stride)
            if (bad := self._grasp_lost()) is not None:
                return bad
            progress = f.t / max(f.trajectory.duration, 1e-9)
            if progress > cfg.contact_after and self._palm_lag() > cfg.contact_tol:
                self._contact = True
                break
            if f.done:
                break
        if self._contact or (f.done and self.robot.arm.at_target(0.01)) or \
                (f.done and self._phase_steps * cfg.dt > f.trajectory.duration + cfg.settle_s):
            self._hold()
            self.robot.hand.open()
            self.phase, self._phase_steps = "release", 0
        return SkillResult.running("descend")

    def _release(self) -> SkillResult:
        assert self._plan is not None
        self.robot.sim_step(self.config.steps_per_tick)
        self._count(self.config.steps_per_tick)
        if self._phase_steps * self.config.dt >= self.config.release_s:
            # retreat from where the descent stopped: shift the planned retreat to start here
            q_now = self.robot.arm.joint_positions()
            W = self._plan.retreat.waypoints
            if self.config.retreat_from_nearest:
                W = W[int(np.argmin(np.max(np.abs(W - q_now), axis=1))):]
            W = W + (q_now - W[0]) * np.linspace(1.0, 0.0, len(W))[:, None]
            self._begin("retreat", time_parameterise(W, self.robot.arm.max_velocity,
                                                     velocity_scale=self.config.retreat_velocity_scale))
        return SkillResult.running("release")

    def _retreat(self) -> SkillResult:
        assert self._follower is not None
        bad = self._advance(watch_collision=True, watch_grasp=False)
        if bad is not None:
            return bad
        if self._follower.done:
            return SkillResult.success("placed", holding=None, contact=self._contact)
        return SkillResult.running("retreat")

    def _start_back_out(self, blocked: SkillResult) -> SkillResult:
        assert self._follower is not None
        path = back_out_path(self._follower.trajectory, self._follower.t, self.robot.arm.joint_positions())
        self._blocked = blocked
        self._begin("back_out", time_parameterise(path, self.robot.arm.max_velocity,
                                                  velocity_scale=self.config.retreat_velocity_scale))
        return SkillResult.running(f"{blocked.message}: backing out")

    def _back_out(self) -> SkillResult:
        assert self._follower is not None and self._blocked is not None
        first = self._blocked
        assert first.reason is not None
        bad = self._advance(watch_collision=True)
        if bad is not None and bad.reason is not FailureReason.COLLISION:
            return bad   # dropped on the way back
        if bad is not None:
            return self._fail(first.reason, f"{first.message}; blocked backing out too ({bad.message})",
                              **{**first.data, "backed_out": False})
        if self._follower.done and self.robot.arm.at_target(0.02):
            return self._fail(first.reason, f"{first.message}; backed out to the start",
                              **{**first.data, "backed_out": True})
        if self._follower.done and self._phase_steps * self.config.dt > \
                self._follower.trajectory.duration + self.config.settle_s:
            self._hold()
            return self._fail(first.reason, f"{first.message}; did not get back to the start",
                              **{**first.data, "backed_out": False})
        return SkillResult.running("backing out")

    # -- helpers --------------------------------------------------------------------------
    def _begin(self, phase: str, traj: Trajectory) -> None:
        arm, robot = self.robot.arm, self.robot

        def set_targets(q: FloatArray) -> None:
            self._cmd = np.asarray(q, dtype=np.float64)
            self._lag.sent(self._cmd)
            arm.set_joint_targets(self._cmd)

        self._follower = TrajectoryFollower(traj, set_targets, robot.sim_step, self.config.dt)
        self._lag = LagMonitor(self.config.lag_window_s, self.config.dt, self._follower.stride)
        self.phase, self._phase_steps = phase, 0

    def _advance(self, watch_collision: bool, watch_grasp: bool = True) -> SkillResult | None:
        assert self._follower is not None
        f, cfg = self._follower, self.config
        for _ in range(max(1, cfg.steps_per_tick // f.stride)):
            f.step(f.stride)
            self._count(f.stride)
            if watch_grasp and (bad := self._grasp_lost()) is not None:
                return bad
            if watch_collision:
                err = self._lag.lag(self.robot.arm.joint_positions())
                if err > cfg.collision_tol:
                    self._hold()
                    return self._fail(FailureReason.COLLISION, f"arm blocked in {self.phase} (lag {err:.2f} rad)",
                                      holding=None if self.phase == "retreat" else self._held_id())
            if f.done:
                break
        return None

    def _grasp_lost(self) -> SkillResult | None:
        if self.config.check_grasp and not self.robot.hand.grasped():
            self._hold()
            return self._fail(FailureReason.DROPPED, f"the object fell out of the hand in {self.phase}", holding=None)
        return None

    def _palm_lag(self) -> float:
        q = self.robot.arm.joint_positions()
        return float(np.linalg.norm(self.arm_model.base2hand(q)[:3, 3] - self.arm_model.base2hand(self._cmd)[:3, 3]))

    def _hold(self) -> None:
        """Stop the arm where it is."""
        q = self.robot.arm.joint_positions()
        self._cmd = q
        self.robot.arm.set_joint_targets(q)

    def _count(self, n: int) -> None:
        self._steps += n
        self._phase_steps += n

    def _held_id(self) -> str | None:
        return getattr(self.goal, "object_id", None)

    def _fail(self, reason: FailureReason, message: str, **data: Any) -> SkillResult:
        self.phase = "failed"
        return SkillResult.failure(reason, message, **data)


__all__ = ["PlaceConfig", "PlaceSkill"]
