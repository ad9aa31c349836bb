"""A 2D footprint occupancy map of a room, and the base's footprint collision test.

The map is rasterised from the room's *static* geometry (floor, walls, furniture; a list of
``(Shape, world2shape)``), the same geometry the simulator builds, never from simulator
state.  Every convex part whose vertical extent overlaps ``[min_height, max_height]`` (above
the floor, below the robot's top) marks the grid cells under its XY convex hull as occupied;
thin things lying on the floor (a rug, the floor slab) are traversable.  A Euclidean distance
transform gives each cell's clearance to the nearest obstacle, so testing a footprint is a
lookup of its sample points.

Frames: world XY (m); an SE(2) pose is ``(x, y, yaw)`` of the base frame (origin under the
base centre, x forward).  The grid cell ``(i, j)`` covers ``x in origin[0] + [i, i+1) * res``,
``y in origin[1] + [j, j+1) * res``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from matplotlib.path import Path as MplPath
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict
from scipy.ndimage import distance_transform_edt
from scipy.spatial import ConvexHull, QhullError

from placer_core.geometry import FloatArray, transform_points, yaw_of
from placer_core.shapes import Shape

#: A short float vector (an SE(2) pose ``(x, y, yaw)``, an XY point): a tuple/list or a float array.
FloatsLike = Sequence[float] | NDArray[np.floating[Any]]


class FootprintConfig(BaseModel):
    """Map and footprint parameters (metres).

    Attributes:
        resolution: grid cell size.
        min_height: parts entirely below this (rugs, the floor) are traversable.
        max_height: parts entirely above this do not block the base.
        base_length: footprint along base x (the RMP base with the arm folded over it).
        base_width: footprint along base y.
        margin: extra clearance required around the footprint.
        sample_step: spacing of the footprint's test points.
    """

    model_config = ConfigDict(extra="forbid")
    resolution: float = 0.02
    min_height: float = 0.03
    max_height: float = 1.8
    base_length: float = 0.65
    base_width: float = 0.55
    margin: float = 0.05
    sample_step: float = 0.05


def footprint_samples(cfg: FootprintConfig) -> FloatArray:
    """(K, 2) test points of the base rectangle (boundary and interior) in the base frame."""
    hx, hy = cfg.base_length / 2, cfg.base_width / 2
    xs = np.linspace(-hx, hx, max(2, int(np.ceil(2 * hx / cfg.sample_step)) + 1))
    ys = np.linspace(-hy, hy, max(2, int(np.ceil(2 * hy / cfg.sample_step)) + 1))
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


class FootprintMap:
    """Occupancy grid + clearance field over a rectangle of the world.

    Args:
        occupied: (NX, NY) bool, True where an obstacle stands.
        origin: (2,) world XY of the grid's lower-left corner.
        config: parameters.
        bounds: (2, 2) [[xmin, ymin], [xmax, ymax]] of the drivable area (the room interior).
    """

    def __init__(self, occupied: NDArray[np.bool_], origin: Sequence[float], config: FootprintConfig | None = None,
                 bounds: FloatArray | None = None) -> None:
        self.config = config or FootprintConfig()
        occ = np.asarray(occupied, dtype=bool)
        if occ.ndim != 2 or min(occ.shape) < 2:
            raise ValueError(f"footprint.FootprintMap: occupied: expected a 2D grid, got shape {occ.shape}")
        self.occupied = occ
        self.origin = np.asarray(origin, dtype=np.float64)
        res = self.config.resolution
        self.clearance: FloatArray = distance_transform_edt(~occ) * res  # m to the nearest occupied cell
        self._top = self.origin + np.array(occ.shape) * res   # the grid's upper corner (world XY)
        self.bounds = np.array([self.origin, self._top]) if bounds is None else np.asarray(bounds, dtype=np.float64)
        self._samples = footprint_samples(self.config)
        # the footprint rectangle is sampled every sample_step; a point's clearance must also
        # cover the gap to its neighbours
        self._need = self.config.margin + 0.5 * self.config.sample_step * np.sqrt(2) / 2
        # is_free's shortcut: a footprint test point p lies within _reach_m of the pose (x, y),
        # and its grid cell's centre within |p - (x, y)| + res sqrt(2) of the centre's cell's;
        # the clearance field (a distance transform) changes by at most that distance, so a
        # pose whose own cell has clearance >= need + _reach_m is free without looking further
        self._reach_m = float(np.linalg.norm(self._samples, axis=1).max()) + res * np.sqrt(2.0)
        # is_free's lookup: the clearance padded with zeros (off the grid: no clearance) wide
        # enough that every test point of a pose on the grid falls inside it, flattened, and
        # the test points in cell units
        self._pad = int(np.ceil(self._reach_m / res)) + 2
        padded = np.pad(self.clearance, self._pad)
        self._ny_padded = padded.shape[1]
        self._clear_flat: FloatArray = padded.ravel()
        self._sx, self._sy = self._samples[:, 0] / res, self._samples[:, 1] / res

    @classmethod
    def from_geometry(cls, pieces: Iterable[tuple[Shape, FloatArray]], bounds: FloatArray,
                      config: FootprintConfig | None = None) -> FootprintMap:
        """Rasterise static pieces.

        Args:
            pieces: (shape, world2shape (4, 4)) of the floor, walls and furniture.
            bounds: (2, 2) [[xmin, ymin], [xmax, ymax]] drivable rectangle (room interior);
                everything outside it counts as occupied.
            config: parameters.
        """
        cfg = config or FootprintConfig()
        b = np.asarray(bounds, dtype=np.float64)
        pad = 0.2
        origin = b[0] - pad
        shape = np.ceil((b[1] - b[0] + 2 * pad) / cfg.resolution).astype(int)
        occ = np.zeros(tuple(shape), dtype=bool)
        cx = origin[0] + (np.arange(shape[0]) + 0.5) * cfg.resolution
        cy = origin[1] + (np.arange(shape[1]) + 0.5) * cfg.resolution
        X, Y = np.meshgrid(cx, cy, indexing="ij")
        occ |= (X < b[0, 0]) | (X > b[1, 0]) | (Y < b[0, 1]) | (Y > b[1, 1])
        _rasterise(occ, origin, pieces, cfg, cfg.min_height)
        return cls(occ, origin, cfg, b)

    def with_obstacles(self, pieces: Iterable[tuple[Shape, FloatArray]], margin: float = 0.05) -> FootprintMap:
        """A copy with extra (movable, perceived) obstacles, each grown by ``margin``.

        Unlike the static map, nothing is too low: a book lying flat would pass under the
        base's 4 cm deck, but a robot does not drive over what it is there to tidy.

        Args:
            pieces: (shape, world2shape (4, 4)) of the perceived objects.
            margin: extra clearance kept from them, m (on top of the footprint's own margin).
        """
        extra = np.zeros_like(self.occupied)
        _rasterise(extra, self.origin, pieces, self.config, -np.inf)
        if margin > 0 and extra.any():
            extra = distance_transform_edt(~extra) * self.config.resolution <= margin
        return FootprintMap(self.occupied | extra, tuple(float(v) for v in self.origin), self.config, self.bounds)

    @property
    def need(self) -> float:
        """Clearance (m) a footprint test point needs at no extra margin: the margin and the gap between points."""
        return float(self._need)

    def piece_cells(self, pieces: Iterable[tuple[Shape, FloatArray]]) -> FloatArray:
        """(N, 2) world XY of the centres of the cells ``pieces`` cover (as :meth:`with_obstacles` marks them)."""
        occ = np.zeros_like(self.occupied)
        _rasterise(occ, self.origin, pieces, self.config, -np.inf)
        i, j = np.nonzero(occ)
        return self.origin + (np.column_stack([i, j]) + 0.5) * self.config.resolution

    # --- queries -------------------------------------------------------------------------
    def cell(self, xy: FloatArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Grid indices (i, j) of world points (N, 2), clipped to the grid."""
        ij = np.floor((np.asarray(xy, dtype=np.float64) - self.origin) / self.config.resolution).astype(np.int64)
        return (np.clip(ij[..., 0], 0, self.occupied.shape[0] - 1), np.clip(ij[..., 1], 0, self.occupied.shape[1] - 1))

    def clearance_at(self, xy: FloatArray) -> FloatArray:
        """Clearance (m) of world points (N, 2) (0 inside obstacles and outside the grid)."""
        P = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        i, j = self.cell(P)
        c = self.clearance[i, j]
        outside = np.any((P < self.origin) | (P >= self._top), axis=1)
        return np.where(outside, 0.0, c)

    def footprint_points(self, pose: FloatsLike) -> FloatArray:
        """(K, 2) world XY of the footprint's test points at ``pose`` (x, y, yaw)."""
        x, y, yaw = (float(v) for v in pose)
        c, s = np.cos(yaw), np.sin(yaw)
        S = self._samples
        return np.column_stack([x + c * S[:, 0] - s * S[:, 1], y + s * S[:, 0] + c * S[:, 1]])

    def footprint_clearance(self, pose: FloatsLike) -> float:
        """Smallest clearance (m) of the footprint's test points at ``pose``."""
        return float(self.clearance_at(self.footprint_points(pose)).min())

    def free_at_heading(self, xy: FloatArray, yaw: float, extra: float = 0.0) -> NDArray[np.bool_]:
        """(N,) ``is_free`` of the poses ``(x, y, yaw)`` for world positions ``xy`` (N, 2), one heading.

        Vectorised for many positions (a lattice over the room): a position far from every
        obstacle is decided by its own cell, the rest by their test points' cells.
        """
        P = np.atleast_2d(np.asarray(xy, dtype=np.float64))
        need = self._need + extra
        centre = self.clearance_at(P)
        free = centre >= need + self._reach_m
        rest = np.flatnonzero(~free & (centre > 0))   # a centre inside an obstacle is never free
        if not len(rest):
            return np.asarray(free, dtype=bool)
        res, (ox, oy), (tx, ty) = self.config.resolution, self.origin, self._top
        c, s = math.cos(yaw), math.sin(yaw)
        Q = P[rest]
        on = (Q[:, 0] >= ox) & (Q[:, 0] < tx) & (Q[:, 1] >= oy) & (Q[:, 1] < ty)
        if np.any(on):
            # is_free's lookup, for many poses at once: the test points' cells in the padded
            # clearance (zeros off the grid), indexed flat (the general query's clipping and
            # bounds tests over every test point were most of a lattice build: 1.4 s in apt-1)
            gx = (Q[on, 0] - ox) / res + self._pad   # > 0: truncation is floor
            gy = (Q[on, 1] - oy) / res + self._pad
            i = (gx[:, None] + (c * self._sx - s * self._sy)[None, :]).astype(np.int64)
            j = (gy[:, None] + (s * self._sx + c * self._sy)[None, :]).astype(np.int64)
            free[rest[on]] = self._clear_flat[i * self._ny_padded + j].min(axis=1) >= need
        if not np.all(on):   # off the grid: the general query
            offsets = self._samples @ np.array([[c, s], [-s, c]])   # base-frame test points, world axes
            off = rest[~on]
            pts = (P[off][:, None, :] + offsets[None, :, :]).reshape(-1, 2)
            free[off] = self.clearance_at(pts).reshape(len(off), len(offsets)).min(axis=1) >= need
        return np.asarray(free, dtype=bool)

    def is_free(self, pose: FloatsLike, extra: float = 0.0) -> bool:
        """True when the base footprint at ``pose`` (x, y, yaw) keeps ``margin + extra`` from every obstacle.

        The same answer as ``footprint_clearance(pose) >= need``, computed as the planners need
        it (every OMPL state is one call): a pose far from every obstacle is decided by its own
        cell (see ``_reach_m``), any other by its test points' cells, without the general
        queries' array checks (measured 231 -> 36 us a call over 20,000 random poses in apt-1, the same answers).
        """
        x, y, yaw = (float(v) for v in pose)
        need = self._need + extra
        res, (ox, oy), (tx, ty) = self.config.resolution, self.origin, self._top
        r = self._reach_m
        if ox + r <= x < tx - r and oy + r <= y < ty - r \
                and self.clearance[math.floor((x - ox) / res), math.floor((y - oy) / res)] >= need + r:
            return True
        if not (ox <= x < tx and oy <= y < ty):
            return self.footprint_clearance((x, y, yaw)) >= need   # off the grid: the general query
        c, s = math.cos(yaw), math.sin(yaw)
        gx, gy = (x - ox) / res + self._pad, (y - oy) / res + self._pad   # > 0: truncation is floor
        i = (gx + c * self._sx - s * self._sy).astype(np.int64)
        j = (gy + s * self._sx + c * self._sy).astype(np.int64)
        return bool(self._clear_flat[i * self._ny_padded + j].min() >= need)


def clear_of_base(static_map: FootprintMap, pieces: list[tuple[Shape, FloatArray]], world2base: FloatArray,
                  margin: float, extra: float) -> tuple[list[tuple[Shape, FloatArray]], FootprintMap | None]:
    """The obstacle pieces less those a base at ``world2base`` stands against (it can only drive away).

    First those whose centre is under the footprint (grown by 10 cm); then, while the base's
    pose is still not free of the rest (margins included: measured in office-1, a base that
    had approached one object stood within the margin of its neighbours and every later plan
    failed "in collision" 115 times), the nearest of the rest.

    Args:
        static_map: the map the pieces are added to.
        pieces: (shape, world2shape (4, 4)) perceived objects.
        world2base: (4, 4) the base pose, world frame.
        margin: clearance grown around the pieces, m (as :meth:`FootprintMap.with_obstacles`).
        extra: clearance the pose must keep on top of the map's margin, m.

    Returns:
        The kept pieces, and the map with them (``margin``) when it had to be built to test
        the pose, else None.
    """
    fc = static_map.config
    base = np.asarray(world2base, dtype=np.float64)
    start = (float(base[0, 3]), float(base[1, 3]), yaw_of(base))
    hx, hy = fc.base_length / 2 + 0.1, fc.base_width / 2 + 0.1
    R, t = base[:3, :3], base[:3, 3]
    keep = []
    for shape, T in pieces:
        p = R.T @ (np.asarray(T, dtype=np.float64)[:3, 3] - t)
        if abs(p[0]) > hx or abs(p[1]) > hy:
            keep.append((shape, T))
    fmap = None
    # only when the static map lets it stand here: else the pieces are not what blocks it
    if keep and static_map.is_free(start, extra):
        keep.sort(key=lambda st: float(np.hypot(*(np.asarray(st[1])[:2, 3] - start[:2]))))
        while keep:
            fmap = static_map.with_obstacles(keep, margin)
            if fmap.is_free(start, extra):
                break
            keep.pop(0)
            fmap = None
    return keep, fmap


def _rasterise(occ: NDArray[np.bool_], origin: FloatArray, pieces: Iterable[tuple[Shape, FloatArray]],
               cfg: FootprintConfig, min_height: float) -> None:
    """Mark (in place) the cells of ``occ`` under the XY hull of every part between the heights."""
    cx = origin[0] + (np.arange(occ.shape[0]) + 0.5) * cfg.resolution
    cy = origin[1] + (np.arange(occ.shape[1]) + 0.5) * cfg.resolution
    X, Y = np.meshgrid(cx, cy, indexing="ij")
    centres = np.column_stack([X.ravel(), Y.ravel()])
    flat = occ.reshape(-1)
    for shape_, T in pieces:
        for part in shape_.parts:
            V = transform_points(np.asarray(T, dtype=np.float64), np.asarray(part.mesh().vertices))
            if V[:, 2].max() < min_height or V[:, 2].min() > cfg.max_height:
                continue
            xy = V[:, :2]
            lo, hi = xy.min(axis=0), xy.max(axis=0)
            sel = ((centres[:, 0] >= lo[0] - cfg.resolution) & (centres[:, 0] <= hi[0] + cfg.resolution)
                   & (centres[:, 1] >= lo[1] - cfg.resolution) & (centres[:, 1] <= hi[1] + cfg.resolution))
            if not np.any(sel):
                continue
            try:
                hull = xy[ConvexHull(xy).vertices]
                inside = MplPath(hull).contains_points(centres[sel], radius=cfg.resolution)
            except QhullError:  # degenerate (a vertical sheet): mark its bounding box
                inside = np.ones(int(sel.sum()), dtype=bool)
            flat[np.flatnonzero(sel)[inside]] = True


__all__ = ["FloatsLike", "FootprintConfig", "FootprintMap", "clear_of_base", "footprint_samples"]
