"""Any OBJ/STL/URDF file as an :class:`~worlds.catalog.ObjectModel` in the canonical frame.

Collision geometry is a union of convex hulls, one per connected body of the mesh: VHACD
outputs (pybullet_data's ``duck_vhacd.obj``, ``teddy2_VHACD_CHs.obj``, ``mug_col.obj``) are
exactly such unions, so they keep their decomposition.  A mesh that is one connected body
becomes the convex hull of the whole mesh (a concave single-body mesh loses its cavities:
run a convex decomposition such as pybullet's ``vhacd`` on it first; no decomposition is
attempted here, so nothing needs a network or an extra package).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError

from placer_core.geometry import FloatArray, rot_x, rot_y, rot_z, transform_from
from placer_core.shapes import Part, Shape, convex
from worlds.catalog import CATEGORIES, ObjectModel
from worlds.library.objects.parts import canonicalise

MESH_SUFFIXES = (".obj", ".stl")
UP_AXES = {"+z": np.eye(3), "-z": rot_x(np.pi), "+y": rot_x(np.pi / 2), "-y": rot_x(-np.pi / 2),
           "+x": rot_y(-np.pi / 2), "-x": rot_y(np.pi / 2)}
MAX_PARTS = 64
DEFAULT_DENSITY = 400.0  # kg/m3 of the hulls when no mass is given anywhere
Rgba = tuple[float, float, float, float]


class MeshFileError(ValueError):
    """A mesh or URDF file that cannot be made into an object (the message names the file)."""


def object_from_file(path: str | Path, id: str | None = None, category: str | None = None,  # noqa: A002
                     scale: float = 1.0, mass: float | None = None, up: str = "+z",
                     rgba: Rgba | None = None) -> ObjectModel:
    """Make an object model from an OBJ/STL mesh or a URDF that names one.

    URDF: the first link's collision mesh (else its visual mesh) is used, with its ``scale``
    and ``origin``; the filename is resolved relative to the URDF (``package://`` stripped);
    its inertial mass and visual colour are used unless ``mass`` / ``rgba`` are given.

    Args:
        path: the .obj, .stl or .urdf file.
        id: the model id; defaults to the file's stem.
        category: one of :data:`worlds.catalog.CATEGORIES`, or None for an unknown object.
        scale: uniform scale applied on top of the URDF's mesh scale.
        mass: kg; default: the URDF's mass, else the hulls' volume at 400 kg/m3.
        up: the file's axis that points up when the object is upright ("+z", "-y", ...).
        rgba: colour of every part (default: the URDF's colour, else grey).

    Returns:
        the model in the canonical frame (origin at the AABB centre, +Z up, +X longest).

    Raises:
        FileNotFoundError: ``path`` (or the mesh a URDF names) does not exist.
        MeshFileError: a bad suffix, URDF without a mesh, empty mesh, unknown ``up``.
        ValueError: unknown category (the message names it).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such mesh or URDF file")
    if category is not None and category not in CATEGORIES:
        raise ValueError(f"{path}: unknown category {category!r}; expected one of {', '.join(CATEGORIES)}")
    if up not in UP_AXES:
        raise MeshFileError(f"{path}: field 'up' must be one of {', '.join(UP_AXES)}, got {up!r}")
    if not (np.isfinite(scale) and scale > 0):
        raise MeshFileError(f"{path}: field 'scale' must be positive, got {scale}")
    suffix = path.suffix.lower()
    file2mesh = np.eye(4)
    mesh_scale = np.ones(3)
    urdf_mass: float | None = None
    urdf_rgba: Rgba | None = None
    mesh_path = path
    if suffix == ".urdf":
        mesh_path, mesh_scale, file2mesh, urdf_mass, urdf_rgba = _parse_urdf(path)
        if not mesh_path.is_file():
            raise FileNotFoundError(f"{path}: mesh file {mesh_path} does not exist")
    elif suffix not in MESH_SUFFIXES:
        raise MeshFileError(f"{path}: unsupported file type {suffix!r}; expected .obj, .stl or .urdf")
    colour = rgba or urdf_rgba or (0.7, 0.7, 0.7, 1.0)
    bodies = _load_bodies(mesh_path)
    up2file = transform_from(UP_AXES[up], np.zeros(3))
    S = np.diag([*(mesh_scale * scale), 1.0])
    T = up2file @ file2mesh @ S
    parts = _hull_parts([v @ T[:3, :3].T + T[:3, 3] for v in bodies], colour, path)
    shape, _ = canonicalise(Shape(tuple(parts)))
    if mass is None:
        mass = urdf_mass if urdf_mass is not None else DEFAULT_DENSITY * sum(abs(p.mesh().volume) for p in parts)
    return ObjectModel(id or path.stem, category, shape, float(mass), source=str(path))


def _parse_urdf(path: Path) -> tuple[Path, FloatArray, FloatArray, float | None, Rgba | None]:
    """(mesh file, scale (3,), link2mesh (4, 4), mass or None, rgba or None) of a URDF's first link."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise MeshFileError(f"{path}: not valid XML ({e})") from e
    link = root.find("link")
    if link is None:
        raise MeshFileError(f"{path}: field 'link' missing")
    geom = None
    for tag in ("collision", "visual"):
        for el in link.findall(tag):
            mesh = el.find("geometry/mesh")
            if mesh is not None and mesh.get("filename"):
                geom = (el, mesh)
                break
        if geom is not None:
            break
    if geom is None:
        raise MeshFileError(f"{path}: field 'link/collision/geometry/mesh' (or visual) with a filename missing")
    el, mesh = geom
    name = str(mesh.get("filename")).removeprefix("package://")
    mesh_path = (path.parent / name) if not Path(name).is_absolute() else Path(name)
    try:
        scale = np.array([float(s) for s in (mesh.get("scale") or "1 1 1").split()])
        if scale.size == 1:
            scale = np.repeat(scale, 3)
        origin = el.find("origin")
        xyz = np.array([float(s) for s in ((origin.get("xyz") if origin is not None else None) or "0 0 0").split()])
        rpy = [float(s) for s in ((origin.get("rpy") if origin is not None else None) or "0 0 0").split()]
        mass_el = link.find("inertial/mass")
        mass = float(mass_el.get("value", "")) if mass_el is not None else None
        colour = link.find("visual/material/color")
        rgba = tuple(float(s) for s in colour.get("rgba", "").split()) if colour is not None else None
    except ValueError as e:
        raise MeshFileError(f"{path}: bad number in a mesh scale, origin, mass or colour field ({e})") from e
    if scale.shape != (3,) or xyz.shape != (3,) or len(rpy) != 3:
        raise MeshFileError(f"{path}: field 'scale' or 'origin' needs 3 numbers")
    R = rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])
    if rgba is not None and len(rgba) != 4:
        rgba = None
    return mesh_path, scale, transform_from(R, xyz), (mass if mass and mass > 0 else None), rgba  # type: ignore[return-value]


def _load_bodies(mesh_path: Path) -> list[FloatArray]:
    """Vertices (V_i, 3) of each connected body of a mesh file (vertices welded)."""
    try:
        loaded = trimesh.load(str(mesh_path), force="mesh", process=False)
    except Exception as e:  # trimesh raises many types on bad files
        raise MeshFileError(f"{mesh_path}: cannot read mesh ({e})") from e
    V = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
    F = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(V) < 4 or len(F) == 0:
        raise MeshFileError(f"{mesh_path}: mesh has no faces")
    scale = float(np.ptp(V, axis=0).max()) or 1.0
    _, weld = np.unique(np.round(V / (scale * 1e-7)), axis=0, return_inverse=True)
    weld = weld.ravel()
    f = weld[F]
    rows = np.concatenate([f[:, 0], f[:, 1], f[:, 2]])
    cols = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    n = int(weld.max()) + 1
    _, labels = connected_components(coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)), directed=False)
    used = np.unique(f)
    vert_label = labels[weld]
    bodies = [V[vert_label == i] for i in np.unique(labels[used])]
    bodies = [b for b in bodies if len(b) >= 4]
    if len(bodies) > MAX_PARTS:  # too fragmented to be a decomposition: one hull of everything
        return [V[np.isin(weld, used)]]
    return bodies


def _hull_parts(bodies: list[FloatArray], rgba: Rgba, path: Path) -> list[Part]:
    """One convex part per body, keeping only each body's hull vertices."""
    parts = []
    for V in bodies:
        try:
            hull = ConvexHull(V)
        except QhullError:
            continue  # a flat or degenerate piece has no volume to collide with
        parts.append(convex(V[hull.vertices], rgba))
    if not parts:
        raise MeshFileError(f"{path}: no body of the mesh has a 3-D convex hull")
    return parts
