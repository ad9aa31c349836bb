"""Room-sized placing areas: tables, couches, shelves, cabinets, fridges, drawers, sinks, bins, rods.

Also rugs (the floor type) and a whiteboard with its marker tray.

All geometry is in the area frame (origin at the footprint centre at the bottom, +Z up, -Y the
front), built from convex boxes and cylinders.  Sizes in metres, typical of furniture catalogues.
"""

from __future__ import annotations

import numpy as np

from placer_core.shapes import Part, Shape, cylinder
from worlds.catalog import AreaModel, Region
from worlds.library.areas.kit import (
    BLACK,
    CHROME,
    DARK_WOOD,
    FABRIC,
    FABRIC_RED,
    GREY,
    PLASTIC_BLUE,
    PLASTIC_GREEN,
    STEEL,
    WHITE,
    WOOD,
    legs,
    open_box,
    region,
    rod,
    slab,
    staved_cup,
)

RGBA = tuple[float, float, float, float]


def table(id: str, sx: float, sy: float, h: float, rgba: RGBA = WOOD, top_t: float = 0.03) -> AreaModel:
    """A table: a top of sx x sy at height ``h`` on four legs; region = the top surface."""
    parts = [slab(-sx / 2, sx / 2, -sy / 2, sy / 2, h - top_t, h, rgba)] + legs(sx, sy, h - top_t)
    return AreaModel(id, "table", Shape(tuple(parts)),
                     (region("surface", -sx / 2 + 0.02, sx / 2 - 0.02, -sy / 2 + 0.02, sy / 2 - 0.02, h, h + 0.5),))


def counter(id: str, sx: float, sy: float, h: float = 0.9) -> AreaModel:
    """A kitchen counter: a closed cabinet body with a stone top overhanging 2 cm at the front."""
    parts = [slab(-sx / 2, sx / 2, -sy / 2 + 0.05, sy / 2, 0.0, h - 0.04, WHITE),
             slab(-sx / 2, sx / 2, -sy / 2, sy / 2, h - 0.04, h, GREY)]
    return AreaModel(id, "table", Shape(tuple(parts)),
                     (region("surface", -sx / 2 + 0.02, sx / 2 - 0.02, -sy / 2 + 0.02, sy / 2 - 0.02, h, h + 0.5),))


def couch(id: str, sx: float, sy: float = 0.85, rgba: RGBA = FABRIC) -> AreaModel:
    """A couch: seat block to 42 cm, backrest to 85 cm, armrests to 60 cm; region = the seat."""
    x, y, arm = sx / 2, sy / 2, 0.15
    parts = [slab(-x, x, -y, y, 0.08, 0.42, rgba),
             slab(-x, x, y - 0.2, y, 0.42, 0.85, rgba),
             slab(-x, -x + arm, -y, y - 0.2, 0.42, 0.60, rgba),
             slab(x - arm, x, -y, y - 0.2, 0.42, 0.60, rgba)] + legs(sx, sy, 0.08, 0.05, 0.04, BLACK)
    return AreaModel(id, "couch", Shape(tuple(parts)),
                     (region("surface", -x + arm + 0.02, x - arm - 0.02, -y + 0.02, y - 0.22, 0.42, 0.8),))


def shelf_case(id: str, type: str, sx: float, sy: float, sz: float, n_levels: int, rgba: RGBA = WOOD,
               plinth: float = 0.06, board: float = 0.02) -> AreaModel:
    """An open-fronted case (sides, back, top, plinth) with ``n_levels`` equal shelf levels.

    One "surface" region per level, from the shelf board to the board above it.
    """
    x, y = sx / 2, sy / 2
    parts: list[Part] = open_box(sx, sy, sz, board, rgba=rgba, front=False, top=True)
    parts.append(slab(-x + board, x - board, -y, y - board, 0.0, plinth, rgba))
    pitch = (sz - board - plinth) / n_levels
    regions: list[Region] = []
    for k in range(n_levels):
        z = plinth + k * pitch
        if k > 0:
            parts.append(slab(-x + board, x - board, -y + 0.01, y - board, z - board, z, rgba))
        regions.append(region("surface", -x + board + 0.01, x - board - 0.01, -y + 0.02, y - board - 0.01, z,
                              z + pitch - board - 0.005))
    return AreaModel(id, type, Shape(tuple(parts)), tuple(regions))


