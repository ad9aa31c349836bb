"""The skill contract (start / step / cancel) and scripted fault injection.

A skill is started with a goal and stepped until it reports SUCCESS or FAILURE; each
``step`` advances the world a bounded amount, so a behaviour tree can poll it once per tick.
``cancel`` stops it and leaves the robot safe (base stopped, arm halted, object still held
or released gently); it is idempotent.

Fault injection: every :class:`SkillBase` takes a :class:`FaultInjector`, a script of
failures by skill name and attempt number (the n-th ``start`` of that skill), so tests and
missions can make the planner time out on attempt 1, the grasp slip, the object drop, the
sensor drop out, localisation drift or the path block.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol, runtime_checkable

from skills.result import FailureReason, SkillResult, SkillStatus


@runtime_checkable
class Skill(Protocol):
    """What the executive needs from a skill."""

    name: str

    def start(self, goal: Any) -> None:
        """Begin working towards ``goal`` (cheap; no blocking work)."""

    def step(self) -> SkillResult:
        """Advance a bounded amount and report; RUNNING until done."""

    def cancel(self) -> None:
        """Stop now, leaving the robot safe; idempotent, a no-op when not running."""


class FaultKind(StrEnum):
    """Scripted failures, each with the reason the skill reports."""

    PLANNER_TIMEOUT = "planner_timeout"
    NO_IK = "no_ik"
    GRASP_SLIP = "grasp_slip"
    DROP = "drop"
    SENSOR_DROPOUT = "sensor_dropout"
    LOCALISATION_DRIFT = "localisation_drift"
    BLOCKED_PATH = "blocked_path"
    UNSTABLE = "unstable"
    AREA_FULL = "area_full"
    FAIL = "fail"  #: a generic failure; give the reason explicitly


DEFAULT_REASONS: dict[FaultKind, FailureReason] = {
    FaultKind.PLANNER_TIMEOUT: FailureReason.PLANNING_TIMEOUT,
    FaultKind.NO_IK: FailureReason.NO_IK,
    FaultKind.GRASP_SLIP: FailureReason.GRASP_SLIPPED,
    FaultKind.DROP: FailureReason.DROPPED,
    FaultKind.SENSOR_DROPOUT: FailureReason.PERCEPTION_FAILED,
    FaultKind.LOCALISATION_DRIFT: FailureReason.LOCALISATION_FAILED,
    FaultKind.BLOCKED_PATH: FailureReason.BLOCKED_PATH,
    FaultKind.UNSTABLE: FailureReason.UNSTABLE,
    FaultKind.AREA_FULL: FailureReason.AREA_FULL,
}


@dataclass(frozen=True)
class Fault:
    """One scripted failure.

    Attributes:
        skill: the skill's registry name ("plan", "grasp", ...).
        kind: what goes wrong.
        attempt: which start of that skill fails (1 = the first), counted over the episode.
        at_step: the step of that attempt on which it fails (1 = the first step).
        reason: the reported reason; defaults to :data:`DEFAULT_REASONS` of ``kind``.
        message: feedback text.
    """

    skill: str
    kind: FaultKind = FaultKind.FAIL
    attempt: int = 1
    at_step: int = 1
    reason: FailureReason | None = None
    message: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", FaultKind(self.kind))
        if self.reason is None:
            if self.kind is FaultKind.FAIL:
                raise ValueError(f"Fault({self.skill}): kind 'fail' needs an explicit reason")
            object.__setattr__(self, "reason", DEFAULT_REASONS[self.kind])
        else:
            object.__setattr__(self, "reason", FailureReason(self.reason))
        if self.attempt < 1 or self.at_step < 1:
            raise ValueError(f"Fault({self.skill}): attempt and at_step start at 1")

    def result(self) -> SkillResult:
        """The FAILURE result this fault produces."""
        assert self.reason is not None
        return SkillResult.failure(self.reason, self.message or f"injected {self.kind.value}",
                                   injected=self.kind.value)


class FaultInjector:
    """A script of faults, shared by all skills of an episode.

    Args:
        faults: the faults; at most one per (skill, attempt).
    """

    def __init__(self, faults: Iterable[Fault] = ()) -> None:
        self.faults = tuple(faults)
        keys = [(f.skill, f.attempt) for f in self.faults]
        if len(set(keys)) != len(keys):
            raise ValueError("FaultInjector: more than one fault for the same (skill, attempt)")
        self._by_key = {(f.skill, f.attempt): f for f in self.faults}
        self.attempts: Counter[str] = Counter()
        self.fired: list[Fault] = []

    @classmethod
    def from_specs(cls, specs: Iterable[Mapping[str, Any]]) -> FaultInjector:
        """Build from plain dicts (mission files): ``{"skill": "plan", "kind": "planner_timeout"}``."""
        return cls(Fault(**dict(s)) for s in specs)

    def on_start(self, skill: str) -> int:
        """Count a start of ``skill``; returns its attempt number (1-based)."""
        self.attempts[skill] += 1
        return self.attempts[skill]

    def check(self, skill: str, attempt: int, step: int) -> Fault | None:
        """The fault due at this step of this attempt, if any (recorded as fired)."""
        fault = self._by_key.get((skill, attempt))
        if fault is not None and fault.at_step == step:
            self.fired.append(fault)
            return fault
        return None


class SkillBase(ABC):
    """Template for skills: goal type checking, fault injection, idempotent cancel.

    Subclasses implement :meth:`_start`, :meth:`_step` and :meth:`_cancel`, and may override
    :meth:`_on_fault` to make an injected fault physical (open the hand on a drop).

    Args:
        injector: shared fault script, None for none.
    """

    #: registry name; subclasses set it.
    name: str = "skill"
    #: the goal type accepted by :meth:`start`, None for any.
    goal_type: type | None = None

    def __init__(self, injector: FaultInjector | None = None) -> None:
        self.injector = injector
        self.goal: Any = None
        self.attempt = 0
        self.steps = 0
        self.last: SkillResult | None = None

    # -- public ---------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        """True between ``start`` and the first SUCCESS/FAILURE (or ``cancel``)."""
        return self.goal is not None and (self.last is None or not self.last.done)

    def start(self, goal: Any) -> None:
        """Begin working on ``goal``.

        Raises:
            TypeError: if ``goal`` is not of :attr:`goal_type`.
        """
        if self.goal_type is not None and not isinstance(goal, self.goal_type):
            raise TypeError(f"skill {self.name!r} takes {self.goal_type.__name__}, got {type(goal).__name__}")
        if self.running:
            self.cancel()
        self.goal = goal
        self.steps = 0
        self.last = None
        self.attempt = self.injector.on_start(self.name) if self.injector is not None else self.attempt + 1
        self._start(goal)

    def step(self) -> SkillResult:
        """Advance a bounded amount; after the end, repeats the final result.

        Raises:
            RuntimeError: if never started.
        """
        if self.goal is None:
            raise RuntimeError(f"skill {self.name!r} stepped before start()")
        if self.last is not None and self.last.done:
            return self.last
        self.steps += 1
        fault = self.injector.check(self.name, self.attempt, self.steps) if self.injector is not None else None
        if fault is not None:
            self._on_fault(fault)
            self.last = fault.result()
        else:
            self.last = self._step()
        return self.last

    def cancel(self) -> None:
        """Stop and leave the robot safe; a no-op unless running."""
        if not self.running:
            return
        self._cancel()
        self.last = SkillResult.failure(FailureReason.CANCELLED, "cancelled")

    # -- for subclasses -------------------------------------------------------------------
    @abstractmethod
    def _start(self, goal: Any) -> None:
        """Accept the goal (cheap)."""

    @abstractmethod
    def _step(self) -> SkillResult:
        """One bounded increment of work."""

    @abstractmethod
    def _cancel(self) -> None:
        """Bring the robot to a safe stop."""

    def _on_fault(self, fault: Fault) -> None:  # noqa: B027 - optional hook
        """Make an injected fault happen in the world (default: nothing)."""


__all__ = ["Fault", "FaultInjector", "FaultKind", "Skill", "SkillBase", "SkillStatus", "DEFAULT_REASONS"]
