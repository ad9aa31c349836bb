"""Building blocks of the object library: canonical-frame recentring and convex-part makers.

Every builder in this package assembles parts in a convenient construction frame and hands
them to :func:`make`, which moves the shape into the canonical object frame
(``../shared/labels/README.md``): origin at the centre of the axis-aligned bounding box, +Z
up as built, +X the longest horizontal extent (a quarter turn about Z when Y is longer).
Bounding boxes are computed analytically per part (exact for boxes, spheres, cylinders,
capsules and polytopes), which keeps building the whole library well under a second.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Literal

import numpy as np

from placer_core.geometry import FloatArray, rot_z, transform_from, transform_points
from placer_core.shapes import Part, Shape, box, capsule, convex, cylinder
from worlds.catalog import ObjectModel

Rgba = tuple[float, float, float, float]
Rest = Literal["upright", "side"]


def rng_for(object_id: str) -> np.random.Generator:
    """A generator seeded by the object id, so per-instance parameters never change."""
    return np.random.default_rng(zlib.crc32(object_id.encode()))


def jitter(rng: np.random.Generator, value: float, rel: float = 0.1) -> float:
    """``value`` scaled by a uniform factor in [1 - rel, 1 + rel]."""
    return float(value * rng.uniform(1.0 - rel, 1.0 + rel))


def shade(rgba: Rgba, rng: np.random.Generator, amount: float = 0.08) -> Rgba:
    """A slightly varied colour (alpha kept)."""
    c = np.clip(np.asarray(rgba[:3]) + rng.uniform(-amount, amount, 3), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]), float(rgba[3]))


def pick(rng: np.random.Generator, palette: list[Rgba]) -> Rgba:
    """One colour of a palette, slightly varied."""
    return shade(palette[int(rng.integers(len(palette)))], rng)


# Bounding boxes and the canonical frame ------------------------------------------------------


def part_bounds(part: Part) -> FloatArray:
    """Exact axis-aligned bounds (2, 3) of one part in the shape frame."""
    R, t = part.shape2part[:3, :3], part.shape2part[:3, 3]
    if part.kind == "convex":
        assert part.vertices is not None
        V = transform_points(part.shape2part, part.vertices)
        return np.stack([V.min(0), V.max(0)])
    if part.kind == "box":
        half = np.abs(R) @ (np.asarray(part.size) / 2)
    elif part.kind == "sphere":
        half = np.full(3, part.size[0])
    else:
        r, length = part.size
        axis = np.abs(R[:, 2])
        if part.kind == "capsule":
            half = axis * length / 2 + r
        else:  # a disc of radius r spans r * sqrt(1 - a_i^2) along world axis i
            half = axis * length / 2 + r * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
    return np.stack([t - half, t + half])


def shape_bounds(shape: Shape) -> FloatArray:
    """Exact axis-aligned bounds (2, 3) of a shape (no meshing, unlike ``Shape.bounds``)."""
    b = np.stack([part_bounds(p) for p in shape.parts])
    return np.stack([b[:, 0].min(0), b[:, 1].max(0)])


def recentre(shape: Shape) -> tuple[Shape, FloatArray]:
    """Move a shape so the centre of its axis-aligned bounding box is the origin.

    Returns:
        the moved shape and ``new2old`` (4, 4), the pose of the old frame in the new one
        (``p_new = new2old @ p_old``).
    """
    b = shape_bounds(shape)
    T = transform_from(np.eye(3), -(b[0] + b[1]) / 2)
    return shape.transformed(T), T


def canonicalise(shape: Shape) -> tuple[Shape, FloatArray]:
    """Recentre on the AABB centre and turn about Z so +X is the longest horizontal extent.

    Returns:
        the canonical shape and ``canon2built`` (4, 4), mapping construction-frame points
        into the canonical frame.
    """
    moved, T = recentre(shape)
    ext = np.diff(shape_bounds(moved), axis=0)[0]
    if ext[1] > ext[0] + 1e-9:
        Rz = transform_from(rot_z(np.pi / 2), np.zeros(3))
        moved, T2 = recentre(moved.transformed(Rz))
        T = T2 @ Rz @ T
    return moved, T


@dataclass(frozen=True)
class Entry:
    """One library object and how it is laid down, in its canonical frame.

    Attributes:
        model: the object.
        rest: "upright" (stands in its canonical pose) or "side" (a stick or hanger that lies
            with ``down`` facing the table).
        down: (3,) unit axis of the canonical frame that faces the table when lying.
        hang_point: (3,) where a rod or peg touches when the object hangs (inside top of a
            hanger's hook, a mug handle or a disc's hole), canonical frame; None if it
            cannot hang.
    """

    model: ObjectModel
    rest: Rest
    down: FloatArray
    hang_point: FloatArray | None


def make(object_id: str, category: str, parts: list[Part], mass: float, *, single: str | None = None,
         friction: float = 0.7, rest: Rest = "upright", down: tuple[float, float, float] | None = None,
         hang_point: tuple[float, float, float] | None = None) -> Entry:
    """Put parts given in a construction frame (+Z up) into the canonical frame and label them.

    ``down`` (default: -Z when upright, -Y when lying on the side) and ``hang_point`` are
    given in the construction frame and moved along.
    """
    shape, T = canonicalise(Shape(tuple(parts)))
    if down is None:
        down = (0.0, 0.0, -1.0) if rest == "upright" else (0.0, -1.0, 0.0)
    d = T[:3, :3] @ np.asarray(down, dtype=np.float64)
    hp = None if hang_point is None else transform_points(T, np.asarray([hang_point], dtype=np.float64))[0]
    model = ObjectModel(object_id, category, shape, float(mass), friction=friction, single=single)
    return Entry(model, rest, d / np.linalg.norm(d), hp)


# Part makers ---------------------------------------------------------------------------------


def frame_along(direction: FloatArray) -> FloatArray:
    """A rotation (3, 3) whose Z axis is ``direction`` (normalised)."""
    z = np.asarray(direction, dtype=np.float64)
    z = z / np.linalg.norm(z)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def rod(p0: tuple[float, ...] | FloatArray, p1: tuple[float, ...] | FloatArray, radius: float, rgba: Rgba,
        kind: Literal["capsule", "cylinder"] = "capsule") -> Part:
    """A capsule (or cylinder) from ``p0`` to ``p1`` (capsule: cap centres at the ends)."""
    a, b = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    d = b - a
    length = float(np.linalg.norm(d))
    mid = tuple((a + b) / 2)
    maker = capsule if kind == "capsule" else cylinder
    return maker(radius, max(length, 1e-4), at=mid, R=frame_along(d), rgba=rgba)


def arc(centre: tuple[float, float, float], radius: float, a0: float, a1: float, n: int, wire: float,
        rgba: Rgba, plane: Literal["xz", "xy", "yz"] = "xz") -> list[Part]:
    """``n`` capsules along the chords of a circular arc from angle ``a0`` to ``a1`` (radians).

    In plane "xz" angle 0 is +X and pi/2 is +Z (``xy``: +X, +Y; ``yz``: +Y, +Z).
    """
    c = np.asarray(centre, dtype=np.float64)
    u, v = {"xz": (0, 2), "xy": (0, 1), "yz": (1, 2)}[plane]
    pts = []
    for a in np.linspace(a0, a1, n + 1):
        q = c.copy()
        q[u] += radius * np.cos(a)
        q[v] += radius * np.sin(a)
        pts.append(q)
    return [rod(pts[i], pts[i + 1], wire, rgba) for i in range(n)]


def circle(r: float, z: float, n: int, phase: float = 0.0) -> FloatArray:
    """(n, 3) points of a horizontal circle of radius ``r`` at height ``z``."""
    a = phase + np.arange(n) * 2 * np.pi / n
    return np.column_stack([r * np.cos(a), r * np.sin(a), np.full(n, z)])


def frustum(r0: float, r1: float, z0: float, z1: float, rgba: Rgba, n: int = 16) -> Part:
    """A solid truncated cone (convex) between heights ``z0`` (radius r0) and ``z1`` (r1)."""
    return convex(np.vstack([circle(max(r0, 1e-4), z0, n), circle(max(r1, 1e-4), z1, n)]), rgba)


def prism(polygon_xy: FloatArray, z0: float, z1: float, rgba: Rgba) -> Part:
    """A convex polygon (K, 2) extruded between heights ``z0`` and ``z1``."""
    P = np.asarray(polygon_xy, dtype=np.float64)
    return convex(np.vstack([np.column_stack([P, np.full(len(P), z0)]),
                             np.column_stack([P, np.full(len(P), z1)])]), rgba)


def ngon_stick(radius: float, z0: float, z1: float, sides: int, rgba: Rgba) -> Part:
    """A regular prism along Z with a flat face normal to +Y and -Y (so it lies on a face)."""
    a = np.pi / 2 - np.pi / sides + np.arange(sides) * 2 * np.pi / sides  # an edge across the top
    return prism(np.column_stack([radius * np.cos(a), radius * np.sin(a)]), z0, z1, rgba)


def blob(radii: tuple[float, float, float], at: tuple[float, float, float], rgba: Rgba,
         z_min: float | None = None, n: int = 10, y_max: float | None = None) -> Part:
    """A convex ellipsoid-like hull, optionally cut flat at ``z >= z_min`` and ``y <= y_max``."""
    u = np.linspace(0.0, np.pi, n // 2 + 1)
    v = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    U, V = np.meshgrid(u, v)
    P = np.column_stack([np.sin(U).ravel() * np.cos(V).ravel() * radii[0],
                         np.sin(U).ravel() * np.sin(V).ravel() * radii[1],
                         np.cos(U).ravel() * radii[2]]) + np.asarray(at)
    P = np.unique(np.round(P, 9), axis=0)
    if z_min is not None:
        P[:, 2] = np.maximum(P[:, 2], z_min)
    if y_max is not None:
        P[:, 1] = np.minimum(P[:, 1], y_max)
    return convex(P, rgba)


def revolved_shell(profile: list[tuple[float, float]], thickness: float, n: int, rgba: Rgba,
                   overlap: float = 0.15) -> list[Part]:
    """A thin wall of revolution as ``n`` x (len(profile) - 1) convex segments.

    Args:
        profile: (r, z) points of the wall's inner surface, bottom to top.
        thickness: wall thickness, offset outward (away from the axis / downward).
        n: segments around the axis.
        rgba: colour.
        overlap: fraction of a segment's angle added on each side so neighbours overlap.
    """
    parts: list[Part] = []
    step = 2 * np.pi / n
    for k in range(len(profile) - 1):
        (r0, z0), (r1, z1) = profile[k], profile[k + 1]
        d = np.array([r1 - r0, z1 - z0])
        nrm = np.array([d[1], -d[0]]) / np.linalg.norm(d)  # outward (or downward) normal
        rings = [(r0, z0), (r1, z1), (r0 + thickness * nrm[0], z0 + thickness * nrm[1]),
                 (r1 + thickness * nrm[0], z1 + thickness * nrm[1])]
        for i in range(n):
            angles = (i * step - overlap * step, (i + 1) * step + overlap * step)
            V = [(r * np.cos(a), r * np.sin(a), z) for r, z in rings for a in angles]
            parts.append(convex(np.asarray(V), rgba))
    return parts


def wall_boxes(r_in: float, thickness: float, z0: float, z1: float, n: int, rgba: Rgba) -> list[Part]:
    """A cylindrical wall of ``n`` thin boxes tangent to a circle (a mug's or cup's wall)."""
    width = 2 * (r_in + thickness) * np.tan(np.pi / n) * 1.02
    rc = r_in + thickness / 2
    out = []
    for i in range(n):
        a = i * 2 * np.pi / n
        out.append(box((thickness, width, z1 - z0), at=(rc * np.cos(a), rc * np.sin(a), (z0 + z1) / 2),
                       R=rot_z(a), rgba=rgba))
    return out


__all__ = ["Entry", "Rgba", "arc", "blob", "box", "canonicalise", "capsule", "circle", "convex", "cylinder",
           "frustum", "jitter", "make", "ngon_stick", "pick", "prism", "recentre", "revolved_shell", "rng_for",
           "rod", "shade", "shape_bounds", "wall_boxes"]
