"""Behaviours of the tidy tree: one generic skill action, small conditions and bookkeeping.

Lifecycle (style anchors (b) 1-3): ``__init__`` stores configuration and registers the
blackboard keys (each with READ or WRITE, all from :mod:`executive.keys`); ``setup`` receives
the skill registry; ``initialise`` starts the skill with a goal read from the blackboard;
``update`` polls ``step()`` once and maps the result to a Status; ``terminate`` cancels an
interrupted skill. Behaviours do no work themselves.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Access, Status

from executive import keys
from skills.base import Skill
from skills.goals import Placement
from skills.result import HAND_EMPTY_REASONS, FailureReason, SkillResult, SkillStatus

GoalFn = Callable[[Mapping[str, Any]], Any]
#: (result, values read) -> {key: value} to write on SUCCESS.
ResultFn = Callable[[SkillResult, Mapping[str, Any]], Mapping[str, Any]]

_MISSING = object()


@dataclass(frozen=True)
class FailureRecord:
    """A failure as the recoveries and the report see it."""

    skill: str
    behaviour: str
    reason: FailureReason
    message: str = ""
    object_id: str | None = None
    #: the objects a navigation found in its way (``NavigateSkill``'s ``blockers``)
    blockers: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = asdict(self)
        d["reason"] = self.reason.value
        return d


class _Client:
    """A blackboard client that only knows keys from :mod:`executive.keys`."""

    def __init__(self, owner: py_trees.behaviour.Behaviour, reads: Iterable[str] = (), writes: Iterable[str] = ()):
        self.bb = owner.attach_blackboard_client(name=owner.name)
        writes = tuple(dict.fromkeys(writes))
        for key, access in [(k, Access.READ) for k in reads if k not in writes] + [(k, Access.WRITE) for k in writes]:
            if key not in keys.ALL_KEYS:
                raise KeyError(f"behaviour {owner.name!r}: blackboard key {key!r} is not in executive.keys")
            self.bb.register_key(key=key, access=access)

    def get(self, key: str, default: Any = None) -> Any:
        try:
            return self.bb.get(key)
        except KeyError:
            return default

    def set(self, key: str, value: Any) -> None:
        self.bb.set(key, value, overwrite=True)


def _record_failure(bb: _Client, rec: FailureRecord) -> None:
    bb.set(keys.LAST_FAILURE, rec)
    log = list(bb.get(keys.FAILURE_LOG, []) or [])
    log.append(rec.as_dict())
    bb.set(keys.FAILURE_LOG, log)


_FAILURE_KEYS = (keys.LAST_FAILURE, keys.FAILURE_LOG)


# ==========================================================================================
# The skill action
# ==========================================================================================
class SkillAction(py_trees.behaviour.Behaviour):
    """Drive one skill: start it in ``initialise``, step it once per tick in ``update``.

    Args:
        name: behaviour name (unique in the tree, e.g. "NavigateToObject").
        skill: the skill's registry name (e.g. "navigate").
        goal: ``values -> goal``: builds the goal from the values of ``reads`` (missing keys
            are absent; a KeyError/ValueError becomes an ``invalid_goal`` failure).
        reads: keys read to build the goal.
        writes: keys ``on_result`` may write.
        on_result: ``(result, values) -> {key: value}`` written on SUCCESS.
        hand: the skill may change what the hand holds: follow ``data["holding"]`` and the
            hand-emptying failure reasons into :data:`keys.HOLDING`.
        max_steps: fail with ``timeout`` after this many steps (sim-time budget), None: no limit.
    """

    def __init__(self, name: str, skill: str, goal: GoalFn, reads: Sequence[str] = (), writes: Sequence[str] = (),
                 on_result: ResultFn | None = None, hand: bool = False, max_steps: int | None = None) -> None:
        super().__init__(name=name)
        self.skill_name = skill
        self.goal_fn = goal
        self.reads = tuple(reads)
        self.writes = tuple(writes)
        self.on_result = on_result
        self.hand = hand
        self.max_steps = max_steps
        w = list(self.writes) + list(_FAILURE_KEYS) + ([keys.HOLDING] if hand else [])
        self.bb = _Client(self, reads=[*self.reads, keys.CURRENT_OBJECT], writes=w)
        self.skill: Skill | None = None
        self._active = False
        self._values: dict[str, Any] = {}
        self._steps = 0
        self._goal_error: str | None = None

    def setup(self, **kwargs: Any) -> None:
        """Look the skill up in ``kwargs["skills"]`` (a name -> Skill registry).

        Raises:
            KeyError: if no registry was given or it lacks this skill.
        """
        skills = kwargs.get("skills")
        if skills is None or self.skill_name not in skills:
            raise KeyError(f"behaviour {self.name!r}: setup(skills=...) must provide skill {self.skill_name!r}")
        self.skill = skills[self.skill_name]

    def initialise(self) -> None:
        """Read the goal's inputs and start the skill."""
        if self.skill is None:
            raise RuntimeError(f"behaviour {self.name!r} ticked before setup(skills=...)")
        self._steps = 0
        self._active = False
        self._goal_error = None
        self._values = {k: v for k in self.reads if (v := self.bb.get(k, _MISSING)) is not _MISSING}
        try:
            goal = self.goal_fn(self._values)
        except (KeyError, ValueError, TypeError, AttributeError) as err:
            self._goal_error = f"no goal: {err!r}"
            return
        self.skill.start(goal)
        self._active = True
        self.feedback_message = f"started {self.skill_name}"

    def update(self) -> Status:
        """Step the skill once and map its result."""
        assert self.skill is not None
        if self._goal_error is not None:
            self._fail(SkillResult.failure(FailureReason.INVALID_GOAL, self._goal_error))
            return Status.FAILURE
        result = self.skill.step()
        self._steps += 1
        self.feedback_message = result.message or result.status.value
        if result.status is SkillStatus.RUNNING:
            if self.max_steps is not None and self._steps >= self.max_steps:
                self.skill.cancel()
                self._active = False
                self._fail(SkillResult.failure(FailureReason.TIMEOUT, f"no result after {self._steps} steps"))
                return Status.FAILURE
            return Status.RUNNING
        self._active = False
        if result.status is SkillStatus.SUCCESS:
            if self.hand and "holding" in result.data:
                self.bb.set(keys.HOLDING, result.data["holding"])
            if self.on_result is not None:
                for key, value in self.on_result(result, self._values).items():
                    if key not in self.writes and not (self.hand and key == keys.HOLDING):
                        raise KeyError(f"behaviour {self.name!r} wrote undeclared key {key!r}")
                    self.bb.set(key, value)
            return Status.SUCCESS
        self._fail(result)
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        """Cancel the skill if it is interrupted while running (halt, timeout, priority)."""
        if new_status == Status.INVALID and self._active and self.skill is not None:
            self.skill.cancel()
            self.feedback_message = f"cancelled {self.skill_name}"
        self._active = False

    def _fail(self, result: SkillResult) -> None:
        assert result.reason is not None
        self.feedback_message = f"{result.reason.value}: {result.message}"
        if self.hand and ("holding" in result.data or result.reason in HAND_EMPTY_REASONS):
            self.bb.set(keys.HOLDING, result.data.get("holding"))
        _record_failure(self.bb, FailureRecord(self.skill_name, self.name, result.reason, result.message,
                                               self.bb.get(keys.CURRENT_OBJECT),
                                               tuple(str(b) for b in result.data.get("blockers", ()))))


