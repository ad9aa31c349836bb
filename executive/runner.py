"""Stewardship of a tidy tree: setup with the skills, a bounded tick loop, halts, the record.

``Runner(root, skills=...)`` sets the tree up (``setup(skills=..., robot=...)`` reaches every
behaviour), writes the mission onto the blackboard, ticks until the root finishes or the
tick/time budget runs out, and on a halt stops the tree (running skills are cancelled) and
ticks a safe-stop tree that puts any held object back. :class:`EventLog` records every
behaviour status change, JSON-serialisable, enough to replay what happened.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Access, Status

from executive import keys
from executive.mission import TaskMission, TidyRoomMission, mission_request
from executive.profile import SkillProfile
from executive.tree import create_root, create_safe_stop

Behaviour = py_trees.behaviour.Behaviour


class EventLog(py_trees.visitors.VisitorBase):
    """Visits the whole tree after each tick and logs every status change.

    Also a behaviour that finished again with another outcome message since it was last seen
    (SUCCESS again, within the ticks between two visits): a placement selected again after one
    was rejected was otherwise missing from the log (the next one's id appeared only when the
    node was reset, measured in office-2 at 22c5e2e).

    Attributes:
        events: ``[{"tick", "behaviour", "type", "from", "to", "feedback"}]``, in order.
    """

    def __init__(self) -> None:
        super().__init__(full=True)
        self.tick = 0
        self.events: list[dict[str, Any]] = []
        self._last: dict[Any, str] = {}
        self._said: dict[Any, str] = {}   # the last finished outcome's message

    def initialise(self) -> None:
        """A new tick begins."""
        self.tick += 1

    def run(self, behaviour: Behaviour) -> None:
        """Log ``behaviour`` if its status changed since it was last seen."""
        before = self._last.get(behaviour.id, Status.INVALID.value)
        now = behaviour.status.value
        said = str(behaviour.feedback_message)
        finished = behaviour.status in (Status.SUCCESS, Status.FAILURE)
        if now != before or (finished and said != self._said.get(behaviour.id)):
            self.events.append({"tick": self.tick, "behaviour": behaviour.name, "type": type(behaviour).__name__,
                                "from": before, "to": now, "feedback": said})
            self._last[behaviour.id] = now
        if finished:
            self._said[behaviour.id] = said

    def sweep(self, root: Behaviour) -> None:
        """Visit every node now (after a stop outside a tick)."""
        for node in root.iterate():
            self.run(node)


@dataclass
class RunReport:
    """What a run did.

    Attributes:
        status: the root's final status ("SUCCESS", "FAILURE", "RUNNING" if halted, ...).
        ticks: ticks of the mission tree.
        halted: why the run was halted (None if the tree finished).
        metrics: see :meth:`Runner.metrics`.
        events: the :class:`EventLog` events (mission tree, then safe stop).
    """

    status: str
    ticks: int
    halted: str | None
    metrics: dict[str, Any]
    events: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> str:
        """JSON text of the whole report."""
        return json.dumps({"status": self.status, "ticks": self.ticks, "halted": self.halted,
                           "metrics": self.metrics, "events": self.events}, indent=1, default=str)


_MISSION_KEYS = (keys.MISSION_OBJECTS, keys.MISSION_CONSTRAINTS, keys.MISSION_TARGET, keys.MISSION_SOURCE,
                 keys.MISSION_COUNT)
_RECORD_KEYS = (keys.SCENE_OBJECTS, keys.OUTCOMES, keys.RECOVERIES, keys.FAILURE_LOG, keys.HOLDING, keys.QUEUE,
                keys.CURRENT_OBJECT)


class Runner:
    """Set up, tick and stop a tree; collect metrics.

    Args:
        root: the mission tree (e.g. :func:`executive.tree.create_root`).
        skills: name -> Skill registry given to every behaviour's ``setup``.
        robot: passed to ``setup`` too (behaviours may ignore it).
        max_ticks: tick budget; the run is halted when it is used up.
        time_budget_s: wall-time budget (None: none); the run is halted when it is used up.
            Where it halts depends on the machine: the event log replays only up to there.
        sim_budget_s: simulated-time budget (None: none), read from ``sim_clock`` before each
            tick; a halt by it is the same on every machine (same seed, same ticks).
        sim_clock: simulated seconds (the robot's ``time``); required with ``sim_budget_s``.
        safe_stop: tree ticked after a halt (default :func:`executive.tree.create_safe_stop`).
        max_safe_ticks: tick budget of the safe stop.
        clock: monotonic seconds (injectable for tests).
        post_tick: called with the runner after each tick (progress bar, live view).
    """

    def __init__(self, root: Behaviour, *, skills: Mapping[str, Any], robot: Any = None, max_ticks: int = 100_000,
                 time_budget_s: float | None = None, safe_stop: Behaviour | None = None, max_safe_ticks: int = 10_000,
                 clock: Callable[[], float] = time.monotonic,
                 post_tick: Callable[[Runner], None] | None = None, sim_budget_s: float | None = None,
                 sim_clock: Callable[[], float] | None = None) -> None:
        if sim_budget_s is not None and sim_clock is None:
            raise ValueError("Runner: sim_budget_s needs a sim_clock (the robot's simulated time)")
        self.sim_budget_s = sim_budget_s
        self.sim_clock = sim_clock
        self._sim0: float | None = None
        self.root = root
        # the tree gets the timed skills; the profile has its own wall clock so an injected
        # ``clock`` (a test's scripted budget) is read only by the budget
        robot_time = getattr(robot, "time", None)
        self.profile = SkillProfile(skills, sim_clock=sim_clock or (robot_time if callable(robot_time) else None))
        self.skills: Mapping[str, Any] = self.profile.skills
        self.robot = robot
        self.max_ticks = max_ticks
        self.time_budget_s = time_budget_s
        self.safe_stop = safe_stop if safe_stop is not None else create_safe_stop()
        self.max_safe_ticks = max_safe_ticks
        self.clock = clock
        self.post_tick = post_tick
        self.tree = py_trees.trees.BehaviourTree(root)
        self.log = EventLog()
        self.tree.add_visitor(self.log)
        self.ticks = 0
        self.halted: str | None = None
        self._t0: float | None = None
        self._wall = 0.0
        self.bb = py_trees.blackboard.Client(name="Runner")
        for key in _MISSION_KEYS:
            self.bb.register_key(key=key, access=Access.WRITE)
        for key in _RECORD_KEYS:
            self.bb.register_key(key=key, access=Access.READ)

    # -- lifecycle ------------------------------------------------------------------------
    def setup(self, timeout: float = 15.0) -> Runner:
        """Call ``setup(skills=..., robot=...)`` on every behaviour of both trees; returns self."""
        self.tree.setup(timeout=timeout, skills=self.skills, robot=self.robot)
        py_trees.trees.setup(self.safe_stop, timeout=timeout, skills=self.skills, robot=self.robot)
        return self

    def write_mission(self, objects: Any = None, constraints: Mapping[str, str] | None = None,
                      target: str | None = None, source: str | None = None, count: int | None = None) -> None:
        """Put the mission's request on the blackboard (see :func:`executive.mission.mission_request`)."""
        self.bb.set(keys.MISSION_OBJECTS, None if objects is None else tuple(objects), overwrite=True)
        self.bb.set(keys.MISSION_CONSTRAINTS, dict(constraints or {}), overwrite=True)
        self.bb.set(keys.MISSION_TARGET, target, overwrite=True)
        self.bb.set(keys.MISSION_SOURCE, source, overwrite=True)
        self.bb.set(keys.MISSION_COUNT, count, overwrite=True)

    def tick(self) -> Status:
        """Tick the mission tree once."""
        if self._t0 is None:
            self._t0 = self.clock()
        if self._sim0 is None and self.sim_clock is not None:
            self._sim0 = self.sim_clock()
        self.tree.tick()
        self.ticks += 1
        self._wall = self.clock() - self._t0
        if self.post_tick is not None:
            self.post_tick(self)
        return self.root.status

    def run(self) -> RunReport:
        """Tick until the root finishes or a budget runs out (then :meth:`halt`)."""
        while self.root.status not in (Status.SUCCESS, Status.FAILURE):
            if self.ticks >= self.max_ticks:
                self.halt(f"tick budget of {self.max_ticks} used up")
                break
            if self.sim_budget_s is not None and self._sim0 is not None and self.sim_clock is not None \
                    and self.sim_clock() - self._sim0 >= self.sim_budget_s:
                self.halt(f"simulated-time budget of {self.sim_budget_s:g} s used up")
                break
            if self.time_budget_s is not None and self._t0 is not None and self._wall >= self.time_budget_s:
                self.halt(f"time budget of {self.time_budget_s:g} s used up (wall clock: not replayable past "
                          f"tick {self.ticks})")
                break
            self.tick()
        return self.report()

    def halt(self, reason: str = "halted") -> None:
        """Stop the mission tree (cancelling running skills) and put any held object back."""
        self.halted = reason
        final = self.root.status
        self.root.stop(Status.INVALID)
        self.log.sweep(self.root)
        self.root.status = final  # keep what it was doing for the report (stop() leaves INVALID)
        if self._get(keys.HOLDING) is None:
            return
        log = EventLog()
        log.tick = self.log.tick
        for _ in range(self.max_safe_ticks):
            self.safe_stop.tick_once()
            log.initialise()
            log.sweep(self.safe_stop)
            if self.safe_stop.status in (Status.SUCCESS, Status.FAILURE):
                break
        self.log.events.extend(log.events)

    # -- results --------------------------------------------------------------------------
    def _get(self, key: str, default: Any = None) -> Any:
        try:
            return self.bb.get(key)
        except KeyError:
            return default

    def metrics(self) -> dict[str, Any]:
        """The run's record.

        Returns:
            ``{"status", "objects", "placed", "gave_up", "skipped" (not the mission's objects),
            "not_attempted", "recoveries", "recoveries_by_kind", "failures" (give-up reasons: n), "skill_failures"
            (every skill failure reason: n), "holding_at_end", "ticks", "wall_seconds",
            "halted", "skill_time" (skill: :class:`executive.profile.SkillTime` totals), "per_object"}``;
            the CLI adds the world's scores (St, Co, ...).
        """
        outcomes: dict[str, dict[str, Any]] = dict(self._get(keys.OUTCOMES, {}) or {})
        objects = list(self._get(keys.SCENE_OBJECTS, []) or [])
        # and those a later survey left out (recognised as none of the mission's objects)
        objects += [o for o in outcomes if o not in objects]
        per_object = []
        current = self._get(keys.CURRENT_OBJECT)
        for obj in objects:
            if obj in outcomes:
                per_object.append(dict(outcomes[obj]))
            else:
                status = "halted" if self.halted and obj == current else "not_attempted"
                per_object.append({"object": obj, "status": status, "attempts": 0, "placement": None, "area": None})
        recoveries = dict(self._get(keys.RECOVERIES, {}) or {})
        log = list(self._get(keys.FAILURE_LOG, []) or [])
        return {
            "status": self.root.status.name, "objects": len(objects),
            "placed": sum(o["status"] == "placed" for o in per_object),
            "gave_up": sum(o["status"] == "gave_up" for o in per_object),
            "skipped": sum(o["status"] == "skipped" for o in per_object),
            "not_attempted": sum(o["status"] in ("not_attempted", "halted") for o in per_object),
            "recoveries": sum(recoveries.values()), "recoveries_by_kind": recoveries,
            "failures": dict(Counter(o["reason"] for o in per_object if o["status"] == "gave_up")),
            "skill_failures": dict(Counter(r["reason"] for r in log)),
            "holding_at_end": self._get(keys.HOLDING), "ticks": self.ticks, "wall_seconds": round(self._wall, 3),
            "halted": self.halted, "skill_time": self.profile.as_dict(), "per_object": per_object,
        }

    def report(self) -> RunReport:
        """The :class:`RunReport` so far."""
        return RunReport(self.root.status.name, self.ticks, self.halted, self.metrics(), list(self.log.events))


def mission_runner(mission: TidyRoomMission | TaskMission, skills: Mapping[str, Any], robot: Any = None,
                   post_tick: Callable[[Runner], None] | None = None) -> Runner:
    """A set-up runner for a mission: its tree config, time budget and request on the blackboard.

    Build the skills with :func:`executive.mission.fault_injector` of the mission to rehearse
    its scripted faults.
    """
    sim_clock = getattr(robot, "time", None) if mission.sim_budget_s is not None else None
    if mission.sim_budget_s is not None and sim_clock is None:
        raise ValueError("mission: sim_budget_s needs a robot with a simulated clock")
    runner = Runner(create_root(mission.tree), skills=skills, robot=robot, time_budget_s=mission.time_budget_s,
                    safe_stop=create_safe_stop(mission.tree), post_tick=post_tick,
                    sim_budget_s=mission.sim_budget_s, sim_clock=sim_clock).setup()
    runner.write_mission(**mission_request(mission).as_kwargs())
    return runner
