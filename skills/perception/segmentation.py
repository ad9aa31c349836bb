"""Scene segmentation: placing areas and loose objects from a world-frame view cloud.

Steps (world frame, +Z up, the floor at z = 0):

1. downsample to one representative point per ``voxel`` (labels are mapped back to every
   input point at the end by nearest neighbour);
2. floor: points below the floor band whose normal is near-vertical. Without a sensor origin
   the band is ``floor_height`` everywhere; given the origin it grows with the range, as the
   Kinect's depth noise does (``floor_band_per_m`` x range, clipped to
   ``[floor_min_height, floor_height]``): near the robot a pen or a mouse pad lying on the
   floor (1 cm tall) stands out of the band instead of being taken for floor;
3. planes, iteratively (RANSAC ``segment_plane`` on what is left, each plane's inliers split
   into connected patches by DBSCAN): near-horizontal patches of at least ``min_plane_area``
   are support planes (table tops, shelf levels); near-vertical patches at least
   ``wall_min_height`` tall and ``wall_min_width`` wide are walls; other patches go back;
4. DBSCAN clusters of the rest: a cluster under a support plane (legs, edges) joins that
   plane's area; a support plane inside a cluster's box (shelf levels between side panels)
   joins that cluster; other clusters are areas when large (``object_max_extent``) or when
   they overlap a caller-given ``known_areas`` box (fixed furniture from the map), else
   objects, each with the support (plane/floor/area) it rests on;
5. given the points' colours: clusters of floor-band points not of the floor's colour
   (:mod:`skills.perception.floor_colour`: a pen lying on the floor is inside the band at
   the survey's ranges) join the object found by shape whose box they touch, or are objects
   of their own, unless they are a wall's foot, part of an area or too big.

Objects standing *in* a rack touch it and merge with it: re-observe such areas with
:mod:`skills.perception.verification` instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict
from scipy.spatial import ConvexHull, QhullError, cKDTree

from placer_core.geometry import FloatArray, check_points
from skills.perception.clouds import o3d_threads, to_o3d, voxel_down_counts
from skills.perception.floor_colour import FloorColourConfig, check_colours, floor_colour_clusters

IntArray = NDArray[np.int64]
WALL = -2
UNASSIGNED = -1


class SegmentationConfig(BaseModel):
    """Parameters of scene segmentation (metres, degrees)."""

    model_config = ConfigDict(extra="forbid")

    voxel: float = 0.02
    floor_height: float = 0.025
    # 3 sigma of a floor point's height at 1 m range: the depth noise (1.4 mm/m^2 x r^2, the
    # Kinect model's default) seen from the head (about 1.4 m up), so sigma_z ~ 2 mm x r
    floor_band_per_m: float = 0.006
    floor_min_height: float = 0.005
    normal_radius: float = 0.05
    plane_distance: float = 0.012
    plane_iterations: int = 300
    ransac_sample: int = 4000
    max_planes: int = 16
    wall_band: float = 0.06
    plane_band: float = 0.03
    wall_max_thickness: float = 0.08
    min_plane_area: float = 0.08
    horizontal_tol_deg: float = 10.0
    vertical_tol_deg: float = 10.0
    wall_min_height: float = 1.0
    wall_min_width: float = 1.0
    patch_eps: float = 0.05
    cluster_eps: float = 0.045
    cluster_min_points: int = 8
    min_segment_points: int = 20
    floor_remnant_height: float = 0.04
    # with a sensor origin: a cluster is floor noise when its top (90th percentile) is below
    # this many floor bands at its range
    floor_remnant_bands: float = 1.6
    # a cluster of few voxels is still an object when many points saw it (a small bottle
    # 2 cm across, 1.9 m away: 12 voxels of 2 cm, 800 points)
    small_object_min_voxels: int = 6
    small_object_min_points: int = 150
    # a cluster longer than object_max_extent is still an object when it is low and small in
    # plan (a keyboard on the floor: 45 x 14 x 3 cm), unless it touches a known area
    low_object_top: float = 0.12
    low_object_max_area: float = 0.1
    # with the map's areas given (known_areas), what is not one of them is an object up to this
    # size (a 33 x 21 cm box's cluster measures 39 x 26 cm with the noise at its foot)
    mapped_object_max_extent: float = 0.5
    object_max_extent: float = 0.35
    support_tol: float = 0.04
    merge_margin: float = 0.06
    absorb_overlap: float = 0.7
    # with colours given: thin objects of the floor band told from the floor by colour
    floor_colour: FloorColourConfig = FloorColourConfig()
    # a colour cluster this close (in plan) to an object found by shape is part of it
    colour_merge_margin: float = 0.02
    seed: int = 0


@dataclass(frozen=True)
class Segment:
    """One segment of the view.

    Attributes:
        kind: "area" (a placing area) or "object" (a loose object).
        structure: "floor", "plane" (support plane, possibly with what holds it up),
            "structure" (rack, holder, shelf: a cluster) or "object".
        indices: (K,) indices into the input cloud.
        points: (K, 3) its points, world frame.
        bbox_min: (3,) world axis-aligned box minimum.
        bbox_max: (3,) maximum.
        centroid: (3,) mean point.
        height: support-plane height (z, m) for planes and the floor, else the box top.
        support: index of the segment it rests on (objects and areas on planes), or -1.
    """

    kind: Literal["area", "object"]
    structure: Literal["floor", "plane", "structure", "object"]
    indices: IntArray
    points: FloatArray
    bbox_min: FloatArray
    bbox_max: FloatArray
    centroid: FloatArray
    height: float
    support: int = -1

    @property
    def extents(self) -> FloatArray:
        """(3,) side lengths of the world axis-aligned box."""
        return self.bbox_max - self.bbox_min


@dataclass(frozen=True)
class SceneSegmentation:
    """Result of :func:`segment_scene`.

    Attributes:
        segments: areas and objects.
        labels: (N,) per input point: segment index, ``WALL`` (-2) or ``UNASSIGNED`` (-1).
    """

    segments: tuple[Segment, ...]
    labels: IntArray

    @property
    def areas(self) -> list[Segment]:
        """The area segments (floor, planes, structures)."""
        return [s for s in self.segments if s.kind == "area"]

    @property
    def objects(self) -> list[Segment]:
        """The object segments."""
        return [s for s in self.segments if s.kind == "object"]


def _dbscan(P: FloatArray, eps: float, min_points: int) -> IntArray:
    if len(P) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(to_o3d(P).cluster_dbscan(eps=eps, min_points=min_points), dtype=np.int64)


def _boxes_touch(amin: FloatArray, amax: FloatArray, bmin: FloatArray, bmax: FloatArray, m: float) -> bool:
    return bool(np.all(amin[:2] <= bmax[:2] + m) and np.all(bmin[:2] <= amax[:2] + m))


@dataclass
class _Group:
    structure: str
    members: list[IntArray]
    height: float

    def idx(self) -> IntArray:
        return np.concatenate(self.members)


def floor_band(cfg: SegmentationConfig, points: FloatArray, origin: FloatArray | None) -> FloatArray:
    """(N,) height below which a near-horizontal point of ``points`` (N, 3) counts as floor.

    ``origin``: (3,) world position of the sensor that saw the points, or None (a constant band).
    """
    if origin is None:
        return np.full(len(points), cfg.floor_height)
    r = np.linalg.norm(points - np.asarray(origin, dtype=np.float64)[None, :], axis=1)
    return np.clip(cfg.floor_band_per_m * r, cfg.floor_min_height, cfg.floor_height)


def _segment_scene(points: ArrayLike, config: SegmentationConfig | None = None,
                   known_areas: Sequence[tuple[ArrayLike, ArrayLike]] = (),
                   origin: ArrayLike | None = None, colors: ArrayLike | None = None) -> SceneSegmentation:
    """Segment a world-frame view cloud into placing areas and loose objects.

    Args:
        points: (N, 3) world-frame points (+Z up, floor at z = 0).
        config: parameters.
        known_areas: world axis-aligned boxes (min (3,), max (3,)) of fixed areas known from
            the map; a cluster overlapping one is an area whatever its size.
        origin: (3,) world position of the sensor (the views of one head sweep share it to a
            few cm); given, the floor band follows the depth noise (see the module docstring).
        colors: (N, 3) RGB in [0, 1] of the points, or None; given, thin objects lying in the
            floor band are found by their colour (step 5 of the module docstring).
    """
    cfg = config or SegmentationConfig()
    C_all = None if colors is None else check_colours(colors, len(np.asarray(points).reshape(-1, 3)),
                                                      "segment_scene colors")
    o = None if origin is None else check_points(np.asarray(origin, dtype=np.float64)[None, :], "origin")[0]
    P_all = check_points(points, "segment_scene points")
    sub, raw = voxel_down_counts(P_all, cfg.voxel)
    D = P_all[sub]
    n = len(D)
    if n == 0:
        return SceneSegmentation((), np.full(len(P_all), UNASSIGNED, dtype=np.int64))
    pc = to_o3d(D)
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=cfg.normal_radius, max_nn=16))
    N = np.asarray(pc.normals)
    cos_h = np.cos(np.radians(cfg.horizontal_tol_deg))
    sin_v = np.sin(np.radians(cfg.vertical_tol_deg))

    # Floor ------------------------------------------------------------------------------
    floor_h = floor_band(cfg, D, o)
    floor = (D[:, 2] < floor_h) & ((np.abs(N[:, 2]) > cos_h) | (D[:, 2] < floor_h / 2))
    free = ~floor
    wall = np.zeros(n, dtype=bool)
    groups: list[_Group] = []
    if floor.any():
        groups.append(_Group("floor", [np.flatnonzero(floor)], 0.0))

    # Planes -----------------------------------------------------------------------------
    o3d.utility.random.seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    min_plane_pts = max(10, int(cfg.min_plane_area / cfg.voxel**2 * 0.5))
    candidates = free.copy()
    for _ in range(cfg.max_planes):
        idx = np.flatnonzero(candidates)
        if len(idx) < min_plane_pts:
            break
        # RANSAC on a random subset (fast), inliers over all candidates
        pick = idx if len(idx) <= cfg.ransac_sample else rng.choice(idx, cfg.ransac_sample, replace=False)
        model, _ = to_o3d(D[pick]).segment_plane(cfg.plane_distance, 3, cfg.plane_iterations)
        normal = np.asarray(model[:3]) / np.linalg.norm(model[:3])
        offset = float(model[3]) / float(np.linalg.norm(model[:3]))
        dist = np.abs(D[idx] @ normal + offset)
        inl_idx = idx[dist <= cfg.plane_distance]
        if len(inl_idx) < min_plane_pts:
            break
        candidates[inl_idx] = False  # never offered to RANSAC again
        horizontal, vertical = abs(normal[2]) > cos_h, abs(normal[2]) < sin_v
        lab = _dbscan(D[inl_idx], cfg.patch_eps, 5)
        for k in range(lab.max() + 1 if len(lab) else 0):
            patch = inl_idx[lab == k]
            Q = D[patch]
            ext = Q.max(axis=0) - Q.min(axis=0)
            if horizontal and len(patch) >= min_plane_pts:
                # keep only points whose own normal agrees (drops object sides grazing the plane)
                patch = patch[np.abs(N[patch, 2]) > cos_h]
                if len(patch) >= min_plane_pts:
                    # widen to the noisy points of a band over the patch (far planes are noisy)
                    lo, hi = D[patch].min(axis=0) - cfg.patch_eps, D[patch].max(axis=0) + cfg.patch_eps
                    band = np.flatnonzero(free & (np.abs(D @ normal + offset) <= cfg.plane_band)
                                          & (np.abs(N[:, 2]) > cos_h)
                                          & np.all((D[:, :2] >= lo[:2]) & (D[:, :2] <= hi[:2]), axis=1))
                    patch = np.union1d(patch, band)
                    candidates[patch] = False
                    groups.append(_Group("plane", [patch], float(np.median(D[patch, 2]))))
                    free[patch] = False
            elif vertical and ext[2] >= cfg.wall_min_height and np.hypot(ext[0], ext[1]) >= cfg.wall_min_width:
                # a wall: also take the noisy points of a wider band over the patch's extent
                lo, hi = Q.min(axis=0) - cfg.wall_band, Q.max(axis=0) + cfg.wall_band
                band = np.flatnonzero(free & (np.abs(D @ normal + offset) <= cfg.wall_band)
                                      & np.all((D >= lo) & (D <= hi), axis=1))
                wall[band] = True
                free[band] = False
                candidates[band] = False

    # Clusters ---------------------------------------------------------------------------
    rest = np.flatnonzero(free)
    lab = _dbscan(D[rest], cfg.cluster_eps, cfg.cluster_min_points)
    clusters = [rest[lab == k] for k in range(lab.max() + 1 if len(lab) else 0)]
    clusters = [c for c in clusters if len(c) >= cfg.min_segment_points
                or (len(c) >= cfg.small_object_min_voxels and int(raw[c].sum()) >= cfg.small_object_min_points)]
    planes = [g for g in groups if g.structure == "plane"]
    pboxes = [(D[g.idx()].min(axis=0), D[g.idx()].max(axis=0)) for g in planes]
    kb = [(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)) for a, b in known_areas]
    m, tol = cfg.merge_margin, cfg.support_tol
    objects: list[IntArray] = []
    seg_wall: list[IntArray] = []
    absorbed_planes: set[int] = set()
    for c in clusters:
        cmin, cmax = D[c].min(axis=0), D[c].max(axis=0)
        # flat noise of the far floor (with an origin, judged at the cluster's own range)
        remnant = cmax[2] < cfg.floor_remnant_height if o is None else \
            float(np.percentile(D[c, 2], 90)) < cfg.floor_remnant_bands * float(np.median(floor_h[c]))
        if remnant and groups and groups[0].structure == "floor":
            groups[0].members.append(c)
            continue
        # under a plane (legs, edges): join it
        top = float(np.percentile(D[c, 2], 95))
        under = [i for i, (g, (pmin, pmax)) in enumerate(zip(planes, pboxes, strict=True))
                 if top <= g.height + tol and cmin[2] < g.height - tol / 2
                 and np.all(cmin[:2] >= pmin[:2] - m) and np.all(cmax[:2] <= pmax[:2] + m)]
        if under:
            planes[max(under, key=lambda i: -planes[i].height)].members.append(c)
            continue
        if _is_wall(D[c], cfg):
            seg_wall.append(c)
            continue
        ext = cmax - cmin
        inside = [i for i, (g, (pmin, pmax)) in enumerate(zip(planes, pboxes, strict=True))
                  if i not in absorbed_planes and _xy_overlap(pmin, pmax, cmin - m, cmax + m) >= cfg.absorb_overlap
                  and cmin[2] - tol <= g.height <= cmax[2] + tol]
        known = _touches_known(cmin, cmax, kb)
        # sizes in plan along the cluster's own axes (a box turned 45 degrees is not bigger)
        long_side, short_side = _plan_extents(D[c])
        low_flat = cmax[2] <= cfg.low_object_top and long_side * short_side <= cfg.low_object_max_area
        max_extent = cfg.mapped_object_max_extent if kb else cfg.object_max_extent
        big = max(long_side, float(ext[2])) > max_extent and not low_flat
        if inside and not (known or big):
            # a small cluster around a plane patch is an object with a flat top (a box, a book
            # lying flat): the patch is part of it, not a shelf level between side panels
            objects.append(np.concatenate([c, *(planes[i].idx() for i in inside)]))
            absorbed_planes.update(inside)
        elif inside or known or big:
            g = _Group("structure", [c], float(cmax[2]))
            for i in inside:
                g.members.extend(planes[i].members)
                absorbed_planes.add(i)
            groups.append(g)
        else:
            objects.append(c)
    # by identity: _Group holds arrays, so == (and list.index) would compare them elementwise
    absorbed = {id(planes[i]) for i in absorbed_planes}
    groups = [g for g in groups if not (g.structure == "plane" and id(g) in absorbed)]
    if kb:
        # with the map's areas known, a small support plane touching none of them (with its
        # sides, joined as "legs") is the top of a loose object: a box, a book lying flat
        loose = []
        for g in groups:
            if g.structure != "plane":
                continue
            Q = D[g.idx()]
            qmin, qmax = Q.min(axis=0), Q.max(axis=0)
            if max(_plan_extents(Q)) <= cfg.mapped_object_max_extent and not _touches_known(qmin, qmax, kb):
                loose.append(g)
        objects += [g.idx() for g in loose]
        groups = [g for g in groups if all(g is not x for x in loose)]

    # Assemble ---------------------------------------------------------------------------
    seg_sub = np.full(n, UNASSIGNED, dtype=np.int64)
    seg_sub[wall] = WALL
    for c in seg_wall:
        seg_sub[c] = WALL
    specs: list[tuple[str, str, IntArray, float]] = [("area", g.structure, g.idx(), g.height) for g in groups]
    specs += [("object", "object", c, float(D[c, 2].max())) for c in objects]
    for i, (_, _, idx, _) in enumerate(specs):
        seg_sub[idx] = i
    tree = cKDTree(D)
    dist, nn = tree.query(P_all, k=1)
    labels = np.where(dist <= 2 * cfg.voxel, seg_sub[nn], UNASSIGNED).astype(np.int64)
    if C_all is not None and cfg.floor_colour.tol > 0:
        low = np.flatnonzero(P_all[:, 2] < cfg.floor_height)   # the band is never higher
        in_band = np.zeros(len(P_all), dtype=bool)
        in_band[low] = P_all[low, 2] < floor_band(cfg, P_all[low], o)
        # boxes and walls from the voxels (a voxel is 2 cm; the tests below allow more)
        boxes = {i: (D[idx].min(axis=0), D[idx].max(axis=0)) for i, (_, st, idx, _) in enumerate(specs)
                 if st != "floor" and len(idx)}
        _add_colour_objects(P_all, C_all, in_band, labels, specs, boxes, D[seg_sub == WALL], kb, cfg)
    segs: list[Segment] = []
    for i, (kind, structure, _, h) in enumerate(specs):
        full = np.flatnonzero(labels == i)
        Q = P_all[full]
        segs.append(Segment(kind, structure, full, Q, Q.min(axis=0), Q.max(axis=0), Q.mean(axis=0), h))  # type: ignore[arg-type]
    segs = [_with_support(s, segs, cfg) for s in segs]
    return SceneSegmentation(tuple(segs), labels)


def _add_colour_objects(P: FloatArray, C: FloatArray, band: NDArray[np.bool_], labels: IntArray,
                        specs: list[tuple[str, str, IntArray, float]],
                        boxes: dict[int, tuple[FloatArray, FloatArray]], walls: FloatArray,
                        known: Sequence[tuple[FloatArray, FloatArray]], cfg: SegmentationConfig) -> None:
    """Objects of the floor band told from the floor by colour; ``labels``, ``specs`` and ``boxes`` updated in place.

    A cluster of odd-coloured band points (:func:`skills.perception.floor_colour.floor_colour_clusters`)
    is left alone when it is mostly an object found by shape already, near a wall (the wall's
    foot), part of an area or a known one (a rug, a table's feet) or too big for an object; it
    joins an object found by shape whose box it touches (that object's foot), else it is a new
    object. ``boxes``: segment index -> (min (3,), max (3,)) world box of every segment but the
    floor; ``walls``: (W, 3) wall points.
    """
    clusters = floor_colour_clusters(P, C, band, cfg.floor_colour)
    if not clusters:
        return
    wall_tree = cKDTree(walls) if len(walls) else None
    objects = [i for i, s in enumerate(specs) if s[0] == "object"]
    max_extent = cfg.mapped_object_max_extent if known else cfg.object_max_extent
    for c in clusters:
        if np.mean(np.isin(labels[c], objects)) >= 0.5:
            continue
        Q = P[c]
        qmin, qmax = Q.min(axis=0), Q.max(axis=0)
        # the foot of a wall (seen between two objects it can be short)
        if wall_tree is not None and np.isfinite(wall_tree.query(Q, k=1, distance_upper_bound=cfg.wall_band)[0]).any():
            continue
        if _touches_known(qmin, qmax, known) or max(_plan_extents(Q)) > max_extent:
            continue
        areas = [i for i in boxes if specs[i][0] == "area"]
        if any(_boxes_touch(qmin, qmax, *boxes[i], 0.0) and qmin[2] <= boxes[i][1][2] for i in areas):
            continue
        near = [i for i in objects if i in boxes and _boxes_touch(qmin, qmax, *boxes[i], cfg.colour_merge_margin)
                and qmin[2] <= boxes[i][1][2] + cfg.support_tol]
        if near:
            k = min(near, key=lambda i: float(np.linalg.norm((boxes[i][0] + boxes[i][1])[:2] / 2 - Q.mean(axis=0)[:2])))
        else:
            specs.append(("object", "object", np.zeros(0, dtype=np.int64), float(qmax[2])))
            k = len(specs) - 1
            objects.append(k)
        labels[c] = k
        lo, hi = boxes.get(k, (qmin, qmax))
        boxes[k] = (np.minimum(lo, qmin), np.maximum(hi, qmax))


def _touches_known(qmin: FloatArray, qmax: FloatArray, known: Sequence[tuple[FloatArray, FloatArray]]) -> bool:
    """True when the box [qmin, qmax] touches one of the ``known`` area boxes (in plan) and overlaps it in z."""
    return any(_boxes_touch(qmin, qmax, a, b, 0.0) and qmin[2] <= b[2] and qmax[2] >= a[2] for a, b in known)


def _plan_extents(Q: FloatArray) -> tuple[float, float]:
    """(long, short) side of the smallest rectangle around the XY footprint of ``Q`` (K, 3), m.

    The rectangle is aligned with an edge of the footprint's convex hull (the minimum-area
    rectangle has a side along one), so a box turned 45 degrees measures as itself.
    """
    xy = np.asarray(Q[:, :2], dtype=np.float64)
    try:
        hull = xy[ConvexHull(xy).vertices]
    except (QhullError, ValueError):   # fewer than 3 points, or all on a line
        e = np.ptp(xy, axis=0) if len(xy) else np.zeros(2)
        return float(e.max()), float(e.min())
    edges = np.diff(np.vstack([hull, hull[:1]]), axis=0)
    ang = np.arctan2(edges[:, 1], edges[:, 0])
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)      # (E, 2) edge directions
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    a, b = np.ptp(hull @ u.T, axis=0), np.ptp(hull @ v.T, axis=0)
    k = int(np.argmin(a * b))
    return float(max(a[k], b[k])), float(min(a[k], b[k]))


def _xy_overlap(amin: FloatArray, amax: FloatArray, bmin: FloatArray, bmax: FloatArray) -> float:
    """Fraction of box a's xy area inside box b's."""
    w = np.clip(np.minimum(amax[:2], bmax[:2]) - np.maximum(amin[:2], bmin[:2]), 0.0, None)
    area = float(np.prod(np.maximum(amax[:2] - amin[:2], 1e-9)))
    return float(np.prod(w)) / area


def _is_wall(Q: FloatArray, cfg: SegmentationConfig) -> bool:
    """A thin, tall, wide, vertical cluster (a wall whose plane RANSAC fragmented)."""
    if len(Q) < 50:
        return False
    C = Q - Q.mean(axis=0)
    w, V = np.linalg.eigh(C.T @ C / len(Q))
    normal = V[:, 0]
    if abs(normal[2]) > np.sin(np.radians(cfg.vertical_tol_deg)) or 2 * np.sqrt(w[0]) > cfg.wall_max_thickness:
        return False
    ext = Q.max(axis=0) - Q.min(axis=0)
    width = float(np.ptp(C @ np.cross(normal, [0.0, 0.0, 1.0])))
    return bool(ext[2] >= cfg.wall_min_height and width >= cfg.wall_min_width)


def _with_support(s: Segment, segs: list[Segment], cfg: SegmentationConfig) -> Segment:
    """The segment with ``support`` set: the highest area whose top is at its bottom, under it."""
    if s.structure in ("floor",):
        return s
    best, best_h = -1, -np.inf
    for j, a in enumerate(segs):
        if a is s or a.kind != "area":
            continue
        top = a.height
        if abs(s.bbox_min[2] - top) <= cfg.support_tol and _boxes_touch(s.bbox_min, s.bbox_max, a.bbox_min,
                                                                        a.bbox_max, 0.0) and top > best_h:
            best, best_h = j, top
    return Segment(s.kind, s.structure, s.indices, s.points, s.bbox_min, s.bbox_max, s.centroid, s.height, best)


# Scoring (ground truth used only here) -----------------------------------------------------


def _iou(a: IntArray, b: IntArray) -> float:
    inter = len(np.intersect1d(a, b, assume_unique=True))
    union = len(a) + len(b) - inter
    return inter / union if union else 0.0


def area_iou(seg: SceneSegmentation, gt_labels: ArrayLike, gt_kinds: dict[int, str]) -> dict[int, float]:
    """Best IoU (over predicted area segments) of every ground-truth area label present.

    Args:
        seg: the segmentation of the cloud whose points ``gt_labels`` labels.
        gt_labels: (N,) ground-truth label per input point.
        gt_kinds: label -> "floor", "wall", "area" or "object"; "floor" and "area" are scored.
    """
    L = np.asarray(gt_labels)
    out: dict[int, float] = {}
    for lab, kind in gt_kinds.items():
        gi = np.flatnonzero(L == lab)
        if kind in ("floor", "area") and len(gi):
            out[lab] = max((_iou(gi, s.indices) for s in seg.areas), default=0.0)
    return out


def object_recall(seg: SceneSegmentation, gt_labels: ArrayLike, gt_kinds: dict[int, str],
                  min_iou: float = 0.5, min_points: int = 30) -> dict[int, bool]:
    """Per ground-truth object seen with >= ``min_points``: found by an object segment with IoU >= ``min_iou``."""
    L = np.asarray(gt_labels)
    out: dict[int, bool] = {}
    for lab, kind in gt_kinds.items():
        gi = np.flatnonzero(L == lab)
        if kind == "object" and len(gi) >= min_points:
            out[lab] = any(_iou(gi, s.indices) >= min_iou for s in seg.objects)
    return out


def segment_scene(points: ArrayLike, config: SegmentationConfig | None = None,
                  known_areas: Sequence[tuple[ArrayLike, ArrayLike]] = (),
                  origin: ArrayLike | None = None, colors: ArrayLike | None = None) -> SceneSegmentation:
    """Segment a world-frame view cloud into placing areas and loose objects (see :func:`_segment_scene`).

    open3d runs on one thread here: its RANSAC plane search races threads for the best plane
    even when seeded, so the same view could segment differently (see ``o3d_threads``).
    """
    with o3d_threads(1):
        return _segment_scene(points, config, known_areas, origin, colors)