class SkillTimeout(py_trees.decorators.Timeout):
    """:class:`py_trees.decorators.Timeout` that records a ``timeout`` failure when it fires.

    The timed-out child is stopped (INVALID), so a :class:`SkillAction` below cancels its skill.
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration: float, skill: str = "") -> None:
        super().__init__(name=name, child=child, duration=duration)
        self.skill_name = skill or child.name
        self.bb = _Client(self, reads=[keys.CURRENT_OBJECT], writes=_FAILURE_KEYS)
        self._clock: Any = time.monotonic

    def setup(self, **kwargs: Any) -> None:
        """Measure in the robot's (simulated) time when ``robot`` has a clock, else wall time.

        A wall-clock budget makes a mission's course depend on the machine's speed and load
        (a skill cut off on a busy machine, not on an idle one): with the simulator's clock
        the same seed gives the same run. Compute-bound skills are bounded by their step
        budget (``TreeConfig.skill_max_steps``).
        """
        robot = kwargs.get("robot")
        clock = getattr(robot, "time", None)
        self._clock = clock if callable(clock) else time.monotonic
        super().setup(**kwargs)

    def initialise(self) -> None:  # noqa: D102
        self.finish_time = float(self._clock()) + self.duration

    def update(self) -> Status:
        """Reflect the child; on a timeout (stopping it) record it as the latest failure."""
        now = float(self._clock())
        if self.decorated.status == Status.RUNNING and now > self.finish_time:
            self.feedback_message = "timed out"
            self.decorated.stop(Status.INVALID)
            status = Status.FAILURE
        else:
            self.feedback_message = "running" if self.decorated.status == Status.RUNNING else "child finished"
            status = self.decorated.status
        if self.feedback_message == "timed out":
            _record_failure(self.bb, FailureRecord(self.skill_name, self.name, FailureReason.TIMEOUT,
                                                   f"over {self.duration:g} s", self.bb.get(keys.CURRENT_OBJECT)))
        return status


# ==========================================================================================
# Conditions
# ==========================================================================================
class _Condition(py_trees.behaviour.Behaviour):
    reads: tuple[str, ...] = ()
    #: the check writes its own feedback message (else "yes" / "no")
    own_message: bool = False

    def __init__(self, name: str) -> None:
        super().__init__(name=name)
        self.bb = _Client(self, reads=self.reads)

    def check(self) -> bool:
        raise NotImplementedError

    def update(self) -> Status:
        ok = self.check()
        if not self.own_message:
            self.feedback_message = "yes" if ok else "no"
        return Status.SUCCESS if ok else Status.FAILURE


class IsHolding(_Condition):
    """SUCCESS while the hand holds the current object."""

    reads = (keys.HOLDING, keys.CURRENT_OBJECT)

    def check(self) -> bool:  # noqa: D102
        held = self.bb.get(keys.HOLDING)
        return held is not None and held == self.bb.get(keys.CURRENT_OBJECT)


class NotHolding(_Condition):
    """SUCCESS while the hand is empty."""

    reads = (keys.HOLDING,)

    def check(self) -> bool:  # noqa: D102
        return self.bb.get(keys.HOLDING) is None


class QueueEmpty(_Condition):
    """SUCCESS when no object is left to handle."""

    reads = (keys.QUEUE,)

    def check(self) -> bool:  # noqa: D102
        return not self.bb.get(keys.QUEUE)


class MoreExpected(_Condition):
    """SUCCESS unless the mission says how many objects to expect and that many are perceived."""

    reads = (keys.MISSION_COUNT, keys.SCENE_OBJECTS)

    def check(self) -> bool:  # noqa: D102
        count = self.bb.get(keys.MISSION_COUNT)
        return count is None or len(self.bb.get(keys.SCENE_OBJECTS) or ()) < int(count)


class SurveyLooksLeft(_Condition):
    """SUCCESS while fewer than ``limit`` looks have been taken from survey views."""

    reads = (keys.SURVEY_LOOKS,)

    def __init__(self, name: str, limit: int) -> None:
        super().__init__(name)
        self.limit = limit

    def check(self) -> bool:  # noqa: D102
        return int(self.bb.get(keys.SURVEY_LOOKS, 0) or 0) < self.limit


class CountSurveyLook(py_trees.behaviour.Behaviour):
    """Count one look taken from a survey view; SUCCESS."""

    def __init__(self, name: str = "CountSurveyLook") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, reads=[keys.SURVEY_LOOKS], writes=[keys.SURVEY_LOOKS])

    def update(self) -> Status:  # noqa: D102
        n = int(self.bb.get(keys.SURVEY_LOOKS, 0) or 0) + 1
        self.bb.set(keys.SURVEY_LOOKS, n)
        self.feedback_message = f"look #{n}"
        return Status.SUCCESS


class ResetSurveyLooks(py_trees.behaviour.Behaviour):
    """Set the survey's look count back to 0 (a new round's survey takes its own looks); SUCCESS."""

    def __init__(self, name: str = "ResetSurveyLooks") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, writes=[keys.SURVEY_LOOKS])

    def update(self) -> Status:  # noqa: D102
        self.bb.set(keys.SURVEY_LOOKS, 0)
        return Status.SUCCESS


def unhandled_objects(perceived: Sequence[str] | None, outcomes: Mapping[str, Any] | None) -> list[str]:
    """The perceived objects, in their order, with no outcome recorded yet (seen since the queue was built)."""
    done = outcomes or {}
    return [o for o in (perceived or ()) if o not in done]


class UnhandledObjects(_Condition):
    """SUCCESS when some perceived object has no outcome yet (placed or given up)."""

    reads = (keys.SCENE_OBJECTS, keys.OUTCOMES)
    own_message = True

    def check(self) -> bool:  # noqa: D102
        new = unhandled_objects(self.bb.get(keys.SCENE_OBJECTS), self.bb.get(keys.OUTCOMES))
        self.feedback_message = f"{len(new)} objects not handled yet"
        return bool(new)


class SeenSinceQueue(_Condition):
    """SUCCESS when some perceived object is neither queued nor handled (seen since the queue was built)."""

    reads = (keys.SCENE_OBJECTS, keys.OUTCOMES, keys.QUEUE)
    own_message = True

    def check(self) -> bool:  # noqa: D102
        queued = set(self.bb.get(keys.QUEUE) or ())
        new = [o for o in unhandled_objects(self.bb.get(keys.SCENE_OBJECTS), self.bb.get(keys.OUTCOMES))
               if o not in queued]
        self.feedback_message = f"{len(new)} objects seen since the queue was built"
        return bool(new)


def placed_count(outcomes: Mapping[str, Any] | None) -> int:
    """How many objects the record says were placed."""
    return sum(1 for e in (outcomes or {}).values() if isinstance(e, Mapping) and e.get("status") == "placed")


class LookDue(_Condition):
    """SUCCESS once ``every`` objects have been placed since the loop last looked again (:class:`MarkLook`)."""

    reads = (keys.OUTCOMES, keys.LOOK_MARK)

    def __init__(self, name: str, every: int) -> None:
        if every < 1:
            raise ValueError(f"LookDue: every must be >= 1, got {every}")
        super().__init__(name)
        self.every = every

    def check(self) -> bool:  # noqa: D102
        return placed_count(self.bb.get(keys.OUTCOMES)) - int(self.bb.get(keys.LOOK_MARK, 0) or 0) >= self.every


class MarkLook(py_trees.behaviour.Behaviour):
    """Note how many objects are placed now: the next look between objects waits for ``every`` more; SUCCESS."""

    def __init__(self, name: str = "MarkLook") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, reads=[keys.OUTCOMES], writes=[keys.LOOK_MARK])

    def update(self) -> Status:  # noqa: D102
        n = placed_count(self.bb.get(keys.OUTCOMES))
        self.bb.set(keys.LOOK_MARK, n)
        self.feedback_message = f"{n} placed"
        return Status.SUCCESS


class CheckFlag(py_trees.behaviour.Behaviour):
    """SUCCESS iff the boolean at ``key`` is set and true."""

    def __init__(self, name: str, key: str) -> None:
        super().__init__(name=name)
        self.key = key
        self.bb = _Client(self, reads=[key])

    def update(self) -> Status:  # noqa: D102
        return Status.SUCCESS if self.bb.get(self.key, False) else Status.FAILURE


class OnFailure(py_trees.behaviour.Behaviour):
    """SUCCESS iff the latest failure came from one of ``skills`` with one of ``reasons``.

    Args:
        name: behaviour name.
        skills: skill names (None: any); ``behaviours`` likewise matches behaviour names.
        reasons: failure reasons (None: any).
        blocked: only a failure that names objects in the way (``blockers``).
    """

    def __init__(self, name: str, skills: Iterable[str] | None = None, reasons: Iterable[FailureReason] | None = None,
                 behaviours: Iterable[str] | None = None, blocked: bool = False) -> None:
        super().__init__(name=name)
        self.skills = None if skills is None else frozenset(skills)
        self.reasons = None if reasons is None else frozenset(reasons)
        self.behaviours = None if behaviours is None else frozenset(behaviours)
        self.blocked = blocked
        self.bb = _Client(self, reads=[keys.LAST_FAILURE])

    def update(self) -> Status:  # noqa: D102
        rec: FailureRecord | None = self.bb.get(keys.LAST_FAILURE)
        ok = rec is not None and (self.skills is None or rec.skill in self.skills) \
            and (self.reasons is None or rec.reason in self.reasons) \
            and (self.behaviours is None or rec.behaviour in self.behaviours) \
            and (not self.blocked or bool(rec.blockers))
        self.feedback_message = f"last failure {rec.reason.value if rec else None}"
        return Status.SUCCESS if ok else Status.FAILURE


# ==========================================================================================
# Bookkeeping
# ==========================================================================================
def feasible_order(objects: Sequence[str], place_supports: Mapping[str, str | None],
                   scene_supports: Mapping[str, str | None],
                   travel: TravelPoints | None = None) -> list[str]:
    """An order to tidy ``objects`` in: piles are built bottom first and unpiled top first.

    Constraints between objects in ``objects``: if A's placement rests on B
    (``place_supports[A] == B``), B is placed before A; if A rests on B now
    (``scene_supports[A] == B``), A is picked before B. Ties and cycles keep the input order
    (a cycle's remainder is appended in input order). With ``travel``, ties go instead to the
    object nearest to where the robot will be (greedy: the start, then each chosen object's
    destination), objects without a position last.

    Args:
        objects: the objects, in the preferred order (e.g. the placer's).
        place_supports: object -> object its chosen placement rests on.
        scene_supports: object -> object it rests on in the scene.
        travel: where the robot starts and where each object is and goes, or None.

    Returns:
        The objects reordered.
    """
    index = {o: i for i, o in enumerate(objects)}
    before: dict[str, set[str]] = {o: set() for o in objects}  # o -> objects that must come first
    for a in objects:
        b = place_supports.get(a)
        if b in index and b != a:
            before[a].add(b)
        b = scene_supports.get(a)
        if b in index and b != a:
            before[b].add(a)
    indeg = {o: len(before[o]) for o in objects}
    after: dict[str, list[str]] = {o: [] for o in objects}
    for o, firsts in before.items():
        for f in firsts:
            after[f].append(o)
    ready = {o for o in objects if indeg[o] == 0}
    here = None if travel is None else travel.start
    out: list[str] = []
    while ready:
        o = min(ready, key=lambda c: (_travel_cost(travel, here, c), index[c]))
        ready.discard(o)
        out.append(o)
        if travel is not None:
            here = travel.destinations.get(o, travel.positions.get(o, here))
        for nxt in after[o]:
            indeg[nxt] -= 1
            if indeg[nxt] == 0:
                ready.add(nxt)
    return out + [o for o in objects if o not in set(out)]


@dataclass(frozen=True)
class TravelPoints:
    """World (x, y) points of a tidy's travel: the base's start, each object's place and destination."""

    start: tuple[float, float] | None
    positions: Mapping[str, tuple[float, float]]
    destinations: Mapping[str, tuple[float, float]]


def _travel_cost(travel: TravelPoints | None, here: tuple[float, float] | None, obj: str) -> float:
    """Distance from ``here`` to ``obj`` (0 without travel or a start; inf without its position)."""
    if travel is None or here is None:
        return 0.0
    p = travel.positions.get(obj)
    return float("inf") if p is None else float(np.hypot(p[0] - here[0], p[1] - here[1]))


class InitialiseMission(py_trees.behaviour.Behaviour):
    """Reset the executive's state and record keys (mission keys are the runner's)."""

    _DEFAULTS: Mapping[str, Callable[[], Any]] = {
        keys.HOLDING: lambda: None, keys.ORIGIN: lambda: None, keys.QUEUE: list, keys.PLACEMENTS: dict,
        keys.FULL_AREAS: set, keys.REJECTED: set, keys.OUTCOMES: dict, keys.RECOVERIES: dict,
        keys.FAILURE_LOG: list, keys.LAST_FAILURE: lambda: None, keys.CURRENT_PLACEMENT: lambda: None,
        keys.SURVEY_LOOKS: lambda: 0, keys.LOOK_MARK: lambda: 0,
    }

    def __init__(self, name: str = "InitialiseMission") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, writes=self._DEFAULTS)

    def update(self) -> Status:  # noqa: D102
        for key, make in self._DEFAULTS.items():
            self.bb.set(key, make())
        return Status.SUCCESS


def _tail_of(objs: set[str], scene_supports: Mapping[str, str | None],
             place_supports: Mapping[str, str | None]) -> set[str]:
    """``objs`` with what must wait for them: what they rest on now, what is to be placed on them (transitively)."""
    out, todo = set(objs), list(objs)
    while todo:
        o = todo.pop()
        waits = [scene_supports.get(o), *(a for a, b in place_supports.items() if b == o)]
        for w in waits:
            if w is not None and w not in out:
                out.add(w)
                todo.append(w)
    return out


class BuildQueue(py_trees.behaviour.Behaviour):
    """Order the objects to tidy (:func:`feasible_order`) into :data:`keys.QUEUE`.

    With ``remaining=True`` it reorders the current queue (after a re-inference) instead of
    the perceived objects; with ``unhandled=True`` it queues only the perceived objects with
    no outcome yet (a later tidy round's, or a look between objects'), those deferred before
    (:class:`DeferObject`) last, with what must wait for them (:func:`_tail_of`): what is
    around them is tidied first, as their deferral meant.
    """

    def __init__(self, name: str = "BuildQueue", remaining: bool = False, unhandled: bool = False) -> None:
        super().__init__(name=name)
        if remaining and unhandled:
            raise ValueError("BuildQueue: remaining and unhandled are exclusive")
        self.remaining = remaining
        self.unhandled = unhandled
        self.bb = _Client(self, reads=[keys.SCENE_OBJECTS, keys.SCENE_SUPPORTS, keys.PLACEMENTS, keys.OUTCOMES,
                                       keys.SCENE_POSITIONS, keys.SCENE_BASE_XY, keys.DEFERRED],
                          writes=[keys.QUEUE])

    def update(self) -> Status:  # noqa: D102
        objs = list(self.bb.get(keys.QUEUE if self.remaining else keys.SCENE_OBJECTS, []) or [])
        supports = self.bb.get(keys.SCENE_SUPPORTS, {}) or {}
        if self.unhandled:
            objs = unhandled_objects(objs, self.bb.get(keys.OUTCOMES))
        placements: Mapping[str, list[Placement]] = self.bb.get(keys.PLACEMENTS, {}) or {}
        place_supports = {o: (c[0].support_id if (c := placements.get(o)) else None) for o in objs}
        last = _tail_of({o for o in (self.bb.get(keys.DEFERRED) or {}) if o in objs}, supports,
                        place_supports) if self.unhandled else set()
        # nearest first from where the robot is, then from each object's destination: the driving
        # is most of a tidy's time (apt-1 seed 0 at 3c1da70: navigation 1286 s of 1822 s, 41 objects
        # queued in the order they were seen, 27 never attempted within the budget)
        positions = dict(self.bb.get(keys.SCENE_POSITIONS, {}) or {})
        travel = None
        if positions:
            dest = {o: (float(c[0].world2obj[0, 3]), float(c[0].world2obj[1, 3]))
                    for o in objs if (c := placements.get(o)) and c[0].world2obj is not None}
            travel = TravelPoints(self.bb.get(keys.SCENE_BASE_XY), positions, dest)
        order = feasible_order(objs, place_supports, supports, travel)
        # the deferred (and what waits for them) after the others, each part in the feasible order
        order = [o for o in order if o not in last] + [o for o in order if o in last]
        self.bb.set(keys.QUEUE, order)
        self.feedback_message = f"{len(order)} objects: {', '.join(order[:5])}{'...' if len(order) > 5 else ''}"
        return Status.SUCCESS


_PER_OBJECT_RESET: Mapping[str, Any] = {
    keys.ATTEMPT: 0, keys.LAST_FAILURE: None, keys.CURRENT_PLACEMENT: None, keys.PERCEIVED: False,
    keys.MATCHES_EXPECTED: True, keys.TRAJECTORY: None, keys.APPROACHED_FROM: (),
}


class PopNextObject(py_trees.behaviour.Behaviour):
    """Take the next object off the queue and reset the per-object state; FAILURE when empty."""

    def __init__(self, name: str = "PopNextObject") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, writes=[keys.QUEUE, keys.CURRENT_OBJECT, keys.REJECTED, *_PER_OBJECT_RESET])

    def update(self) -> Status:  # noqa: D102
        queue = list(self.bb.get(keys.QUEUE, []) or [])
        if not queue:
            self.feedback_message = "queue empty"
            return Status.FAILURE
        obj = queue.pop(0)
        self.bb.set(keys.QUEUE, queue)
        self.bb.set(keys.CURRENT_OBJECT, obj)
        self.bb.set(keys.REJECTED, set())
        for key, value in _PER_OBJECT_RESET.items():
            self.bb.set(key, value)
        self.feedback_message = f"next: {obj} ({len(queue)} left)"
        return Status.SUCCESS


