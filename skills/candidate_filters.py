"""Which sampled placements the robot can use: filters over a candidate sampler.

The strategy scores and chooses among sampled candidates (:mod:`placer_core.candidates`);
some are stable by the rigid-body test yet no good for this robot:

- **out of reach**: no free base pose lets the arm get to the position
  (:func:`reach_keep`, over :class:`skills.navigation.reach_table.PointReachability`);
- **on top of a container**: an "inside" region (an open drawer) is sampled from above its top,
  so an object can drop into it; where the drawer is still under the chest's top, the drop
  ends on that top instead: on the chest, not in the drawer (:func:`inside_keep`; office-1
  seed 0 at 4b6f062: two books stood on the drawer desk's top, which the labels score as the
  drawer, not correct for a book);
- **at a surface's edge**: an object overhanging a table's edge is stable, but exposed to
  the arm working in front of the table (tidy-small seed 0: the mug, placed with 2.7 cm of it
  over the table's front edge, was knocked off by the arm in two runs, by two causes since
  fixed) (:func:`edge_keep`; off by default, ``InferConfig.edge_margin``: it leaves
  placements near a small table's centre whose place poses have no IK).

:class:`FilteredSampler` draws more candidates than asked and keeps those every filter
passes, so an area half out of reach keeps its good half well sampled.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

from placer_core.candidates import Candidates, Sampler
from placer_core.geometry import FloatArray, invert_transform
from worlds.catalog import Region

#: ``candidates -> (K,) bool``: which to keep
Keep = Callable[[Candidates], NDArray[np.bool_]]


class FilteredSampler:
    """Up to ``n`` candidates of ``inner`` that ``keep`` passes, from ``factor * n`` drawn."""

    def __init__(self, inner: Sampler, keep: Keep, factor: int = 2) -> None:
        self.inner = inner
        self.keep = keep
        self.factor = factor

    def sample(self, n: int, rng: np.random.Generator, check_collision: bool = True) -> Candidates:
        """Up to ``n`` kept candidates, in the inner sampler's order."""
        c = self.inner.sample(n * self.factor, rng, check_collision)
        if len(c) == 0:
            return c
        return c.subset(np.flatnonzero(self.keep(c))[:n])


def reach_keep(reachable: Callable[[FloatArray], NDArray[np.bool_]], vertices: FloatArray | None = None) -> Keep:
    """Keep candidates whose reach point (world) ``reachable`` passes.

    The reach point is the object frame's origin; with ``vertices`` (V, 3, object frame) it is
    raised to the object's top at that pose: the hand placing it from above holds it there,
    and the reach test's palm heights (5 and 15 cm over the point, the navigation's) then
    cover the place and pre-place palms (3 cm over the top plus the 10 cm pre-place). Why:
    measured on apt-1's dining table, top-down palms 5-15 cm over a placement's origin had IK
    from nearly every free base pose around it, 30 cm over it from 0-7 of 60; the strategy
    chose placements by their origin and the navigation found no base pose for 7 of them in a
    row (seed 0 at fc11de4).
    """
    top = None if vertices is None else _hull(np.asarray(vertices, dtype=np.float64).reshape(-1, 3))

    def keep(c: Candidates) -> NDArray[np.bool_]:
        P = np.array(c.world2obj[:, :3, 3], dtype=np.float64)
        if top is not None and len(P):
            # the highest vertex: the rotation's z row times the hull's vertices, plus the origin
            P[:, 2] += np.max(np.einsum("kj,vj->kv", c.world2obj[:, 2, :3], top), axis=1)
        return np.asarray(reachable(P), dtype=bool)

    return keep


def _hull(V: FloatArray) -> FloatArray:
    """(H, 3) the convex hull's vertices of (V, 3) points (all of them when they are degenerate)."""
    if len(V) < 5:
        return V
    try:
        return V[ConvexHull(V).vertices]
    except QhullError:   # flat or collinear
        return V


def edge_keep(regions: Sequence[Region], world2area: FloatArray, vertices: FloatArray, margin: float) -> Keep:
    """Keep candidates lying wholly over their surface region, ``margin`` in from its sides.

    Args:
        regions: the area's regions, indexed by the candidates' ``box`` (the sampler's boxes
            are the regions in order, :func:`worlds.sampling.sampling_boxes`).
        world2area: (4, 4) area pose.
        vertices: (V, 3) the object's vertices, object frame.
        margin: m inside the region's XY rectangle (which is itself inside the surface).

    Candidates from regions other than ``surface`` (slots, hooks, containers, where objects
    stand out of their region by design) are kept.
    """
    V = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)

    def inside_margins(reg: Region, T: FloatArray) -> bool:
        P = V @ T[:3, :3].T + T[:3, 3]
        hx, hy = reg.size[0] / 2 - margin, reg.size[1] / 2 - margin
        return bool(np.all(np.abs(P[:, 0]) <= hx) and np.all(np.abs(P[:, 1]) <= hy))

    return _per_region(regions, world2area, "surface", inside_margins)


def inside_keep(regions: Sequence[Region], world2area: FloatArray, vertices: FloatArray, tol: float = 0.005) -> Keep:
    """Keep candidates of ``inside`` regions whose lowest point is in the region (not over its top).

    Args:
        regions: the area's regions, indexed by the candidates' ``box`` (see :func:`edge_keep`).
        world2area: (4, 4) area pose.
        vertices: (V, 3) the object's vertices, object frame.
        tol: m above the region's top the lowest point may still be.

    Candidates of other kinds of region are kept.
    """
    V = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)

    def in_it(reg: Region, T: FloatArray) -> bool:
        return bool((V @ T[2, :3] + T[2, 3]).min() <= reg.size[2] / 2 + tol)

    return _per_region(regions, world2area, "inside", in_it)


def _per_region(regions: Sequence[Region], world2area: FloatArray, kind: str,
                test: Callable[[Region, FloatArray], bool]) -> Keep:
    """Keep candidates of ``kind`` regions that ``test(region, region2obj)`` passes, and all of other kinds.

    ``regions`` are indexed by the candidates' ``box`` (the sampler's boxes are the regions in
    order, :func:`worlds.sampling.sampling_boxes`); ``region2obj`` is the (4, 4) candidate pose
    in its region's frame.
    """
    region2world = [invert_transform(world2area @ r.area2region) for r in regions]

    def keep(c: Candidates) -> NDArray[np.bool_]:
        out = np.ones(len(c), dtype=bool)
        for k in range(len(c)):
            reg = regions[int(c.box[k])]
            if reg.kind == kind:
                out[k] = test(reg, region2world[int(c.box[k])] @ c.world2obj[k])
        return out

    return keep


def both(a: Keep | None, b: Keep | None) -> Keep | None:
    """The filter passing what both pass (None: no filter)."""
    if a is None or b is None:
        return a if b is None else b

    def keep(c: Candidates) -> NDArray[np.bool_]:
        return a(c) & b(c)

    return keep


__all__ = ["FilteredSampler", "Keep", "both", "edge_keep", "inside_keep", "reach_keep"]
