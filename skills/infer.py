"""The ``infer_strategy`` skill: the whole placing strategy from what the robot perceived.

Inputs are only the robot's knowledge (:class:`skills.knowledge.Knowledge`): each object's
cloud and geometry (the recognised library model's shape "with models", else a box around its
observed cloud, in the frame perception gave it), the static map's areas (furniture models and
their poses, sampled into clouds), and the learned models theta_s (stability) and theta_p
(semantic preference) of :mod:`placer_core.multi`. No category, area type, label or simulator
pose enters the scores: the mission's own constraints (``target_area``, ``{category:
area_type}``) only restrict which areas an object may go to, and a category is known only when
perception recognised the object's model.

Procedure (one :meth:`step` of pure computation per group of objects):

1. each object gets its allowed areas (all map areas minus the full ones, restricted by the
   goal's target area or the category constraints); objects with the same allowed areas form
   a group;
2. per group, :func:`placer_core.multi.plan` builds the candidate set (sampled with
   :func:`worlds.sampling.sampler_for`, objects already resting in the areas and the
   placements chosen for earlier groups as obstacles; less those no free base pose lets the
   arm reach and those over a surface's edge, :mod:`skills.candidate_filters`), scores it with theta_s and theta_p and
   solves the ILP (stacking included); with a simulated ``check_placement`` the chosen area
   placements of modelled objects are tested and the ILP re-solved without the failures
   (:func:`placer_core.multi.refine_by_check`, at most ``check_rounds`` solves), so every
   object's first choice passed and the choices stay free of overlaps with one another;
3. each object's ranked list is the ILP's choice first, then its other area candidates by
   score, without the rejected ones; with a simulated ``check_placement`` (the paper's
   protocol, :func:`skills.verify.first_passing_placement`) candidates that fail it go last.

SUCCESS data: ``placements`` (object id -> list of :class:`skills.goals.Placement`),
``stats`` (per group: solver figures). No candidate for an object -> it maps to an empty list
(the tree then reports ``no_placement``); nothing at all -> ``no_placement`` failure.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

from placer_core.candidates import Candidates, Sampler
from placer_core.evaluation.semantic import CloudDescriptors, describe_cloud
from placer_core.geometry import FloatArray, invert_transform, yaw_of
from placer_core.multi import (
    AreaInput,
    MultiConfig,
    MultiProblem,
    ObjectInput,
    PreferenceModel,
    StabilityModel,
    describe_area,
    refine_by_check,
)
from placer_core.multi import plan as multi_plan
from placer_core.shapes import Shape, box
from skills.base import FaultInjector, SkillBase
from skills.candidate_filters import FilteredSampler, both, edge_keep, inside_keep, reach_keep
from skills.goals import InferStrategyGoal, Placement
from skills.knowledge import Knowledge
from skills.perception.clouds import trimmed_bounds
from skills.result import FailureReason, SkillResult
from skills.verify import CheckPlacement, first_passing_placement
from worlds.catalog import AreaModel, ObjectModel
from worlds.sampling import sampler_for

#: ``object_id -> (world2obj -> world2obj turned for its grasp, or None if blocked) or None``
GraspFit = Callable[[str], Callable[[FloatArray], FloatArray | None] | None]

#: ``(N, 3) world points -> (N,) bool``: some free base pose lets the arm reach the point
#: (:class:`skills.navigation.reach_table.PointReachability`)
Reachable = Callable[[FloatArray], NDArray[np.bool_]]

#: ``goal -> Reachable``, called once per inference: the test for the room as it is then
ReachableFor = Callable[[InferStrategyGoal], Reachable]

OBJECT_POINTS = 2000


class InferConfig(BaseModel):
    """Settings of the strategy inference.

    Attributes:
        alternatives: ranked candidates kept per object (the ILP's choice included).
        grasp_draw_factor: a held object's candidates are drawn this many times over and
            filtered by its grasp (:class:`GraspFilteredSampler`).
        filter_draw_factor: with a ``reachable`` test, an ``edge_margin`` or ``inside_only``, candidates are
            drawn this many times over and filtered (:class:`skills.candidate_filters.FilteredSampler`).
        edge_margin: placements on a surface keep the whole object this far inside its region
            (itself 2 cm inside the surface's edges), m; 0: only the object's centre is inside.
        inside_only: placements of an ``inside`` region (a drawer) rest in it, not on the
            furniture over it (:func:`skills.candidate_filters.inside_keep`).
        multi: instance construction and solver settings.
        max_checks: placements simulated per object by ``check_placement`` (0: none).
        check_rounds: re-solves of the strategy without the chosen placements that failed
            ``check_placement`` (0: the ILP's choice is only re-ordered after the fact).
        near_margin: other areas within this of an area's footprint are its obstacles, m.
        seed: sampling seed.
    """

    model_config = ConfigDict(extra="forbid")
    alternatives: int = 8
    grasp_draw_factor: int = 4
    filter_draw_factor: int = 2
    # off by default: with 1 cm (3 cm from a table's edges) tidy-mini seed 0 at 91b6aaa placed
    # nothing (the test's models): the placements left near the small table's centre had no IK
    # for their place poses, which the reach filter (the object's centre, the palm 5-15 cm
    # above it) does not see; the mug it was for is now kept safe by the grasp's planned swing
    edge_margin: float = 0.0
    inside_only: bool = True
    # the pile rule off for the robot: its first strategy is inferred from the floor views,
    # before any object is recognised, where theta_p's scores are unsure; measured in tidy-mini
    # seed 0 (the test's models) at dd39a51: with the rule the mug, no longer allowed on the
    # book, was sent to the low bookshelf, where no place pose had IK, 3 attempts each, and
    # nothing was placed (0 of 2; 2 of 2 without it, the same log as before the rule)
    multi: MultiConfig = MultiConfig(n_raw=80, max_per_pair=40, stack_raw=30, time_limit=20.0, pile_rule=False)
    max_checks: int = 4
    check_rounds: int = 6
    near_margin: float = 0.3
    seed: int = 0


@dataclass(frozen=True)
class MapAreaModel:
    """An area of the static map with its catalog model (regions for sampling)."""

    id: str
    model: AreaModel
    world2area: FloatArray


def object_geometry(knowledge: Knowledge, object_id: str) -> ObjectModel:
    """The geometry the robot has for a perceived object, as an :class:`ObjectModel`.

    The recognised library model when there is one; else :func:`box_geometry` of its cloud,
    down to the floor (z = 0, world) when it rests there.
    """
    o = knowledge.objects[object_id]
    if o.model_id is not None:
        m = knowledge.models[o.model_id]
        return ObjectModel(m.id, m.category, m.shape, m.mass)
    return box_geometry(f"{object_id}-box", o.world2obj, o.cloud, support_z=0.0 if o.support == "floor" else None)


#: the least extent of an unmodelled object's box along each axis, m
MIN_BOX_EXTENT = 0.02
#: the least height of a box grown down to its known support, m
MIN_BOX_HEIGHT = 0.003


def box_geometry(model_id: str, world2obj: FloatArray, cloud_world: FloatArray,
                 support_z: float | None = None) -> ObjectModel:
    """An unmodelled object as the box around its cloud (N, 3, world) in its frame ``world2obj``.

    ``world2obj`` is the cloud's resting box frame (z up); the box is the cloud's bounds in
    it, its stray points trimmed (:func:`skills.perception.clouds.trimmed_bounds`), at least
    ``MIN_BOX_EXTENT`` each way; mass a guess of 0.3 kg (only the shape is used by sampling
    and planning).

    ``support_z``: the world height of the surface it rests on, when known (the floor): the
    box reaches down to it, however thin (at least ``MIN_BOX_HEIGHT``), instead of being
    padded to 2 cm about the cloud's centre. Why: a camera sees a thin object's top only; a
    pen 7 mm thick became a box from 3 mm under the floor to 17 mm over it, whose top grasp
    stopped its fingertips 5 mm over the floor and closed over the pen (polar bench grasp
    --modes kinect on office-1 at 984491e: 2 of 7 stationery lifted), where a box of the
    pen's own height gets the flat objects' grasp (:data:`skills.grasps.FLAT`). Measured on
    the 22 thin objects of the paper scenes, 2 trials each: 16 of 44 lifted before, 15 after
    (the eraser 0/2 -> 2/2; pens and spoons slip or are missed either way).
    """
    local = (invert_transform(world2obj)[:3, :3] @ np.asarray(cloud_world).T).T + invert_transform(world2obj)[:3, 3]
    lo, hi = trimmed_bounds(local)   # less the stray points around a far cluster
    if support_z is None:
        ext = np.maximum(hi - lo, MIN_BOX_EXTENT)
        centre = (lo + hi) / 2
    else:
        # the frame is upright: a world height is a local z less the frame's origin height
        lo[2] = float(support_z) - float(np.asarray(world2obj)[2, 3])
        hi[2] = max(float(hi[2]), lo[2] + MIN_BOX_HEIGHT)
        ext = np.maximum(hi - lo, MIN_BOX_EXTENT)
        ext[2] = hi[2] - lo[2]
        centre = (lo + hi) / 2
    size = (float(ext[0]), float(ext[1]), float(ext[2]))
    at = (float(centre[0]), float(centre[1]), float(centre[2]))
    return ObjectModel(model_id, None, Shape((box(size, at=at),)), 0.3)


class InferStrategySkill(SkillBase):
    """Infer placements of the goal's objects (see the module docstring).

    Args:
        knowledge: shared knowledge (perceived objects, the static map, the model library).
        areas: the static map's areas with their catalog models, by id.
        stability: trained theta_s.
        preference: trained theta_p.
        check_placement: optional simulated pre-check ``(model_id, world2obj, area_id) -> bool``.
        config: settings.
        injector: shared fault script.
        grasp_fit: ``object_id -> (world2obj -> world2obj or None) or None``: for a held object,
            a placement turned to suit its grasp, or None when the hand cannot make it
            (:meth:`skills.rank_grasp.RankForGraspSkill.fitter`). Used when the goal is
            ``in_hand``: the object's candidates in every allowed area are searched, best first,
            for those its grasp can make (a book held from the top fits no bookshelf slot).
        reachable: ``goal -> ((N, 3) world points -> (N,) bool)``, called at each start: whether
            some free base pose lets the arm reach a placement's position (in the room as it is
            when the goal is inferred); candidates it rules out are not part of the strategy
            (measured in office-1 at c51e965: placements on the drawer unit's top against the
            wall and in the corner of the small table, which no base pose reaches, were chosen
            and re-chosen). None: every candidate is kept.
    """

    name = "infer_strategy"
    goal_type = InferStrategyGoal

    def __init__(self, knowledge: Knowledge, areas: Mapping[str, MapAreaModel], stability: StabilityModel,
                 preference: PreferenceModel, check_placement: CheckPlacement | None = None,
                 config: InferConfig | None = None, injector: FaultInjector | None = None,
                 grasp_fit: GraspFit | None = None, reachable: ReachableFor | None = None) -> None:
        super().__init__(injector)
        self.grasp_fit = grasp_fit
        self.reachable = reachable
        self.knowledge = knowledge
        self.areas = dict(areas)
        self.stability = stability
        self.preference = preference
        self.check_placement = check_placement
        self.config = config or InferConfig()
        self._area_desc: dict[str, tuple[AreaInput, CloudDescriptors]] = {}
        self._obj_desc: dict[tuple[str, str | None], tuple[ObjectInput, CloudDescriptors]] = {}
        self.stats: list[dict[str, Any]] = []

    # -- SkillBase ------------------------------------------------------------------------
    def _start(self, goal: InferStrategyGoal) -> None:
        self._reach = self.reachable(goal) if self.reachable is not None else None
        self._groups = self._group(goal)
        self._out: dict[str, list[Placement]] = {o: [] for o in goal.object_ids if o in self.knowledge.objects}
        self._planned: list[tuple[Shape, FloatArray]] = []
        self.stats = []
        self._tested: dict[tuple[str, bytes, str], bool] = {}

    def _check(self, model_id: str, world2obj: FloatArray, area_id: str) -> bool:
        """``check_placement``, each (model, pose, area) simulated once per goal.

        The strategy's re-solves and the ranking after them test the same first choices.
        """
        assert self.check_placement is not None
        key = (model_id, np.asarray(world2obj, dtype=np.float64).tobytes(), area_id)
        if key not in self._tested:
            self._tested[key] = bool(self.check_placement(model_id, world2obj, area_id))
        return self._tested[key]

    def _step(self) -> SkillResult:
        if self._groups:
            areas, objs = self._groups.pop(0)
            self._plan_group(list(objs), list(areas))
            return SkillResult.running(f"planned {len(objs)} objects on {len(areas)} areas")
        unknown = [o for o in self.goal.object_ids if o not in self.knowledge.objects]
        if not any(self._out.values()):
            return SkillResult.failure(FailureReason.NO_PLACEMENT, "no candidate placement for any object",
                                       unknown=unknown, stats=self.stats)
        return SkillResult.success(f"strategy for {sum(bool(v) for v in self._out.values())} objects",
                                   placements=self._out, stats=self.stats, unknown=unknown)

    def _cancel(self) -> None:
        self._groups = []

    # -- grouping -------------------------------------------------------------------------
    def _allowed(self, oid: str, goal: InferStrategyGoal) -> tuple[str, ...]:
        ids = [a for a in sorted(self.areas) if a not in goal.full_areas]
        if goal.target_area:
            t = goal.target_area
            return tuple(a for a in ids if a == t or self.areas[a].model.type == t)
        cat = self.knowledge.category(oid)
        if cat is not None and cat in goal.constraints:
            return tuple(a for a in ids if self.areas[a].model.type == goal.constraints[cat])
        return tuple(ids)

    def _group(self, goal: InferStrategyGoal) -> list[tuple[tuple[str, ...], list[str]]]:
        groups: dict[tuple[str, ...], list[str]] = {}
        for oid in goal.object_ids:
            if oid in self.knowledge.objects:
                groups.setdefault(self._allowed(oid, goal), []).append(oid)
        return sorted(((a, o) for a, o in groups.items() if a), key=lambda g: len(g[0]))

    # -- inputs ---------------------------------------------------------------------------
    def _area_input(self, aid: str) -> tuple[AreaInput, CloudDescriptors]:
        if aid not in self._area_desc:
            from worlds.datasets.multi import area_cloud, is_flat, region_cells  # noqa: PLC0415

            a = self.areas[aid]
            # sampled (at the training's point density) and described (placer_core's
            # describe_area, in the area's frame) as theta_s and theta_p's training areas were:
            # the curvature histogram depends on the density, the FPFH and Zernike descriptors
            # on the frame. Sampled with 6000 points (training: up to 30000) and described in
            # the world, theta_p scored book-05 (office-3) +0.95 on the rug and -1.02 on the
            # office table, against -0.74 and +1.40 as trained, and the strategy sent three
            # of the six books to the rug (labels: a book on the floor 0)
            P, C = area_cloud(a.model, a.world2area, self.config.seed)
            inp = AreaInput(aid, a.world2area, P, C, region_cells(a.model), is_flat(a.model))
            self._area_desc[aid] = (inp, describe_area(inp))
        return self._area_desc[aid]

    def _object_input(self, oid: str) -> tuple[ObjectInput, CloudDescriptors, ObjectModel]:
        geo = object_geometry(self.knowledge, oid)
        key = (oid, self.knowledge.objects[oid].model_id)
        if key not in self._obj_desc:
            o = self.knowledge.objects[oid]
            if o.model_id is not None:
                P, C = geo.shape.sample_surface(OBJECT_POINTS, np.random.default_rng(self.config.seed))
            else:
                inv = invert_transform(o.world2obj)
                P, C = (inv[:3, :3] @ o.cloud.T).T + inv[:3, 3], o.colors
            inp = ObjectInput(oid, geo.shape, P, C)
            self._obj_desc[key] = (inp, describe_cloud(P, C))
        inp, d = self._obj_desc[key]
        return inp, d, geo

    def _obstacles(self, aid: str, placing: Sequence[str]) -> list[tuple[Shape, FloatArray]]:
        a = self.areas[aid]
        ca = a.world2area[:2, 3]
        ra = float(np.linalg.norm(a.model.shape.extents()[:2])) / 2
        out: list[tuple[Shape, FloatArray]] = []
        for other in self.areas.values():
            if other.id == aid:
                continue
            rb = float(np.linalg.norm(other.model.shape.extents()[:2])) / 2
            if np.linalg.norm(other.world2area[:2, 3] - ca) < ra + rb + self.config.near_margin:
                out.append((other.model.shape, other.world2area))
        for oid, o in self.knowledge.objects.items():  # objects already resting there stay where they are
            if oid not in placing and np.linalg.norm(o.world2obj[:2, 3] - ca) < ra + 0.3:
                out.append((object_geometry(self.knowledge, oid).shape, o.world2obj))
        for s, T in self._planned:
            if np.linalg.norm(T[:2, 3] - ca) < ra + 0.3:
                out.append((s, T))
        return out

    # -- planning -------------------------------------------------------------------------
    def _plan_group(self, objs: list[str], areas: list[str]) -> None:
        cfg = self.config
        t0 = time.perf_counter()
        oin = [self._object_input(o) for o in objs]
        ain = [self._area_input(a) for a in areas]
        obstacles = {k: self._obstacles(a, objs) for k, a in enumerate(areas)}

        fits = {i: self.grasp_fit(o) if self.goal.in_hand and self.grasp_fit is not None else None
                for i, o in enumerate(objs)}

        vertices = [np.concatenate([np.asarray(p.mesh().vertices) for p in o[2].shape.parts]) for o in oin]

        def factory(i: int, k: int) -> Sampler:
            a = self.areas[areas[k]]
            s: Sampler = sampler_for(oin[i][2], a.model, a.world2area, obstacles=obstacles[k],
                                     seed=cfg.seed + 7919 * i + k)
            keep = both(reach_keep(self._reach, vertices[i]) if self._reach is not None else None,
                        edge_keep(a.model.regions, a.world2area, vertices[i], cfg.edge_margin)
                        if cfg.edge_margin > 0 else None)
            if cfg.inside_only and any(r.kind == "inside" for r in a.model.regions):
                keep = both(keep, inside_keep(a.model.regions, a.world2area, vertices[i]))
            if keep is not None:
                s = FilteredSampler(s, keep, cfg.filter_draw_factor)
            fit = fits[i]
            return s if fit is None else GraspFilteredSampler(s, fit, cfg.grasp_draw_factor)

        problem = MultiProblem([o[0] for o in oin], [a[0] for a in ain], factory, 0.0)
        mcfg = cfg.multi.model_copy(update={"seed": cfg.seed})
        mp = multi_plan(problem, self.stability, self.preference, mcfg,
                        descriptors=([o[1] for o in oin], [a[1] for a in ain]))
        check = self._check
        if self.check_placement is not None and cfg.max_checks > 0 and cfg.check_rounds > 0:
            model_ids = [self.knowledge.objects[o].model_id for o in objs]

            def joint_check(i: int, W: FloatArray, k: int, pile: Sequence[tuple[int, FloatArray]]) -> bool:
                # the check knows models on areas only: a pile, or an object of no known model, passes
                mid = model_ids[i]
                return bool(pile) or mid is None or check(mid, W, areas[k])

            mp = refine_by_check(mp, joint_check, mcfg, max_rounds=cfg.check_rounds)
        inst, geom = mp.instance, mp.geometry
        rejected = self.goal.rejected
        for i, oid in enumerate(objs):
            ranked: list[Placement] = []
            if i in mp.world2obj:
                W = mp.world2obj[i]
                kind, b = mp.base[i]
                support = objs[b] if kind == "object" else None
                area = areas[b] if kind == "area" else self._bottom_area(i, mp.base, areas)
                ranked.append(self._placement(oid, area, W, float("inf"), support, "ilp"))
            vs = np.flatnonzero((inst.obj == i) & ~inst.on_object & (inst.base != geom.unplaced_area))
            for v in vs[np.argsort(-inst.score[vs], kind="stable")]:
                ranked.append(self._placement(oid, areas[int(inst.base[v])], geom.pose[v], float(inst.score[v]),
                                              None, "alternative"))
            # a held object's area candidates were drawn through its grasp's fit already
            # (GraspFilteredSampler); a placement on another object was not
            fit = fits[i]
            seen: set[str] = set()
            uniq = []
            for p in ranked:
                if p.id in seen or p.id in rejected:
                    continue
                seen.add(p.id)
                if fit is not None and p.support_id is not None and p.world2obj is not None:
                    turned = fit(p.world2obj)
                    if turned is None:
                        continue
                    p = replace(p, world2obj=turned)
                uniq.append(p)
                if len(uniq) >= cfg.alternatives:
                    break
            uniq = self._checked(oid, uniq)
            self._out[oid] = uniq
            if uniq and uniq[0].world2obj is not None:
                self._planned.append((oin[i][2].shape, uniq[0].world2obj))
        self.stats.append({"objects": objs, "areas": areas, "seconds": round(time.perf_counter() - t0, 2),
                           "used": mp.stats.get("used"), "unplaced": [objs[k] for k in mp.stats.get("unplaced", [])],
                           "stacked": mp.stats.get("stacked", 0), "check": mp.stats.get("check")})

    @staticmethod
    def _bottom_area(i: int, base: Mapping[int, tuple[str, int]], areas: list[str]) -> str:
        seen = {i}
        kind, b = base[i]
        while kind == "object" and b not in seen:
            seen.add(b)
            kind, b = base[b]
        return areas[b] if kind == "area" else areas[0]

    @staticmethod
    def _placement(oid: str, area: str, W: FloatArray, score: float, support: str | None, how: str) -> Placement:
        x, y, z = (float(v) for v in W[:3, 3])
        yaw = float(np.degrees(yaw_of(W)))
        up = tuple(int(round(float(v))) for v in W[2, :3])
        pid = f"{oid}@{area}:{x:.2f},{y:.2f},{z:.2f},{yaw:.0f},{up}" + (f"^{support}" if support else "")
        return Placement(id=pid, object_id=oid, area_id=area, world2obj=np.array(W, dtype=np.float64),
                         score=score, support_id=support, extra={"how": how})

    def _checked(self, oid: str, ranked: list[Placement]) -> list[Placement]:
        """The paper's protocol: simulated check of the top candidates, failures moved last."""
        model_id = self.knowledge.objects[oid].model_id
        if self.check_placement is None or model_id is None or self.config.max_checks <= 0:
            return ranked
        flat = [p for p in ranked if p.support_id is None]
        head, rejected = first_passing_placement(flat, model_id, self._check, self.config.max_checks,
                                                 keep_order=True)
        rej = set(rejected)
        stacked = [p for p in ranked if p.support_id is not None]
        bad = [p for p in flat if p.id in rej]
        rest = [p for p in flat if p.id not in rej and (head is None or p.id != head.id)]
        return stacked + ([head] if head is not None else []) + rest + bad


class GraspFilteredSampler:
    """A held object's sampler: only the placements its grasp can make.

    It draws ``factor`` times as many candidates and keeps, turned for the grasp, those the
    hand can make (``fit``), up to the number asked for. A held object's strategy would
    otherwise score a handful of candidates per area that the grasp rules out (measured in
    tidy-small: a bottle registered as lying and held across its side, none of the 40 kept per
    area clear; lying placements were never drawn).
    """

    def __init__(self, inner: Sampler, fit: Callable[[FloatArray], FloatArray | None], factor: int = 4) -> None:
        self.inner = inner
        self.fit = fit
        self.factor = factor

    def sample(self, n: int, rng: np.random.Generator, check_collision: bool = True) -> Candidates:
        """Up to ``n`` candidates the grasp can make (world2obj turned for it)."""
        c = self.inner.sample(n * self.factor, rng, check_collision)
        keep: list[int] = []
        poses: list[FloatArray] = []
        for k in range(len(c)):
            W = self.fit(c.world2obj[k])
            if W is not None:
                keep.append(k)
                poses.append(W)
                if len(keep) >= n:
                    break
        return c.subset(np.array(keep, dtype=np.intp), np.array(poses) if poses else np.zeros((0, 4, 4)))


ProblemHook = Callable[[MultiProblem], None]

__all__ = ["GraspFilteredSampler", "InferConfig", "InferStrategySkill", "MapAreaModel", "box_geometry",
           "object_geometry"]