class SetCurrentObject(py_trees.behaviour.Behaviour):
    """Make ``object_id`` the current object (scripted tasks) and reset the per-object state."""

    def __init__(self, name: str, object_id: str) -> None:
        super().__init__(name=name)
        self.object_id = object_id
        self.bb = _Client(self, writes=[keys.CURRENT_OBJECT, *_PER_OBJECT_RESET])

    def update(self) -> Status:  # noqa: D102
        self.bb.set(keys.CURRENT_OBJECT, self.object_id)
        for key, value in _PER_OBJECT_RESET.items():
            self.bb.set(key, value)
        return Status.SUCCESS


class StartAttempt(py_trees.behaviour.Behaviour):
    """Count an attempt on the current object."""

    def __init__(self, name: str = "StartAttempt") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, writes=[keys.ATTEMPT])

    def update(self) -> Status:  # noqa: D102
        n = int(self.bb.get(keys.ATTEMPT, 0) or 0) + 1
        self.bb.set(keys.ATTEMPT, n)
        self.feedback_message = f"attempt {n}"
        return Status.SUCCESS


class SelectPlacement(py_trees.behaviour.Behaviour):
    """Choose the best candidate of the current object not rejected and not in a full area.

    FAILURE (recorded as ``no_placement``) when none is left.
    """

    def __init__(self, name: str = "SelectPlacement") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, reads=[keys.CURRENT_OBJECT, keys.PLACEMENTS, keys.REJECTED, keys.FULL_AREAS],
                          writes=[keys.CURRENT_PLACEMENT, *_FAILURE_KEYS])

    def update(self) -> Status:  # noqa: D102
        obj = self.bb.get(keys.CURRENT_OBJECT)
        rejected = self.bb.get(keys.REJECTED, set()) or set()
        full = self.bb.get(keys.FULL_AREAS, set()) or set()
        for cand in (self.bb.get(keys.PLACEMENTS, {}) or {}).get(obj, []):
            if cand.id not in rejected and cand.area_id not in full:
                self.bb.set(keys.CURRENT_PLACEMENT, cand)
                self.feedback_message = f"{cand.id} (score {cand.score:.2f})"
                return Status.SUCCESS
        self.bb.set(keys.CURRENT_PLACEMENT, None)
        _record_failure(self.bb, FailureRecord("select_placement", self.name, FailureReason.NO_PLACEMENT,
                                               f"no candidate left for {obj}", obj))
        self.feedback_message = "no placement left"
        return Status.FAILURE


