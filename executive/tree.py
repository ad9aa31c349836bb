"""Pure functions that build the tidy tree (no skills, robot or simulator needed to build/render).

``create_root(cfg)`` is the whole mission; the ``create_*`` pieces are reused by
:mod:`executive.api`. Recoveries follow Nav2's recovery nodes: ``Retry(Selector(action,
Sequence(recovery, Failure)))``, so every failure of the action runs its recovery before the
next try (also after the last try: a re-localisation before giving up is harmless).

Recovery map:
- navigation failure -> re-localise, navigate again (``navigate_tries``); after a drop, re-grasp;
  "unreachable" (no free base pose reaches the goal, no path) is not retried
  (:class:`RetryUnless`): the same map gives the same answer
- grasp failure (slip, miss) -> re-approach the object, grasp again (``grasp_tries``);
  "no_grasp" (every grasp of the object slipped or missed too often), "not_requested" (the
  close view identifies it as something the mission does not ask for) and the grasp's
  "object_lost" (its close view sees the place empty) are not retried and end the object's
  attempts (a not_requested object is recorded "skipped", not given up)
- not_requested in the hand (an object grasped unidentified, seen in the hand not to be one
  of the mission's, or still unidentified) -> no second look; the attempt ends, the object is
  put back where it was and recorded "skipped"
- planning failure -> plan again (``plan_tries``, counted by :class:`CountingRetry`, so only
  re-plans that happen are counted); when exhausted -> next-best placement
- place/verify failure -> reject the placement, next attempt takes the next-best one
- no base pose reaches the chosen placement -> reject it (and its neighbours within
  ``unreachable_reject_radius``) and drive to the next-best one in the same attempt, up to
  ``unreachable_placement_tries`` placements (finding that out costs a base-pose search, not
  a drive); then the next attempt
- area full -> mark it full, re-infer the remaining objects' placements, reorder the queue
- no placement left -> re-infer the current object
- object in hand not what was expected -> re-infer its placement
- object unreachable (navigating to it, hand empty) -> to the back of the queue, at most
  ``max_deferrals`` times while others are queued (what is around it may be tidied first)
- ``max_object_attempts`` attempts or ``object_timeout_s`` -> give up, record why, put the
  held object back (where it came from, else on the floor).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import py_trees
from py_trees.composites import Selector, Sequence
from pydantic import BaseModel, ConfigDict, Field

from executive import keys
from executive.behaviours import (
    BuildQueue,
    CheckFlag,
    CountingRetry,
    CountRecovery,
    CountSurveyLook,
    DeferObject,
    GoalFn,
    InitialiseMission,
    IsHolding,
    LookDue,
    MarkAreaFull,
    MarkLook,
    MoreExpected,
    NotHolding,
    OnFailure,
    PopNextObject,
    QueueEmpty,
    RecordOutcome,
    RejectPlacement,
    ResetSurveyLooks,
    ResultFn,
    RetryUnless,
    SeenSinceQueue,
    SelectPlacement,
    SkillAction,
    SkillTimeout,
    StartAttempt,
    SurveyLooksLeft,
    UnhandledObjects,
    unhandled_objects,
)
from skills.goals import (
    GraspGoal,
    InferStrategyGoal,
    LocaliseGoal,
    NavigateGoal,
    NextViewGoal,
    PerceiveObjectGoal,
    PlaceGoal,
    Placement,
    PlanGoal,
    PutBackGoal,
    RankForGraspGoal,
    SegmentGoal,
    VerifyGoal,
)
from skills.navigation.reach import se2_matrix, se2_of
from skills.result import HAND_EMPTY_REASONS, FailureReason, SkillResult

Behaviour = py_trees.behaviour.Behaviour

_DEFAULT_TIMEOUTS = {"localise": 60.0, "segment": 120.0, "next_view": 30.0,
                     "infer_strategy": 120.0, "navigate": 300.0, "grasp": 120.0,
                     "perceive_object": 120.0, "rank_for_grasp": 30.0,
                     "plan": 120.0, "place": 120.0, "verify": 60.0, "put_back": 300.0}


#: Navigation failures a re-localisation may cure (not a drop: then the object must be re-grasped;
#: not "unreachable": no free goal pose or path in the map, which the pose estimate does not
#: change; measured in office-1: 87 re-localisations after 90 such failures).
_NAV_RECOVERABLE = frozenset(FailureReason) - HAND_EMPTY_REASONS - {FailureReason.INVALID_GOAL,
                                                                    FailureReason.UNREACHABLE}


class TreeConfig(BaseModel):
    """Bounds of the tidy tree's retries and timeouts (wall-clock seconds)."""

    model_config = ConfigDict(extra="forbid")

    max_object_attempts: int = Field(default=3, ge=1, description="attempts per object before giving up")
    max_deferrals: int = Field(default=2, ge=0, description="times an unreachable object goes to the back of the "
                               "queue before its attempts go on")
    localise_tries: int = Field(default=2, ge=1)
    segment_tries: int = Field(default=2, ge=1)
    survey_views: int = Field(default=4, ge=0, description="looks from other base poses after the first (0: none)")
    survey_skips: int = Field(default=4, ge=0, description="views the robot could not drive to, beyond survey_views, "
                                                           "before the survey ends")
    # off by default: seed 0 at 0d6814e, look_every 4 against 0: apt-1 10 / 9 / 8 placed / stable /
    # correct (at cf280ea) against 12 / 10 / 10; office-2 13 / 13 / 5 against 19 / 18 / 11
    look_every: int = Field(default=0, ge=0, description="between objects, once this many more are placed: look "
                            "from one more view if one shows look_min_gain_cells unseen floor cells (0: never)")
    look_min_gain_cells: int = Field(default=16, ge=1, description="unseen floor cells (0.25 m) a view between "
                                     "objects must show")
    tidy_rounds: int = Field(default=2, ge=0, description="once the queue is handled: survey again and tidy the "
                             "objects seen since, up to this many times (0: none; no survey, no rounds)")
    infer_tries: int = Field(default=2, ge=1)
    navigate_tries: int = Field(default=3, ge=1, description="navigation tries, each failure re-localises")
    grasp_tries: int = Field(default=3, ge=1, description="grasp tries, each failure re-approaches")
    perceive_tries: int = Field(default=2, ge=1)
    plan_tries: int = Field(default=2, ge=1, description="planning tries per placement")
    put_back_tries: int = Field(default=3, ge=1)
    object_timeout_s: float = Field(default=900.0, gt=0, description="wall time per object before giving up")
    skill_timeouts_s: dict[str, float] = Field(default_factory=lambda: dict(_DEFAULT_TIMEOUTS))
    skill_max_steps: dict[str, int] = Field(default_factory=dict, description="step budget per skill (sim time)")
    orientation_tolerance_deg: float = Field(default=15.0, gt=0)
    perceive_views: int = Field(default=5, ge=1)
    unreachable_reject_radius: float = Field(default=0.12, ge=0, description="m: when no base pose reaches a "
                                             "placement, the object's candidates this close on the same area go too")
    unreachable_placement_tries: int = Field(
        default=5, ge=1, description="placements tried in one attempt while no base pose reaches them (measured "
        "in office-1 at dd313c6: 6 objects given up after 3 attempts, each an unreachable placement found in a "
        "few ticks, while other areas were never tried)")


