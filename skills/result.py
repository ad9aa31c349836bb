"""What a skill reports after each step: a status, and on failure a reason from a fixed set.

Expected failures (the planner timed out, the grasp slipped) are results, never exceptions;
exceptions are for programming errors (a wrong goal type, stepping a skill never started).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from types import MappingProxyType
from typing import Any


class SkillStatus(Enum):
    """Where a skill stands after a step."""

    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


class FailureReason(StrEnum):
    """Why a skill failed: the fixed set the executive's recoveries and the reports key on."""

    UNREACHABLE = "unreachable"  #: no base pose reaches the target / target outside the map
    NO_IK = "no_ik"  #: no inverse-kinematics solution for a pre-place/place/retreat pose
    PLANNING_TIMEOUT = "planning_timeout"  #: the motion planner hit its time limit
    PLANNING_FAILED = "planning_failed"  #: the planner proved no path (or the path failed checks)
    COLLISION = "collision"  #: unexpected contact while moving
    GRASP_FAILED = "grasp_failed"  #: the fingers closed on nothing
    GRASP_SLIPPED = "grasp_slipped"  #: the object slipped while lifting
    NO_GRASP = "no_grasp"  #: every predefined grasp of the object has slipped or missed too often on it
    OBJECT_LOST = "object_lost"  #: the object is no longer where it was perceived
    PERCEPTION_FAILED = "perception_failed"  #: capture/segmentation/registration failed (sensor dropout)
    UNEXPECTED_OBJECT = "unexpected_object"  #: the object in hand is not what was expected
    UNSTABLE = "unstable"  #: the placed object moved during the stability check
    WRONG_ORIENTATION = "wrong_orientation"  #: placed more than the tolerance off the intended orientation
    AREA_FULL = "area_full"  #: the target area has no free placement left
    NO_PLACEMENT = "no_placement"  #: no candidate placement is left for the object
    LOCALISATION_FAILED = "localisation_failed"  #: the base pose estimate is lost or drifted
    BLOCKED_PATH = "blocked_path"  #: the base path is blocked by an obstacle
    DROPPED = "dropped"  #: the held object fell out of the hand
    CANCELLED = "cancelled"  #: the skill was cancelled before it finished
    TIMEOUT = "timeout"  #: the skill (or the object) ran out of its time/step budget
    INVALID_GOAL = "invalid_goal"  #: the goal cannot be acted on (unknown object id, ...)
    NOT_REQUESTED = "not_requested"  #: the object is not one the mission asks for (or not identified as one)


#: Reasons after which the hand is known to be empty.
HAND_EMPTY_REASONS: frozenset[FailureReason] = frozenset(
    {FailureReason.DROPPED, FailureReason.GRASP_SLIPPED, FailureReason.GRASP_FAILED, FailureReason.OBJECT_LOST,
     FailureReason.NO_GRASP}
)


@dataclass(frozen=True)
class SkillResult:
    """One step's outcome.

    Attributes:
        status: RUNNING, SUCCESS or FAILURE.
        reason: why it failed; set if and only if ``status`` is FAILURE.
        message: a human-readable line for feedback and reports.
        data: read-only skill-specific outputs (see :mod:`skills.goals` for each skill's keys).
    """

    status: SkillStatus
    reason: FailureReason | None = None
    message: str = ""
    data: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.status, SkillStatus):
            raise TypeError(f"status must be a SkillStatus, got {self.status!r}")
        if (self.status is SkillStatus.FAILURE) != (self.reason is not None):
            raise ValueError(f"reason must be set exactly when status is FAILURE (status={self.status}, "
                             f"reason={self.reason})")
        if self.reason is not None and not isinstance(self.reason, FailureReason):
            object.__setattr__(self, "reason", FailureReason(self.reason))
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    # -- constructors ---------------------------------------------------------------------
    @classmethod
    def running(cls, message: str = "", **data: Any) -> SkillResult:
        """A RUNNING result."""
        return cls(SkillStatus.RUNNING, None, message, data)

    @classmethod
    def success(cls, message: str = "", **data: Any) -> SkillResult:
        """A SUCCESS result."""
        return cls(SkillStatus.SUCCESS, None, message, data)

    @classmethod
    def failure(cls, reason: FailureReason | str, message: str = "", **data: Any) -> SkillResult:
        """A FAILURE result with its reason."""
        return cls(SkillStatus.FAILURE, FailureReason(reason), message, data)

    # -- queries --------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        """True when the skill has finished (SUCCESS or FAILURE)."""
        return self.status is not SkillStatus.RUNNING

    @property
    def ok(self) -> bool:
        """True on SUCCESS."""
        return self.status is SkillStatus.SUCCESS
