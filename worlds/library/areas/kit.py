"""Building blocks for placing areas: boards, legs, open boxes, staved cups and regions.

Every function returns :class:`placer_core.shapes.Part` s (or :class:`worlds.catalog.Region` s)
in the **area frame**: origin at the centre of the footprint at the bottom (z = 0 is where the
area stands), +Z up, -Y towards the user (the front), +X to the user's right.  Lengths in metres.
"""

from __future__ import annotations

import numpy as np

from placer_core.geometry import rot_x, rot_y, rot_z, transform_from
from placer_core.shapes import Part, box, cylinder
from worlds.catalog import Region, RegionKind

RGBA = tuple[float, float, float, float]

WOOD: RGBA = (0.62, 0.45, 0.28, 1.0)
DARK_WOOD: RGBA = (0.40, 0.27, 0.16, 1.0)
WHITE: RGBA = (0.92, 0.92, 0.90, 1.0)
STEEL: RGBA = (0.70, 0.72, 0.75, 1.0)
CHROME: RGBA = (0.82, 0.84, 0.88, 1.0)
PLASTIC_BLUE: RGBA = (0.25, 0.45, 0.80, 1.0)
PLASTIC_GREEN: RGBA = (0.20, 0.60, 0.30, 1.0)
BLACK: RGBA = (0.12, 0.12, 0.13, 1.0)
FABRIC: RGBA = (0.35, 0.38, 0.50, 1.0)
FABRIC_RED: RGBA = (0.60, 0.22, 0.20, 1.0)
GREY: RGBA = (0.50, 0.50, 0.52, 1.0)


def slab(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, rgba: RGBA = WOOD) -> Part:
    """An axis-aligned box spanning [x0, x1] x [y0, y1] x [z0, z1] (area frame)."""
    return box((x1 - x0, y1 - y0, z1 - z0), ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), rgba=rgba)


def rod(p0: tuple[float, float, float], p1: tuple[float, float, float], radius: float,
        rgba: RGBA = STEEL) -> Part:
    """A cylinder of ``radius`` from point ``p0`` to point ``p1`` (area frame)."""
    a, b = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length
    # rotation taking +Z to d
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(ref, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return cylinder(radius, length, tuple((a + b) / 2), np.column_stack([x, y, z]), rgba=rgba)


def legs(sx: float, sy: float, height: float, inset: float = 0.04, size: float = 0.05,
         rgba: RGBA = DARK_WOOD) -> list[Part]:
    """Four square legs of a ``sx`` x ``sy`` piece of furniture, from z = 0 to ``height``."""
    out = []
    for ix in (-1, 1):
        for iy in (-1, 1):
            cx, cy = ix * (sx / 2 - inset), iy * (sy / 2 - inset)
            out.append(slab(cx - size / 2, cx + size / 2, cy - size / 2, cy + size / 2, 0.0, height, rgba))
    return out


def open_box(sx: float, sy: float, sz: float, wall: float, z0: float = 0.0, rgba: RGBA = WOOD,
             front: bool = True, top: bool = False) -> list[Part]:
    """A box open at the top (bottom + 4 walls) of outer size sx x sy x sz from height ``z0``.

    Args:
        sx: outer size along X.
        sy: outer size along Y.
        sz: outer height.
        wall: wall and bottom thickness.
        z0: height of the bottom's underside.
        rgba: colour.
        front: keep the front wall (-Y); False gives an open-fronted case.
        top: also close the top (a case like a bookshelf, open at the front only).
    """
    x, y = sx / 2, sy / 2
    z1 = z0 + sz
    parts = [slab(-x, x, -y, y, z0, z0 + wall, rgba),                    # bottom
             slab(-x, -x + wall, -y, y, z0, z1, rgba),                    # left
             slab(x - wall, x, -y, y, z0, z1, rgba),                      # right
             slab(-x + wall, x - wall, y - wall, y, z0, z1, rgba)]        # back
    if front:
        parts.append(slab(-x + wall, x - wall, -y, -y + wall, z0, z1, rgba))
    if top:
        parts.append(slab(-x, x, -y, y, z1 - wall, z1, rgba))
    return parts


def staved_cup(radius: float, height: float, wall: float, n: int = 12, z0: float = 0.0,
               bottom: float = 0.008, rgba: RGBA = BLACK) -> list[Part]:
    """A round open cup: a bottom disc and ``n`` wall staves (boxes) around a circle.

    The staves overlap slightly so the wall has no gaps; the inner radius is ``radius - wall``.
    """
    parts = [cylinder(radius, bottom, (0.0, 0.0, z0 + bottom / 2), rgba=rgba)]
    r_mid = radius - wall / 2
    chord = 2 * radius * np.tan(np.pi / n) * 1.05
    for k in range(n):
        a = 2 * np.pi * k / n
        at = (r_mid * np.cos(a), r_mid * np.sin(a), z0 + bottom + (height - bottom) / 2)
        parts.append(box((wall, chord, height - bottom), at, rot_z(a), rgba=rgba))
    return parts


def region(kind: RegionKind, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float,
           yaw: float = 0.0) -> Region:
    """A sampling box spanning [x0, x1] x [y0, y1] x [z0, z1] in the area frame.

    For "surface" regions z0 is the supporting surface and z1 - z0 the free height above it;
    for "slot", "hang" and "inside" the box bounds where an object's centre may go.
    """
    return Region(kind, transform_from(rot_z(yaw), ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2)),
                  (x1 - x0, y1 - y0, z1 - z0))


__all__ = ["slab", "rod", "legs", "open_box", "staved_cup", "region", "rot_x", "rot_y", "rot_z"]
