"""Scene files: a room, its placing areas, the objects to tidy, their scatter and the robot start.

A scene is a YAML file (``worlds/scenes/NAME.yaml``) validated on load by pydantic models that
forbid unknown keys, then checked for meaning (known models, areas inside the room, no
overlapping furniture, a scatter that fits).  Any problem raises one :class:`SceneError` naming
the file and the field, e.g. ``office-1.yaml: areas[3].model: unknown area 'rack9' (did you
mean 'rack1'?)``.

Frames (all right-handed, metres, yaw in degrees in the file and radians nowhere else):
- world: origin at the centre of the room's floor, +Z up; the room interior is
  ``[-sx/2, sx/2] x [-sy/2, sy/2]`` and the walls stand outside it.
- area frame (``world2area``): as in :mod:`worlds.catalog` - footprint centre at the bottom,
  +Z up, -Y the front.  An area with ``on: PARENT`` is posed by (x, y, yaw) in the parent's area
  frame, standing on the parent's top surface region (or the one chosen by ``level``).
- scatter frame (``world2surface``): the floor (world frame) or the scatter area's frame lifted
  to its supporting surface; ``rect`` is ``[[xmin, ymin], [xmax, ymax]]`` in it.

:func:`initial_object_poses` is a pure function of (scene, seed) using only geometry.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from placer_core.geometry import FloatArray, rot_z, transform_from
from placer_core.shapes import Shape, convex
from worlds.catalog import CATEGORIES, AreaModel, ObjectModel, Region

SCENE_DIR = Path(__file__).resolve().parent / "scenes"
ROBOT_RADIUS = 0.35  # m, the base's footprint radius kept clear of furniture and walls


class SceneError(ValueError):
    """A scene file is wrong; the message names the file and the field."""


# --------------------------------------------------------------------------------------------
# File schema


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


Pose2 = tuple[float, float, float]  # x, y (m), yaw (deg)


class RoomSpec(_Strict):
    """The room: a rectangular floor centred on the world origin and four walls around it."""

    size: tuple[float, float] = Field(description="interior x, y extents (m)")
    wall_height: float = Field(2.5, gt=0)
    wall_thickness: float = Field(0.1, gt=0)


class AreaSpec(_Strict):
    """One placing area instance."""

    id: str | None = Field(None, description="instance id; defaults to the model id")
    model: str = Field(description="area model id in worlds.library.areas")
    pose: Pose2 = Field((0.0, 0.0, 0.0), description="x, y, yaw_deg on the floor or in the parent's frame")
    on: str | None = Field(None, description="instance id of the area it stands on")
    level: int | None = Field(None, description="index of the parent's surface region (default: the top one)")


class ObjectSpec(_Strict):
    """One object to tidy: a library model or an external mesh."""

    id: str | None = None
    model: str | None = None
    mesh: str | None = Field(None, description="OBJ/STL path, relative to the scene file")
    scale: float = Field(1.0, gt=0)
    category: str | None = None
    mass: float = Field(0.2, gt=0)


class ScatterSpec(_Strict):
    """Where the objects start: a rectangle on the floor or on an area's top surface."""

    on: str = "floor"
    rect: tuple[tuple[float, float], tuple[float, float]]
    gap: float = Field(0.02, ge=0, description="minimum clearance between objects (m)")


class RobotSpec(_Strict):
    """The robot's start pose on the floor."""

    pose: Pose2


class SceneSpec(_Strict):
    """A whole scene file."""

    name: str
    description: str = ""
    room: RoomSpec
    areas: list[AreaSpec]
    objects: list[ObjectSpec]
    scatter: ScatterSpec
    robot: RobotSpec


# --------------------------------------------------------------------------------------------
# Resolved scene


@dataclass(frozen=True)
class SceneArea:
    """A placed area.

    Attributes:
        id: instance id.
        model: the area model.
        world2area: (4, 4) pose of the area frame in the world.
        on: instance id of the supporting area, or None (on the floor).
    """

    id: str
    model: AreaModel
    world2area: FloatArray
    on: str | None

    def footprint_world(self) -> FloatArray:
        """Corners (4, 2) of the footprint rectangle in world XY."""
        return _corners(self.model.xy_footprint(), self.world2area)


@dataclass(frozen=True)
class SceneObject:
    """An object to tidy.

    Attributes:
        id: instance id (unique in the scene).
        model: the object model.
        rest: (3, 3) rotation world2obj of the object lying at rest on a flat surface, yaw 0.
    """

    id: str
    model: ObjectModel
    rest: FloatArray

    @property
    def model_id(self) -> str:
        """The model's id (e.g. "mug-03")."""
        return self.model.id


