"""Scripted skills for tests: queued outcomes over N steps, with call counters.

:class:`FakeSkill` plays a script of outcomes, one per ``start``; :func:`make_fake_skills`
builds a full registry (every name in :data:`skills.goals.SKILL_NAMES`) whose successes carry
the data each skill's contract promises, over a tiny :class:`FakeWorld` that tracks what the
hand holds independently of the executive's blackboard.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from skills.base import FaultInjector, SkillBase
from skills.goals import GOAL_TYPES, InferStrategyGoal, Placement
from skills.result import HAND_EMPTY_REASONS, FailureReason, SkillResult, SkillStatus

#: A script entry: a final result, a failure reason (or its value), "success", or
#: (entry, steps) to override how many steps that attempt takes.
Outcome = SkillResult | FailureReason | str | tuple[Any, int]


def _to_result(entry: SkillResult | FailureReason | str) -> SkillResult:
    if isinstance(entry, SkillResult):
        if not entry.done:
            raise ValueError("a scripted outcome must be SUCCESS or FAILURE, not RUNNING")
        return entry
    if entry == "success":
        return SkillResult.success()
    return SkillResult.failure(FailureReason(entry))


class FakeSkill(SkillBase):
    """A skill that returns queued outcomes, each after ``steps`` RUNNING steps.

    Args:
        name: registry name.
        script: outcomes of the 1st, 2nd, ... start; after it runs out, ``default``.
        steps: steps per attempt (the last one returns the outcome), >= 1.
        default: outcome once the script is exhausted (default SUCCESS).
        data_fn: ``goal -> dict`` merged under the data of SUCCESS outcomes.
        on_done: ``(goal, final result) -> None`` called when an attempt ends (not on cancel).
        goal_type: the accepted goal type (default :data:`GOAL_TYPES` of ``name``, else any).
        injector: shared fault script.

    Attributes:
        starts, step_calls, cancel_calls, cancels: call counters (``cancels`` counts the
            cancels that stopped a running attempt).
        goals: every goal started, in order.
        results: every final result, in order.
    """

    def __init__(self, name: str, script: Iterable[Outcome] = (), steps: int = 1,
                 default: SkillResult | FailureReason | str = "success",
                 data_fn: Callable[[Any], Mapping[str, Any]] | None = None,
                 on_done: Callable[[Any, SkillResult], None] | None = None,
                 goal_type: type | None = None, injector: FaultInjector | None = None) -> None:
        super().__init__(injector)
        if steps < 1:
            raise ValueError(f"FakeSkill({name}): steps must be >= 1, got {steps}")
        self.name = name
        self.goal_type = goal_type if goal_type is not None else GOAL_TYPES.get(name)
        self.script: list[Outcome] = list(script)
        self.default_steps = steps
        self.default = default
        self.data_fn = data_fn
        self.on_done = on_done
        self.starts = 0
        self.step_calls = 0
        self.cancel_calls = 0
        self.cancels = 0
        self.goals: list[Any] = []
        self.results: list[SkillResult] = []
        self._outcome: SkillResult = SkillResult.success()
        self._n_steps = steps

    def push(self, *outcomes: Outcome) -> FakeSkill:
        """Append outcomes to the script; returns self."""
        self.script.extend(outcomes)
        return self

    def cancel(self) -> None:
        """Count the call, then cancel (idempotent)."""
        self.cancel_calls += 1
        if self.running:
            self.cancels += 1
        super().cancel()

    def _start(self, goal: Any) -> None:
        self.starts += 1
        self.goals.append(goal)
        entry: Any = self.script.pop(0) if self.script else self.default
        steps = self.default_steps
        if isinstance(entry, tuple):
            entry, steps = entry
        self._outcome = _to_result(entry)
        self._n_steps = max(1, int(steps))

    def _step(self) -> SkillResult:
        self.step_calls += 1
        if self.steps < self._n_steps:
            return SkillResult.running(f"{self.name} {self.steps}/{self._n_steps}")
        out = self._outcome
        if out.ok and self.data_fn is not None:
            out = SkillResult(SkillStatus.SUCCESS, None, out.message, {**self.data_fn(self.goal), **out.data})
        self._finish(out)
        return out

    def _finish(self, result: SkillResult) -> None:
        self.results.append(result)
        if self.on_done is not None:
            self.on_done(self.goal, result)

    def _cancel(self) -> None:
        pass

    def _on_fault(self, fault: Any) -> None:
        self.step_calls += 1
        self._finish(fault.result())


@dataclass
class FakeWorld:
    """What the fake skills did to the world: the hand's content and where objects ended.

    Attributes:
        held: the object in the hand, None when empty.
        placed: object id -> placement id (or "put_back") of its last release.
    """

    held: str | None = None
    placed: dict[str, str] = field(default_factory=dict)

    def on_grasp(self, goal: Any, result: SkillResult) -> None:
        """Grasp ended: holding on success."""
        self.held = goal.object_id if result.ok else None

    def on_release(self, goal: Any, result: SkillResult) -> None:
        """Place/put-back ended: released on success or on a drop."""
        if result.ok:
            self.placed[goal.object_id] = getattr(getattr(goal, "placement", None), "id", "put_back")
            self.held = None
        elif result.reason in HAND_EMPTY_REASONS:
            self.held = None

    def on_carry(self, goal: Any, result: SkillResult) -> None:
        """Any other skill ended: a drop empties the hand."""
        if result.reason in HAND_EMPTY_REASONS:
            self.held = None


def fake_placements(goal: InferStrategyGoal, areas: Sequence[str] = ("area-A", "area-B"),
                    per_object: int = 3, supports: Mapping[str, str] | None = None) -> dict[str, list[Placement]]:
    """Ranked candidates for each object of ``goal``: ``per_object`` of them, round-robin over areas.

    Skips full areas and rejected ids; ``goal.target_area`` overrides the areas;
    ``supports`` gives the object each object's placements rest on (stacking).
    """
    pool = [goal.target_area] if goal.target_area else [a for a in areas if a not in goal.full_areas]
    out: dict[str, list[Placement]] = {}
    for obj in goal.object_ids:
        cands: list[Placement] = []
        for k in range(per_object * max(1, len(pool))):
            if not pool or len(cands) == per_object:
                break
            area = pool[k % len(pool)]
            pid = f"{obj}@{area}#{k}"
            if pid in goal.rejected:
                continue
            cands.append(Placement(id=pid, object_id=obj, area_id=area, world2obj=np.eye(4), score=1.0 - 0.1 * k,
                                   support_id=(supports or {}).get(obj)))
        out[obj] = cands
    return out


def make_fake_skills(objects: Sequence[str] = ("mug-1", "book-1"), *, steps: int = 1,
                     scripts: Mapping[str, Iterable[Outcome]] | None = None,
                     injector: FaultInjector | None = None, world: FakeWorld | None = None,
                     areas: Sequence[str] = ("area-A", "area-B"), per_object: int = 3,
                     piles: Mapping[str, str] | None = None,
                     place_supports: Mapping[str, str] | None = None) -> dict[str, FakeSkill]:
    """A registry of every skill, succeeding with contract data unless scripted otherwise.

    Args:
        objects: the ids ``segment`` reports.
        steps: steps per attempt of every skill.
        scripts: per-skill outcome scripts.
        injector: shared fault script.
        world: the fake world to update (a new one is made and reachable as
            ``skills["grasp"].on_done.__self__``; pass your own to keep a handle).
        areas: area ids the fake placer proposes.
        per_object: candidates per object.
        piles: object -> the object it rests on in the scene (segment's ``supports``).
        place_supports: object -> the object its placements rest on.

    Returns:
        name -> FakeSkill.
    """
    w = world if world is not None else FakeWorld()
    scripts = dict(scripts or {})
    eye = np.eye(4)
    data: dict[str, Callable[[Any], Mapping[str, Any]]] = {
        "localise": lambda g: {"world2base": eye},
        "segment": lambda g: {"objects": list(objects), "areas": list(areas), "supports": dict(piles or {})},
        "next_view": lambda g: {"view": None, "gain": 0, "seen": 1.0},
        "infer_strategy": lambda g: {"placements": fake_placements(g, areas, per_object, place_supports)},
        "navigate": lambda g: {"world2base": eye},
        "grasp": lambda g: {"holding": g.object_id, "world2obj": eye, "hand2obj": eye},
        "perceive_object": lambda g: {"matches_expected": True, "hand2obj": eye},
        "rank_for_grasp": lambda g: {"placements": {g.object_id: list(g.placements)}},
        "plan": lambda g: {"trajectory": f"traj:{g.placement.id}"},
        "place": lambda g: {"holding": None},
        "verify": lambda g: {"stable": True, "angle_deg": 0.0},
        "put_back": lambda g: {"holding": None, "world2obj": eye},
    }
    hooks = {"grasp": w.on_grasp, "place": w.on_release, "put_back": w.on_release}
    return {name: FakeSkill(name, scripts.get(name, ()), steps=steps, data_fn=fn, on_done=hooks.get(name, w.on_carry),
                            injector=injector)
            for name, fn in data.items()}
