"""Inputs of the multi-object placing problem: objects and areas seen as clouds, plus geometry.

Inference sees, per object, its point cloud (object frame, with colours) and the geometry used
to sample and collision-check candidates ("with models": the model's shape; the same role a
mesh reconstructed from the cloud would play); per area, its cloud in the world frame, its pose
and its sampling regions.  No category, area type or label enters here: semantic preference is
learned (:mod:`placer_core.multi.learn`) and applied to the clouds' features.

Configurations: index ``j`` in ``0..23`` is the axis-aligned rotation
``axis_aligned_rotations()[j]`` *relative to the yaw-only frame of the pile's bottom area*, so an
object in configuration ``j`` on area ``a`` has world rotation ``R_a @ A_j`` (areas stand
upright, so ``R_a`` is a yaw and the XY-projected area of configuration ``j`` is the same on
every area).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.candidates import Sampler
from placer_core.geometry import FloatArray, axis_aligned_rotations
from placer_core.shapes import Shape

__all__ = ["ObjectInput", "AreaInput", "MultiProblem", "MultiConfig", "config_index", "ROTATIONS"]

ROTATIONS: tuple[FloatArray, ...] = axis_aligned_rotations()
"""The 24 configurations."""


def config_index(R: FloatArray) -> int:
    """Index of the axis-aligned rotation closest to ``R`` (3, 3)."""
    return int(np.argmax([float(np.trace(A.T @ R)) for A in ROTATIONS]))


@dataclass(frozen=True)
class ObjectInput:
    """One object to place.

    Attributes:
        id: instance id.
        shape: geometry in the object frame (sampling, fcl conflicts).
        cloud: (N, 3) points in the object frame.
        colors: (N, 3) RGB in [0, 1] or None.
    """

    id: str
    shape: Shape
    cloud: FloatArray
    colors: FloatArray | None = None


@dataclass(frozen=True)
class AreaInput:
    """One placing area.

    Attributes:
        id: instance id.
        world2area: (4, 4) area pose (Z up).
        cloud: (M, 3) points in the world frame.
        colors: (M, 3) or None.
        region_cells: location cell size (m) per sampling region (box index of the sampler):
            about 0.10 on surfaces and in containers (the paper's 10 cm), finer in slots and on
            rods where neighbouring slots are centimetres apart.
        flat: the area is a flat support (used only by the "prior" baseline).
    """

    id: str
    world2area: FloatArray
    cloud: FloatArray
    colors: FloatArray | None
    region_cells: tuple[float, ...]
    flat: bool = True


SamplerFactory = Callable[[int, int], Sampler]
"""(object index, area index) -> a candidate sampler of that object in that area."""


@dataclass(frozen=True)
class MultiProblem:
    """Objects, areas and how to sample candidates.

    Attributes:
        objects: the objects.
        areas: the areas.
        sampler: factory of candidate samplers (obstacles: the other areas).
        floor_z: the floor height (m) for the base-height feature.
    """

    objects: Sequence[ObjectInput]
    areas: Sequence[AreaInput]
    sampler: SamplerFactory
    floor_z: float = 0.0


class MultiConfig(BaseModel):
    """Parameters of instance construction (see :mod:`placer_core.multi.build` for the pruning).

    Attributes:
        areas_per_object: areas kept per object, best semantic score first.
        n_raw: candidates drawn per (object, area) before keeping the axis-aligned ones.
        max_per_pair: at most this many distinct (configuration, location) candidates of one
            (object, area) are featurised (random subset beyond).
        stacking: build stacking variables.
        stack_bases: candidate base objects per object (best stacking-preference first).
        base_configs: configurations per base object that can carry a pile (its best ones).
        stack_raw: candidates drawn per (object, base, base configuration).
        stack_keep: stacking variables kept per (object, base, base configuration).
        pile_rule: an object may be stacked only in a pile standing on an area theta_p scores
            positive for it (``StrategyInstance.pile_ok``: the labels' rule for stacking; the
            paper's ILP scores a stacking by the two objects alone). Base objects whose
            candidate areas include such an area are tried first.
        top_k: variables kept per object (``prune_top_k``), with ``min_area`` area variables.
        min_area: area variables in distinct slots kept per object.
        weight: "paper" (``log Psi(1) - log Psi(0)`` of the AND factor) or "sum" (a + b).
        stability_points: object points used by the stability features.
        solver: exact ILP solver.
        time_limit: ILP time limit (s); then the LP-rounding result if the ILP found nothing.
        seed: sampling seed.
    """

    model_config = ConfigDict(extra="forbid")
    areas_per_object: int = 3
    n_raw: int = 160
    max_per_pair: int = 60
    stacking: bool = True
    stack_bases: int = 2
    base_configs: int = 2
    stack_raw: int = 60
    stack_keep: int = 3
    pile_rule: bool = True
    top_k: int = 30
    min_area: int = 6
    weight: str = "paper"
    stability_points: int = 500
    solver: str = "highs"
    time_limit: float = 60.0
    seed: int = 0
