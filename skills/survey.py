"""next_view: where to look at the room from next, so that every loose object gets seen.

After each ``segment`` sweep the shared :class:`~skills.knowledge.Knowledge` holds a
:class:`~skills.perception.coverage.CoverageGrid` of the floor seen closely enough; this skill
picks the free base pose, reachable from where the base stands, whose sweep covers the most
floor not yet seen (greedy next-best view, :func:`skills.perception.coverage.next_view`), or
reports that the survey is done.  The
executive then drives there, re-localises and segments again (:func:`executive.tree.create_survey`).
The floor worth seeing is the static map's free floor (not under furniture: no sweep sees it).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from placer_core.geometry import FloatArray
from placer_core.shapes import Shape
from skills.base import FaultInjector, SkillBase
from skills.goals import NextViewGoal
from skills.knowledge import Knowledge
from skills.navigation.connectivity import ConnectivityConfig, Reachable
from skills.navigation.footprint import FootprintMap
from skills.navigation.reach import se2_of
from skills.perception.coverage import CoverageGrid, next_view
from skills.result import FailureReason, SkillResult
from worlds.robot.interface import Robot


class NextViewConfig(BaseModel):
    """When the survey stops and how far views keep from what is in the way (metres).

    Attributes:
        done_fraction: the survey is over once this share of the free floor has been seen.
        floor_clearance: a floor cell is worth seeing when it is this far from the static map's
            obstacles (closer, the sweep sees it only over the furniture's edge).
        object_margin: a view's base footprint keeps this far from every perceived object, and
        extra_margin: this much more from everything: what ``navigate`` asks of a goal pose
            (its ``object_margin`` and ``planner.plan_extra_margin``), so it can go there.
    """

    model_config = ConfigDict(extra="forbid")
    done_fraction: float = Field(default=0.9, gt=0, le=1)
    floor_clearance: float = Field(default=0.1, ge=0)
    object_margin: float = Field(default=0.05, ge=0)
    extra_margin: float = Field(default=0.015, ge=0)
    connectivity: ConnectivityConfig = Field(default_factory=ConnectivityConfig)


class NextViewSkill(SkillBase):
    """Choose the next base pose to survey the room from (one step: a few ms of grid work).

    Args:
        robot: the robot (its base odometry: where it stands now).
        knowledge: shared knowledge (the coverage grid and the perceived objects).
        footprint: the room's static footprint map (where the base may stand).
        config: stopping and clearance parameters.
        obstacles: ``() -> [(Shape, world2shape)]`` the perceived objects the base must keep
            clear of (as ``navigate``'s), None for none.
        injector: scripted faults.
    """

    name = "next_view"
    goal_type = NextViewGoal

    def __init__(self, robot: Robot, knowledge: Knowledge, footprint: FootprintMap,
                 config: NextViewConfig | None = None, injector: FaultInjector | None = None,
                 obstacles: Callable[[], list[tuple[Shape, FloatArray]]] | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.knowledge = knowledge
        self.footprint = footprint
        self.config = config or NextViewConfig()
        self.obstacles = obstacles
        #: every view offered so far, with the obstacles' signature then: none is offered twice
        #: among the same obstacles (reached, it is in the grid's views; not reached, the
        #: navigation found no path to it: measured in apt-1 seed 0 at 61266e6, the same view
        #: across the room offered 4 times, each "no base path", and the survey ended after its
        #: first sweep with 14 of 51 objects seen)
        self.offered: list[tuple[tuple[float, float, float], tuple[tuple[float, float], ...]]] = []

    def _start(self, goal: NextViewGoal) -> None:
        pass

    def _step(self) -> SkillResult:
        grid = self.knowledge.coverage
        if grid is None:
            return SkillResult.failure(FailureReason.PERCEPTION_FAILED, "no sweep seen yet: segment the room first")
        target = self.target(grid)
        seen = grid.fraction_seen(target)
        if seen >= self.config.done_fraction:
            return SkillResult.success(f"{seen:.0%} of the free floor seen", view=None, gain=0, seen=seen)
        pieces = list(self.obstacles()) if self.obstacles is not None else []
        fmap = self.footprint.with_obstacles(pieces, self.config.object_margin) if pieces else self.footprint
        current = tuple(float(v) for v in se2_of(self.robot.base.odometry()))
        # only views the base can drive to from here: measured in apt-1 seed 0 at 142c1ed, the
        # 14 objects seen first and the dining table closed the start's corner off (15 % of the
        # free lattice reachable) and all 8 views offered lay beyond them, each a planner timeout
        reach = Reachable(fmap, current, self.config.extra_margin, self.config.connectivity)

        def is_free(pose: tuple[float, float, float]) -> bool:
            return fmap.is_free(pose, self.config.extra_margin) and reach.contains(pose)

        # a view offered before is not offered again while the objects in the way are where they
        # were then (tidying them may open a path to it)
        signature = _signature(pieces)
        avoid = [v for v, sig in self.offered if sig == signature]
        view, gain = next_view(grid, target, is_free, current, avoid=avoid, min_gain=self.goal.min_gain_cells)
        reachable = f"{reach.fraction():.0%} of the free floor reachable"
        if view is None:
            return SkillResult.success(f"{seen:.0%} of the free floor seen; no reachable view shows more "
                                       f"({reachable})", view=None, gain=0, seen=seen)
        self.offered.append((view, signature))
        return SkillResult.success(f"look from ({view[0]:.2f}, {view[1]:.2f}): {gain} unseen cells, "
                                   f"{seen:.0%} seen, {reachable}", view=view, gain=gain, seen=seen)

    def _cancel(self) -> None:
        pass

    def target(self, grid: CoverageGrid) -> NDArray[np.bool_]:
        """(NX, NY) the grid's cells worth seeing: the free floor of the static map."""
        xy = grid.centres().reshape(-1, 2)
        free = self.footprint.clearance_at(xy) > self.config.floor_clearance
        return np.asarray(free.reshape(grid.shape), dtype=bool)


def _signature(pieces: list[tuple[Shape, FloatArray]]) -> tuple[tuple[float, float], ...]:
    """The obstacles' positions to the cm, sorted: equal when nothing in the way has moved."""
    return tuple(sorted((round(float(T[0, 3]), 2), round(float(T[1, 3]), 2)) for _, T in pieces))


__all__ = ["NextViewConfig", "NextViewSkill"]