class RejectPlacement(py_trees.behaviour.Behaviour):
    """Reject the current placement so the next attempt takes the next-best one.

    With ``radius`` > 0 the current object's other candidates on the same area and support
    whose position lies within ``radius`` (m, horizontal) of the rejected one are rejected
    too. Why: the next-best candidate is usually the neighbouring spot, and where no base pose
    reaches a placement (an area's far edge against a wall) none reaches its neighbours either
    (measured in office-1 at d28f7d8: 9 "no free base pose reaches" on table-small's wall side,
    y 1.76-2.04 m, each a full base-pose search).
    """

    def __init__(self, name: str = "RejectPlacement", radius: float = 0.0) -> None:
        super().__init__(name=name)
        if not radius >= 0.0:
            raise ValueError(f"RejectPlacement: radius must be >= 0 m, got {radius}")
        self.radius = radius
        self.bb = _Client(self, reads=[keys.PLACEMENTS], writes=[keys.REJECTED, keys.CURRENT_PLACEMENT])

    def _neighbours(self, cur: Placement) -> set[str]:
        if self.radius <= 0.0 or cur.world2obj is None:
            return set()
        here = np.asarray(cur.world2obj)[:2, 3]
        out = set()
        for cand in (self.bb.get(keys.PLACEMENTS, {}) or {}).get(cur.object_id, []):
            if (cand.area_id == cur.area_id and cand.support_id == cur.support_id and cand.world2obj is not None
                    and float(np.linalg.norm(np.asarray(cand.world2obj)[:2, 3] - here)) <= self.radius):
                out.add(cand.id)
        return out

    def update(self) -> Status:  # noqa: D102
        cur: Placement | None = self.bb.get(keys.CURRENT_PLACEMENT)
        if cur is None:
            return Status.FAILURE
        ids = {cur.id} | self._neighbours(cur)
        self.bb.set(keys.REJECTED, set(self.bb.get(keys.REJECTED, set()) or set()) | ids)
        self.bb.set(keys.CURRENT_PLACEMENT, None)
        extra = f" and {len(ids) - 1} within {self.radius:.2f} m" if len(ids) > 1 else ""
        self.feedback_message = f"rejected {cur.id}{extra}"
        return Status.SUCCESS