@dataclass(frozen=True)
class Scatter:
    """The scatter rectangle.

    Attributes:
        on: "floor" or the area instance id the objects start on.
        world2surface: (4, 4) frame whose XY plane is the supporting surface.
        rect: (2, 2) [[xmin, ymin], [xmax, ymax]] in that frame.
        gap: clearance between objects (m).
        obstacles: footprints (K, 4, 2) of areas standing on that surface, in its XY.
    """

    on: str
    world2surface: FloatArray
    rect: FloatArray
    gap: float
    obstacles: FloatArray


@dataclass(frozen=True)
class Scene:
    """A validated scene.

    Attributes:
        name: scene name.
        path: the file it came from.
        spec: the parsed file.
        room: room spec (interior size, walls).
        areas: placed areas, file order.
        objects: objects to tidy, file order.
        scatter: where the objects start.
        robot_pose: (x, y, yaw_rad) of the robot base on the floor.
    """

    name: str
    path: Path
    spec: SceneSpec
    room: RoomSpec
    areas: tuple[SceneArea, ...]
    objects: tuple[SceneObject, ...]
    scatter: Scatter
    robot_pose: tuple[float, float, float]

    @property
    def n_areas(self) -> int:
        """Number of placing areas."""
        return len(self.areas)

    @property
    def n_objects(self) -> int:
        """Number of objects to tidy."""
        return len(self.objects)

    def area(self, id: str) -> SceneArea:
        """The area instance ``id`` (KeyError if absent)."""
        for a in self.areas:
            if a.id == id:
                return a
        raise KeyError(f"scene {self.name}: no area {id!r}")

    def object(self, id: str) -> SceneObject:
        """The object instance ``id`` (KeyError if absent)."""
        for o in self.objects:
            if o.id == id:
                return o
        raise KeyError(f"scene {self.name}: no object {id!r}")

    def world2robot(self) -> FloatArray:
        """(4, 4) start pose of the robot base frame (on the floor, yaw about +Z)."""
        x, y, yaw = self.robot_pose
        return transform_from(rot_z(yaw), (x, y, 0.0))


# --------------------------------------------------------------------------------------------
# Geometry helpers (2D, pure numpy)


def _corners(fp: FloatArray, world2frame: FloatArray) -> FloatArray:
    """Corners (4, 2) in world XY of the rectangle ``fp`` [[x0, y0], [x1, y1]] of a frame."""
    (x0, y0), (x1, y1) = fp
    local = np.array([[x0, y0, 0, 1], [x1, y0, 0, 1], [x1, y1, 0, 1], [x0, y1, 0, 1]], dtype=np.float64)
    return (local @ world2frame.T)[:, :2]


def _overlap(a: FloatArray, b: FloatArray, tol: float = 1e-3) -> bool:
    """True when convex polygons ``a`` (N, 2) and ``b`` (M, 2) interpenetrate by more than ``tol``."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for n in np.column_stack([-edges[:, 1], edges[:, 0]]):
            norm = np.linalg.norm(n)
            if norm < 1e-12:
                continue
            n = n / norm
            pa, pb = a @ n, b @ n
            if pa.max() <= pb.min() + tol or pb.max() <= pa.min() + tol:
                return False
    return True


def _inside(points: FloatArray, rect: FloatArray, tol: float = 1e-6) -> bool:
    """True when all (N, 2) points lie in the rectangle [[x0, y0], [x1, y1]]."""
    return bool(np.all(points >= rect[0] - tol) and np.all(points <= rect[1] + tol))


def surface_regions(model: AreaModel) -> list[Region]:
    """The model's "surface" regions, lowest first."""
    regs = [r for r in model.regions if r.kind == "surface"]
    return sorted(regs, key=lambda r: r.area2region[2, 3] - r.size[2] / 2)


def _region_rect(r: Region) -> tuple[FloatArray, float]:
    """XY rectangle [[x0, y0], [x1, y1]] (area frame) and supporting height of a surface region."""
    c = r.area2region[:3, 3]
    h = np.asarray(r.size) / 2
    return np.array([c[:2] - h[:2], c[:2] + h[:2]]), float(c[2] - h[2])


# --------------------------------------------------------------------------------------------
# Loading


class _Loader(yaml.SafeLoader):
    """YAML 1.2 booleans: only true/false (so the key ``on:`` stays the string "on")."""


_Loader.yaml_implicit_resolvers = {k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:bool"]
                                   for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))


def list_scenes() -> list[str]:
    """Names of the built-in scenes (files in ``worlds/scenes``), sorted."""
    return sorted(p.stem for p in SCENE_DIR.glob("*.yaml"))


