"""segment: look around the room and find the loose objects (and see the placing areas).

The head sweeps a fixed set of pan/tilt views (one view per few steps), the world-frame clouds
are merged, segmented into areas and objects (skills.perception.segmentation, with the static
map's furniture boxes as known areas), and each object cluster is registered against the
model library (one object per step, so no step blocks for long).  Results go into the shared
:class:`~skills.knowledge.Knowledge`; the blackboard gets the object ids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform, transform_points
from skills.base import FaultInjector, SkillBase
from skills.goals import SegmentGoal
from skills.knowledge import Knowledge, PerceivedObject
from skills.perception.clouds import upright_box_pose
from skills.perception.registration import ModelLibrary, complete_object
from skills.perception.segmentation import SegmentationConfig, segment_scene
from skills.result import FailureReason, SkillResult
from worlds.robot.interface import Robot


class SegmentConfig(BaseModel):
    """Where to look and what counts as an object."""

    model_config = ConfigDict(extra="forbid")
    pans_deg: tuple[float, ...] = (-75.0, -45.0, -15.0, 15.0, 45.0, 75.0)
    tilts_deg: tuple[float, ...] = (35.0, 60.0)
    settle_steps: int = 24
    max_settle_steps: int = 240
    robot_radius: float = 0.6  # points this close to the base (the robot itself) are ignored
    min_object_points: int = 30
    max_object_extent: float = 0.6
    # Single far views rarely register (1 of 20 objects in office-2): by default objects are
    # recognised later from the 5 in-hand views, as the paper did; True tries here as well.
    recognise: bool = False


@dataclass
class _Sweep:
    views: list[tuple[float, float]]
    index: int = 0
    waited: int = 0


class SegmentSkill(SkillBase):
    """Look at the room and list the loose objects.

    Args:
        robot: the robot (camera, base odometry, clock).
        knowledge: shared knowledge (static map in, perceived objects out).
        library: object models to recognise; None runs "without object models".
        config: sweep and filtering parameters.
        injector: scripted faults.
    """

    name = "segment"
    goal_type = SegmentGoal

    def __init__(self, robot: Robot, knowledge: Knowledge, library: ModelLibrary | None,
                 config: SegmentConfig | None = None, seg_config: SegmentationConfig | None = None,
                 injector: FaultInjector | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.knowledge = knowledge
        self.library = library
        self.config = config or SegmentConfig()
        self.seg_config = seg_config or SegmentationConfig()
        self._sweep: _Sweep | None = None
        self._clouds: list[FloatArray] = []
        self._colors: list[FloatArray] = []
        self._pending: list[tuple[FloatArray, FloatArray, str]] = []
        self._found: list[str] = []

    def _start(self, goal: SegmentGoal) -> None:
        c = self.config
        self._sweep = _Sweep([(np.radians(p), np.radians(t)) for t in c.tilts_deg for p in c.pans_deg])
        self._clouds, self._colors, self._pending, self._found = [], [], [], []
        self._goal = goal
        self.robot.camera.set_pan_tilt(*self._sweep.views[0])

    def _step(self) -> SkillResult:
        sw = self._sweep
        assert sw is not None
        if sw.index < len(sw.views):
            return self._look(sw)
        if self._clouds:
            self._segment()
            self._clouds = []
            return SkillResult.running(f"{len(self._pending)} object clusters to recognise")
        if self._pending:
            self._recognise(*self._pending.pop(0))
            return SkillResult.running(f"{len(self._found)} objects recognised")
        if not self._found:
            return SkillResult.failure(FailureReason.PERCEPTION_FAILED, "no loose objects seen")
        return SkillResult.success(objects=list(self._found), areas=sorted(self.knowledge.areas),
                                   supports={i: None for i in self._found})

    def _cancel(self) -> None:
        self._sweep = None

    # Private interface -----------------------------------------------------------------------

    def _look(self, sw: _Sweep) -> SkillResult:
        self.robot.sim_step(self.config.settle_steps)
        sw.waited += self.config.settle_steps
        if not self.robot.camera.at_target() and sw.waited < self.config.max_settle_steps:
            return SkillResult.running("turning the head")
        frame = self.robot.camera.capture()
        self._clouds.append(frame.points)
        self._colors.append(frame.colors)
        sw.index += 1
        sw.waited = 0
        if sw.index < len(sw.views):
            self.robot.camera.set_pan_tilt(*sw.views[sw.index])
        return SkillResult.running(f"view {sw.index}/{len(sw.views)}")

    def _segment(self) -> None:
        P = np.concatenate(self._clouds)
        C = np.concatenate(self._colors)
        base = self.robot.base.odometry()
        local = transform_points(invert_transform(base), P)
        keep = np.hypot(local[:, 0], local[:, 1]) > self.config.robot_radius  # not the robot itself
        P, C = P[keep], C[keep]
        known = [a.world_box() for a in self.knowledge.areas.values()]
        seg = segment_scene(P, self.seg_config, known_areas=known)
        areas = list(self.knowledge.areas.values())
        for s in seg.objects:
            if len(s.points) < self.config.min_object_points or np.max(s.extents) > self.config.max_object_extent:
                continue
            support = "floor"
            for a in areas:
                lo, hi = a.world_box()
                if np.all(s.centroid[:2] >= lo[:2]) and np.all(s.centroid[:2] <= hi[:2]) and s.centroid[2] > 0.05:
                    support = a.id
            if self._goal.source_area is not None and support != self._goal.source_area:
                continue
            self._pending.append((s.points, C[s.indices], support))

    def _recognise(self, points: FloatArray, colors: FloatArray, support: str) -> None:
        oid = f"obj-{len(self.knowledge.objects):02d}"
        if self.config.recognise:
            # The "hand" frame of complete_object is just the cloud's frame: here the world.
            obs = complete_object(points, colors, self.library)
            # a new object's frame: its box as it rests (z up, yawed with it), not the world's axes
            T = obs.hand2obj if obs.model_id is not None else upright_box_pose(obs.cloud)
            po = PerceivedObject(oid, obs.cloud, obs.colors, T, obs.model_id, obs.fitness, support)
        else:
            po = PerceivedObject(oid, points, colors, upright_box_pose(points), None, 0.0, support)
        self.knowledge.objects[oid] = po
        self._found.append(oid)
