"""Script a new task from the skills and the tree's building blocks in a few lines.

    >>> task = Task("put juice in bin").localise().pick("juice-box").place_on("recycle_bin")
    >>> report = task.run(skills)            # a registry of the 10 skills (real or fake)
    >>> report.metrics["placed"]
    1

Each step appends a subtree built by :mod:`executive.tree` (with its recoveries); ``build``
wraps them so that a failed task never ends holding an object (safe put-back, then FAILURE).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import py_trees
from py_trees.composites import Selector, Sequence

from executive import keys
from executive.behaviours import InitialiseMission, RecordOutcome, SetCurrentObject, StartAttempt
from executive.runner import Runner, RunReport
from executive.tree import (
    SEGMENT_WRITES,
    TreeConfig,
    _infer_goal,
    _merge_placements,
    _segment_goal,
    _segment_result,
    create_acquire,
    create_attempt_recovery,
    create_deliver,
    create_localise,
    create_perceive_in_hand,
    create_safe_put_back,
    skill_action,
)

Behaviour = py_trees.behaviour.Behaviour


class Task:
    """A scripted task: a sequence of steps over the current object.

    Args:
        name: the task's name (the root behaviour's name).
        cfg: retry/timeout bounds (default :class:`TreeConfig`).
    """

    def __init__(self, name: str, cfg: TreeConfig | None = None) -> None:
        self.name = name
        self.cfg = cfg if cfg is not None else TreeConfig()
        self.steps: list[Behaviour] = []

    def _add(self, b: Behaviour) -> Task:
        self.steps.append(b)
        return self

    def localise(self) -> Task:
        """Localise the base."""
        return self._add(create_localise(self.cfg, name=f"Localise{len(self.steps)}"))

    def look(self) -> Task:
        """Segment the room (fills the perceived objects)."""
        return self._add(skill_action(self.cfg, f"Look{len(self.steps)}", "segment", _segment_goal,
                                      reads=(keys.MISSION_OBJECTS, keys.MISSION_SOURCE, keys.MISSION_COUNT),
                                      writes=SEGMENT_WRITES, on_result=_segment_result))

    def pick(self, object_id: str) -> Task:
        """Make ``object_id`` current, navigate to it and grasp it (re-grasping on failure)."""
        self._add(SetCurrentObject(f"Select {object_id}", object_id))
        return self._add(create_acquire(self.cfg))

    def perceive(self) -> Task:
        """Perceive the held object (re-infer its placement if it is not what was expected)."""
        return self._add(create_perceive_in_hand(self.cfg))

    def place_on(self, area: str) -> Task:
        """Infer placements of the current object in ``area`` (type or id), then place and verify it.

        Retries up to ``max_object_attempts`` with the next-best placement (re-grasping if it
        had been released).
        """
        infer = skill_action(self.cfg, f"InferOn {area}", "infer_strategy",
                             lambda v: _infer_goal((str(v[keys.CURRENT_OBJECT]),), {**v, keys.MISSION_TARGET: area}),
                             reads=(keys.CURRENT_OBJECT, keys.FULL_AREAS, keys.REJECTED, keys.PLACEMENTS,
                                    keys.MISSION_CONSTRAINTS), writes=(keys.PLACEMENTS,), on_result=_merge_placements)
        attempt = Selector(f"PlaceOn {area}", memory=True, children=[
            Sequence("TryPlace", memory=True, children=[
                StartAttempt("StartAttempt"), create_acquire(self.cfg), create_deliver(self.cfg),
                RecordOutcome("RecordPlaced", "placed")]),
            Sequence("AfterFailedPlace", memory=True, children=[
                create_attempt_recovery(self.cfg), py_trees.behaviours.Failure("RetryPlace")])])
        self._add(infer)
        return self._add(py_trees.decorators.Retry(f"Attempts on {area}", attempt, self.cfg.max_object_attempts))

    def put_back(self) -> Task:
        """Put the held object back where it came from (or on the floor)."""
        return self._add(create_safe_put_back(self.cfg, name=f"PutBack{len(self.steps)}"))

    def then(self, behaviour: Behaviour) -> Task:
        """Append any behaviour (e.g. a custom :class:`executive.behaviours.SkillAction`)."""
        return self._add(behaviour)

    def build(self) -> Behaviour:
        """The task's tree: its steps; on failure, a safe put-back, and FAILURE."""
        body = Sequence("Steps", memory=True, children=[InitialiseMission("InitialiseTask"), *self.steps])
        safe = Sequence("FailSafely", memory=True, children=[
            create_safe_put_back(self.cfg, name="TaskPutBack"), py_trees.behaviours.Failure("TaskFailed")])
        return Selector(self.name, memory=True, children=[body, safe])

    def run(self, skills: Mapping[str, Any], robot: Any = None, max_ticks: int = 10_000) -> RunReport:
        """Build, set up with ``skills`` and run to the end."""
        runner = Runner(self.build(), skills=skills, robot=robot, max_ticks=max_ticks).setup()
        runner.write_mission()
        return runner.run()
