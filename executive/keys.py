"""Every blackboard key of the executive, with who writes and who reads it.

All keys live under ``/tidy``; behaviours register each one they touch with READ or WRITE
access (:func:`executive.behaviours` never uses a key not listed in :data:`ALL_KEYS`).
Writers/readers name behaviour classes of :mod:`executive.behaviours` and the runner.
"""

from __future__ import annotations

NAMESPACE = "/tidy"

# -- the mission (written once by the runner before the first tick) -------------------------
#: tuple[str, ...] | None: objects to tidy (ids, model names or categories), None: all.
#: Writer: Runner (write_mission). Readers: SkillAction "Segment".
MISSION_OBJECTS = "/tidy/mission/objects"
#: dict[str, str]: {category: area_type} constraints. Writer: Runner. Readers: SkillAction infer_strategy.
MISSION_CONSTRAINTS = "/tidy/mission/constraints"
#: str | None: every object goes to this area. Writer: Runner. Readers: SkillAction infer_strategy.
MISSION_TARGET = "/tidy/mission/target"
#: str | None: only objects from this area. Writer: Runner. Readers: SkillAction "Segment".
MISSION_SOURCE = "/tidy/mission/source"
#: int | None: how many objects are expected. Writer: Runner. Readers: SkillAction "Segment", MoreExpected
#: (the survey stops once that many are perceived).
MISSION_COUNT = "/tidy/mission/count"

# -- the scene and the strategy --------------------------------------------------------------
#: list[str]: perceived objects to tidy (every sweep's so far). Writer: SkillAction "Segment".
#: Readers: SkillActions "InferStrategy" and "InferNewObjects", BuildQueue, "NewObjects?".
SCENE_OBJECTS = "/tidy/scene/objects"
#: dict[str, str | None]: object -> object it rests on now (piles). Writer: "Segment". Readers: BuildQueue.
SCENE_SUPPORTS = "/tidy/scene/supports"
#: dict[str, tuple[float, float]]: where each perceived object was believed to be (world x, y)
#: at the last sweep. Writer: "Segment". Readers: BuildQueue (the order of travel).
SCENE_POSITIONS = "/tidy/scene/positions"
#: tuple[float, float] | None: where the base stood (world x, y) at the last sweep. Writer:
#: "Segment". Readers: BuildQueue (where the travel starts).
SCENE_BASE_XY = "/tidy/scene/base_xy"
#: tuple[float, float, float] | None: the base pose (x, y, yaw) to survey the room from next,
#: None when the survey is done. Writer: SkillAction "NextView". Readers: "ViewLeft?", "NavigateToView".
SURVEY_VIEW = "/tidy/scene/survey_view"
#: int: looks taken from survey views (a view the robot could not drive to is not one).
#: Writers: InitialiseMission and ResetSurveyLooks (each tidy round's survey), CountSurveyLook.
#: Readers: "LooksLeft?".
SURVEY_LOOKS = "/tidy/scene/survey_looks"
#: int: objects placed when the object loop last looked again between objects (or found no
#: view worth it). Writers: InitialiseMission, MarkLook. Readers: "LookDue?".
LOOK_MARK = "/tidy/scene/look_mark"
#: dict[str, list[Placement]]: ranked candidates per object. Writers: SkillActions on
#: infer_strategy (merge). Readers: BuildQueue, SelectPlacement.
PLACEMENTS = "/tidy/strategy/placements"
#: set[str]: areas found full. Writer: MarkAreaFull. Readers: SelectPlacement, infer_strategy actions.
FULL_AREAS = "/tidy/strategy/full_areas"
#: set[str]: rejected placement ids. Writers: StartObject (reset), RejectPlacement. Readers:
#: SelectPlacement, infer_strategy actions.
REJECTED = "/tidy/strategy/rejected"

# -- the object loop -------------------------------------------------------------------------
#: list[str]: objects still to handle, in feasible order. Writers: BuildQueue, PopNextObject.
#: Readers: QueueEmpty, SkillAction "ReInferRemaining".
QUEUE = "/tidy/queue"
#: str: the object being handled. Writers: PopNextObject, SetCurrentObject. Readers: most actions.
CURRENT_OBJECT = "/tidy/current/object"
#: Placement | None: the chosen placement. Writers: StartObject (reset), SelectPlacement.
#: Readers: plan/place/verify actions, RejectPlacement, MarkAreaFull.
CURRENT_PLACEMENT = "/tidy/current/placement"
#: int: attempts on the current object so far. Writers: StartObject, StartAttempt. Readers: RecordOutcome.
ATTEMPT = "/tidy/current/attempt"
#: object | None: opaque trajectory from ``plan``. Writer: SkillAction "Plan". Readers: SkillAction "Place".
TRAJECTORY = "/tidy/current/trajectory"
#: bool: the held object has been perceived and matches. Writers: StartObject, SkillAction
#: "PerceiveInHand", grasp actions (reset). Readers: condition "Perceived?".
PERCEIVED = "/tidy/current/perceived"
#: tuple[(x, y, yaw), ...]: base poses the current object was approached from. Writers:
#: StartObject (reset), SkillActions "NavigateToObject"/"ReapproachObject". Readers: "ReapproachObject".
APPROACHED_FROM = "/tidy/current/approached_from"
#: bool: the perceived object matches what was expected. Writer: "PerceiveInHand". Readers: "AsExpected?".
MATCHES_EXPECTED = "/tidy/current/matches_expected"
#: FailureRecord | None: the latest failure. Writers: every SkillAction, SkillTimeout,
#: SelectPlacement, StartObject (reset). Readers: OnFailure, RecordOutcome.
LAST_FAILURE = "/tidy/current/last_failure"

# -- the robot --------------------------------------------------------------------------------
#: str | None: the object in the hand. Writers: SkillActions of grasp/place/put_back/navigate
#: (and any failure that empties the hand). Readers: IsHolding, NotHolding, SafePutBack, Runner.
HOLDING = "/tidy/robot/holding"
#: (4, 4) | None: where the held object was picked from, in its current model's frame. Writers: SkillAction
#: "Grasp", SkillAction "PerceiveInHand" (re-framed when the object is recognised as another model). Readers:
#: put_back actions.
ORIGIN = "/tidy/robot/origin"

# -- the record ------------------------------------------------------------------------------
#: dict[str, dict]: per-object outcome {status, reason, attempts, placement, message}.
#: Writers: RecordOutcome. Readers: Runner (metrics); "NewObjects?", "SeenSinceQueue?",
#: "InferNewObjects", BuildQueue (a tidy round's objects are those without one), "LookDue?" and MarkLook.
OUTCOMES = "/tidy/record/outcomes"
#: dict[str, int]: recoveries by kind. Writer: CountRecovery. Readers: Runner.
RECOVERIES = "/tidy/record/recoveries"
#: dict[str, int]: how many times each object was put back in the queue, unreachable for now.
#: Writer: DeferObject. Readers: DeferObject.
DEFERRED = "/tidy/record/deferred"
#: list[dict]: every skill failure {skill, behaviour, object, reason, message}. Writers: every
#: SkillAction, SkillTimeout. Readers: Runner.
FAILURE_LOG = "/tidy/record/failure_log"

ALL_KEYS: frozenset[str] = frozenset(
    v for k, v in dict(globals()).items() if k.isupper() and isinstance(v, str) and v.startswith(NAMESPACE + "/")
)