# ==========================================================================================
# Goals and results (values are the blackboard values a SkillAction read)
# ==========================================================================================
def _obj(v: Mapping[str, Any]) -> str:
    return str(v[keys.CURRENT_OBJECT])


#: grasp failures another try cannot change: every grasp failed too often on the object; the
#: close view found it is not one the mission asks for
FINAL_GRASP_REASONS = (FailureReason.NO_GRASP, FailureReason.NOT_REQUESTED)
#: ... and, from the grasp skill only, "object_lost": its close view found the place empty or
#: the object gone from it (another approach looks at the same belief; a verify's object_lost
#: is not final: the next attempt grasps the object where it fell)
FINAL_OF_GRASP = {"grasp": (FailureReason.OBJECT_LOST,)}


def _requested(v: Mapping[str, Any]) -> tuple[str, ...] | None:
    """The mission's objects (model ids or categories), None: every object."""
    asked = v.get(keys.MISSION_OBJECTS)
    return tuple(asked) if asked is not None else None


def _grasp_goal(v: Mapping[str, Any]) -> GraspGoal:
    return GraspGoal(_obj(v), requested=_requested(v))


def _infer_goal(objects: tuple[str, ...], v: Mapping[str, Any], in_hand: bool = False) -> InferStrategyGoal:
    return InferStrategyGoal(object_ids=objects, constraints=dict(v.get(keys.MISSION_CONSTRAINTS) or {}),
                             target_area=v.get(keys.MISSION_TARGET), full_areas=frozenset(v.get(keys.FULL_AREAS) or ()),
                             rejected=frozenset(v.get(keys.REJECTED) or ()), in_hand=in_hand)


_INFER_READS = (keys.MISSION_CONSTRAINTS, keys.MISSION_TARGET, keys.FULL_AREAS, keys.REJECTED, keys.PLACEMENTS)


def _selectable(v: Mapping[str, Any]) -> tuple[Placement, ...]:
    """The current object's placements not rejected and not in a full area (SelectPlacement's choice)."""
    rejected = v.get(keys.REJECTED) or set()
    full = v.get(keys.FULL_AREAS) or set()
    return tuple(p for p in (v.get(keys.PLACEMENTS) or {}).get(_obj(v), ())
                 if p.id not in rejected and p.area_id not in full)


def _merge_placements(r: SkillResult, v: Mapping[str, Any]) -> dict[str, Any]:
    return {keys.PLACEMENTS: {**(v.get(keys.PLACEMENTS) or {}), **dict(r.data["placements"])}}


def _segment_goal(v: Mapping[str, Any]) -> SegmentGoal:
    objs = v.get(keys.MISSION_OBJECTS)
    return SegmentGoal(objects=tuple(objs) if objs is not None else None, source_area=v.get(keys.MISSION_SOURCE),
                       count=v.get(keys.MISSION_COUNT))


def _segment_result(r: SkillResult, v: Mapping[str, Any]) -> dict[str, Any]:
    base = r.data.get("base_xy")
    positions = dict(r.data.get("positions") or {})
    return {keys.SCENE_OBJECTS: list(r.data["objects"]), keys.SCENE_SUPPORTS: dict(r.data.get("supports") or {}),
            keys.SCENE_POSITIONS: {o: (float(x), float(y)) for o, (x, y) in positions.items()},
            keys.SCENE_BASE_XY: None if base is None else (float(base[0]), float(base[1]))}


