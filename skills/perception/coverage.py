"""Which parts of the room the robot has seen well enough, and where to look from next.

One look from the start pose leaves much of a room unseen or seen too coarsely: in office-1
17 of 29 objects (measured), the rest hidden behind furniture, out of the sweep, or so far
away that a pen lying on the floor is a few noisy points.  :class:`CoverageGrid` counts, per
floor cell, the points that came from within ``good_range`` of the sensor (close enough for
the segmentation to tell a 1 cm object from the floor); :func:`next_view` picks the base pose
whose head sweep would cover the most cells not yet seen that well (a greedy next-best view:
no ray casting, so occlusion is only learnt by looking).

Frames: world XY (m), the grid cell ``(i, j)`` covers ``x in x0 + [i, i+1) * res``,
``y in y0 + [j, j+1) * res``; a base pose is ``(x, y, yaw)``.  No simulator here: the grid
sees world-frame points and sensor origins, :func:`next_view` a free-pose test.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field

from placer_core.geometry import FloatArray, check_points


class CoverageConfig(BaseModel):
    """What counts as seen, and how views are chosen (metres, degrees).

    Attributes:
        resolution: grid cell size.
        good_range: points farther than this from the sensor do not count (beyond it a thin
            object is inside the floor's noise band, see the segmentation's floor band).
        min_points: points a cell needs to count as seen.
        max_height: points above this are not the floor's (shelves, walls) and do not count.
        view_min_range: nearest cell centre a view covers (the head looks down past the base).
        half_sweep_deg: half the horizontal angle one sweep covers (pans +-75 degrees plus half
            the Kinect's 57 degree field of view).
        candidate_step: spacing of the candidate base positions.
        yaw_steps: headings tried at each candidate position.
        min_gain_cells: a view must cover at least this many unseen cells, else the survey is over.
        travel_cost: cells of gain one metre of driving is worth (prefers near views).
        visited_radius: candidates this close to a pose already looked from are not offered again.
    """

    model_config = ConfigDict(extra="forbid")
    resolution: float = Field(default=0.25, gt=0)
    good_range: float = Field(default=2.6, gt=0)
    min_points: int = Field(default=20, ge=1)
    max_height: float = 0.5
    view_min_range: float = Field(default=0.7, ge=0)
    half_sweep_deg: float = Field(default=100.0, gt=0, le=180)
    candidate_step: float = Field(default=0.5, gt=0)
    yaw_steps: int = Field(default=8, ge=1)
    min_gain_cells: int = Field(default=6, ge=1)
    travel_cost: float = Field(default=2.0, ge=0)
    visited_radius: float = Field(default=0.6, ge=0)


class CoverageGrid:
    """Points seen per floor cell of a rectangle of the world.

    Args:
        bounds: (2, 2) [[xmin, ymin], [xmax, ymax]] world XY (the room interior).
        config: parameters.
    """

    def __init__(self, bounds: FloatArray, config: CoverageConfig | None = None) -> None:
        b = np.asarray(bounds, dtype=np.float64)
        if b.shape != (2, 2) or not np.all(np.isfinite(b)) or np.any(b[1] <= b[0]):
            raise ValueError(f"coverage.CoverageGrid: bounds: expected [[xmin, ymin], [xmax, ymax]], got {b.tolist()}")
        self.config = config or CoverageConfig()
        self.bounds = b
        res = self.config.resolution
        self.shape = tuple(int(v) for v in np.ceil((b[1] - b[0]) / res))
        self.counts: NDArray[np.int64] = np.zeros(self.shape, dtype=np.int64)
        self.views: list[tuple[float, float, float]] = []

    def centres(self) -> FloatArray:
        """(NX, NY, 2) world XY of every cell centre."""
        res = self.config.resolution
        cx = self.bounds[0, 0] + (np.arange(self.shape[0]) + 0.5) * res
        cy = self.bounds[0, 1] + (np.arange(self.shape[1]) + 0.5) * res
        X, Y = np.meshgrid(cx, cy, indexing="ij")
        return np.stack([X, Y], axis=-1)

    def observe(self, points: FloatArray, origin: FloatArray, view: Sequence[float] | None = None) -> int:
        """Count the world points (N, 3) seen from ``origin`` (3,); returns how many counted.

        ``view``: the base pose (x, y, yaw) looked from, remembered so it is not offered again.
        """
        P = check_points(points, "CoverageGrid.observe points")
        o = np.asarray(origin, dtype=np.float64).reshape(3)
        c = self.config
        keep = (np.linalg.norm(P - o, axis=1) <= c.good_range) & (P[:, 2] <= c.max_height)
        ij = np.floor((P[keep, :2] - self.bounds[0]) / c.resolution).astype(np.int64)
        inside = np.all((ij >= 0) & (ij < np.array(self.shape)), axis=1)
        ij = ij[inside]
        np.add.at(self.counts, (ij[:, 0], ij[:, 1]), 1)
        if view is not None:
            self.views.append(tuple(float(v) for v in view))   # type: ignore[arg-type]
        return int(len(ij))

    def seen(self) -> NDArray[np.bool_]:
        """(NX, NY) True where a cell has been seen well enough."""
        return self.counts >= self.config.min_points

    def fraction_seen(self, target: NDArray[np.bool_]) -> float:
        """Share of the ``target`` cells (NX, NY) seen well enough."""
        n = int(target.sum())
        return float((self.seen() & target).sum()) / n if n else 1.0


def view_gain(grid: CoverageGrid, pose: Sequence[float], unseen_xy: FloatArray) -> int:
    """How many of the unseen cell centres ``unseen_xy`` (K, 2) one sweep from ``pose`` covers."""
    c = grid.config
    x, y, yaw = (float(v) for v in pose)
    d = unseen_xy - np.array([x, y])
    r = np.hypot(d[:, 0], d[:, 1])
    bearing = np.abs((np.arctan2(d[:, 1], d[:, 0]) - yaw + np.pi) % (2 * np.pi) - np.pi)
    return int(np.sum((r >= c.view_min_range) & (r <= c.good_range) & (bearing <= np.radians(c.half_sweep_deg))))


def next_view(grid: CoverageGrid, target: NDArray[np.bool_], is_free: Callable[[tuple[float, float, float]], bool],
              current: Sequence[float],
              avoid: Sequence[Sequence[float]] = (),
              min_gain: int | None = None) -> tuple[tuple[float, float, float] | None, int]:
    """The next base pose to look from, and the unseen target cells it would cover.

    Args:
        grid: what has been seen.
        target: (NX, NY) cells worth seeing (the free floor: where loose objects lie).
        is_free: ``(x, y, yaw) -> bool``, True where the base may stand.
        current: the base pose now (x, y, yaw): driving far costs ``travel_cost`` per metre.
        avoid: base poses (x, y, yaw) offered before: like the poses looked from, none within
            ``visited_radius`` of one is offered (a view the robot could not drive to).
        min_gain: the fewest unseen cells a view must cover, None: the grid's ``min_gain_cells``.

    Returns:
        ``(pose, gain)``, pose None when no view covers that many unseen cells.
    """
    c = grid.config
    need = c.min_gain_cells if min_gain is None else int(min_gain)
    unseen = target & ~grid.seen()
    unseen_xy = grid.centres()[unseen]
    if len(unseen_xy) < need:
        return None, 0
    lo, hi = grid.bounds[0] + c.candidate_step / 2, grid.bounds[1]
    xs, ys = np.arange(lo[0], hi[0], c.candidate_step), np.arange(lo[1], hi[1], c.candidate_step)
    yaws = np.arange(c.yaw_steps) * 2 * np.pi / c.yaw_steps - np.pi
    cur = np.asarray(current, dtype=np.float64)
    best: tuple[float, tuple[float, float, float] | None, int] = (-np.inf, None, 0)
    for x in xs:
        for y in ys:
            if any(np.hypot(x - v[0], y - v[1]) < c.visited_radius for v in (*grid.views, *avoid)):
                continue
            travel = float(np.hypot(x - cur[0], y - cur[1]))
            for yaw in yaws:
                gain = view_gain(grid, (x, y, yaw), unseen_xy)
                score = gain - c.travel_cost * travel
                if gain >= need and score > best[0]:
                    pose = (float(x), float(y), float(yaw))
                    if is_free(pose):
                        best = (score, pose, gain)
    return best[1], best[2]


__all__ = ["CoverageConfig", "CoverageGrid", "next_view", "view_gain"]
