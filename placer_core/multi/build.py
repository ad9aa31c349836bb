"""The strategy instance of a scene from clouds, its pruning, the ILP and the decoded poses.

Construction (:func:`build_instance`), all from the problem's clouds and geometry:

1. Semantic scores: theta_p . phi_p for every (object, area) pair and every (object, object)
   pair (the latter for stacking), from the 801 semantic features of the clouds.  One model
   for all objects, or one per object (:func:`semantic_scores`: an evaluation that keeps every
   object new to the model scoring it, without leaving its whole category out).
2. Area pruning: each object keeps its ``areas_per_object`` best areas by semantic score.  The
   semantic term is the same for every placement in an area, so a worse area only enters the
   optimum when the better ones are full; three areas keep a fallback while cutting the
   sampling and featurising cost by the number of areas (13 in apt-1).
3. Area candidates: ``n_raw`` draws of the candidate sampler (lowered, fcl-checked against the
   area and the scene's other areas), of which the axis-aligned ones are kept: their rotation
   relative to the area is one of the 24 configurations.  Location = the cell of the origin on
   the region's grid (``AreaInput.region_cells``: 10 cm on surfaces as in the paper, 2 cm in
   slots and on rods); one candidate per (configuration, location); at most ``max_per_pair``
   featurised (random subset).
4. Stability scores theta_s . phi_s (178 features against the area cloud).
5. Stacking candidates: for object ``i``, its ``stack_bases`` best base objects ``r`` by
   stacking preference, each in its ``base_configs`` best configurations ``t`` (those of its
   best area variables).  ``r`` is laid in configuration ``t`` on a plane in a yaw-free local
   frame and ``i`` is sampled on its top (a 3 cm box over ``r``'s centre), lowered; features
   against ``r``'s cloud; the ``stack_keep`` best per (i, r, t).  Variables whose base is not
   larger in the paper's projected-area order are inadmissible (never chosen).  With
   ``pile_rule``, the instance's ``pile_ok`` (theta_p positive for the object on the area) lets
   an object be stacked only in a pile on such an area, and base objects with candidates on
   one are tried first (a shoe piled on a book on the table was the commonest wrong placement
   of the scenes: 14 of 29 at 40b82da).
6. Weights :func:`~placer_core.multi.learn.paper_weight` (soft AND of the two scores).
7. Pruning :func:`~placer_core.strategy.prune_top_k` (``top_k`` per object, ``min_area`` area
   variables in distinct slots; see its docstring), then conflicts: python-fcl tests between
   the kept area variables of different objects whose world AABBs overlap.
8. A virtual "unplaced" area with one location per object and weight -50 keeps the ILP
   feasible when the sampled candidates cannot hold every object (reported, never chosen
   otherwise).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import fcl
import numpy as np
from numpy.typing import NDArray

from placer_core.candidates import CandidateSampler, SamplingBox
from placer_core.collision import CollisionShape
from placer_core.evaluation.semantic import CloudDescriptors, describe_cloud
from placer_core.features.config import MULTI_CONFIG
from placer_core.features.stability import StabilityFeaturizer
from placer_core.geometry import FloatArray, invert_transform, transform_from, transform_points
from placer_core.multi.learn import Pair, PreferenceModel, StabilityModel, paper_weight
from placer_core.multi.problem import ROTATIONS, AreaInput, MultiConfig, MultiProblem, config_index
from placer_core.strategy import (
    Assignment,
    StrategyInfeasible,
    StrategyInstance,
    prune_top_k,
    solve_ilp,
    solve_lp_round,
)

__all__ = ["PlanGeometry", "MultiPlan", "build_instance", "decode", "plan", "solve_instance", "assemble",
           "describe_area", "describe_problem", "semantic_scores", "UNPLACED_WEIGHT"]

UNPLACED_WEIGHT = -50.0


@dataclass(frozen=True)
class PlanGeometry:
    """Poses behind the instance's variables.

    Attributes:
        pose: (V, 4, 4): area variables: world2obj; stacking variables: local2obj in the base's
            yaw-free local frame (the base resting at ``base_local[(r, t)]``); the virtual
            "unplaced" variables: identity.
        base_local: (r, t) -> local2base (4, 4), the base r in configuration t on the plane z = 0.
        unplaced_area: index of the virtual area (``n_areas - 1``).
        stability: (V,) theta_s scores; semantic: (V,) theta_p scores.
    """

    pose: FloatArray
    base_local: dict[tuple[int, int], FloatArray]
    unplaced_area: int
    stability: FloatArray
    semantic: FloatArray


@dataclass
class MultiPlan:
    """A solved strategy with world poses.

    Attributes:
        instance: the (pruned) strategy instance.
        geometry: its poses.
        assignment: the solver's choice.
        world2obj: object index -> planned world pose (4, 4); unplaced objects are absent.
        base: object index -> ("area", area index) or ("object", object index).
        order: placed objects, bottom of every pile first.
        stats: sizes and timings (see :func:`plan`).
    """

    instance: StrategyInstance
    geometry: PlanGeometry
    assignment: Assignment
    world2obj: dict[int, FloatArray]
    base: dict[int, tuple[str, int]]
    order: list[int]
    stats: dict[str, Any] = field(default_factory=dict)


def describe_area(area: AreaInput) -> CloudDescriptors:
    """Semantic descriptors of an area's cloud, as the training areas are described.

    The cloud is described in the area's own frame (``world2area``; the training areas were
    described standing at the origin, unrotated): the FPFH normals are oriented towards the
    origin, and its voxel grid and the Zernike grid are axis-aligned, so neither a moved nor a
    yawed copy of a cloud describes the same. ``top`` is then set to the cloud's 99th-percentile
    height in the world (the base-height feature).
    """
    pts = np.asarray(area.cloud, dtype=np.float64)
    d = describe_cloud(transform_points(invert_transform(area.world2area), pts), area.colors)
    return dataclasses.replace(d, top=float(np.percentile(pts[:, 2], 99)))


def describe_problem(problem: MultiProblem) -> tuple[list[CloudDescriptors], list[CloudDescriptors]]:
    """Semantic descriptors of every object cloud (object frame) and area cloud (:func:`describe_area`)."""
    od = [describe_cloud(o.cloud, o.colors) for o in problem.objects]
    return od, [describe_area(a) for a in problem.areas]


def projected_areas(clouds: list[FloatArray]) -> FloatArray:
    """(n, 24) XY-projected bounding-box area (m^2) of each object cloud in each configuration."""
    out = np.zeros((len(clouds), len(ROTATIONS)))
    for i, c in enumerate(clouds):
        for j, A in enumerate(ROTATIONS):
            e = np.ptp(c @ A.T, axis=0)
            out[i, j] = float(e[0] * e[1])
    return out


def _thin(points: FloatArray, n: int, seed: int) -> FloatArray:
    if len(points) <= n:
        return points
    return points[np.random.default_rng(seed).choice(len(points), n, replace=False)]


def _resting(cloud: FloatArray, A: FloatArray) -> FloatArray:
    """local2obj: rotation A, lowest point on z = 0, AABB centre over the origin."""
    p = cloud @ A.T
    return transform_from(A, (0.0, 0.0, -float(p[:, 2].min())))


class _Rows:
    def __init__(self) -> None:
        self.cols: dict[str, list[Any]] = {k: [] for k in ("obj", "config", "on", "base", "bconf", "loc", "stab",
                                                            "sem", "pose")}

    def add(self, obj: int, config: int, on: bool, base: int, bconf: int, loc: int, stab: float, sem: float,
            pose: FloatArray) -> None:
        for k, v in zip(self.cols, (obj, config, on, base, bconf, loc, stab, sem, pose), strict=True):
            self.cols[k].append(v)

    def __len__(self) -> int:
        return len(self.cols["obj"])


def semantic_scores(preference: PreferenceModel | Sequence[PreferenceModel], od: Sequence[CloudDescriptors],
                    ad: Sequence[CloudDescriptors], area_heights: Sequence[float], stacking: bool = True
                    ) -> tuple[FloatArray, FloatArray]:
    """theta_p . phi_p of every (object, area) pair (n, m) and (object, base object) pair (n, n).

    Args:
        preference: one model, or one per object (row ``i`` scored by ``preference[i]``; objects
            sharing a model are scored in one batch).
        od: the n objects' descriptors.
        ad: the m areas' descriptors.
        area_heights: (m,) each area's base height above the floor, m.
        stacking: also score object bases (else that matrix is -inf).
    """
    n, m = len(od), len(ad)
    models = [preference] * n if isinstance(preference, PreferenceModel) else list(preference)
    if len(models) != n:
        raise ValueError(f"placer_core/multi/build.py: preference: expected one model or {n} (one per object), "
                         f"got {len(models)}")
    sem_area = np.zeros((n, m))
    sem_obj = np.full((n, n), -np.inf)
    groups: dict[int, list[int]] = {}
    for i, model in enumerate(models):
        groups.setdefault(id(model), []).append(i)
    for rows in groups.values():
        model = models[rows[0]]
        pairs: list[Pair] = [(od[i], ad[a], float(area_heights[a])) for i in rows for a in range(m)]
        sem_area[rows] = model.decision(pairs).reshape(len(rows), m)
        if stacking:
            sem_obj[rows] = model.decision([(od[i], od[r], 0.0) for i in rows for r in range(n)]).reshape(len(rows), n)
    return sem_area, sem_obj


def build_instance(problem: MultiProblem, stability: StabilityModel,
                   preference: PreferenceModel | Sequence[PreferenceModel], config: MultiConfig | None = None,
                   descriptors: tuple[list[CloudDescriptors], list[CloudDescriptors]] | None = None,
                   ) -> tuple[StrategyInstance, PlanGeometry, dict[str, Any]]:
    """The pruned strategy instance of a problem (module docstring: steps and pruning).

    Returns:
        (instance, geometry, stats) where stats holds candidate counts and seconds per step.
    """
    cfg = config or MultiConfig()
    t0 = time.perf_counter()
    n, m = len(problem.objects), len(problem.areas)
    if n == 0 or m == 0:
        raise ValueError("placer_core/multi/build.py: problem: needs at least one object and one area")
    od, ad = descriptors if descriptors is not None else describe_problem(problem)
    sem_area, sem_obj = semantic_scores(preference, od, ad, [float(d.top) - problem.floor_z for d in ad], cfg.stacking)
    t_sem = time.perf_counter()

    rng = np.random.default_rng(cfg.seed)
    pts = [_thin(np.asarray(o.cloud, dtype=np.float64), cfg.stability_points, cfg.seed + i)
           for i, o in enumerate(problem.objects)]
    parea = projected_areas([np.asarray(o.cloud, dtype=np.float64) for o in problem.objects])
    rows = _Rows()
    featurizers: dict[int, StabilityFeaturizer] = {}
    slot_ids: list[dict[tuple[int, int, int], int]] = [{} for _ in range(m)]
    n_drawn = 0
    # the areas each object's candidates were drawn on, and where each may be stacked
    drawn_on: list[set[int]] = [set() for _ in range(n)]
    pile_ok = np.zeros((n, m + 1), dtype=bool)
    pile_ok[:, :m] = sem_area > 0.0
    for i in range(n):
        for a in np.argsort(-sem_area[i], kind="stable")[: cfg.areas_per_object]:
            a = int(a)
            drawn_on[i].add(a)
            area = problem.areas[a]
            sampler = problem.sampler(i, a)
            cand = sampler.sample(cfg.n_raw, rng)
            n_drawn += cfg.n_raw
            Ra = area.world2area[:3, :3]
            area2world = invert_transform(area.world2area)
            seen: dict[tuple[int, int], int] = {}
            for k in np.flatnonzero(cand.kind == 0):
                T = cand.world2obj[k]
                j = config_index(Ra.T @ T[:3, :3])
                b = int(cand.box[k])
                cell = area.region_cells[b] if b < len(area.region_cells) else 0.1
                p = area2world[:3, :3] @ T[:3, 3] + area2world[:3, 3]
                slot = (b, int(np.floor(p[0] / cell)), int(np.floor(p[1] / cell)))
                loc = slot_ids[a].setdefault(slot, len(slot_ids[a]))
                seen.setdefault((j, loc), int(k))
            keys = list(seen)
            if len(keys) > cfg.max_per_pair:
                keys = [keys[q] for q in np.sort(rng.choice(len(keys), cfg.max_per_pair, replace=False))]
            if not keys:
                continue
            if a not in featurizers:
                featurizers[a] = StabilityFeaturizer(area.cloud, MULTI_CONFIG)
            poses = cand.world2obj[[seen[key] for key in keys]]
            s = stability.decision(featurizers[a].batch(pts[i], poses))
            for (j, loc), T, sv in zip(keys, poses, s, strict=True):
                rows.add(i, j, False, a, -1, loc, float(sv), float(sem_area[i, a]), T)
    n_area_rows = len(rows)
    t_area = time.perf_counter()

    base_local: dict[tuple[int, int], FloatArray] = {}
    if cfg.stacking and n > 1:
        obj = np.asarray(rows.cols["obj"])
        w_area = paper_weight(rows.cols["stab"], rows.cols["sem"], cfg.weight)
        states: dict[int, list[int]] = {}
        for r in range(n):
            vr = np.flatnonzero(obj == r)
            best: dict[int, float] = {}
            for v in vr:
                j = int(rows.cols["config"][v])
                best[j] = max(best.get(j, -np.inf), float(w_area[v]))
            states[r] = sorted(best, key=lambda j: -best[j])[: cfg.base_configs]
        loc_counter = 0
        for i in range(n):
            order = [int(r) for r in np.argsort(-sem_obj[i], kind="stable") if int(r) != i]
            if cfg.pile_rule:  # bases that can stand where i may be first (stable: by preference)
                order.sort(key=lambda r: not any(pile_ok[i, a] for a in drawn_on[r]))
            bases = [r for r in order if states[r] and max(parea[r, t] for t in states[r]) > parea[i].min()]
            for r in bases[: cfg.stack_bases]:
                for t in states[r]:
                    if parea[r, t] <= parea[i].min():
                        continue
                    key = (r, t)
                    if key not in base_local:
                        base_local[key] = _resting(np.asarray(problem.objects[r].cloud), ROTATIONS[t])
                    L = base_local[key]
                    base_cloud = transform_points(L, np.asarray(problem.objects[r].cloud))
                    top = float(base_cloud[:, 2].max())
                    hi = float(np.linalg.norm(problem.objects[i].shape.extents())) / 2 + 0.01
                    box_local = transform_from(np.eye(3), (0.0, 0.0, top + hi / 2))
                    box = SamplingBox(invert_transform(L) @ box_local, (0.03, 0.03, hi))
                    sampler = CandidateSampler(problem.objects[i].shape, problem.objects[r].shape, L, [box],
                                               object_points=None, seed=cfg.seed)
                    cand = sampler.sample(cfg.stack_raw, rng)
                    n_drawn += cfg.stack_raw
                    seen_j: dict[int, int] = {}
                    for k in np.flatnonzero(cand.kind == 0):
                        seen_j.setdefault(config_index(cand.world2obj[k][:3, :3]), int(k))
                    if not seen_j:
                        continue
                    js = list(seen_j)
                    poses = cand.world2obj[[seen_j[j] for j in js]]
                    s = stability.decision(StabilityFeaturizer(base_cloud, MULTI_CONFIG).batch(pts[i], poses))
                    w = paper_weight(s, np.full(len(s), sem_obj[i, r]), cfg.weight)
                    for q in np.argsort(-w, kind="stable")[: cfg.stack_keep]:
                        rows.add(i, js[q], True, r, t, loc_counter, float(s[q]), float(sem_obj[i, r]), poses[q])
                        loc_counter += 1
    t_stack = time.perf_counter()

    unplaced = m
    for i in range(n):  # the virtual "unplaced" area: one location per object
        rows.add(i, 0, False, unplaced, -1, i, 0.0, 0.0, np.eye(4))
    c = rows.cols
    stab = np.asarray(c["stab"], dtype=np.float64)
    sem = np.asarray(c["sem"], dtype=np.float64)
    score = paper_weight(stab, sem, cfg.weight)
    is_unplaced = (~np.asarray(c["on"], dtype=bool)) & (np.asarray(c["base"]) == unplaced)
    score[is_unplaced] = UNPLACED_WEIGHT
    full = StrategyInstance(n, m + 1, np.asarray(c["obj"]), np.asarray(c["config"]), np.asarray(c["on"], dtype=bool),
                            np.asarray(c["base"]), np.asarray(c["bconf"]), np.asarray(c["loc"]), score, parea)
    pruned = prune_top_k(full, cfg.top_k, cfg.min_area)
    # prune_top_k keeps rows in order; rows are unique by (obj, config, on, base, bconf, loc)
    index = {k: v for v, k in enumerate(zip(full.obj.tolist(), full.config.tolist(), full.on_object.tolist(),
                                            full.base.tolist(), full.base_config.tolist(), full.location.tolist(),
                                            strict=True))}
    keep = np.array([index[k] for k in zip(pruned.obj.tolist(), pruned.config.tolist(), pruned.on_object.tolist(),
                                           pruned.base.tolist(), pruned.base_config.tolist(),
                                           pruned.location.tolist(), strict=True)], dtype=np.int64)
    # make sure every object keeps its unplaced fallback
    missing = [v for v in np.flatnonzero(is_unplaced) if v not in set(keep.tolist())]
    if missing:
        mask = np.zeros(full.n_variables, dtype=bool)
        mask[keep] = True
        mask[missing] = True
        keep = np.flatnonzero(mask)
    all_pose = np.stack(c["pose"])
    pose = all_pose[keep]
    t_prune = time.perf_counter()
    conflicts, n_tested = _conflicts(problem, full.obj[keep], full.on_object[keep], full.base[keep], pose, unplaced)
    inst = StrategyInstance(n, m + 1, full.obj[keep], full.config[keep], full.on_object[keep], full.base[keep],
                            full.base_config[keep], full.location[keep], full.score[keep], parea, conflicts,
                            pile_ok if cfg.pile_rule else None)
    t_conf = time.perf_counter()
    geom = PlanGeometry(pose, base_local, unplaced, stab[keep], sem[keep])
    stats = {"objects": n, "areas": m, "candidates_drawn": n_drawn, "area_variables_full": n_area_rows,
             "stacking_variables_full": len(rows) - n_area_rows - n, "variables_full": full.n_variables,
             "variables_pruned": inst.n_variables, "conflict_pairs_tested": n_tested,
             "conflicts": int(conflicts.shape[0]),
             "seconds": {"semantic": t_sem - t0, "area_candidates": t_area - t_sem, "stacking": t_stack - t_area,
                         "prune": t_prune - t_stack, "conflicts": t_conf - t_prune, "total": t_conf - t0},
             "semantic_area_scores": sem_area}
    return inst, geom, stats


def _aabbs(problem: MultiProblem, obj: NDArray[np.int64], pose: FloatArray) -> tuple[FloatArray, FloatArray]:
    corners = []
    for o in problem.objects:
        lo, hi = np.asarray(o.shape.bounds())
        corners.append(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]))
    lo = np.empty((len(obj), 3))
    hi = np.empty((len(obj), 3))
    for v, (i, T) in enumerate(zip(obj, pose, strict=True)):
        w = corners[int(i)] @ T[:3, :3].T + T[:3, 3]
        lo[v], hi[v] = w.min(0), w.max(0)
    return lo, hi


def _conflicts(problem: MultiProblem, obj: NDArray[np.int64], on: NDArray[np.bool_], base: NDArray[np.int64],
               pose: FloatArray, unplaced: int) -> tuple[NDArray[np.int64], int]:
    """fcl-overlapping pairs of area variables of different objects (AABB broad phase first)."""
    t = np.flatnonzero(~on & (base != unplaced))
    if t.size < 2:
        return np.zeros((0, 2), dtype=np.int64), 0
    lo, hi = _aabbs(problem, obj[t], pose[t])
    shrink = 1e-3  # touching neighbours are not overlapping
    ov = np.all((lo[:, None, :] < hi[None, :, :] - shrink) & (lo[None, :, :] < hi[:, None, :] - shrink), axis=2)
    ov &= obj[t][:, None] != obj[t][None, :]
    a_idx, b_idx = np.nonzero(np.triu(ov, 1))
    shapes: dict[int, CollisionShape] = {}

    def moved(v: int) -> list[fcl.CollisionObject]:
        if v not in shapes:
            shapes[v] = CollisionShape(problem.objects[int(obj[v])].shape, pose[v])
        return shapes[v].objects

    req = fcl.CollisionRequest()
    out = []
    for a, b in zip(t[a_idx], t[b_idx], strict=True):
        hit = False
        for oa in moved(int(a)):
            for ob in moved(int(b)):
                res = fcl.CollisionResult()
                if fcl.collide(oa, ob, req, res):
                    hit = True
                    break
            if hit:
                break
        if hit:
            out.append((int(a), int(b)))
    return (np.array(out, dtype=np.int64).reshape(-1, 2), int(a_idx.size))


def decode(inst: StrategyInstance, geom: PlanGeometry, assignment: Assignment
           ) -> tuple[dict[int, FloatArray], dict[int, tuple[str, int]], list[int]]:
    """World poses of the chosen variables, bases, and a bottom-first order of the placed objects.

    A stacked object's world pose is ``world2base @ inv(local2base) @ local2obj``: its base's
    planned world pose carried through the base's yaw-free local frame.
    """
    chosen = {p.object: p for p in assignment.placements if p is not None}
    world: dict[int, FloatArray] = {}
    base: dict[int, tuple[str, int]] = {}
    order: list[int] = []

    def resolve(i: int, depth: int = 0) -> FloatArray | None:
        if i in world:
            return world[i]
        p = chosen.get(i)
        if p is None or depth > inst.n_objects:
            return None
        if not p.on_object:
            if p.base == geom.unplaced_area:
                return None
            world[i] = geom.pose[p.variable]
            base[i] = ("area", p.base)
        else:
            below = resolve(p.base, depth + 1)
            if below is None:
                return None
            world[i] = below @ invert_transform(geom.base_local[(p.base, p.base_config)]) @ geom.pose[p.variable]
            base[i] = ("object", p.base)
        order.append(i)
        return world[i]

    for i in range(inst.n_objects):
        resolve(i)
    return world, base, order


def plan(problem: MultiProblem, stability: StabilityModel, preference: PreferenceModel | Sequence[PreferenceModel],
         config: MultiConfig | None = None,
         descriptors: tuple[list[CloudDescriptors], list[CloudDescriptors]] | None = None) -> MultiPlan:
    """Build, solve (exact ILP and LP relaxation + rounding) and decode a placing strategy.

    ``stats`` adds ``ilp`` / ``lp`` {method, status, seconds, objective, feasible}, ``lp_bound``,
    ``gap`` (LP bound - ILP objective), ``rounding_gap`` (ILP - rounded objective) and
    ``unplaced`` (objects on the virtual area).  The exact ILP is used when it returns an
    incumbent, else the rounded LP.  ``preference``: one model, or one per object
    (:func:`semantic_scores`).
    """
    cfg = config or MultiConfig()
    inst, geom, stats = build_instance(problem, stability, preference, cfg, descriptors)
    use, solve_stats = solve_instance(inst, cfg)
    return assemble(inst, geom, use, stats | solve_stats)


def assemble(inst: StrategyInstance, geom: PlanGeometry, assignment: Assignment, stats: dict[str, Any]) -> MultiPlan:
    """The plan of a solved instance: decoded poses, with ``unplaced`` and ``stacked`` added to ``stats``."""
    world, base, order = decode(inst, geom, assignment)
    stats = stats | {"unplaced": [i for i in range(inst.n_objects) if i not in world],
                     "stacked": sum(1 for k in base.values() if k[0] == "object")}
    return MultiPlan(inst, geom, assignment, world, base, order, stats)


def solve_instance(inst: StrategyInstance, config: MultiConfig | None = None) -> tuple[Assignment, dict[str, Any]]:
    """Exact ILP and LP relaxation + rounding of an instance; the ILP's answer when it has one.

    Returns:
        (the assignment used, stats: ``ilp`` / ``lp`` {method, status, seconds, objective,
        feasible}, ``lp_bound``, ``gap`` (LP bound - ILP objective), ``rounding_gap`` (ILP -
        rounded objective), ``used``).
    """
    cfg = config or MultiConfig()
    ilp: Assignment | None = None
    try:
        ilp = solve_ilp(inst, cfg.solver, cfg.time_limit)  # type: ignore[arg-type]
    except StrategyInfeasible:
        ilp = None
    lp = solve_lp_round(inst, cfg.solver, cfg.time_limit)  # type: ignore[arg-type]
    use = ilp if ilp is not None and all(p is not None for p in ilp.placements) else lp
    stats: dict[str, Any] = {
        "ilp": None if ilp is None else {"method": ilp.method, "status": ilp.status, "seconds": ilp.seconds,
                                         "objective": ilp.objective, "feasible": ilp.feasible},
        "lp": {"method": lp.method, "status": lp.status, "seconds": lp.seconds, "objective": lp.objective,
               "feasible": lp.feasible},
        "lp_bound": lp.lp_bound,
        "gap": None if ilp is None or lp.lp_bound is None else float(lp.lp_bound - ilp.objective),
        "rounding_gap": None if ilp is None else float(ilp.objective - lp.objective),
        "used": use.method}
    return use, stats