def _field(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _hint(name: str, known: list[str]) -> str:
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _library_objects() -> tuple[Mapping[str, ObjectModel], Callable[[str], FloatArray] | None]:
    from worlds.library import objects as lib  # noqa: PLC0415 (the object library is large)

    return lib.all_objects(), getattr(lib, "rest_rotation", None)


def _mesh_object(id: str, path: Path, scale: float, category: str | None, mass: float) -> ObjectModel:
    """An external mesh as an object: its convex hull, scaled, recentred to its bounding box."""
    import trimesh  # noqa: PLC0415

    mesh = trimesh.load(path, force="mesh")
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(f"{path}: mesh: expected a single triangle mesh, got {type(mesh).__name__}")
    v = np.asarray(mesh.vertices, dtype=np.float64) * scale
    v = v - (v.min(axis=0) + v.max(axis=0)) / 2
    return ObjectModel(id, category, Shape((convex(v),)), mass, source=str(path))


def load_scene(name_or_path: str | Path, objects: Mapping[str, ObjectModel] | None = None,
               areas: Mapping[str, AreaModel] | None = None) -> Scene:
    """Load and validate a scene.

    Args:
        name_or_path: a built-in scene name (see :func:`list_scenes`) or a YAML file path.
        objects: object models by id; defaults to ``worlds.library.objects.all_objects()``.
        areas: area models by id; defaults to ``worlds.library.areas.all_areas()``.

    Raises:
        SceneError: the first problem found, naming the file and the field.
    """
    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") or path.exists()):
        known = list_scenes()
        if str(name_or_path) not in known:
            raise SceneError(f"{name_or_path}: unknown scene{_hint(str(name_or_path), known)}; "
                             f"known: {', '.join(known)}")
        path = SCENE_DIR / f"{name_or_path}.yaml"
    fname = path.name

    def fail(field: str, msg: str) -> SceneError:
        return SceneError(f"{fname}: {field}: {msg}")

    if not path.is_file():
        raise SceneError(f"{fname}: file not found: {path}")
    try:
        raw = yaml.load(path.read_text(), Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        raise SceneError(f"{fname}: not valid YAML: {e}") from None
    if not isinstance(raw, dict):
        raise SceneError(f"{fname}: (top level): expected a mapping of scene fields")
    try:
        spec = SceneSpec.model_validate(raw)
    except ValidationError as e:
        err = e.errors()[0]
        msg = "unknown key" if err["type"] == "extra_forbidden" else err["msg"]
        if err["type"] == "missing":
            msg = "missing required field"
        raise fail(_field(tuple(err["loc"])), msg) from None

    if areas is None:
        from worlds.library.areas import all_areas  # noqa: PLC0415

        areas = all_areas()
    rest_fn: Callable[[str], FloatArray] | None = None
    if objects is None:
        objects, rest_fn = _library_objects()
    return _resolve(spec, path, areas, objects, rest_fn, fail)


def _resolve(spec: SceneSpec, path: Path, area_lib: Mapping[str, AreaModel], obj_lib: Mapping[str, ObjectModel],
             rest_fn: Callable[[str], FloatArray] | None, fail: Callable[[str, str], SceneError]) -> Scene:
    sx, sy = spec.room.size
    if sx <= 0 or sy <= 0:
        raise fail("room.size", f"must be positive, got {spec.room.size}")
    room_rect = np.array([[-sx / 2, -sy / 2], [sx / 2, sy / 2]])

    # areas ---------------------------------------------------------------------------------
    ids = [a.id or a.model for a in spec.areas]
    index: dict[str, int] = {}
    for i, (a, aid) in enumerate(zip(spec.areas, ids, strict=True)):
        if aid in index:
            raise fail(f"areas[{i}].id", f"duplicate area id {aid!r} (also areas[{index[aid]}])")
        index[aid] = i
        if a.model not in area_lib:
            raise fail(f"areas[{i}].model", f"unknown area {a.model!r}{_hint(a.model, list(area_lib))}")
        if a.on is not None and a.on not in ids:
            raise fail(f"areas[{i}].on", f"unknown area instance {a.on!r}{_hint(a.on, ids)}")
        if a.on == aid:
            raise fail(f"areas[{i}].on", "an area cannot stand on itself")
    poses: dict[str, FloatArray] = {}

    def place(i: int, stack: tuple[int, ...] = ()) -> FloatArray:
        aid = ids[i]
        if aid in poses:
            return poses[aid]
        if i in stack:
            raise fail(f"areas[{i}].on", "cycle of areas standing on each other")
        a = spec.areas[i]
        x, y, yaw = a.pose
        local = transform_from(rot_z(math.radians(yaw)), (x, y, 0.0))
        model = area_lib[a.model]
        if a.on is None:
            T = local
            if not _inside(_corners(model.xy_footprint(), T), room_rect):
                raise fail(f"areas[{i}].pose", f"area {aid!r} footprint lies outside the room "
                           f"({sx:g} x {sy:g} m, centred at the origin)")
            if model.height() > spec.room.wall_height:
                raise fail(f"areas[{i}].model", f"area {aid!r} is taller than the walls")
        else:
            j = index[a.on]
            parent = area_lib[spec.areas[j].model]
            surf = surface_regions(parent)
            if not surf:
                raise fail(f"areas[{i}].on", f"area {a.on!r} ({parent.id}) has no surface to stand on")
            lvl = len(surf) - 1 if a.level is None else a.level
            if not 0 <= lvl < len(surf):
                raise fail(f"areas[{i}].level", f"{a.level} out of range: {a.on!r} has {len(surf)} surfaces")
            rect, z = _region_rect(surf[lvl])
            local[2, 3] = z
            if not _inside(_corners(model.xy_footprint(), local), rect, tol=0.02):
                raise fail(f"areas[{i}].pose", f"area {aid!r} footprint overhangs the surface of {a.on!r}")
            T = place(j, stack + (i,)) @ local
        poses[aid] = T
        return T

    placed = [SceneArea(aid, area_lib[a.model], place(i), a.on) for i, (a, aid) in enumerate(zip(spec.areas, ids,
                                                                                                strict=True))]
    for j, b in enumerate(placed):
        for i in range(j):
            pa = placed[i]
            if pa.on != b.on:
                continue  # different supports (floor vs a table, or two different tables)
            if _overlap(pa.footprint_world(), b.footprint_world()):
                where = "on the floor" if pa.on is None else f"on {pa.on!r}"
                raise fail(f"areas[{j}].pose", f"area {b.id!r} overlaps area {pa.id!r} (areas[{i}]) {where}")

    # objects -------------------------------------------------------------------------------
    objs: list[SceneObject] = []
    seen: dict[str, int] = {}
    counts: dict[str, int] = {}
    for i, o in enumerate(spec.objects):
        if (o.model is None) == (o.mesh is None):
            raise fail(f"objects[{i}]", "give exactly one of 'model' and 'mesh'")
        if o.category is not None and o.category not in CATEGORIES:
            hint = _hint(o.category, list(CATEGORIES))
            raise fail(f"objects[{i}].category", f"unknown category {o.category!r}{hint}")
        base = o.model if o.model is not None else Path(str(o.mesh)).stem
        counts[base] = counts.get(base, 0) + 1
        oid = o.id or (base if counts[base] == 1 else f"{base}_{counts[base]}")
        if oid in seen:
            raise fail(f"objects[{i}].id", f"duplicate object id {oid!r} (also objects[{seen[oid]}])")
        seen[oid] = i
        if o.model is not None:
            if o.model not in obj_lib:
                raise fail(f"objects[{i}].model", f"unknown object {o.model!r}{_hint(o.model, list(obj_lib))}")
            model = obj_lib[o.model]
            rest = np.asarray(rest_fn(o.model), dtype=np.float64) if rest_fn is not None else np.eye(3)
        else:
            mpath = (path.parent / str(o.mesh)).resolve()
            if not mpath.is_file():
                raise fail(f"objects[{i}].mesh", f"mesh file not found: {mpath}")
            try:
                model = _mesh_object(oid, mpath, o.scale, o.category, o.mass)
            except Exception as e:  # trimesh raises many types on bad files
                raise fail(f"objects[{i}].mesh", f"cannot read mesh {mpath.name}: {e}") from None
            rest = np.eye(3)
        objs.append(SceneObject(oid, model, rest))

    # scatter -------------------------------------------------------------------------------
    sc = spec.scatter
    rect = np.asarray(sc.rect, dtype=np.float64)
    if np.any(rect[1] <= rect[0]):
        raise fail("scatter.rect", f"expected [[xmin, ymin], [xmax, ymax]] with min < max, got {sc.rect}")
    if sc.on == "floor":
        world2surface = np.eye(4)
        if not _inside(_corners(rect, world2surface), room_rect):
            raise fail("scatter.rect", "lies outside the room")
        obstacles = [a.footprint_world() for a in placed if a.on is None]
    else:
        if sc.on not in index:
            raise fail("scatter.on", f"unknown area instance {sc.on!r}{_hint(sc.on, ids + ['floor'])}")
        host = placed[index[sc.on]]
        surf = surface_regions(host.model)
        if not surf:
            raise fail("scatter.on", f"area {sc.on!r} has no surface")
        srect, z = _region_rect(surf[-1])
        if not _inside(rect, srect):
            raise fail("scatter.rect", f"lies outside the top surface of {sc.on!r} "
                       f"({srect.round(3).tolist()} in its frame)")
        world2surface = host.world2area @ transform_from(np.eye(3), (0.0, 0.0, z))
        inv = np.linalg.inv(world2surface)
        obstacles = [(np.column_stack([a.footprint_world(), np.zeros(4), np.ones(4)]) @ inv.T)[:, :2]
                     for a in placed if a.on == sc.on]
    scatter = Scatter(sc.on, world2surface, rect, sc.gap,
                      np.asarray(obstacles, dtype=np.float64).reshape(-1, 4, 2))

    # robot ---------------------------------------------------------------------------------
    rx, ry, ryaw = spec.robot.pose
    disk = np.array([[rx + ROBOT_RADIUS * math.cos(t), ry + ROBOT_RADIUS * math.sin(t)]
                     for t in np.linspace(0, 2 * math.pi, 16, endpoint=False)])
    if not _inside(disk, room_rect):
        raise fail("robot.pose", f"robot base (radius {ROBOT_RADIUS} m) does not fit in the room there")
    for pa in placed:
        if pa.on is None and _overlap(disk, pa.footprint_world()):
            raise fail("robot.pose", f"robot base overlaps area {pa.id!r}")

    scene = Scene(spec.name, path, spec, spec.room, tuple(placed), tuple(objs), scatter, (rx, ry, math.radians(ryaw)))
    try:
        initial_object_poses(scene, 0)
    except SceneError as e:
        raise fail("scatter", str(e)) from None
    return scene


# --------------------------------------------------------------------------------------------
# Scatter


def _vertices(shape: Shape) -> FloatArray:
    return np.asarray(shape.mesh().vertices, dtype=np.float64)


_VERT_CACHE: dict[int, tuple[Shape, FloatArray]] = {}  # id -> (shape kept alive, its vertices)


def initial_object_poses(scene: Scene, seed: int, max_tries: int = 400) -> dict[str, FloatArray]:
    """Seeded, non-overlapping start poses of the scene's objects, resting on the scatter surface.

    Each object keeps its rest rotation (upright, or lying for sticks and hangers) with a random
    yaw; its rotated footprint (an oriented rectangle in the surface plane) must lie in the
    scatter rectangle, clear of the other objects by ``scatter.gap`` and of the areas standing
    on that surface.  Its lowest point is put 1 mm above the surface.  Pure geometry, no
    simulator: the same (scene, seed) always gives the same poses.

    Returns:
        instance id -> world2obj (4, 4).

    Raises:
        SceneError: the objects do not fit in the rectangle.
    """
    rng = np.random.default_rng(seed)
    sc = scene.scatter
    placed: list[FloatArray] = list(sc.obstacles)
    out: dict[str, FloatArray] = {}
    half_gap = sc.gap / 2
    for o in scene.objects:
        key = id(o.model.shape)
        if key not in _VERT_CACHE:
            _VERT_CACHE[key] = (o.model.shape, _vertices(o.model.shape))
        V = _VERT_CACHE[key][1] @ o.rest.T  # rest pose, yaw 0, surface frame orientation
        lo, hi = V.min(axis=0), V.max(axis=0)
        box2 = np.array([lo[:2] - half_gap, hi[:2] + half_gap])
        for _ in range(max_tries):
            yaw = rng.uniform(-math.pi, math.pi)
            xy = rng.uniform(sc.rect[0], sc.rect[1])
            T = transform_from(rot_z(yaw), (xy[0], xy[1], 0.0))
            poly = _corners(box2, T)
            inner = _corners(np.array([lo[:2], hi[:2]]), T)
            if not _inside(inner, sc.rect):
                continue
            if any(_overlap(poly, q, tol=0.0) for q in placed):
                continue
            break
        else:
            raise SceneError(f"cannot fit object {o.id!r} ({len(out)} of {scene.n_objects} placed) in the "
                             f"scatter rect {sc.rect.tolist()} on {sc.on}")
        placed.append(poly)
        surface2obj = transform_from(rot_z(yaw) @ o.rest, (xy[0], xy[1], 0.001 - lo[2]))
        out[o.id] = sc.world2surface @ surface2obj
    return out


__all__ = ["SceneError", "Scene", "SceneArea", "SceneObject", "Scatter", "SceneSpec", "load_scene", "list_scenes",
           "initial_object_poses", "surface_regions"]
