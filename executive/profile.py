"""Where a mission's time goes: wall and simulated seconds per skill.

A run on a slow machine ends on its wall budget long before its objects are done, so the
question a user asks first is which skill spent the time. :class:`SkillProfile` wraps a
skill registry: every ``start``, ``step`` and ``cancel`` is timed by the wall clock and, when
the robot has one, by its simulated clock. The wrapped skills are otherwise the same objects
(same name, same results), so a tree cannot tell them apart.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from skills.result import SkillResult, SkillStatus


@dataclass
class SkillTime:
    """One skill's totals.

    Attributes:
        starts: goals started.
        steps: steps taken.
        succeeded / failed: results reported (a cancelled goal is neither).
        wall_s: wall seconds inside start / step / cancel.
        sim_s: simulated seconds that passed inside them (0 without a simulated clock).
    """

    starts: int = 0
    steps: int = 0
    succeeded: int = 0
    failed: int = 0
    wall_s: float = 0.0
    sim_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready totals, seconds rounded to milliseconds."""
        return {"starts": self.starts, "steps": self.steps, "succeeded": self.succeeded, "failed": self.failed,
                "wall_s": round(self.wall_s, 3), "sim_s": round(self.sim_s, 3)}


class TimedSkill:
    """A skill whose calls are added to a :class:`SkillTime`; otherwise the wrapped skill itself."""

    def __init__(self, skill: Any, record: SkillTime, clock: Callable[[], float],
                 sim_clock: Callable[[], float] | None) -> None:
        self.skill = skill
        self.name: str = getattr(skill, "name", "")
        self._record = record
        self._clock = clock
        self._sim = sim_clock

    def _timed(self, call: Callable[[], Any]) -> Any:
        t0 = self._clock()
        s0 = self._sim() if self._sim is not None else 0.0
        try:
            return call()
        finally:
            self._record.wall_s += self._clock() - t0
            if self._sim is not None:
                self._record.sim_s += float(self._sim()) - s0

    def start(self, goal: Any) -> None:
        """Start the wrapped skill."""
        self._record.starts += 1
        self._timed(lambda: self.skill.start(goal))

    def step(self) -> SkillResult:
        """Step the wrapped skill and count its result."""
        self._record.steps += 1
        result: SkillResult = self._timed(self.skill.step)
        if result.status is SkillStatus.SUCCESS:
            self._record.succeeded += 1
        elif result.status is SkillStatus.FAILURE:
            self._record.failed += 1
        return result

    def cancel(self) -> None:
        """Cancel the wrapped skill."""
        self._timed(self.skill.cancel)

    def __getattr__(self, attr: str) -> Any:
        # anything else a behaviour or test reads (config, counters, injected faults) is the skill's own
        if attr == "skill":   # not set yet (a copy being built): no endless lookup
            raise AttributeError(attr)
        return getattr(self.skill, attr)


class SkillProfile:
    """Times every skill of a registry.

    Args:
        skills: name -> skill.
        clock: monotonic wall seconds.
        sim_clock: simulated seconds (the robot's ``time``), None: wall time only.

    Attributes:
        skills: name -> :class:`TimedSkill`, to hand to the tree in place of ``skills``.
        times: name -> :class:`SkillTime`.
    """

    def __init__(self, skills: Mapping[str, Any], clock: Callable[[], float] = time.perf_counter,
                 sim_clock: Callable[[], float] | None = None) -> None:
        self.times: dict[str, SkillTime] = {name: SkillTime() for name in skills}
        self.skills: dict[str, TimedSkill] = {name: TimedSkill(skill, self.times[name], clock, sim_clock)
                                              for name, skill in skills.items()}

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """Name -> totals for the skills that were started, most wall time first."""
        used = [(n, t) for n, t in self.times.items() if t.starts or t.steps]
        return {n: t.as_dict() for n, t in sorted(used, key=lambda nt: -nt[1].wall_s)}
