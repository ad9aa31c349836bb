"""Which sampled placements the robot can use: filters over a candidate sampler.

The strategy scores and chooses among sampled candidates (:mod:`placer_core.candidates`);
some are stable by the rigid-body test yet no good for this robot:

- **out of reach**: no free base pose lets the arm get to the position
  (:func:`reach_keep`, over :class:`skills.navigation.reach_table.PointReachability`);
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


def reach_keep(reachable: Callable[[FloatArray], NDArray[np.bool_]]) -> Keep:
    """Keep candidates whose position (the object frame's origin, world) ``reachable`` passes."""

    def keep(c: Candidates) -> NDArray[np.bool_]:
        return np.asarray(reachable(c.world2obj[:, :3, 3]), dtype=bool)

    return keep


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
    region2world = [invert_transform(world2area @ r.area2region) for r in regions]

    def keep(c: Candidates) -> NDArray[np.bool_]:
        out = np.ones(len(c), dtype=bool)
        for k in range(len(c)):
            reg = regions[int(c.box[k])]
            if reg.kind != "surface":
                continue
            T = region2world[int(c.box[k])] @ c.world2obj[k]
            P = V @ T[:3, :3].T + T[:3, 3]
            hx, hy = reg.size[0] / 2 - margin, reg.size[1] / 2 - margin
            out[k] = bool(np.all(np.abs(P[:, 0]) <= hx) and np.all(np.abs(P[:, 1]) <= hy))
        return out

    return keep


def both(a: Keep | None, b: Keep | None) -> Keep | None:
    """The filter passing what both pass (None: no filter)."""
    if a is None or b is None:
        return a if b is None else b

    def keep(c: Candidates) -> NDArray[np.bool_]:
        return a(c) & b(c)

    return keep


__all__ = ["FilteredSampler", "Keep", "both", "edge_keep", "reach_keep"]