class MarkAreaFull(py_trees.behaviour.Behaviour):
    """Mark the current placement's area full (no more placements proposed there)."""

    def __init__(self, name: str = "MarkAreaFull") -> None:
        super().__init__(name=name)
        self.bb = _Client(self, reads=[keys.CURRENT_PLACEMENT], writes=[keys.FULL_AREAS])

    def update(self) -> Status:  # noqa: D102
        cur: Placement | None = self.bb.get(keys.CURRENT_PLACEMENT)
        if cur is None:
            return Status.FAILURE
        self.bb.set(keys.FULL_AREAS, set(self.bb.get(keys.FULL_AREAS, set()) or set()) | {cur.area_id})
        self.feedback_message = f"{cur.area_id} is full"
        return Status.SUCCESS


class DeferObject(py_trees.behaviour.Behaviour):
    """Put the current object at the back of the queue (it is unreachable for now); FAILURE when it may not.

    In a cluttered room an object in the middle is reached once those around it are tidied
    (measured in office-1: 13 of 23 perceived objects unreachable at first, no free base pose
    among the others).  An object is deferred at most ``max_deferrals`` times, and only while
    some other object is still queued (else nothing will change around it).  The queued objects
    the navigation found in its way (the last failure's ``blockers``) move to the front, in the
    queue's order: they are tidied first (measured in office-2 seed 0 at 0f82c5b: the floor's
    objects cut the base off from a quarter of the floor, 7 objects given up unreachable).
    """

    def __init__(self, name: str, max_deferrals: int) -> None:
        super().__init__(name=name)
        self.max_deferrals = max_deferrals
        self.bb = _Client(self, reads=[keys.CURRENT_OBJECT, keys.LAST_FAILURE], writes=[keys.QUEUE, keys.DEFERRED])

    def update(self) -> Status:  # noqa: D102
        obj = self.bb.get(keys.CURRENT_OBJECT)
        queue = list(self.bb.get(keys.QUEUE, []) or [])
        deferred = dict(self.bb.get(keys.DEFERRED, {}) or {})
        n = deferred.get(obj, 0)
        if obj is None or not queue or n >= self.max_deferrals:
            self.feedback_message = f"{obj}: not deferred ({n} times, {len(queue)} queued)"
            return Status.FAILURE
        rec: FailureRecord | None = self.bb.get(keys.LAST_FAILURE)
        ahead = [o for o in queue if rec is not None and o in rec.blockers]
        deferred[obj] = n + 1
        self.bb.set(keys.DEFERRED, deferred)
        self.bb.set(keys.QUEUE, [*ahead, *[o for o in queue if o not in ahead], obj])
        self.feedback_message = f"{obj}: deferred ({n + 1}/{self.max_deferrals}) behind {len(queue)} objects" + (
            f", {', '.join(ahead)} (in the way) first" if ahead else "")
        return Status.SUCCESS


