"""Build a :class:`worlds.scene.Scene` into a pybullet client: floor, walls, areas, objects.

Frames: world as in :mod:`worlds.scene` (origin at the floor's centre, +Z up, floor top at
z = 0); every body is made by :func:`worlds.bullet.bodies.create_body`, so a body's pose is
read back in its shape frame (area frame or canonical object frame) with
:func:`worlds.bullet.bodies.body_pose`.  No robot here (the CLI adds it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from placer_core.geometry import FloatArray, transform_from
from placer_core.shapes import Shape, box
from worlds.bullet.bodies import body_pose, create_body
from worlds.bullet.client import BulletClient
from worlds.bullet.sleeping import enable_sleeping
from worlds.scene import Scene, initial_object_poses

FLOOR_T = 0.1  # m, thickness of the floor slab (its top is z = 0)
FLOOR_RGBA = (0.78, 0.74, 0.68, 1.0)
WALL_RGBA = (0.90, 0.90, 0.86, 1.0)


@dataclass(frozen=True)
class StaticPiece:
    """One fixed body, for collision checking and sensing.

    Attributes:
        name: "floor", "wall-0".."wall-3" or the area instance id.
        kind: what it is.
        shape: geometry in its own frame.
        world2shape: (4, 4) pose of that frame in the world.
        body: pybullet body id.
    """

    name: str
    kind: Literal["floor", "wall", "area"]
    shape: Shape
    world2shape: FloatArray
    body: int


@dataclass
class Room:
    """A scene built in a client.

    Attributes:
        client: the physics client.
        scene: the scene it was built from.
        seed: the scatter seed.
        floor: floor body id.
        walls: wall body ids.
        area_bodies: area instance id -> body id (fixed, mass 0).
        object_bodies: object instance id -> body id (dynamic).
        object_coms: object instance id -> centre of mass (3,) in the object frame.
        initial_poses: object instance id -> world2obj (4, 4) before settling (the scatter).
        static: every fixed body (floor, walls, areas) with its geometry.
    """

    client: BulletClient
    scene: Scene
    seed: int
    floor: int
    walls: tuple[int, ...]
    area_bodies: dict[str, int]
    object_bodies: dict[str, int] = field(default_factory=dict)
    object_coms: dict[str, FloatArray] = field(default_factory=dict)
    initial_poses: dict[str, FloatArray] = field(default_factory=dict)
    static: tuple[StaticPiece, ...] = ()

    def object_pose(self, instance_id: str) -> FloatArray:
        """Current world2obj (4, 4) of an object (its canonical frame in the world)."""
        return body_pose(self.client, self.object_bodies[instance_id], self.object_coms[instance_id])

    def object_poses(self) -> dict[str, FloatArray]:
        """Current world2obj of every object."""
        return {k: self.object_pose(k) for k in self.object_bodies}

    def static_geometry(self) -> list[StaticPiece]:
        """Fixed geometry (floor, walls, areas) in the world, for collision checks and sensing."""
        return list(self.static)

    def area_of_body(self, body: int) -> str | None:
        """The area instance id of a body id, or None."""
        for k, b in self.area_bodies.items():
            if b == body:
                return k
        return None


def _room_pieces(scene: Scene) -> list[tuple[str, Literal["floor", "wall"], Shape, FloatArray]]:
    sx, sy = scene.room.size
    t, h = scene.room.wall_thickness, scene.room.wall_height
    out: list[tuple[str, Literal["floor", "wall"], Shape, FloatArray]] = [
        ("floor", "floor", Shape((box((sx + 2 * t, sy + 2 * t, FLOOR_T), rgba=FLOOR_RGBA),)),
         transform_from(np.eye(3), (0.0, 0.0, -FLOOR_T / 2)))]
    walls = [((sx + 2 * t, t, h), (0.0, sy / 2 + t / 2)), ((sx + 2 * t, t, h), (0.0, -sy / 2 - t / 2)),
             ((t, sy, h), (sx / 2 + t / 2, 0.0)), ((t, sy, h), (-sx / 2 - t / 2, 0.0))]
    for k, (size, (x, y)) in enumerate(walls):
        out.append((f"wall-{k}", "wall", Shape((box(size, rgba=WALL_RGBA),)),
                    transform_from(np.eye(3), (x, y, h / 2))))
    return out


def settle(client: BulletClient, bodies: list[int], max_s: float = 2.0, lin_tol: float = 0.01,
           ang_tol_deg: float = 5.0, check_every: int = 12) -> float:
    """Step the simulation until every body in ``bodies`` is at rest (or ``max_s`` passed).

    Returns:
        simulated seconds.
    """
    dt = client.timestep
    steps = 0
    max_steps = int(round(max_s / dt))
    ang_tol = np.radians(ang_tol_deg)
    while steps < max_steps:
        for _ in range(check_every):
            client.stepSimulation()
        steps += check_every
        if steps * dt < 0.1:
            continue
        if all(np.linalg.norm(v) < lin_tol and np.linalg.norm(w) < ang_tol
               for v, w in (client.getBaseVelocity(b) for b in bodies)):
            break
    return steps * dt


def build_room(client: BulletClient, scene: Scene, seed: int, objects: bool = True, settle_s: float = 2.0,
               visual: bool = True, sleeping: bool = False) -> Room:
    """Create the scene's floor, walls, areas (fixed) and, optionally, its scattered objects.

    Args:
        client: an empty (or reset) physics client with gravity set.
        scene: the validated scene.
        seed: scatter seed (see :func:`worlds.scene.initial_object_poses`).
        objects: also create the objects to tidy at their scatter poses and let them settle.
        settle_s: at most this many simulated seconds of settling (0: none).
        visual: create visual shapes (needed for camera images).
        sleeping: let the objects sleep once at rest, after the settling
            (:mod:`worlds.bullet.sleeping`: a step costs an eighth; teleports must wake them).

    Returns:
        the built room.
    """
    static: list[StaticPiece] = []
    for name, kind, shape, T in _room_pieces(scene):
        body, _ = create_body(client, shape, 0.0, T, friction=0.8, visual=visual)
        static.append(StaticPiece(name, kind, shape, T, body))
    area_bodies: dict[str, int] = {}
    for a in scene.areas:
        body, _ = create_body(client, a.model.shape, 0.0, a.world2area, friction=0.8, visual=visual)
        area_bodies[a.id] = body
        static.append(StaticPiece(a.id, "area", a.model.shape, a.world2area, body))
    room = Room(client, scene, seed, static[0].body, tuple(s.body for s in static if s.kind == "wall"),
                area_bodies, static=tuple(static))
    if objects:
        poses = initial_object_poses(scene, seed)
        room.initial_poses = poses
        for o in scene.objects:
            body, com = create_body(client, o.model.shape, o.model.mass, poses[o.id], o.model.friction, visual=visual)
            room.object_bodies[o.id] = body
            room.object_coms[o.id] = com
        if settle_s > 0:
            settle(client, list(room.object_bodies.values()), settle_s)
        if sleeping:
            enable_sleeping(client, room.object_bodies.values())
    return room


__all__ = ["Room", "StaticPiece", "build_room", "settle"]
