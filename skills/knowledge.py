"""What the robot knows: the static map, the object model library and what it has perceived.

Skills share heavy data (clouds, shapes) through one :class:`Knowledge` object handed to each
of them at construction; the blackboard carries only ids.  Nothing here comes from simulator
ground truth: the static map is the kind of prior map a robot is given (furniture and where it
stands), object models are the library the robot may recognise, and objects are what its own
perception found.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from placer_core.candidates import SamplingBox
from placer_core.geometry import FloatArray, transform_points
from placer_core.shapes import Shape
from skills.perception.coverage import CoverageGrid


@dataclass(frozen=True)
class MapArea:
    """A placing area of the static map.

    Attributes:
        id: instance id in the scene ("desk", "rack1-1", ...).
        type: area type (semantic_preferences.csv column).
        shape: geometry in the area frame (the map's furniture model).
        world2area: (4, 4) its pose in the world.
        boxes: where objects may be placed (area frame), see placer_core.candidates.
    """

    id: str
    type: str
    shape: Shape
    world2area: FloatArray
    boxes: tuple[SamplingBox, ...]

    def world_box(self) -> tuple[FloatArray, FloatArray]:
        """World axis-aligned bounds (min (3,), max (3,)) of the area's geometry."""
        lo, hi = self.shape.bounds()
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        w = transform_points(self.world2area, corners)
        return w.min(axis=0), w.max(axis=0)


@dataclass(frozen=True)
class ObjectModelInfo:
    """A model the robot can recognise: geometry in its canonical frame and its category."""

    id: str
    category: str | None
    shape: Shape
    mass: float


@dataclass
class PerceivedObject:
    """An object the robot has seen.

    Attributes:
        id: perception's id ("obj-03").
        cloud: (N, 3) world-frame points as observed (or the completed model cloud).
        colors: (N, 3) in [0, 1].
        world2obj: (4, 4) estimated pose of the object's canonical frame, when a model matched;
            else the cloud's box as it rests (z up, x along its longest horizontal axis:
            :func:`skills.perception.clouds.upright_box_pose`).
        model_id: the matched library model, None for a new object.
        fitness: registration fitness (0 when unmodelled).
        support: what it rests on: an area id, "floor", or another object's id.
    """

    id: str
    cloud: FloatArray
    colors: FloatArray
    world2obj: FloatArray
    model_id: str | None = None
    fitness: float = 0.0
    support: str = "floor"


@dataclass
class Knowledge:
    """The robot's knowledge, shared by its skills (mutable: perception updates it)."""

    areas: dict[str, MapArea]
    models: dict[str, ObjectModelInfo]
    objects: dict[str, PerceivedObject] = field(default_factory=dict)
    room_size: tuple[float, float] = (6.0, 5.0)
    walls: tuple[tuple[Shape, FloatArray], ...] = ()
    #: what the head sweeps have seen of the floor (made by the first ``segment``)
    coverage: CoverageGrid | None = None

    def room_bounds(self) -> FloatArray:
        """(2, 2) [[xmin, ymin], [xmax, ymax]] of the room interior (centred on the world origin)."""
        hx, hy = self.room_size[0] / 2, self.room_size[1] / 2
        return np.array([[-hx, -hy], [hx, hy]])

    def static_obstacles(self) -> list[tuple[Shape, FloatArray]]:
        """Fixed geometry (walls and furniture) for collision checks."""
        return [*self.walls, *((a.shape, a.world2area) for a in self.areas.values())]

    def object_shape(self, object_id: str) -> Shape | None:
        """The model geometry of a perceived object, None when it is unmodelled."""
        o = self.objects.get(object_id)
        if o is None or o.model_id is None:
            return None
        return self.models[o.model_id].shape

    def category(self, object_id: str) -> str | None:
        """The recognised category of a perceived object, None when unknown."""
        o = self.objects.get(object_id)
        if o is None or o.model_id is None:
            return None
        return self.models[o.model_id].category
