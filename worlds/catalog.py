"""Typed descriptions of the things and places the world is made of (no simulator here).

Frames:
- object frame (canonical): origin at the centre of the model's axis-aligned bounding box in
  the canonical pose, +Z "up" as people call it upright, +X the longest remaining extent
  (../shared/labels/README.md).
- area frame: origin at the centre of the area's footprint at its bottom (z = 0 is where it
  stands), +Z up, -Y towards the person using it (its front), so a scene places an area by
  (x, y, yaw) on the floor or on another area's surface.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from placer_core.geometry import FloatArray, check_transform
from placer_core.shapes import Shape

#: The paper's 16 object categories (rows of semantic_preferences.csv).
CATEGORIES: tuple[str, ...] = (
    "big_bottle", "book", "box", "clothes", "computer_accessory", "hat_glove", "dishware", "food",
    "misc_household", "martini_glass", "mug", "shoe", "small_bottle", "stationery", "toy", "utensil",
)

#: Placing-area types (columns of semantic_preferences.csv).
AREA_TYPES: tuple[str, ...] = (
    "floor", "table", "couch", "bookshelf", "cabinet", "drawer", "fridge", "dish_rack",
    "utensil_organizer", "stemware_holder", "pen_holder", "hanging_rod", "hook", "sink",
    "recycle_bin", "whiteboard_tray",
)

#: Names of the 8 objects of the single-object experiments (orientation_preferences.csv).
SINGLE_OBJECTS: tuple[str, ...] = (
    "plate", "mug", "martini_glass", "bowl", "spoon", "candy_cane", "disc", "tuning_fork",
)

#: Area kinds of the single-object experiments ("rack" covers rack1-3).
SINGLE_AREAS: tuple[str, ...] = ("rack", "flat", "pen_holder", "hook", "stemware_holder")

RegionKind = Literal["surface", "slot", "hang", "inside"]


@dataclass(frozen=True)
class ObjectModel:
    """A graspable object model.

    Attributes:
        id: unique name, e.g. "mug-03".
        category: one of :data:`CATEGORIES`, or None for an unknown (external) object.
        shape: geometry in the canonical object frame.
        mass: kg.
        friction: lateral friction coefficient.
        single: the single-object experiment name it plays (one of :data:`SINGLE_OBJECTS`), if any.
        source: "builtin" or the mesh/URDF path it was made from.
    """

    id: str
    category: str | None
    shape: Shape
    mass: float
    friction: float = 0.7
    single: str | None = None
    source: str = "builtin"

    def __post_init__(self) -> None:
        if self.category is not None and self.category not in CATEGORIES:
            raise ValueError(f"object {self.id}: unknown category {self.category!r}")
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"object {self.id}: mass must be positive, got {self.mass}")


@dataclass(frozen=True)
class Region:
    """A volume of an area where an object's placement location may be sampled.

    Semantics (placer_core.candidates.SamplingBox): the object's ORIGIN (its AABB centre) starts
    anywhere in the box and is lowered until it touches; it must also end inside the box.  So a
    box spans from just above its supporting surface up to as high as a placed object's centre
    may be (e.g. a table top: 0.0-0.3 m above the top; a rod: from ~0.35 m below to ~0.05 m
    below the rod for a hanger whose hook is above its centre).

    Attributes:
        kind: "surface" (rests on top), "slot" (stands between spikes/in a slot), "hang"
            (hangs from a rod, hook or holder), "inside" (inside a container or compartment).
        area2region: (4, 4) pose of the region's centre in the area frame (Z up).
        size: full extents (3,) of the sampling box, in the region frame.
    """

    kind: RegionKind
    area2region: FloatArray
    size: tuple[float, float, float]

    def __post_init__(self) -> None:
        check_transform(self.area2region, "region pose")


@dataclass(frozen=True)
class AreaModel:
    """A placing area (furniture, rack, holder...).  Areas are static (fixed) bodies.

    Attributes:
        id: unique name, e.g. "rack1", "table-small".
        type: one of :data:`AREA_TYPES`.
        shape: geometry in the area frame.
        regions: where objects may be placed.
        single: the single-object experiment area kind it plays, if any.
        footprint: (2, 2) [[xmin, ymin], [xmax, ymax]] in the area frame, for overlap checks;
            defaults to the shape's XY bounds.
    """

    id: str
    type: str
    shape: Shape
    regions: tuple[Region, ...]
    single: str | None = None
    footprint: FloatArray | None = field(default=None)

    def __post_init__(self) -> None:
        if self.type not in AREA_TYPES:
            raise ValueError(f"area {self.id}: unknown area type {self.type!r}")
        if self.single is not None and self.single not in SINGLE_AREAS:
            raise ValueError(f"area {self.id}: unknown single-experiment kind {self.single!r}")

    def xy_footprint(self) -> FloatArray:
        """[[xmin, ymin], [xmax, ymax]] in the area frame."""
        if self.footprint is not None:
            return np.asarray(self.footprint, dtype=np.float64)
        return self.shape.bounds()[:, :2]

    def height(self) -> float:
        """Top of the area's geometry above its frame origin."""
        return float(self.shape.bounds()[1, 2])
