"""Goal types of the skills, and each skill's result contract.

Every skill is registered under one of :data:`SKILL_NAMES` and takes the goal type in
:data:`GOAL_TYPES`. The executive reads these keys of ``SkillResult.data`` on SUCCESS
(all optional unless marked *required*):

- ``localise``: ``world2base`` (4, 4) base pose in the world frame.
- ``segment``: *required* ``objects`` (list[str], ids of the objects to tidy, as perceived);
  ``areas`` (list[str]); ``supports`` (dict[str, str | None]: the object each object rests on
  now, None on furniture/floor: piles).
- ``next_view``: *required* ``view`` ((x, y, yaw) base pose to look from next, or None when
  the room has been seen well enough); ``gain`` (int, unseen floor cells it covers);
  ``seen`` (float, share of the free floor seen so far).
- ``infer_strategy``: *required* ``placements`` (dict[str, list[Placement]]: for each object
  the candidate placements, best first). Objects missing from the dict keep their old ones.
- ``navigate``: ``world2base``; ``holding`` (str | None) when the hand state changed.
- ``grasp``: ``holding`` (defaults to the goal's object); ``world2obj`` (4, 4) where the object
  was before the grasp (put-back target); ``hand2obj`` (4, 4).
- ``perceive_object``: ``matches_expected`` (bool, default True); ``category``; ``hand2obj``;
  ``world2obj_origin`` (the pick pose in the new model's frame, when recognised as another model).
- ``rank_for_grasp``: *required* ``placements`` (as ``infer_strategy``'s, for the held object:
  reordered, and turned about a symmetry axis, for the grasp); ``blocked`` (int).
- ``plan``: ``trajectory`` (opaque to the executive, passed to ``place``).
- ``place``: ``holding`` (defaults to None).
- ``verify``: ``world2obj``; ``stable`` (bool); ``angle_deg`` (float).
- ``put_back``: ``holding`` (defaults to None); ``world2obj``.

On FAILURE any skill may set ``holding``; reasons in
:data:`skills.result.HAND_EMPTY_REASONS` imply an empty hand.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

FloatArray = np.ndarray


@dataclass(frozen=True)
class Placement:
    """One candidate placement of an object.

    Attributes:
        id: unique key of this candidate (e.g. "mug-03@rack1#0"); used to reject it.
        object_id: the object placed.
        area_id: the area it is placed in/on (e.g. "dish_rack-1").
        world2obj: (4, 4) float64 target pose of the object in the world frame, or None when
            the placer works in the area frame only (then ``area2obj``).
        score: the placer's score (higher is better).
        support_id: the object this placement rests on (stacking), None if on the area itself.
            Orders piles bottom first.
        area2obj: (4, 4) float64 target pose of the object in the area frame, optional.
        extra: anything the place/plan skills need (strategy name, approach direction, ...).
    """

    id: str
    object_id: str
    area_id: str
    world2obj: FloatArray | None = field(default=None, compare=False, repr=False)
    score: float = 0.0
    support_id: str | None = None
    area2obj: FloatArray | None = field(default=None, compare=False, repr=False)
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class LocaliseGoal:
    """Estimate the base pose (re-localise after drift)."""

    views: int = 1


@dataclass(frozen=True)
class SegmentGoal:
    """Look at the room: segment areas and objects.

    Attributes:
        objects: ids, model names or categories to keep (None: every loose object).
        source_area: only objects on/in this area (e.g. "table-1"), None: anywhere.
        count: how many objects are expected (e.g. 16 plates), None: unknown.
    """

    objects: tuple[str, ...] | None = None
    source_area: str | None = None
    count: int | None = None


@dataclass(frozen=True)
class NextViewGoal:
    """Choose where to look at the room from next (a survey step after ``segment``).

    Attributes:
        min_gain_cells: a view must show at least this many floor cells not yet seen, None:
            the coverage grid's own ``min_gain_cells`` (a look between objects asks for more:
            it interrupts the tidying).
    """

    min_gain_cells: int | None = None

    def __post_init__(self) -> None:
        if self.min_gain_cells is not None and self.min_gain_cells < 1:
            raise ValueError(f"NextViewGoal: min_gain_cells must be >= 1 or None, got {self.min_gain_cells}")


@dataclass(frozen=True)
class InferStrategyGoal:
    """Infer placements (the whole strategy, or again for some objects).

    Attributes:
        object_ids: the objects to place.
        constraints: {category: area_type} the user insists on ("books on the bookshelf").
        target_area: every object goes to this area (type or id), None: the placer chooses.
        full_areas: areas found full; propose nothing there.
        rejected: placement ids already tried and rejected.
        in_hand: the object is held (re-inference after perceiving it in the hand).
    """

    object_ids: tuple[str, ...]
    constraints: Mapping[str, str] = field(default_factory=dict)
    target_area: str | None = None
    full_areas: frozenset[str] = frozenset()
    rejected: frozenset[str] = frozenset()
    in_hand: bool = False


@dataclass(frozen=True)
class NavigateGoal:
    """Drive the base so the arm can reach a target.

    Exactly one of ``world2base_target`` (a (4, 4) base pose in the world frame) or
    ``target`` (a world point (x, y, z), m, to reach within ``reach`` metres) is given;
    ``object_id``/``area_id`` name what is being approached (for re-perception). ``avoid``:
    base poses (x, y, yaw) not to choose again for a target point (see ``NavigateConfig.avoid_xy``
    and ``avoid_yaw``): a re-approach after a grasp that failed from there. ``world2obj``: the
    placement (4, 4) the held object is being brought to, when there is one: the base pose is
    then chosen for the hand poses placing it needs (the navigate skill's ``hand_targets``).
    """

    target: tuple[float, float, float] | None = None
    world2base_target: FloatArray | None = field(default=None, compare=False, repr=False)
    reach: float = 0.8
    object_id: str | None = None
    area_id: str | None = None
    avoid: tuple[tuple[float, float, float], ...] = ()
    world2obj: FloatArray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        given = (self.target is not None) + (self.world2base_target is not None)
        if given == 0 and self.object_id is None and self.area_id is None:
            raise ValueError("NavigateGoal needs target, world2base_target, object_id or area_id")
        if given == 2:
            raise ValueError("NavigateGoal: give target or world2base_target, not both")
        if self.reach <= 0:
            raise ValueError(f"NavigateGoal: reach must be positive, got {self.reach}")


@dataclass(frozen=True)
class GraspGoal:
    """Grasp and lift an object with one of its predefined grasps.

    Attributes:
        object_id: the object.
        requested: the mission's model ids or categories (None: any object): an object the
            close view identifies as something else is not grasped (``not_requested``).
    """

    object_id: str
    requested: tuple[str, ...] | None = None


@dataclass(frozen=True)
class PerceiveObjectGoal:
    """Capture the held object (several views) and check it is what was expected.

    Attributes:
        object_id: the object held.
        views: wrist angles captured.
        prior_model: model the robot believes it holds (its grasp's), or None.
        prior_hand2obj: (4, 4) where in the hand (the predefined grasp it made), or None.
        requested: the mission's model ids or categories (None: any object): held, the object
            is not one of them, or not identified as one -> ``not_requested`` (the tidy's
            registry decides, with what it knows of the object after these views).
    """

    object_id: str
    views: int = 5
    prior_model: str | None = None
    prior_hand2obj: FloatArray | None = field(default=None, compare=False, repr=False)
    requested: tuple[str, ...] | None = None


@dataclass(frozen=True)
class RankForGraspGoal:
    """Order the held object's placements by what its grasp allows (best first).

    Attributes:
        object_id: the held object.
        placements: its placements, in the placer's order.
    """

    object_id: str
    placements: tuple[Placement, ...] = field(default=(), compare=False, repr=False)


@dataclass(frozen=True)
class PlanGoal:
    """Plan pre-place, place and retreat motions for a placement."""

    object_id: str
    placement: Placement
    planner: str = "RRTConnect"
    #: wall-clock backstop; the work budget below ends a plan first on this machine even
    #: under load (20,000 checks at the 120 us a check measured in tidy-small: about 2.4 s)
    time_limit_s: float = 20.0
    #: validity checks the arm planner may make (a fixed amount of work: the same plan on
    #: any machine): 10x the most a transit took in tidy-small seed 0 (1,751 and 1,097)
    max_checks: int | None = 20_000


@dataclass(frozen=True)
class PlaceGoal:
    """Execute a planned placement: pre-place, descend, release, retreat."""

    object_id: str
    placement: Placement
    trajectory: Any = None


@dataclass(frozen=True)
class VerifyGoal:
    """Re-perceive a placed object: stable, and within the orientation tolerance."""

    object_id: str
    placement: Placement
    orientation_tolerance_deg: float = 15.0
    settle_s: float = 2.0


@dataclass(frozen=True)
class PutBackGoal:
    """Put the held object down somewhere safe.

    Attributes:
        object_id: the held object.
        world2obj_origin: (4, 4) where it was picked from (tried first), None if unknown.
        allow_floor: may fall back to a free spot on the floor.
        set_down: the last resort only: lower the object straight down from where the hand
            holds it until it touches something, and let go there (no planned target).
    """

    object_id: str
    world2obj_origin: FloatArray | None = field(default=None, compare=False, repr=False)
    allow_floor: bool = True
    set_down: bool = False


#: The skills the executive drives, by registry name.
SKILL_NAMES: tuple[str, ...] = (
    "localise", "segment", "next_view",
    "infer_strategy", "navigate", "grasp", "perceive_object", "rank_for_grasp", "plan",
    "place", "verify", "put_back",
)

#: The goal type each skill accepts.
GOAL_TYPES: dict[str, type] = {
    "localise": LocaliseGoal,
    "segment": SegmentGoal,
    "next_view": NextViewGoal,
    "infer_strategy": InferStrategyGoal,
    "navigate": NavigateGoal,
    "grasp": GraspGoal,
    "perceive_object": PerceiveObjectGoal,
    "rank_for_grasp": RankForGraspGoal,
    "plan": PlanGoal,
    "place": PlaceGoal,
    "verify": VerifyGoal,
    "put_back": PutBackGoal,
}
