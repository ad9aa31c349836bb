"""segment: look around the room and find the loose objects (and see the placing areas).

The head sweeps a fixed set of pan/tilt views (one view per few steps), the world-frame clouds
are merged, segmented into areas and objects (skills.perception.segmentation, with the static
map's furniture boxes as known areas), and each object cluster is registered against the
model library (one object per step, so no step blocks for long).  Results go into the shared
:class:`~skills.knowledge.Knowledge`; the blackboard gets the object ids.

The skill runs again from each survey pose (``next_view``): a cluster within ``merge_radius``
of an object already perceived is that object (the two clouds fused), others are new; the
result lists every object perceived so far.  Each sweep also adds what it saw closely to the
knowledge's floor coverage grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform, transform_points
from skills.base import FaultInjector, SkillBase
from skills.goals import SegmentGoal
from skills.knowledge import Knowledge, PerceivedObject
from skills.navigation.reach import se2_of
from skills.perception.clouds import upright_box_pose, voxel_down_indices
from skills.perception.coverage import CoverageConfig, CoverageGrid
from skills.perception.registration import ModelLibrary, complete_object
from skills.perception.segmentation import SegmentationConfig, segment_scene
from skills.requests import is_requested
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
    # one object seen from two survey poses: cluster centroids this close (XY, m) are the same
    merge_radius: float = 0.12
    fuse_voxel: float = 0.004
    coverage: CoverageConfig = CoverageConfig()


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
        self._origins: list[FloatArray] = []
        self._pending: list[tuple[FloatArray, FloatArray, str]] = []
        self._found: list[str] = []
        self._perceived: list[str] = []   # over every sweep: what the result lists

    def _start(self, goal: SegmentGoal) -> None:
        c = self.config
        self._sweep = _Sweep([(np.radians(p), np.radians(t)) for t in c.tilts_deg for p in c.pans_deg])
        self._clouds, self._colors, self._origins, self._pending, self._found = [], [], [], [], []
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
        # what an earlier sweep found and is still known (the registry drops wall residue)
        for oid in self._found:
            if oid not in self._perceived:
                self._perceived.append(oid)
        found = [o for o in self._perceived if o in self.knowledge.objects]
        if not found:
            return SkillResult.failure(FailureReason.PERCEPTION_FAILED, "no loose objects seen")
        # the mission's objects: those recognised as something else are left where they are
        # (and stay known, as obstacles); unidentified ones stay in doubt, for the close view
        # (none left is no failure: the survey's other views may show them)
        K = self.knowledge
        asked = self._goal.objects
        found = [o for o in found if is_requested(asked, K.objects[o].model_id, K.category(o)) is not False]
        positions = {o: tuple(float(v) for v in self.knowledge.objects[o].world2obj[:2, 3]) for o in found}
        base = tuple(float(v) for v in np.asarray(self.robot.base.odometry())[:2, 3])
        return SkillResult.success(f"{len(self._found)} objects in this sweep, {len(found)} in all",
                                   objects=found, areas=sorted(self.knowledge.areas), supports={i: None for i in found},
                                   positions=positions, base_xy=base)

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
        self._origins.append(np.asarray(frame.world2camera, dtype=np.float64)[:3, 3])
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
        # the head pans about its neck: one sensor origin serves the sweep (to a few cm), and
        # lets the floor band follow the depth noise with range
        origin = np.mean(self._origins, axis=0) if self._origins else None
        if origin is not None:
            K = self.knowledge
            if K.coverage is None:
                K.coverage = CoverageGrid(K.room_bounds(), self.config.coverage)
            K.coverage.observe(P, origin, view=tuple(float(v) for v in se2_of(base)))
        seg = segment_scene(P, self.seg_config, known_areas=known, origin=origin, colors=C)
        areas = list(self.knowledge.areas.values())
        for s in seg.objects:
            if len(s.points) < self.config.min_object_points or np.max(s.extents) > self.config.max_object_extent:
                continue
            support = "floor"
            for a in areas:
                lo, hi = a.world_box()
                if np.all(s.centroid[:2] >= lo[:2]) and np.all(s.centroid[:2] <= hi[:2]) and s.centroid[2] > 0.05:
                    support = a.id
            if self._goal.source_area is not None and not self._on_source(support):
                continue
            self._pending.append((s.points, C[s.indices], support))

    def _on_source(self, support: str) -> bool:
        """Whether ``support`` (an area id or "floor") is the goal's source area: its id or its type."""
        src = self._goal.source_area
        area = self.knowledge.areas.get(support)
        return support == src or (area is not None and area.type == src)

    def _same_as(self, points: FloatArray) -> str | None:
        """The perceived object this cluster (N, 3) is another view of, if any."""
        c = points.mean(axis=0)
        best, best_d = None, self.config.merge_radius
        for oid, o in self.knowledge.objects.items():
            if not len(o.cloud):
                continue
            d = float(np.hypot(*(o.cloud.mean(axis=0)[:2] - c[:2])))
            if d < best_d:
                best, best_d = oid, d
        return best

    def _recognise(self, points: FloatArray, colors: FloatArray, support: str) -> None:
        same = self._same_as(points)
        if same is not None:
            o = self.knowledge.objects[same]
            # each view sees another side of it: the clouds are fused (the robot re-localises
            # before each sweep, to a cm) and thinned to one point per voxel; a model match
            # (made later, in the hand or on approach) is never replaced by a raw cluster
            if o.model_id is None:
                P = np.vstack([o.cloud, points])
                C = np.vstack([o.colors, colors])
                keep = voxel_down_indices(P, self.config.fuse_voxel)
                o.cloud, o.colors, o.world2obj = P[keep], C[keep], upright_box_pose(P[keep])
            if same not in self._found:
                self._found.append(same)
            return
        # never an id used before: the registry drops wall residue, so len() could repeat one
        k = len(self.knowledge.objects)
        while f"obj-{k:02d}" in self.knowledge.objects or f"obj-{k:02d}" in self._perceived:
            k += 1
        oid = f"obj-{k:02d}"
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