class CountRecovery(py_trees.behaviour.Behaviour):
    """Count one recovery of ``kind`` (e.g. "relocalise", "regrasp", "replan")."""

    def __init__(self, name: str, kind: str) -> None:
        super().__init__(name=name)
        self.kind = kind
        self.bb = _Client(self, writes=[keys.RECOVERIES])

    def update(self) -> Status:  # noqa: D102
        rec = dict(self.bb.get(keys.RECOVERIES, {}) or {})
        rec[self.kind] = rec.get(self.kind, 0) + 1
        self.bb.set(keys.RECOVERIES, rec)
        self.feedback_message = f"{self.kind} #{rec[self.kind]}"
        return Status.SUCCESS


class RecordOutcome(py_trees.behaviour.Behaviour):
    """Record what became of the current object: "placed" or "gave_up" (with the reason why).

    A give-up for ``not_requested`` (the object is not one the mission asks for) is recorded
    "skipped".
    """

    def __init__(self, name: str, status: str) -> None:
        super().__init__(name=name)
        if status not in ("placed", "gave_up"):
            raise ValueError(f"RecordOutcome: status must be 'placed' or 'gave_up', got {status!r}")
        self.outcome = status
        self.bb = _Client(self, reads=[keys.CURRENT_OBJECT, keys.CURRENT_PLACEMENT, keys.ATTEMPT, keys.LAST_FAILURE],
                          writes=[keys.OUTCOMES])

    def update(self) -> Status:  # noqa: D102
        obj = self.bb.get(keys.CURRENT_OBJECT)
        cur: Placement | None = self.bb.get(keys.CURRENT_PLACEMENT)
        rec: FailureRecord | None = self.bb.get(keys.LAST_FAILURE)
        entry: dict[str, Any] = {"object": obj, "status": self.outcome, "attempts": int(self.bb.get(keys.ATTEMPT, 0)),
                                 "placement": cur.id if cur is not None and self.outcome == "placed" else None,
                                 "area": cur.area_id if cur is not None and self.outcome == "placed" else None}
        if self.outcome == "gave_up":
            entry["reason"] = rec.reason.value if rec is not None else "unknown"
            entry["skill"] = rec.skill if rec is not None else None
            entry["message"] = rec.message if rec is not None else ""
            if rec is not None and rec.reason == FailureReason.NOT_REQUESTED:
                entry["status"] = "skipped"   # not the mission's to move: no failure
        outcomes = dict(self.bb.get(keys.OUTCOMES, {}) or {})
        outcomes[obj] = entry
        self.bb.set(keys.OUTCOMES, outcomes)
        self.feedback_message = f"{obj}: {entry['status']}" + (f" ({entry['reason']})" if "reason" in entry else "")
        return Status.SUCCESS


