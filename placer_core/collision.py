"""python-fcl collision models of :class:`placer_core.shapes.Shape` s (no simulator).

fcl types never leave this module: callers get :class:`CollisionScene` with boolean and
distance queries on (4, 4) poses.
"""

from __future__ import annotations

from collections.abc import Sequence

import fcl
import numpy as np

from placer_core.geometry import FloatArray, matrix_to_quat
from placer_core.shapes import Part, Shape


def fcl_geometry(part: Part, inflate: float = 0.0) -> fcl.CollisionGeometry:
    """The fcl geometry of a part, grown by ``inflate`` metres on every side (conservative for boxes).

    Made once per part and margin (:meth:`Part.memo`) and shared by every fcl object of the
    part: fcl objects hold their geometry by reference and never change it.
    """
    return part.memo(f"fcl:{float(inflate)!r}", lambda p: _make_geometry(p, float(inflate)))


def _make_geometry(part: Part, m: float) -> fcl.CollisionGeometry:
    if part.kind == "box":
        return fcl.Box(*(s + 2 * m for s in part.size))
    if part.kind == "cylinder":
        return fcl.Cylinder(part.size[0] + m, part.size[1] + 2 * m)
    if part.kind == "sphere":
        return fcl.Sphere(part.size[0] + m)
    if part.kind == "capsule":
        return fcl.Capsule(part.size[0] + m, part.size[1])
    V, faces = part.local_arrays()
    if m > 0:
        d = V - V.mean(axis=0)
        V = V + m * d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    # fcl.Convex wants a flat face list [n, i0, i1, ..., n, ...]
    flat = np.column_stack([np.full(len(faces), 3), faces]).ravel()
    return fcl.Convex(np.ascontiguousarray(V, dtype=np.float64), len(faces), flat)


def _transform(T: FloatArray) -> fcl.Transform:
    q = matrix_to_quat(T[:3, :3])  # (x, y, z, w); fcl wants (w, x, y, z)
    return fcl.Transform(np.array([q[3], q[0], q[1], q[2]]), np.asarray(T[:3, 3], dtype=np.float64))


class CollisionShape:
    """fcl objects for one shape, movable as a whole.

    Args:
        shape: the geometry in its own frame.
        world2shape: (4, 4) initial pose.
    """

    def __init__(self, shape: Shape, world2shape: FloatArray | None = None) -> None:
        self._parts = [(p.shape2part, fcl.CollisionObject(fcl_geometry(p))) for p in shape.parts]
        self.set_pose(np.eye(4) if world2shape is None else world2shape)

    @property
    def objects(self) -> list[fcl.CollisionObject]:
        """The underlying fcl objects (for the owning scene only)."""
        return [o for _, o in self._parts]

    def set_pose(self, world2shape: FloatArray) -> None:
        """Move every part so the shape frame is at ``world2shape``."""
        for shape2part, obj in self._parts:
            obj.setTransform(_transform(world2shape @ shape2part))


class CollisionScene:
    """Static obstacles in a broad-phase manager, queried by a moving shape.

    Args:
        obstacles: (shape, world2shape) pairs, fixed.
    """

    def __init__(self, obstacles: Sequence[tuple[Shape, FloatArray]] = ()) -> None:
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._shapes: list[CollisionShape] = []
        for shape, pose in obstacles:
            self.add(shape, pose)

    def add(self, shape: Shape, world2shape: FloatArray) -> None:
        """Add a fixed obstacle."""
        cs = CollisionShape(shape, world2shape)
        self._shapes.append(cs)
        self._manager.registerObjects(cs.objects)
        self._manager.setup()

    def collides(self, moving: CollisionShape) -> bool:
        """Whether any part of ``moving`` (at its current pose) intersects an obstacle."""
        if not self._shapes:
            return False
        for obj in moving.objects:
            data = fcl.CollisionData(request=fcl.CollisionRequest())
            self._manager.collide(obj, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return True
        return False

    def distance(self, moving: CollisionShape) -> float:
        """Smallest distance (m) between ``moving`` and the obstacles; <= 0 when touching."""
        if not self._shapes:
            return float("inf")
        best = float("inf")
        for obj in moving.objects:
            data = fcl.DistanceData(request=fcl.DistanceRequest())
            self._manager.distance(obj, data, fcl.defaultDistanceCallback)
            best = min(best, float(data.result.min_distance))
        return best


def shapes_collide(a: Shape, world2a: FloatArray, b: Shape, world2b: FloatArray) -> bool:
    """Whether two shapes at the given poses intersect (a one-off narrow-phase query)."""
    return CollisionScene([(b, world2b)]).collides(CollisionShape(a, world2a))