#: what a segment action writes (:func:`_segment_result`)
SEGMENT_WRITES = (keys.SCENE_OBJECTS, keys.SCENE_SUPPORTS, keys.SCENE_POSITIONS, keys.SCENE_BASE_XY)


def _grasp_result(r: SkillResult, v: Mapping[str, Any]) -> dict[str, Any]:
    return {keys.HOLDING: r.data.get("holding", _obj(v)), keys.ORIGIN: r.data.get("world2obj"),
            keys.PERCEIVED: False}


def _perceive_result(r: SkillResult, v: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {keys.PERCEIVED: True, keys.MATCHES_EXPECTED: bool(r.data.get("matches_expected", True))}
    # recognised as another model in the hand: the object's frame changed, so the pick pose is
    # re-expressed in it (measured in tidy-small seed 2: the stale origin, in the cluster's frame,
    # with the model's hand2obj asked the put-back for hand poses with no IK at any of 9 spots)
    if r.data.get("world2obj_origin") is not None:
        out[keys.ORIGIN] = r.data["world2obj_origin"]
    return out


def _area_goal(v: Mapping[str, Any]) -> NavigateGoal:
    p = v[keys.CURRENT_PLACEMENT]
    target = None if p.world2obj is None else tuple(float(x) for x in p.world2obj[:3, 3])
    return NavigateGoal(target=target, area_id=p.area_id, world2obj=p.world2obj)  # type: ignore[arg-type]


def _origin_goal(v: Mapping[str, Any]) -> NavigateGoal:
    origin = v.get(keys.ORIGIN)
    if origin is None:
        raise ValueError("no origin to return to")   # SkillAction turns this into a FAILURE
    o = np.asarray(origin, dtype=np.float64)
    return NavigateGoal(target=(float(o[0, 3]), float(o[1, 3]), float(o[2, 3])))


def _grasp_base_goal(v: Mapping[str, Any]) -> NavigateGoal:
    poses = tuple(v.get(keys.APPROACHED_FROM) or ())
    if not poses:
        raise ValueError("no base pose the object was approached from")   # a FAILURE of the action
    return NavigateGoal(world2base_target=se2_matrix(poses[-1]))


def _put_back_goal(v: Mapping[str, Any]) -> PutBackGoal:
    return PutBackGoal(object_id=str(v[keys.HOLDING]), world2obj_origin=v.get(keys.ORIGIN))


def _set_down_goal(v: Mapping[str, Any]) -> PutBackGoal:
    return PutBackGoal(object_id=str(v[keys.HOLDING]), allow_floor=False, set_down=True)


# ==========================================================================================
# Building blocks
# ==========================================================================================
def _cfg(cfg: TreeConfig | None) -> TreeConfig:
    return cfg if cfg is not None else TreeConfig()


def skill_action(cfg: TreeConfig | None, name: str, skill: str, goal: GoalFn, reads: tuple[str, ...] = (),
                 writes: tuple[str, ...] = (), on_result: ResultFn | None = None, hand: bool = False) -> Behaviour:
    """A :class:`SkillAction` under a :class:`SkillTimeout` of the skill's configured duration."""
    c = _cfg(cfg)
    action = SkillAction(name, skill, goal, reads=reads, writes=writes, on_result=on_result, hand=hand,
                         max_steps=c.skill_max_steps.get(skill))
    return SkillTimeout(f"{name}Timeout", action, c.skill_timeouts_s.get(skill, 300.0), skill=skill)


def create_localise(cfg: TreeConfig | None = None, name: str = "Localise") -> Behaviour:
    """Localise, retried."""
    return py_trees.decorators.Retry(f"Retry{name}", skill_action(cfg, name, "localise", lambda v: LocaliseGoal()),
                                     _cfg(cfg).localise_tries)


def _segment_action(cfg: TreeConfig | None, name: str = "Segment") -> Behaviour:
    return skill_action(cfg, name, "segment", _segment_goal,
                        reads=(keys.MISSION_OBJECTS, keys.MISSION_SOURCE, keys.MISSION_COUNT),
                        writes=SEGMENT_WRITES, on_result=_segment_result)


def _view_goal(v: Mapping[str, Any]) -> NavigateGoal:
    return NavigateGoal(world2base_target=se2_matrix(v[keys.SURVEY_VIEW]))


def _next_view(cfg: TreeConfig | None, name: str, min_gain_cells: int | None = None) -> Behaviour:
    return skill_action(cfg, name, "next_view", lambda v: NextViewGoal(min_gain_cells=min_gain_cells),
                        writes=(keys.SURVEY_VIEW,), on_result=lambda r, v: {keys.SURVEY_VIEW: r.data.get("view")})


def _look_from_view(cfg: TreeConfig | None, name: str, suffix: str = "") -> Behaviour:
    """Drive to :data:`keys.SURVEY_VIEW` (stowed), re-localise there and segment the room again."""
    return Sequence(name, memory=True, children=[
        skill_action(cfg, f"NavigateToView{suffix}", "navigate", _view_goal, reads=(keys.SURVEY_VIEW,), hand=True),
        skill_action(cfg, f"LocaliseAtView{suffix}", "localise", lambda v: LocaliseGoal()),
        _segment_action(cfg, f"SegmentFromView{suffix}")])


def create_survey(cfg: TreeConfig | None = None) -> Behaviour:
    """Look again from up to ``survey_views`` other base poses (next-best views), then SUCCESS.

    Each step asks ``next_view`` where the floor not yet seen closely is best seen from; a view
    it cannot reach is skipped (``next_view`` never offers it again) and does not count as a
    look, up to ``survey_skips`` of them; the survey ends when ``next_view`` has none left (the
    floor is seen well enough), ``survey_views`` looks are taken, the steps are spent, or the
    mission's expected ``count`` of objects is perceived (each view costs 20-30 s of driving
    and sensing, measured in tidy-mini: 2 views added 40-60 s to its ~60 s; a skipped one a
    few ticks: in apt-1 seed 0 at 5fe0245 four views across the cluttered floor, each "no base
    path", ended the survey with 14 of 51 objects perceived).
    """
    c = _cfg(cfg)
    look = Sequence("LookFromView", memory=True, children=[_look_from_view(cfg, "DriveAndSegment"),
                                                           CountSurveyLook("CountSurveyLook")])
    step = Sequence("SurveyStep", memory=True, children=[
        MoreExpected("MoreExpected?"), SurveyLooksLeft("LooksLeft?", c.survey_views), _next_view(cfg, "NextView"),
        CheckFlag("ViewLeft?", keys.SURVEY_VIEW),
        Selector("LookOrSkip", memory=True, children=[look, py_trees.behaviours.Success("SkipView")])])
    return Selector("Survey", memory=True, children=[
        py_trees.decorators.Repeat("SurveyViews", step, num_success=c.survey_views + c.survey_skips),
        py_trees.behaviours.Success("SurveyDone")])


def create_look_between_objects(cfg: TreeConfig | None = None) -> Behaviour:
    """Once ``look_every`` more objects are placed, look from one more view and queue what it shows; always SUCCESS.

    Why: the first survey sees only the floor the base can reach among the objects seen then,
    and the tidy rounds that look again start only once the queue is handled (measured in apt-1
    seed 0 at a3522dd: the survey saw 36 % of the free floor, 25 % reachable; 19 of 51 objects
    were never seen, the 1800 s budget ending with 5 of the 41 queued not attempted). Placing
    objects opens the floor, so between objects ``next_view`` is asked for a view showing at
    least ``look_min_gain_cells`` unseen cells (the mark moves on whether or not one is found,
    so a room seen well enough costs one ``next_view`` call per ``look_every`` placements);
    the objects it shows, and the queued ones, are inferred again and queued afresh, nearest
    first from where the base stands.
    """
    c = _cfg(cfg)
    look = Sequence("LookNow", memory=True, children=[
        LookDue("LookDue?", c.look_every), MarkLook("MarkLook"), NotHolding("HandEmptyNow?"),
        MoreExpected("MoreExpectedNow?"),
        _next_view(cfg, "NextViewNow", c.look_min_gain_cells), CheckFlag("ViewNow?", keys.SURVEY_VIEW),
        _look_from_view(cfg, "DriveAndSegmentNow", "Now"), SeenSinceQueue("SeenSinceQueue?"),
        create_infer_strategy(cfg, unhandled=True), BuildQueue("RebuildQueue", unhandled=True)])
    return Selector("MaybeLookAgain", memory=True, children=[look, py_trees.behaviours.Success("NoLookNow")])


def create_look_at_room(cfg: TreeConfig | None = None) -> Behaviour:
    """Localise, segment the room's areas and objects (mission filters applied), survey the rest."""
    segment = _segment_action(cfg)
    children: list[Behaviour] = [create_localise(cfg),
                                 py_trees.decorators.Retry("RetrySegment", segment, _cfg(cfg).segment_tries)]
    if _cfg(cfg).survey_views > 0:
        children.append(create_survey(cfg))
    return Sequence("LookAtRoom", memory=True, children=children)


def create_infer_strategy(cfg: TreeConfig | None = None, unhandled: bool = False) -> Behaviour:
    """Infer the placements of every perceived object once (``unhandled``: of those with no outcome yet)."""
    name = "InferNewObjects" if unhandled else "InferStrategy"

    def goal(v: Mapping[str, Any]) -> InferStrategyGoal:
        objs = unhandled_objects(v[keys.SCENE_OBJECTS], v.get(keys.OUTCOMES)) if unhandled else v[keys.SCENE_OBJECTS]
        return _infer_goal(tuple(objs), v)

    infer = skill_action(cfg, name, "infer_strategy", goal, reads=(keys.SCENE_OBJECTS, keys.OUTCOMES, *_INFER_READS),
                         writes=(keys.PLACEMENTS,), on_result=_merge_placements)
    return py_trees.decorators.Retry(f"Retry{name}", infer, _cfg(cfg).infer_tries)


def create_navigate(cfg: TreeConfig | None, name: str, goal: GoalFn, reads: tuple[str, ...],
                    guard_holding: bool = False, writes: tuple[str, ...] = (),
                    on_result: ResultFn | None = None) -> Behaviour:
    """Navigate with re-localisation after each failure; ``guard_holding`` stops after a drop."""
    c = _cfg(cfg)
    relocalise = Sequence(f"RelocaliseAfter{name}", memory=True, children=[
        OnFailure(f"{name}Lost?", skills=["navigate"], reasons=_NAV_RECOVERABLE),
        CountRecovery(f"Count{name}Recovery", "relocalise"),
        skill_action(cfg, f"Relocalise{name}", "localise", lambda v: LocaliseGoal()),
        py_trees.behaviours.Failure(f"Retry{name}Now")])
    body: Behaviour = Selector(f"{name}OrRelocalise", memory=True, children=[
        skill_action(cfg, name, "navigate", goal, reads=reads, writes=writes, on_result=on_result, hand=True),
        relocalise])
    if guard_holding:
        body = Sequence(f"{name}IfHolding", memory=True, children=[IsHolding(f"StillHolding{name}?"), body])
    # "unreachable" is the map's and the arm's answer for this goal: the same call gives it again
    return RetryUnless(f"Retry{name}", body, c.navigate_tries, final=(FailureReason.UNREACHABLE,))


def create_acquire(cfg: TreeConfig | None = None) -> Behaviour:
    """Get the current object into the hand: navigate to it, grasp; re-approach and re-grasp on failure."""
    c = _cfg(cfg)

    def nav_goal(v: Mapping[str, Any]) -> NavigateGoal:
        return NavigateGoal(object_id=_obj(v))

    def reapproach_goal(v: Mapping[str, Any]) -> NavigateGoal:
        # not from where the grasp just failed: the same pose gives the same no_ik (measured in
        # office-1: 74 re-grasps, most of them the same failure from the same base pose)
        return NavigateGoal(object_id=_obj(v), avoid=tuple(v.get(keys.APPROACHED_FROM) or ()))

    def approached(r: SkillResult, v: Mapping[str, Any]) -> dict[str, Any]:
        T = r.data.get("goal", r.data.get("world2base"))
        if T is None:
            return {}
        pose = tuple(float(x) for x in se2_of(np.asarray(T, dtype=np.float64)))
        return {keys.APPROACHED_FROM: (*tuple(v.get(keys.APPROACHED_FROM) or ()), pose)}

    grasp = skill_action(cfg, "Grasp", "grasp", _grasp_goal, reads=(keys.CURRENT_OBJECT, keys.MISSION_OBJECTS),
                         writes=(keys.ORIGIN, keys.PERCEIVED), on_result=_grasp_result, hand=True)
    regrasp = Sequence("RegraspRecovery", memory=True, children=[
        # no re-approach once every grasp of the object has failed too often (no_grasp)
        # ... nor once the objects its grasps' approach meets are named (they are tidied first)
        py_trees.decorators.Inverter("GraspsLeft?", Selector("NoGraspNow?", memory=False, children=[
            OnFailure("NoGraspLeft", skills=["grasp"], reasons=[*FINAL_GRASP_REASONS, *FINAL_OF_GRASP["grasp"]]),
            OnFailure("GraspBlocked", skills=["grasp"], blocked=True)])),
        CountRecovery("CountRegrasp", "regrasp"),
        skill_action(cfg, "ReapproachObject", "navigate", reapproach_goal,
                     reads=(keys.CURRENT_OBJECT, keys.APPROACHED_FROM), writes=(keys.APPROACHED_FROM,),
                     on_result=approached, hand=True),
        py_trees.behaviours.Failure("RegraspNow")])
    retry_grasp = RetryUnless("RetryGrasp", Selector("GraspOrRegrasp", memory=True, children=[grasp, regrasp]),
                              c.grasp_tries, final=FINAL_GRASP_REASONS, final_of=FINAL_OF_GRASP,
                              final_when_blocked=("grasp",))
    return Selector("Acquire", memory=True, children=[
        IsHolding("Holding?"),
        Sequence("FetchObject", memory=True, children=[
            create_navigate(cfg, "NavigateToObject", nav_goal, (keys.CURRENT_OBJECT, keys.APPROACHED_FROM),
                            writes=(keys.APPROACHED_FROM,), on_result=approached), retry_grasp])])


def create_perceive_in_hand(cfg: TreeConfig | None = None) -> Behaviour:
    """Perceive the held object once per grasp; re-infer its placement if it is not what was expected.

    The hand found empty (``object_lost``) ends the attempt at once and the hand is known empty
    (:data:`keys.HOLDING`), so the next attempt fetches the object again rather than showing
    the empty hand to the camera (measured in office-2 seed 0 at 5cd73a8: a toy dropped after
    its grasp, six captures "too few points", given up "perception_failed").

    Held and not one of the mission's objects (``not_requested``: the registry, from what is
    known of it after the views) fails the attempt at once; the object is then put back
    (:func:`create_handle_object`'s give-up, recorded "skipped").
    """
    c = _cfg(cfg)
    perceive = skill_action(
        cfg, "PerceiveInHand", "perceive_object",
        lambda v: PerceiveObjectGoal(_obj(v), views=c.perceive_views, requested=_requested(v)),
        reads=(keys.CURRENT_OBJECT, keys.MISSION_OBJECTS),
        writes=(keys.PERCEIVED, keys.MATCHES_EXPECTED, keys.ORIGIN), on_result=_perceive_result, hand=True)
    reinfer = skill_action(cfg, "ReInferHeldObject", "infer_strategy", lambda v: _infer_goal((_obj(v),), v, True),
                           reads=(keys.CURRENT_OBJECT, *_INFER_READS), writes=(keys.PLACEMENTS,),
                           on_result=_merge_placements)
    return Selector("PerceiveOnce", memory=True, children=[
        CheckFlag("Perceived?", keys.PERCEIVED),
        Sequence("PerceiveAndCheck", memory=True, children=[
            # held and not the mission's: no second look (the attempt ends and it is put back);
            # the hand found empty: no second look either (the next attempt fetches it again)
            RetryUnless("RetryPerceive", perceive, c.perceive_tries,
                        final=(FailureReason.NOT_REQUESTED, FailureReason.OBJECT_LOST)),
            Selector("AsExpectedOrReInfer", memory=True, children=[
                CheckFlag("AsExpected?", keys.MATCHES_EXPECTED),
                Sequence("ReInferInHand", memory=True, children=[CountRecovery("CountReInferInHand", "reinfer_in_hand"),
                                                                 reinfer])])])])


def create_deliver(cfg: TreeConfig | None = None) -> Behaviour:
    """Choose a placement, carry the object there, plan, place and verify."""
    c = _cfg(cfg)
    pl = (keys.CURRENT_OBJECT, keys.CURRENT_PLACEMENT)
    plan = skill_action(cfg, "Plan", "plan", lambda v: PlanGoal(_obj(v), v[keys.CURRENT_PLACEMENT]), reads=pl,
                        writes=(keys.TRAJECTORY,), on_result=lambda r, v: {keys.TRAJECTORY: r.data.get("trajectory")})
    retry_plan = CountingRetry("Replan", Sequence("PlanIfHolding", memory=True, children=[
        IsHolding("StillHoldingPlan?"), plan]), c.plan_tries, kind="replan")
    place = skill_action(cfg, "Place", "place",
                         lambda v: PlaceGoal(_obj(v), v[keys.CURRENT_PLACEMENT], v.get(keys.TRAJECTORY)),
                         reads=(*pl, keys.TRAJECTORY), hand=True,
                         on_result=lambda r, v: {keys.HOLDING: r.data.get("holding")})
    verify = skill_action(cfg, "Verify", "verify",
                          lambda v: VerifyGoal(_obj(v), v[keys.CURRENT_PLACEMENT], c.orientation_tolerance_deg),
                          reads=pl)
    # the held object's placements reordered for its grasp (the hand's clearance) before each
    # choice; when the grasp makes none of them (a book held from the top fits no shelf slot),
    # re-infer the held object, searching every allowed area for placements the grasp can make;
    # if that finds none either, carry on with the blocked ones (the planner has the last word)
    # only the placements SelectPlacement may still choose: once the clear ones are rejected
    # (the planner found the arm cannot make them), "none clear" re-infers for the grasp rather
    # than trying the blocked ones, which fail at the place pose (measured in tidy-mini seed 0 at
    # 1ac84c6: the only clear placement of the mug, in a shelf, had no arm IK; then 2 more
    # attempts on blocked ones, each a drive and a failed plan, and the mug was given up)
    rank_action = skill_action(
        cfg, "RankForGrasp", "rank_for_grasp", lambda v: RankForGraspGoal(_obj(v), _selectable(v)),
        reads=(keys.CURRENT_OBJECT, keys.PLACEMENTS, keys.REJECTED, keys.FULL_AREAS), writes=(keys.PLACEMENTS,),
        on_result=_merge_placements)
    reinfer = skill_action(cfg, "ReInferForGrasp", "infer_strategy", lambda v: _infer_goal((_obj(v),), v, True),
                           reads=(keys.CURRENT_OBJECT, *_INFER_READS), writes=(keys.PLACEMENTS,),
                           on_result=_merge_placements)
    rank = Selector("RankOrReInfer", memory=True, children=[
        rank_action,
        Sequence("ReInferForGraspIfNoneClear", memory=True, children=[
            OnFailure("NoneClearForGrasp?", skills=["rank_for_grasp"], reasons=[FailureReason.NO_PLACEMENT]),
            CountRecovery("CountReInferForGrasp", "reinfer_for_grasp"), reinfer]),
        py_trees.behaviours.Success("KeepPlacements")])
    # no base pose reaches the placement: the next-best one at once, without spending an
    # attempt (the object is held; only a base-pose search was made). Any other failure, or
    # no placement left, ends the loop at once and the attempt's recovery takes over
    go = Sequence("ChooseAndGo", memory=True, children=[
        SelectPlacement("SelectPlacement"),
        Selector("GoOrNextPlacement", memory=True, children=[
            create_navigate(cfg, "NavigateToArea", _area_goal, pl, guard_holding=True),
            Sequence("UnreachableNextPlacement", memory=True, children=[
                OnFailure("PlacementUnreachableNow?", skills=["navigate"], reasons=[FailureReason.UNREACHABLE],
                          behaviours=["NavigateToArea"]),
                RejectPlacement("RejectUnreachableNow", c.unreachable_reject_radius),
                CountRecovery("CountUnreachableNow", "next_placement"),
                py_trees.behaviours.Failure("TryNextPlacementNow")])])])
    to_area = RetryUnless("ReachablePlacement", go, c.unreachable_placement_tries,
                          final=tuple(r for r in FailureReason if r is not FailureReason.UNREACHABLE))
    return Sequence("Deliver", memory=True, children=[rank, to_area, retry_plan, place, verify])


def create_attempt_recovery(cfg: TreeConfig | None = None) -> Behaviour:
    """After a failed attempt: re-infer (area full / no placement) or move to the next-best placement."""
    reinfer_rest = skill_action(
        cfg, "ReInferRemaining", "infer_strategy",
        lambda v: _infer_goal((_obj(v), *[o for o in v.get(keys.QUEUE) or [] if o != _obj(v)]), v),
        reads=(keys.CURRENT_OBJECT, keys.QUEUE, *_INFER_READS), writes=(keys.PLACEMENTS,), on_result=_merge_placements)
    reinfer_one = skill_action(cfg, "ReInferObject", "infer_strategy", lambda v: _infer_goal((_obj(v),), v),
                               reads=(keys.CURRENT_OBJECT, *_INFER_READS), writes=(keys.PLACEMENTS,),
                               on_result=_merge_placements)
    return Selector("AttemptRecovery", memory=True, children=[
        Sequence("AreaFullRecovery", memory=True, children=[
            OnFailure("AreaFull?", reasons=[FailureReason.AREA_FULL]), MarkAreaFull("MarkAreaFull"),
            CountRecovery("CountReInferAreaFull", "reinfer"), reinfer_rest,
            BuildQueue("ReorderQueue", remaining=True)]),
        Sequence("NoPlacementRecovery", memory=True, children=[
            OnFailure("NoPlacement?", reasons=[FailureReason.NO_PLACEMENT]),
            CountRecovery("CountReInferNoPlacement", "reinfer"), reinfer_one]),
        Sequence("NextPlacementRecovery", memory=True, children=[
            OnFailure("PlacementFailed?", skills=["plan", "place", "verify"]), RejectPlacement("RejectPlacement"),
            CountRecovery("CountNextPlacement", "next_placement")]),
        # no base pose reaches the placement: the next one (measured in office-1 at c51e965: the
        # same unreachable placement on the drawer unit chosen again on 3 attempts, 9 navigations)
        Sequence("PlacementUnreachableRecovery", memory=True, children=[
            OnFailure("PlacementUnreachable?", skills=["navigate"], reasons=[FailureReason.UNREACHABLE],
                      behaviours=["NavigateToArea"]),
            RejectPlacement("RejectUnreachablePlacement", _cfg(cfg).unreachable_reject_radius),
            CountRecovery("CountUnreachablePlacement", "next_placement")]),
        py_trees.behaviours.Success("NoAttemptRecovery")])


def create_attempt(cfg: TreeConfig | None = None) -> Behaviour:
    """One attempt at the current object; on failure, its recovery, then FAILURE (for the Retry).

    An object the base cannot get to (empty-handed), or whose every grasp meets other objects
    on its approach, goes to the back of the queue instead, those in the way queued first
    (SUCCESS: the object loop moves on; :class:`DeferObject` bounds how often).
    """
    defer = Sequence("DeferUnreachable", memory=True, children=[
        Selector("UnreachableNow?", memory=True, children=[
            OnFailure("ObjectUnreachable?", skills=["navigate"], reasons=[FailureReason.UNREACHABLE],
                      behaviours=["NavigateToObject", "ReapproachObject"]),
            # the grasps' approach meets other objects (named): they are tidied first
            OnFailure("GraspApproachBlocked?", skills=["grasp"], reasons=[FailureReason.COLLISION],
                      behaviours=["Grasp"], blocked=True)]),
        NotHolding("HandEmptyToDefer?"), DeferObject("DeferObject", _cfg(cfg).max_deferrals),
        CountRecovery("CountDefer", "defer")])
    return Selector("Attempt", memory=True, children=[
        Sequence("TryObject", memory=True, children=[
            StartAttempt("StartAttempt"), create_acquire(cfg), create_perceive_in_hand(cfg), create_deliver(cfg),
            RecordOutcome("RecordPlaced", "placed")]),
        defer,
        Sequence("AfterFailedAttempt", memory=True, children=[
            create_attempt_recovery(cfg), py_trees.behaviours.Failure("RetryObject")])])


def create_safe_put_back(cfg: TreeConfig | None = None, name: str = "SafePutBack") -> Behaviour:
    """Never end holding an object: put the held one back (origin, else floor), retried.

    Then the same from a base pose that reaches the origin, then from the grasp's base pose;
    last, set it down straight below the hand (:class:`skills.put_back.PutBackSkill`).
    """

    def put_back_action(action: str, goal: Callable[[Mapping[str, Any]], PutBackGoal] = _put_back_goal,
                        reads: tuple[str, ...] = (keys.HOLDING, keys.ORIGIN)) -> Behaviour:
        return skill_action(cfg, action, "put_back", goal, reads=reads, hand=True,
                            on_result=lambda r, v: {keys.HOLDING: r.data.get("holding")})

    put_back = put_back_action(f"{name}Skill")
    # from where it stands the arm may reach no free spot (the floor in front of the base is
    # under the table it faces: measured in tidy-mini, all 9 spots blocked by the table): then
    # drive back to where the object was picked, which the arm reached once, and put it there
    back = skill_action(cfg, f"{name}ReturnToOrigin", "navigate", _origin_goal, reads=(keys.HOLDING, keys.ORIGIN),
                        hand=True)
    put_back_there = put_back_action(f"{name}AtOrigin")
    # a base pose chosen to reach the origin may still leave the held object's grasp without IK
    # (measured in tidy-small seeds 1 and 2: 9 spots without IK there, the object left held):
    # last, stand exactly where the grasp was made, from where the arm reached that pose
    back_to_grasp = skill_action(cfg, f"{name}ReturnToGraspPose", "navigate", _grasp_base_goal,
                                 reads=(keys.HOLDING, keys.APPROACHED_FROM), hand=True)
    put_back_from_grasp = put_back_action(f"{name}FromGraspPose")
    # the last resort, when no put-back plans and the base cannot drive (the arm has no carry
    # configuration: measured in apt-1 seed 0 at f8a61ac, the mission ended holding a shoe out
    # over a kitchen cabinet): lower it straight down until it touches something and let go
    set_down = put_back_action(f"{name}SetDownHere", _set_down_goal, (keys.HOLDING,))
    return Selector(name, memory=True, children=[
        NotHolding(f"{name}HandEmpty?"),
        py_trees.decorators.Retry(f"Retry{name}", put_back, _cfg(cfg).put_back_tries),
        Sequence(f"{name}FromOrigin", memory=True, children=[back, put_back_there]),
        Sequence(f"{name}FromGrasp", memory=True, children=[back_to_grasp, put_back_from_grasp]),
        set_down])


def create_handle_object(cfg: TreeConfig | None = None) -> Behaviour:
    """Tidy the current object within bounded attempts and time, else give up and put it back."""
    c = _cfg(cfg)
    # another attempt cannot change a no_grasp (the grasp skill remembers every failed grasp)
    # nor a not_requested
    attempts = RetryUnless("ObjectAttempts", create_attempt(cfg), c.max_object_attempts,
                           final=FINAL_GRASP_REASONS, final_of=FINAL_OF_GRASP)
    return Selector("HandleObject", memory=True, children=[
        SkillTimeout("ObjectTimeout", attempts, c.object_timeout_s, skill="object"),
        Sequence("GiveUp", memory=True, children=[RecordOutcome("RecordGiveUp", "gave_up"),
                                                  create_safe_put_back(cfg)])])


def create_object_loop(cfg: TreeConfig | None = None) -> Behaviour:
    """Handle each queued object in turn; SUCCESS once the queue is empty with an empty hand.

    Before each object, with ``look_every`` and ``survey_views``: :func:`create_look_between_objects`.
    """
    c = _cfg(cfg)
    children: list[Behaviour] = [PopNextObject("PopNextObject"), create_handle_object(cfg)]
    if c.look_every > 0 and c.survey_views > 0:
        children.insert(0, create_look_between_objects(cfg))
    each = py_trees.decorators.Repeat("ForEachObject", Sequence("NextObject", memory=True, children=children),
                                      num_success=-1)
    return Selector("TidyObjects", memory=True, children=[
        each, Sequence("AllHandled", memory=True, children=[QueueEmpty("QueueEmpty?"), NotHolding("HandEmpty?")])])


def create_tidy_rounds(cfg: TreeConfig | None = None) -> Behaviour:
    """Survey again and tidy what was seen since, up to ``tidy_rounds`` times; always SUCCESS.

    Why: objects seen first can close off the rest of the room, and tidying them opens it
    (measured in apt-1 seed 0 at 142c1ed: the 14 objects seen first and the dining table left
    15 % of the free floor reachable from the start's corner, and 37 of 51 objects were never
    seen). A round's survey starts from where the base stands, among the objects as they are
    now (``next_view`` offers again a view it could not reach among the old ones); a round
    that sees nothing new ends the rounds.
    """
    c = _cfg(cfg)
    one = Sequence("TidyRound", memory=True, children=[
        ResetSurveyLooks("ResetSurveyLooks"), create_survey(cfg), UnhandledObjects("NewObjects?"),
        create_infer_strategy(cfg, unhandled=True), BuildQueue("BuildRoundQueue", unhandled=True),
        create_object_loop(cfg)])
    return Selector("LookAgain", memory=True, children=[
        py_trees.decorators.Repeat("TidyRounds", one, num_success=c.tidy_rounds),
        py_trees.behaviours.Success("NoMoreRounds")])


def create_root(cfg: TreeConfig | None = None) -> Behaviour:
    """The tidy-room mission: look, infer the strategy, tidy every object in a feasible order; then look again.

    It ends with the hand empty (a final check: no round may leave an object held).
    """
    c = _cfg(cfg)
    children: list[Behaviour] = [InitialiseMission("InitialiseMission"), create_look_at_room(cfg),
                                 create_infer_strategy(cfg), BuildQueue("BuildQueue"), create_object_loop(cfg)]
    if c.tidy_rounds > 0 and c.survey_views > 0:
        children.append(create_tidy_rounds(cfg))
    children.append(NotHolding("EndHandEmpty?"))
    return Sequence("Tidy", memory=True, children=children)


def create_safe_stop(cfg: TreeConfig | None = None) -> Behaviour:
    """What the runner ticks after a halt: put any held object back."""
    return create_safe_put_back(cfg, name="SafeStop")
