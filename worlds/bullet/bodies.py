"""Turn a :class:`placer_core.shapes.Shape` into one pybullet multi-body."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
import trimesh

from placer_core.geometry import FloatArray, matrix_to_quat, quat_to_matrix
from placer_core.shapes import Part, Shape
from worlds.bullet.client import BulletClient

_MESH_CACHE = Path.home() / ".cache" / "polar-tidy" / "convex"


def _convex_obj(part: Part) -> str:
    """Write a convex part's hull to a cached OBJ file (pybullet loads meshes from files)."""
    assert part.vertices is not None
    mesh = part.local_mesh()
    key = hashlib.sha1(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes()).hexdigest()[:16]
    path = _MESH_CACHE / f"{key}.obj"
    if not path.exists():
        _MESH_CACHE.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp")
        mesh.export(tmp, file_type="obj")
        tmp.replace(path)  # atomic, so parallel workers never read a half-written file
    return str(path)


def _shape_arrays(parts: tuple[Part, ...], com: FloatArray) -> dict[str, list[object]]:
    """Arguments of create{Collision,Visual}ShapeArray for all parts, frames relative to ``com``."""
    out: dict[str, list[object]] = {k: [] for k in ("shapeTypes", "halfExtents", "radii", "lengths",
                                                    "fileNames", "meshScales", "pos", "quat")}
    kinds = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "capsule": p.GEOM_CAPSULE,
             "sphere": p.GEOM_SPHERE, "convex": p.GEOM_MESH}
    for pt in parts:
        out["shapeTypes"].append(kinds[pt.kind])
        out["halfExtents"].append([s / 2 for s in pt.size] if pt.kind == "box" else [0.0, 0.0, 0.0])
        out["radii"].append(pt.size[0] if pt.kind in ("cylinder", "capsule", "sphere") else 0.0)
        out["lengths"].append(pt.size[1] if pt.kind in ("cylinder", "capsule") else 0.0)
        out["fileNames"].append(_convex_obj(pt) if pt.kind == "convex" else "")
        out["meshScales"].append([1.0, 1.0, 1.0])
        out["pos"].append((pt.shape2part[:3, 3] - com).tolist())
        out["quat"].append(matrix_to_quat(pt.shape2part[:3, :3]).tolist())
    return out


def _mesh_obj(mesh: trimesh.Trimesh) -> str:
    key = hashlib.sha1(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes()
                       + np.ascontiguousarray(mesh.faces).tobytes()).hexdigest()[:16]
    path = _MESH_CACHE / f"v{key}.obj"
    if not path.exists():
        _MESH_CACHE.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp")
        mesh.export(tmp, file_type="obj")
        tmp.replace(path)
    return str(path)


def _visual_arrays(shape: Shape, com: FloatArray) -> dict[str, list[object]]:
    """Visual shapes grouped by colour, one mesh per colour.

    pybullet's visual shape arrays crash beyond 16 entries, and a mug has 27 parts; a mesh per
    colour keeps each part's colour with a handful of entries.
    """
    groups: dict[tuple[float, ...], list[Part]] = {}
    for pt in shape.parts:
        groups.setdefault(tuple(pt.rgba), []).append(pt)
    if len(groups) > 16:  # merge the rarest colours into the most common one
        order = sorted(groups, key=lambda k: -len(groups[k]))
        for k in order[16:]:
            groups[order[0]].extend(groups.pop(k))
    out: dict[str, list[object]] = {k: [] for k in ("shapeTypes", "halfExtents", "radii", "lengths", "fileNames",
                                                    "meshScales", "visualFramePositions",
                                                    "visualFrameOrientations", "rgbaColors")}
    for rgba, parts in groups.items():
        mesh = trimesh.util.concatenate([pt.mesh() for pt in parts])
        mesh.apply_translation(-com)
        out["shapeTypes"].append(p.GEOM_MESH)
        out["halfExtents"].append([0.0, 0.0, 0.0])
        out["radii"].append(0.0)
        out["lengths"].append(0.0)
        out["fileNames"].append(_mesh_obj(mesh))
        out["meshScales"].append([1.0, 1.0, 1.0])
        out["visualFramePositions"].append([0.0, 0.0, 0.0])
        out["visualFrameOrientations"].append([0.0, 0.0, 0.0, 1.0])
        out["rgbaColors"].append(list(rgba))
    return out