class CountingRetry(py_trees.decorators.Retry):
    """:class:`py_trees.decorators.Retry` that counts each re-run as a recovery of ``kind``."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, num_failures: int, kind: str) -> None:
        super().__init__(name=name, child=child, num_failures=num_failures)
        self.kind = kind
        self.bb = _Client(self, writes=[keys.RECOVERIES])

    def update(self) -> Status:
        """Reflect Retry; count a recovery when the child will run again."""
        status = super().update()
        if status == Status.RUNNING and self.decorated.status == Status.FAILURE:
            rec = dict(self.bb.get(keys.RECOVERIES, {}) or {})
            rec[self.kind] = rec.get(self.kind, 0) + 1
            self.bb.set(keys.RECOVERIES, rec)
        return status


class RetryUnless(py_trees.decorators.Retry):
    """:class:`py_trees.decorators.Retry` that stops at once after a failure no retry can change.

    When the child fails and the latest failure (``LAST_FAILURE``) has one of ``final``
    reasons, the decorator fails without re-running it. Why: a navigation that found no free
    base pose for a point fails the same way from the same place on the same map (measured in
    office-1 at c51e965: 3 identical "no free base pose reaches" per delivery, 51 in all, each
    costing up to 40 failing IK tests).
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, num_failures: int,
                 final: Iterable[FailureReason],
                 final_of: Mapping[str, Iterable[FailureReason]] | None = None,
                 final_when_blocked: Iterable[str] = ()) -> None:
        """Store the final reasons.

        ``final``: reasons final from any skill; ``final_of``: skill name -> reasons final from
        it only; ``final_when_blocked``: skills whose failures naming objects in the way
        (``blockers``) are final (another try meets the same objects: tidying them first is the
        way on).
        """
        super().__init__(name=name, child=child, num_failures=num_failures)
        self.final = frozenset(final)
        self.final_of = {k: frozenset(v) for k, v in (final_of or {}).items()}
        self.final_when_blocked = frozenset(final_when_blocked)
        self.bb = _Client(self, reads=[keys.LAST_FAILURE])

    def update(self) -> Status:
        """Reflect Retry, except FAILURE at once after a final failure."""
        if self.decorated.status == Status.FAILURE:
            rec: FailureRecord | None = self.bb.get(keys.LAST_FAILURE)
            if rec is not None and (rec.reason in self.final or rec.reason in self.final_of.get(rec.skill, ())
                                    or (rec.blockers and rec.skill in self.final_when_blocked)):
                self.feedback_message = f"not retried: {rec.reason.value}" + (
                    f" ({', '.join(rec.blockers)} in the way)" if rec.blockers else "")
                return Status.FAILURE
        return super().update()
