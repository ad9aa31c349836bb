"""Turn a :class:`placer_core.shapes.Shape` into one pybullet multi-body."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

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
    """A shape written once as a single-link URDF, spawned many times.

    pybullet's create*ShapeArray calls silently keep only the first 16 parts (a rack has 40),
    while a URDF link takes any number of collision and visual elements and an exact inertial
    block, so every body is loaded from a generated, cached URDF (about 1.3 ms per spawn).
    """

    urdf: str
    mass: float
    com: FloatArray
    friction: float


def _rpy(R: FloatArray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed XYZ) of a rotation matrix."""
    pitch = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    if abs(np.cos(pitch)) < 1e-9:  # gimbal lock: put everything into yaw
        return 0.0, pitch, float(np.arctan2(-R[0, 1], R[1, 1]))
    return float(np.arctan2(R[2, 1], R[2, 2])), pitch, float(np.arctan2(R[1, 0], R[0, 0]))


def _geometry_xml(part: Part) -> str:
    if part.kind == "box":
        return '<box size="{:.6g} {:.6g} {:.6g}"/>'.format(*part.size)
    if part.kind == "cylinder":
        return f'<cylinder radius="{part.size[0]:.6g}" length="{part.size[1]:.6g}"/>'
    if part.kind == "capsule":
        return f'<capsule radius="{part.size[0]:.6g}" length="{part.size[1]:.6g}"/>'
    if part.kind == "sphere":
        return f'<sphere radius="{part.size[0]:.6g}"/>'
    return f'<mesh filename="{_convex_obj(part)}" scale="1 1 1"/>'


def shape_urdf(shape: Shape, mass: float, visual: bool = True) -> tuple[str, FloatArray]:
    """URDF text of a one-link body with the shape's parts, and its centre of mass (3,)."""
    com, inertia = mass_properties(shape) if mass > 0 else (np.zeros(3), np.zeros(3))
    inertia_kg = inertia * mass
    elems = []
    for pt in shape.parts:
        T = pt.shape2part
        origin = '<origin xyz="{:.9g} {:.9g} {:.9g}" rpy="{:.9g} {:.9g} {:.9g}"/>'.format(*T[:3, 3], *_rpy(T[:3, :3]))
        geom = f"<geometry>{_geometry_xml(pt)}</geometry>"
        elems.append(f"<collision>{origin}{geom}</collision>")
        if visual:
            rgba = "{:.4g} {:.4g} {:.4g} {:.4g}".format(*pt.rgba)
            material = f'<material name="c{len(elems)}"><color rgba="{rgba}"/></material>'
            elems.append(f"<visual>{origin}{geom}{material}</visual>")
    # a fixed body still gets an inertial block: without one pybullet prints a warning per load
    inertial = '<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>'
    if mass > 0:
        inertial = ('<inertial><origin xyz="{:.9g} {:.9g} {:.9g}"/><mass value="{:.9g}"/>'
                    '<inertia ixx="{:.9g}" iyy="{:.9g}" izz="{:.9g}" ixy="0" ixz="0" iyz="0"/></inertial>'
                    ).format(*com, mass, *inertia_kg)
    # one element per line: pybullet's URDF reader fails on very long lines
    body = "\n".join([inertial, *elems])
    return f'<?xml version="1.0"?>\n<robot name="shape">\n<link name="body">\n{body}\n</link>\n</robot>\n', com


def make_template(client: BulletClient, shape: Shape, mass: float, friction: float = 0.8,
                  visual: bool = True) -> BodyTemplate:
    """Write (once, cached by content) the shape's URDF; ``client`` is unused but kept for symmetry."""
    del client
    text, com = shape_urdf(shape, mass, visual)
    key = hashlib.sha1(text.encode()).hexdigest()[:16]
    path = _MESH_CACHE / f"u{key}.urdf"
    if not path.exists():
        _MESH_CACHE.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp")
        tmp.write_text(text)
        tmp.replace(path)  # atomic: parallel workers never read a half-written file
    return BodyTemplate(str(path), float(mass), com, float(friction))


def spawn(client: BulletClient, template: BodyTemplate, world2shape: FloatArray) -> int:
    """Create a body from a template with its shape frame at ``world2shape``; returns its id."""
    flags = p.URDF_USE_INERTIA_FROM_FILE | p.URDF_ENABLE_CACHED_GRAPHICS_SHAPES
    body = client.loadURDF(template.urdf, world2shape[:3, 3].tolist(), matrix_to_quat(world2shape[:3, :3]).tolist(),
                           useFixedBase=template.mass == 0, flags=flags)
    client.changeDynamics(body, -1, lateralFriction=template.friction, rollingFriction=1e-4, spinningFriction=1e-4)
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