def fridge(id: str, sx: float, sy: float, sz: float, shelf_z: tuple[float, ...], freezer_z: float) -> AreaModel:
    """A fridge with its door open 90 degrees (hinged at the front-right corner, swung to -Y).

    The cabinet has walls, a top, glass shelves at ``shelf_z`` and a freezer floor at
    ``freezer_z``; the door carries three bins on its inner face.  Regions: one surface per
    fridge shelf (bottom included) and one "inside" per door bin.  The footprint includes the
    open door.
    """
    wall = 0.04
    x, y = sx / 2, sy / 2
    parts: list[Part] = open_box(sx, sy, sz, wall, rgba=WHITE, front=False, top=True)
    regions: list[Region] = []
    levels = (wall,) + shelf_z
    for k, z in enumerate(levels):
        if k > 0:
            parts.append(slab(-x + wall, x - wall, -y + 0.03, y - wall, z - 0.008, z, (0.8, 0.9, 0.95, 1.0)))
        z_next = (levels[k + 1] - 0.008) if k + 1 < len(levels) else freezer_z - wall
        regions.append(region("surface", -x + wall + 0.01, x - wall - 0.01, -y + 0.04, y - wall - 0.01, z,
                              z_next - 0.005))
    parts.append(slab(-x + wall, x - wall, -y, y - wall, freezer_z - wall, freezer_z, WHITE))
    # open door: a panel in the YZ plane from the hinge (x, -y) to (x, -y - sx)
    door_t = 0.05
    parts.append(slab(x, x + door_t, -y - sx, -y, 0.02, sz, WHITE))
    for z in (0.35, 0.75, 1.10)[: max(1, int(np.floor(sz / 0.5)))]:
        b0, b1 = -y - sx + 0.06, -y - 0.06
        parts.append(slab(x - 0.08, x, b0, b1, z, z + 0.006, WHITE))          # bin floor
        parts.append(slab(x - 0.08, x - 0.074, b0, b1, z, z + 0.08, WHITE))   # bin lip
        regions.append(region("inside", x - 0.072, x - 0.005, b0 + 0.01, b1 - 0.01, z + 0.006, z + 0.15))
    hx, hy = x + door_t + 0.03, -y - sx + 0.06
    parts.append(rod((hx, hy, sz * 0.5), (hx, hy, sz * 0.8), 0.012, CHROME))
    fp = np.array([[-x, -y - sx], [x + door_t + 0.045, y]])
    return AreaModel(id, "fridge", Shape(tuple(parts)), tuple(regions), footprint=fp)