def mass_properties(shape: Shape) -> tuple[FloatArray, FloatArray]:
    """Centre of mass (3,) and principal-diagonal inertia per kg (3,) of a uniform-density shape.

    Overlapping parts are counted twice; the parts of the library overlap only slightly.
    """
    meshes = [pt.mesh() for pt in shape.parts]
    vols = np.array([max(abs(m.volume), 1e-9) for m in meshes])
    com = np.sum([m.center_mass * v for m, v in zip(meshes, vols, strict=True)], axis=0) / vols.sum()
    inertia = np.zeros((3, 3))
    for m, v in zip(meshes, vols, strict=True):
        m.density = 1.0
        d = np.asarray(m.center_mass) - com
        # moment_inertia is per unit density about the part's own centre of mass
        inertia += np.asarray(m.moment_inertia) + v * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return com, np.diag(inertia) / vols.sum()


@dataclass(frozen=True)
class BodyTemplate:
    """Collision (and visual) shapes of a shape registered once in a client, reusable.

    pybullet parses convex OBJ files and builds compound shapes at creation; labelling
    creates the same object thousands of times, so the shapes are made once per client.
    """

    collision: int
    visual: int
    mass: float
    com: FloatArray
    inertia: FloatArray  # (3,) principal-diagonal inertia, kg m^2
    friction: float


def make_template(client: BulletClient, shape: Shape, mass: float, friction: float = 0.8,
                  visual: bool = True) -> BodyTemplate:
    """Register the shape's parts as one compound collision shape (and a visual shape)."""
    com, inertia = mass_properties(shape) if mass > 0 else (np.zeros(3), np.zeros(3))
    a = _shape_arrays(shape.parts, com)
    common = {k: a[k] for k in ("shapeTypes", "halfExtents", "radii", "lengths", "fileNames", "meshScales")}
    col = client.createCollisionShapeArray(collisionFramePositions=a["pos"], collisionFrameOrientations=a["quat"],
                                           **common)
    vis = client.createVisualShapeArray(**_visual_arrays(shape, com)) if visual else -1
    return BodyTemplate(int(col), int(vis), float(mass), com, inertia * mass, float(friction))


def spawn(client: BulletClient, template: BodyTemplate, world2shape: FloatArray) -> int:
    """Create a body from a template with its shape frame at ``world2shape``; returns its id."""
    base_pos = (world2shape[:3, :3] @ template.com + world2shape[:3, 3]).tolist()
    body = client.createMultiBody(baseMass=template.mass, baseCollisionShapeIndex=template.collision,
                                  baseVisualShapeIndex=template.visual, basePosition=base_pos,
                                  baseOrientation=matrix_to_quat(world2shape[:3, :3]).tolist())
    dyn: dict[str, object] = {"lateralFriction": template.friction, "rollingFriction": 1e-4, "spinningFriction": 1e-4}
    if template.mass > 0:
        dyn["localInertiaDiagonal"] = template.inertia.tolist()
    client.changeDynamics(body, -1, **dyn)
    return int(body)


def create_body(client: BulletClient, shape: Shape, mass: float, world2shape: FloatArray,
                friction: float = 0.8, visual: bool = True) -> tuple[int, FloatArray]:
    """Create one rigid body whose collision (and visual) geometry is the shape's parts.

    The parts become one compound collision shape, so the body is a single rigid link.
    pybullet puts a base's frame at its centre of mass; the returned ``com`` offset converts
    between the two (see :func:`body_pose`).

    Args:
        client: physics client.
        shape: the geometry, in the shape frame.
        mass: kg; 0 makes a fixed body.
        world2shape: (4, 4) pose of the shape frame in the world.
        friction: lateral friction coefficient.
        visual: also create visual shapes (off for stability tests: nothing is rendered).

    Returns:
        (body unique id, com (3,) in the shape frame).
    """
    t = make_template(client, shape, mass, friction, visual)
    return spawn(client, t, world2shape), t.com


def body_pose(client: BulletClient, body: int, com: FloatArray) -> FloatArray:
    """Pose (4, 4) of the shape frame of a body made by :func:`create_body`, in the world."""
    pos, quat = client.getBasePositionAndOrientation(body)
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(quat)
    T[:3, 3] = np.asarray(pos) - T[:3, :3] @ com
    return T


def set_body_pose(client: BulletClient, body: int, com: FloatArray, world2shape: FloatArray) -> None:
    """Teleport a body so its shape frame is at ``world2shape``, at rest."""
    client.resetBasePositionAndOrientation(body, (world2shape[:3, :3] @ com + world2shape[:3, 3]).tolist(),
                                           matrix_to_quat(world2shape[:3, :3]).tolist())
    client.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
