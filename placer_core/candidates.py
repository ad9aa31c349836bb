"""Sample candidate placements of an object in an area, lowered until they just touch.

A candidate is a pose of the object's canonical frame in the world.  Locations are drawn in
the area's sampling boxes (its support surfaces, slots, hang points, insides: each box is the
volume where the object's origin may end up); orientations are the 24 axis-aligned rotations
(relative to the area frame, so a plate can line up with a rack's slots) with and without a
random turn about the vertical, plus uniformly random rotations.  Each candidate starts with
its origin anywhere in its box and is lowered until it touches: the drop is computed for all
candidates at once on a voxel grid of the area's surface points.  Candidates that start in
collision, fall through their box, or (checked with python-fcl) intersect the area or other
objects at release are discarded, as the paper eliminated collisions after sampling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from placer_core.collision import CollisionScene, CollisionShape
from placer_core.geometry import FloatArray, axis_aligned_rotations, random_rotation, rot_z, transform_points
from placer_core.shapes import Shape

_CELL = 0.004  # m, occupancy-grid resolution
_RELEASE_GAP = 0.002  # m, released this far above first contact (a "2 mm above" pose rests stably)


@dataclass(frozen=True)
class SamplingBox:
    """Where an object's origin may start before it is lowered: a box in the area frame.

    The origin ends inside the box too (a candidate that would fall below its bottom is
    discarded), so a box should span from just above its supporting surface to as high as a
    placed object's centre may be.

    Attributes:
        area2box: (4, 4) pose of the box centre in the area frame (Z up).
        size: full extents (3,) of the box in its own frame.
        above: m, the start may also be this far above the box top (to drop into a cup).
        below: m, the origin may start and end this far below the box bottom (a hanging
            object's centre is well below the rod it hangs from).
    """

    area2box: FloatArray
    size: tuple[float, float, float]
    above: float = 0.0
    below: float = 0.0


@dataclass(frozen=True)
class Candidates:
    """Sampled placements (K of them).

    Attributes:
        world2obj: (K, 4, 4) object poses in the world.
        box: (K,) index of the sampling box each came from.
        kind: (K,) 0 = axis-aligned, 1 = axis-aligned with random yaw, 2 = random rotation.
        drop: (K,) m the candidate was lowered from the top of its box.
    """

    world2obj: FloatArray
    box: np.ndarray
    kind: np.ndarray
    drop: FloatArray

    def __len__(self) -> int:
        return len(self.box)

    def subset(self, index: np.ndarray, world2obj: FloatArray | None = None) -> Candidates:
        """The candidates at ``index`` (K',), optionally with new poses (K', 4, 4)."""
        idx = np.asarray(index, dtype=np.intp)
        W = self.world2obj[idx] if world2obj is None else np.asarray(world2obj, dtype=np.float64).reshape(-1, 4, 4)
        return Candidates(W, self.box[idx], self.kind[idx], self.drop[idx])


class Sampler(Protocol):
    """Anything that draws candidate placements like :meth:`CandidateSampler.sample`."""

    def sample(self, n: int, rng: np.random.Generator, check_collision: bool = True) -> Candidates:
        """Up to ``n`` candidates."""
        ...


#: Share of each orientation kind (axis-aligned, axis-aligned + random yaw, uniformly random).
#: Areas' slots, pegs and rails are aligned with the area frame, and the preferred poses of the
#: labels (upright, upside down, on edge) are axis-aligned, so a uniform 1/3 mix left almost no
#: positives in racks, hooks and holders (e.g. 0 of 14 kept martini glasses on the stemware
#: holder); weighting the axis-aligned poses keeps every kind in the data (random ones remain
#: the hard negatives) while giving the rare good placements a fair chance to be drawn.
ORIENTATION_MIX: tuple[float, float, float] = (0.6, 0.2, 0.2)


def sample_orientations(n: int, rng: np.random.Generator, world2area: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """``n`` world rotations (n, 3, 3) and their kinds (see :class:`Candidates`).

    Kinds are drawn with the probabilities :data:`ORIENTATION_MIX`.
    """
    aligned = axis_aligned_rotations()
    Ra = world2area[:3, :3]
    kinds = rng.choice(3, size=n, p=ORIENTATION_MIX)
    out = np.empty((n, 3, 3))
    for i, k in enumerate(kinds):
        if k == 2:
            out[i] = random_rotation(rng)
            continue
        R = Ra @ aligned[int(rng.integers(len(aligned)))]
        out[i] = rot_z(rng.uniform(0, 2 * np.pi)) @ R if k == 1 else R
    return out, kinds


class CandidateSampler:
    """Samples lowered, collision-free candidates of one object in one area.

    Args:
        obj: object geometry in its canonical frame.
        area: area geometry in the area frame.
        world2area: (4, 4) area pose.
        boxes: sampling boxes in the area frame.
        obstacles: other fixed shapes (e.g. objects already there), (shape, world2shape).
        object_points: (N, 3) surface points of the object (canonical frame) for the drop
            computation; sampled from ``obj`` if None.
        area_points: (M, 3) surface points of the area (world frame); sampled if None.
        seed: for the internal point sampling only.
    """

    def __init__(self, obj: Shape, area: Shape, world2area: FloatArray, boxes: Sequence[SamplingBox],
                 obstacles: Sequence[tuple[Shape, FloatArray]] = (), object_points: FloatArray | None = None,
                 area_points: FloatArray | None = None, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self.obj = obj
        self.world2area = np.asarray(world2area, dtype=np.float64)
        self.boxes = list(boxes)
        if not self.boxes:
            raise ValueError("candidate sampler: the area has no sampling boxes")
        pts = object_points if object_points is not None else _dense_points(obj, rng)
        self._obj_pts = _voxel_thin(pts, 0.005)
        self._area_pts = area_points if area_points is not None else transform_points(
            self.world2area, _dense_points(area, rng, per_m2=60000))
        self._radius = float(np.max(np.linalg.norm(self._obj_pts, axis=1)))
        self._scene = CollisionScene([(area, self.world2area), *obstacles])
        self._moving = CollisionShape(obj)
        self._maps = [self._height_map(b) for b in self.boxes]

    # Public interface ------------------------------------------------------------------------

    def sample(self, n: int, rng: np.random.Generator, check_collision: bool = True) -> Candidates:
        """Draw ``n`` raw candidates and keep the valid ones (so fewer than ``n`` come back).

        Args:
            n: candidates to draw before elimination.
            rng: random generator (the result is a pure function of its state).
            check_collision: run the fcl check at release (off only for speed studies).
        """
        box_idx = rng.integers(0, len(self.boxes), size=n)
        R, kinds = sample_orientations(n, rng, self.world2area)
        starts = np.empty((n, 3))
        for b, box in enumerate(self.boxes):
            sel = np.flatnonzero(box_idx == b)
            u = rng.uniform(-0.5, 0.5, size=(len(sel), 3)) * np.asarray(box.size)
            u[:, 2] = rng.uniform(-0.5 * box.size[2] - box.below, 0.5 * box.size[2] + box.above, size=len(sel))
            starts[sel] = transform_points(self.world2area @ box.area2box, u)
        drop = np.full(n, np.nan)
        for b in range(len(self.boxes)):
            sel = np.flatnonzero(box_idx == b)
            if len(sel):
                drop[sel] = self._drops(R[sel], starts[sel], b)
        ok = np.isfinite(drop)
        poses = np.zeros((n, 4, 4))
        poses[:, :3, :3] = R
        poses[:, :3, 3] = starts
        poses[:, 2, 3] -= np.where(ok, drop, 0.0) - _RELEASE_GAP
        poses[:, 3, 3] = 1.0
        if check_collision:
            for i in np.flatnonzero(ok):
                self._moving.set_pose(poses[i])
                ok[i] = not self._scene.collides(self._moving)
        return Candidates(poses[ok], box_idx[ok], kinds[ok], drop[ok])

    # Private interface -----------------------------------------------------------------------

    def _height_map(self, box: SamplingBox) -> _Occupancy:
        """Voxel occupancy of the area's surface points around a box, with "surface below" lookup.

        A single height per XY cell is not enough: a hanger's garment hangs *below* the rod
        that its hook rests on, and a shelf has another shelf above it.  So for every voxel we
        precompute the highest occupied voxel at or below it in its column.
        """
        world2box = self.world2area @ box.area2box
        corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5) for sz in (-.5, .5)]) * box.size
        corners[:4, 2] -= box.below
        corners[4:, 2] += box.above
        cw = transform_points(world2box, corners)
        lo = np.append(cw[:, :2].min(0) - self._radius, cw[:, 2].min() - self._radius) - 2 * _CELL
        hi = np.append(cw[:, :2].max(0) + self._radius, cw[:, 2].max() + self._radius) + 2 * _CELL
        # keep the grid under ~8M voxels: big areas (a floor) get coarser cells
        cell = max(_CELL, float(np.cbrt(np.prod(hi - lo) / 8e6)))
        shape = np.ceil((hi - lo) / cell).astype(int) + 1
        P = self._area_pts
        m = np.all((P >= lo) & (P <= hi), axis=1)
        ijk = np.floor((P[m] - lo) / cell).astype(int)
        occ = np.zeros(shape, dtype=bool)
        occ[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
        k = np.arange(shape[2], dtype=np.int32)
        below = np.maximum.accumulate(np.where(occ, k[None, None, :], -1), axis=2).astype(np.int32)
        return _Occupancy(below, lo, cell, float(cw[:, 2].min()))

    def _drops(self, R: FloatArray, starts: FloatArray, b: int) -> FloatArray:
        """Vertical drop (k,) until first contact for k candidates; NaN if invalid."""
        chunk = max(1, 2_000_000 // len(self._obj_pts))  # bound the (k, n, 3) temporaries
        return np.concatenate([self._drops_chunk(R[i:i + chunk], starts[i:i + chunk], b)
                               for i in range(0, len(R), chunk)]) if len(R) else np.zeros(0)

    def _drops_chunk(self, R: FloatArray, starts: FloatArray, b: int) -> FloatArray:
        occ = self._maps[b]
        pts = np.matmul(self._obj_pts[None], R.transpose(0, 2, 1)) + starts[:, None, :]  # (k, n, 3) world
        ijk = np.floor((pts - occ.lo) / occ.cell).astype(np.int64)
        dims = np.asarray(occ.below.shape)
        inside = np.all((ijk >= 0) & (ijk < dims), axis=2)
        ijk = np.clip(ijk, 0, dims - 1)
        top = occ.below[ijk[..., 0], ijk[..., 1], ijk[..., 2]]  # highest occupied voxel below each point
        # a point whose own voxel is occupied starts inside the area: the whole candidate is invalid
        starts_inside = (top == ijk[..., 2]) & inside
        surface_z = occ.lo[2] + (top + 1) * occ.cell
        gap = np.where((top >= 0) & inside, pts[..., 2] - surface_z, np.inf)
        drop = gap.min(axis=1)
        valid = np.isfinite(drop) & ~starts_inside.any(axis=1) & (starts[:, 2] - drop >= occ.bottom_z)
        return np.where(valid, np.maximum(drop, 0.0), np.nan)


@dataclass(frozen=True)
class _Occupancy:
    below: np.ndarray  # (I, J, K) int32: highest occupied k' <= k in column (i, j), -1 if none
    lo: FloatArray  # (3,) world coordinates of voxel (0, 0, 0)'s corner
    cell: float
    bottom_z: float  # the origin may not end below the box bottom


def _voxel_thin(points: FloatArray, voxel: float) -> FloatArray:
    """Keep the first point of every occupied voxel (deterministic thinning)."""
    keys = np.floor(points / voxel).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def _dense_points(shape: Shape, rng: np.random.Generator, per_m2: float = 250000.0) -> FloatArray:
    """Surface points at roughly 2 mm spacing (capped), for drop computations."""
    area = float(shape.mesh().area)
    n = int(np.clip(area * per_m2, 500, 60000))
    return shape.sample_surface(n, rng)[0]