def drawer_unit(id: str, sx: float, sy: float, sz: float, drawer_h: float, pull: float, rgba: RGBA = WOOD) -> AreaModel:
    """A chest whose top drawer (inner depth ``drawer_h`` - 2 cm) is pulled out by ``pull``.

    Below the open drawer the body is solid (closed drawers, with fronts drawn on).  Region =
    the inside of the open drawer.  The footprint includes the pulled-out drawer.
    """
    x, y, t = sx / 2, sy / 2, 0.02
    z0 = sz - drawer_h - t
    parts: list[Part] = [slab(-x, x, -y, y, 0.0, z0, rgba),
                         slab(-x, x, -y, y, sz - t, sz, rgba),
                         slab(-x, -x + t, -y, y, z0, sz - t, rgba),
                         slab(x - t, x, -y, y, z0, sz - t, rgba),
                         slab(-x + t, x - t, y - t, y, z0, sz - t, rgba)]
    n_closed = max(1, int(z0 // 0.2))
    for k in range(n_closed):  # closed drawer fronts and knobs
        zc = z0 * (k + 0.5) / n_closed
        hz = z0 / n_closed / 2 - 0.005
        parts.append(slab(-x + 0.01, x - 0.01, -y - 0.01, -y, zc - hz, zc + hz, DARK_WOOD))
    dx, dy = x - t - 0.005, y - t
    dz0 = z0 + 0.005
    drawer = open_box(2 * dx, 2 * dy, drawer_h - 0.005, 0.012, z0=dz0, rgba=(0.85, 0.78, 0.62, 1.0))
    off = -pull
    for p in drawer:
        T = p.shape2part.copy()
        T[1, 3] += off
        parts.append(Part(p.kind, p.size, T, p.vertices, p.rgba))
    parts.append(slab(-x, x, -dy + off - 0.02, -dy + off, z0, sz - t, DARK_WOOD))  # drawer front
    ky, kz = -dy + off - 0.02, z0 + drawer_h / 2
    parts.append(rod((-0.05, ky, kz), (0.05, ky, kz), 0.008, CHROME))
    regions = (region("inside", -dx + 0.02, dx - 0.02, -dy + off + 0.02, dy + off - 0.02, dz0 + 0.012, sz - t - 0.005),)
    fp = np.array([[-x, -dy + off - 0.03], [x, y]])
    return AreaModel(id, "drawer", Shape(tuple(parts)), regions, footprint=fp)


def sink(id: str, sx: float, sy: float, bx: float, by: float, bz: float, h: float = 0.9) -> AreaModel:
    """A sink cabinet: a counter top with a bx x by hole over a basin bz deep, and a faucet.

    Region = the inside of the basin.
    """
    x, y, t = sx / 2, sy / 2, 0.04
    hx, hy = bx / 2, by / 2
    yc = -0.02
    top0 = h - t
    parts: list[Part] = [slab(-x, x, -y + 0.05, y, 0.0, h - bz - t, WHITE),
                         slab(-x, -hx, -y, y, top0, h, GREY), slab(hx, x, -y, y, top0, h, GREY),
                         slab(-hx, hx, -y, yc - hy, top0, h, GREY), slab(-hx, hx, yc + hy, y, top0, h, GREY)]
    basin = open_box(bx, by, bz + t, 0.01, z0=h - bz - t, rgba=STEEL)
    for p in basin:
        T = p.shape2part.copy()
        T[1, 3] += yc
        parts.append(Part(p.kind, p.size, T, p.vertices, p.rgba))
    fy = y - 0.06
    parts += [rod((0.0, fy, h), (0.0, fy, h + 0.28), 0.015, CHROME),
              rod((0.0, fy, h + 0.28), (0.0, fy - 0.18, h + 0.28), 0.012, CHROME)]
    regions = (region("inside", -hx + 0.02, hx - 0.02, yc - hy + 0.02, yc + hy - 0.02, h - bz - t + 0.01, h),)
    return AreaModel(id, "sink", Shape(tuple(parts)), regions)


def recycle_bin_square() -> AreaModel:
    """A blue 35 x 30 x 60 cm open bin."""
    parts = open_box(0.35, 0.30, 0.60, 0.01, rgba=PLASTIC_BLUE)
    return AreaModel("recycle-bin", "recycle_bin", Shape(tuple(parts)),
                     (region("inside", -0.16, 0.16, -0.135, 0.135, 0.01, 0.60),))


def recycle_bin_round() -> AreaModel:
    """A green round bin, 36 cm across and 55 cm tall."""
    parts = staved_cup(0.18, 0.55, 0.01, n=16, bottom=0.01, rgba=PLASTIC_GREEN)
    return AreaModel("recycle-bin-round", "recycle_bin", Shape(tuple(parts)),
                     (region("inside", -0.12, 0.12, -0.12, 0.12, 0.01, 0.55),))


def closet(id: str, sx: float, sy: float, sz: float, rod_z: float) -> AreaModel:
    """A closet: open-fronted case with a shelf above a wooden rod along X at ``rod_z``.

    The rod (14 mm radius) runs wall to wall at mid depth; region = a thin box along its top.
    """
    x, y, t = sx / 2, sy / 2, 0.02
    parts: list[Part] = open_box(sx, sy, sz, t, rgba=WOOD, front=False, top=True)
    parts.append(slab(-x + t, x - t, -y + 0.02, y - t, rod_z + 0.15, rod_z + 0.17, WOOD))
    r = 0.014
    parts.append(rod((-x + t, 0.0, rod_z), (x - t, 0.0, rod_z), r, DARK_WOOD))
    return AreaModel(id, "hanging_rod", Shape(tuple(parts)),
                     (region("hang", -x + 0.05, x - 0.05, -0.004, 0.004, rod_z + r, rod_z + r + 0.01),))


def clothes_rack() -> AreaModel:
    """A free-standing garment rack: two uprights on feet and a steel rod at 1.5 m."""
    w, z, r = 0.55, 1.5, 0.013
    parts: list[Part] = []
    for s in (-1, 1):
        parts.append(slab(s * w - 0.02, s * w + 0.02, -0.25, 0.25, 0.0, 0.03, BLACK))
        parts.append(rod((s * w, 0.0, 0.03), (s * w, 0.0, z + 0.03), 0.015, STEEL))
    parts.append(rod((-w - 0.015, 0.0, z), (w + 0.015, 0.0, z), r, CHROME))
    return AreaModel("clothes-rack", "hanging_rod", Shape(tuple(parts)),
                     (region("hang", -w + 0.05, w - 0.05, -0.004, 0.004, z + r, z + r + 0.01),))


def rug(id: str, sx: float, sy: float, t: float, rgba: RGBA) -> AreaModel:
    """A floor area: a thin rug or mat lying on the floor; region = its top."""
    return AreaModel(id, "floor", Shape((slab(-sx / 2, sx / 2, -sy / 2, sy / 2, 0.0, t, rgba),)),
                     (region("surface", -sx / 2 + 0.02, sx / 2 - 0.02, -sy / 2 + 0.02, sy / 2 - 0.02, t, t + 0.6),))


def whiteboard() -> AreaModel:
    """A free-standing whiteboard 1.2 m wide with a marker tray along its bottom edge at 90 cm."""
    w = 0.6
    parts: list[Part] = []
    for s in (-1, 1):
        parts.append(slab(s * (w + 0.04) - 0.025, s * (w + 0.04) + 0.025, -0.25, 0.25, 0.0, 0.03, BLACK))
        parts.append(slab(s * (w + 0.04) - 0.02, s * (w + 0.04) + 0.02, -0.01, 0.03, 0.03, 1.90, GREY))
    parts.append(slab(-w - 0.02, w + 0.02, 0.0, 0.02, 0.95, 1.85, WHITE))
    parts += [slab(-w, w, -0.08, 0.0, 0.90, 0.91, GREY),
              slab(-w, w, -0.08, -0.074, 0.91, 0.935, GREY),
              slab(-w, w, -0.006, 0.0, 0.91, 0.95, GREY)]
    return AreaModel("whiteboard-tray", "whiteboard_tray", Shape(tuple(parts)),
                     (region("inside", -w + 0.02, w - 0.02, -0.072, -0.008, 0.91, 0.95),))


def furniture_areas() -> list[AreaModel]:
    """All room-sized areas."""
    return [
        table("table-small", 0.60, 0.60, 0.72),
        table("table-office", 1.40, 0.70, 0.74, (0.85, 0.85, 0.82, 1.0)),
        table("table-dining", 1.60, 0.90, 0.75, DARK_WOOD),
        table("table-coffee", 1.00, 0.55, 0.45),
        table("table-side", 0.45, 0.45, 0.55, DARK_WOOD),
        table("desk", 1.20, 0.60, 0.74, (0.55, 0.55, 0.58, 1.0)),
        counter("counter", 1.80, 0.60),
        couch("couch-3seat", 2.00),
        couch("couch-2seat", 1.50, rgba=FABRIC_RED),
        couch("armchair", 0.90),
        shelf_case("bookshelf-tall", "bookshelf", 0.80, 0.30, 1.80, 5),
        shelf_case("bookshelf-low", "bookshelf", 0.90, 0.30, 0.80, 2, DARK_WOOD),
        shelf_case("bookshelf-wide", "bookshelf", 1.20, 0.35, 1.20, 3, WHITE),
        shelf_case("cabinet-kitchen", "cabinet", 0.80, 0.45, 0.90, 2, WHITE),
        shelf_case("cabinet-pantry", "cabinet", 0.60, 0.45, 1.90, 5, WHITE),
        shelf_case("cabinet-low", "cabinet", 1.00, 0.40, 0.60, 2, GREY),
        shelf_case("cabinet-china", "cabinet", 0.90, 0.40, 1.60, 4, DARK_WOOD),
        fridge("fridge", 0.70, 0.65, 1.75, (0.45, 0.80, 1.15), 1.40),
        fridge("fridge-mini", 0.50, 0.50, 0.85, (0.40,), 0.85),
        drawer_unit("drawer-dresser", 0.80, 0.45, 0.90, 0.16, 0.30),
        drawer_unit("drawer-desk", 0.40, 0.55, 0.70, 0.10, 0.30, (0.55, 0.55, 0.58, 1.0)),
        drawer_unit("drawer-kitchen", 0.60, 0.55, 0.90, 0.10, 0.35, WHITE),
        sink("sink-kitchen", 1.00, 0.60, 0.50, 0.40, 0.20),
        sink("sink-bar", 0.60, 0.50, 0.34, 0.30, 0.15),
        recycle_bin_square(),
        recycle_bin_round(),
        closet("closet", 1.00, 0.60, 2.00, 1.70),
        clothes_rack(),
        rug("floor-rug", 1.60, 1.00, 0.006, (0.55, 0.30, 0.25, 1.0)),
        rug("floor-mat", 0.80, 0.50, 0.008, (0.25, 0.25, 0.25, 1.0)),
        whiteboard(),
    ]


__all__ = ["furniture_areas", "cylinder"]
