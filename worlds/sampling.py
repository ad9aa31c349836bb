"""Bridge from the catalog (areas with regions) to placer_core's candidate sampler."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from placer_core.candidates import CandidateSampler, SamplingBox
from placer_core.geometry import FloatArray
from placer_core.shapes import Shape
from worlds.catalog import AreaModel, ObjectModel, RegionKind


def sampling_boxes(area: AreaModel, obj: ObjectModel, kinds: Sequence[RegionKind] | None = None) -> list[SamplingBox]:
    """The area's regions (optionally only some kinds) as sampling boxes for ``obj``.

    Regions say where an object's centre may go, but an object dropped *into* something (a
    cup, a slot, a drawer) must start above it, and an object hung from a rod, hook or
    holder has its centre below the support by up to its own size: the boxes are extended by
    the object's bounding radius accordingly.
    """
    r = float(np.linalg.norm(obj.shape.extents()) / 2)
    extend = {"surface": (0.0, 0.0), "inside": (r, 0.0), "slot": (r, 0.0), "hang": (r, r)}
    out = []
    for reg in area.regions:
        if kinds is None or reg.kind in kinds:
            above, below = extend[reg.kind]
            out.append(SamplingBox(reg.area2region, reg.size, above=above, below=below))
    return out


def sampler_for(obj: ObjectModel, area: AreaModel, world2area: FloatArray | None = None,
                obstacles: Sequence[tuple[Shape, FloatArray]] = (), seed: int = 0,
                kinds: Sequence[RegionKind] | None = None) -> CandidateSampler:
    """A candidate sampler of ``obj`` over all (or some kinds of) regions of ``area``."""
    return CandidateSampler(obj.shape, area.shape, np.eye(4) if world2area is None else world2area,
                            sampling_boxes(area, obj, kinds), obstacles=obstacles, seed=seed)
