"""Small placing areas: dish racks, stemware holders, pen holders, hooks, organizers, the flat board.

These are the areas of the single-object experiments plus the kitchen's holders.

All geometry is in the area frame (origin at the footprint centre at the bottom, +Z up, -Y the
front), built from convex parts so a plate can stand between two tines and a glass foot can slide
between two rails.  Sizes in metres.
"""

from __future__ import annotations

import numpy as np

from placer_core.shapes import Part, Shape, box, convex, cylinder
from worlds.catalog import AreaModel, Region
from worlds.library.areas.kit import (
    BLACK,
    CHROME,
    DARK_WOOD,
    GREY,
    PLASTIC_BLUE,
    PLASTIC_GREEN,
    STEEL,
    WHITE,
    WOOD,
    open_box,
    region,
    rod,
    slab,
    staved_cup,
)


def _tine_row_x(x0: float, x1: float, pitch: float, y: float, z0: float, height: float, radius: float,
                rgba: tuple[float, float, float, float]) -> list:
    """Vertical tines at x = x0, x0 + pitch, ... <= x1 on the line y, standing from z0."""
    n = int(round((x1 - x0) / pitch)) + 1
    return [cylinder(radius, height, (x0 + k * pitch, y, z0 + height / 2), rgba=rgba) for k in range(n)]


def _tine_row_y(y0: float, y1: float, pitch: float, x: float, z0: float, height: float, radius: float,
                rgba: tuple[float, float, float, float]) -> list:
    """Vertical tines at y = y0, y0 + pitch, ... <= y1 on the line x, standing from z0."""
    n = int(round((y1 - y0) / pitch)) + 1
    return [cylinder(radius, height, (x, y0 + k * pitch, z0 + height / 2), rgba=rgba) for k in range(n)]


def _cradle(half_len: float, side: int, y_out: float, z0: float, along: str = "x",
            centre: float = 0.0) -> Part:
    """One side of the V-shaped cradle that a plate's rim rests in.

    A wedge rising at 20 degrees from the slot's mid-line (``centre``) out to ``y_out``, running
    +-``half_len`` along the slots.
    """
    h = y_out * np.tan(np.radians(20.0))
    pts = []
    for a in (-half_len, half_len):
        for off, z in ((0.0, z0), (y_out, z0), (y_out, z0 + h)):
            pts.append((a, centre + side * off, z) if along == "x" else (centre + side * off, a, z))
    return convex(np.array(pts), rgba=CHROME)


def dish_rack(id: str, sx: float, sy: float, pitch: float, tine_h: float, rows: tuple[float, ...],
              rail_y: float, rgba: tuple[float, float, float, float]) -> AreaModel:
    """A dish rack whose plates stand with their face normal along X.

    A base tray (15 mm) carries a V-shaped cradle along X (two 20-degree wedges out to
    y = +-``rail_y``) in which a plate's rim rests, centred by the V, and rows of vertical tines at the y values
    ``rows`` with spacing ``pitch`` along X: a plate stands in the slot between two neighbouring
    tines of every row.  A low rim frames the tray.
    """
    base_t, rail_h = 0.015, 0.012
    x, y = sx / 2, sy / 2
    parts = [slab(-x, x, -y, y, 0.0, base_t, rgba)]
    for s in (-1, 1):  # low rim
        parts.append(slab(-x, x, s * y - 0.004, s * y + 0.004, base_t, base_t + 0.03, rgba))
        parts.append(slab(s * x - 0.004, s * x + 0.004, -y, y, base_t, base_t + 0.03, rgba))
        parts.append(_cradle(x - 0.01, s, rail_y, base_t))
    x0 = -(np.floor((x - 0.02) / pitch)) * pitch
    for ry in rows:
        parts += _tine_row_x(x0, -x0, pitch, ry, base_t, tine_h, 0.003, CHROME)
    top = base_t + rail_h
    # The whole tray, and the band over the cradle's V where a standing plate is held (measured:
    # a plate released upright more than ~2 cm off the V's mid-line slides in and moves > 2 cm).
    regions = (region("slot", x0, -x0, -rail_y - 0.03, rail_y + 0.03, top, base_t + tine_h + 0.1),
               region("slot", x0, -x0, -0.015, 0.015, top, base_t + tine_h + 0.1))
    return AreaModel(id, "dish_rack", Shape(tuple(parts)), regions, single="rack")


def rack3() -> AreaModel:
    """rack3: two banks on one tray.

    Plate slots with normals along Y (tine rows along Y) on the left, and a 2 x 3 grid of tall
    cup pegs (for mugs and glasses upside down) on the right.
    """
    sx, sy, base_t, rail_h = 0.52, 0.38, 0.015, 0.012
    x, y = sx / 2, sy / 2
    rgba = WHITE
    parts = [slab(-x, x, -y, y, 0.0, base_t, rgba)]
    for s in (-1, 1):
        parts.append(slab(-x, x, s * y - 0.004, s * y + 0.004, base_t, base_t + 0.035, rgba))
        parts.append(slab(s * x - 0.004, s * x + 0.004, -y, y, base_t, base_t + 0.035, rgba))
    cx = -0.12
    for s in (-1, 1):
        parts.append(_cradle(y - 0.01, s, 0.06, base_t, along="y", centre=cx))
        parts += _tine_row_y(-0.16, 0.16, 0.04, cx + s * 0.075, base_t, 0.12, 0.0032, STEEL)
    pegs = [(px, py) for px in (0.09, 0.19) for py in (-0.11, 0.0, 0.11)]
    for px, py in pegs:
        parts.append(cylinder(0.006, 0.13, (px, py, base_t + 0.065), rgba=STEEL))
    top = base_t + rail_h
    regions = (region("slot", cx - 0.075, cx + 0.075, -0.16, 0.16, top, base_t + 0.24),
               region("slot", cx - 0.015, cx + 0.015, -0.16, 0.16, top, base_t + 0.24),  # over the V
               region("slot", 0.05, 0.23, -0.15, 0.15, base_t, base_t + 0.18))
    return AreaModel("rack3", "dish_rack", Shape(tuple(parts)), regions, single="rack")


def stemware_holder(id: str, n_slots: int, depth: float, height: float, single: str | None) -> AreaModel:
    """A stand whose ceiling carries inverted-T rails along Y, for glasses hanging upside down.

    A glass's foot rests on the flanges of two neighbouring rails, its stem in the gap between.

    Slots are 100 mm apart (foot diameter up to 94 mm; the 24 mm gap clears a stem and the flare
    where it meets the foot); the foot has 30 mm of head room between flanges and ceiling.
    """
    pitch, web_t, flange_w, flange_t, web_h, board = 0.10, 0.006, 0.076, 0.008, 0.03, 0.02
    n_rails = n_slots + 1
    half_w = (n_rails - 1) * pitch / 2 + flange_w / 2 + 0.01
    y = depth / 2
    ceil0 = height - board
    flange_top = ceil0 - web_h
    parts = [slab(-half_w - 0.02, half_w + 0.02, -y, y, 0.0, 0.015, DARK_WOOD),        # base
             slab(-half_w - 0.02, -half_w, -y, y, 0.015, ceil0, DARK_WOOD),             # left side
             slab(half_w, half_w + 0.02, -y, y, 0.015, ceil0, DARK_WOOD),               # right side
             slab(-half_w - 0.02, half_w + 0.02, -y, y, ceil0, height, DARK_WOOD)]      # ceiling
    xs = [(k - (n_rails - 1) / 2) * pitch for k in range(n_rails)]
    for rx in xs:
        parts.append(slab(rx - web_t / 2, rx + web_t / 2, -y, y, flange_top, ceil0, CHROME))
        parts.append(slab(rx - flange_w / 2, rx + flange_w / 2, -y, y, flange_top - flange_t, flange_top, CHROME))
    slots = [(a + b) / 2 for a, b in zip(xs[:-1], xs[1:], strict=True)]
    regions = tuple(region("hang", sx - 0.006, sx + 0.006, -y + 0.02, y - 0.02, flange_top, flange_top + 0.01)
                    for sx in slots)
    return AreaModel(id, "stemware_holder", Shape(tuple(parts)), regions, single=single)


def pen_holder_round(id: str, radius: float, height: float, rgba: tuple[float, float, float, float],
                     single: str | None = None) -> AreaModel:
    """A round pen cup: bottom disc and 14 wall staves; region = the inside of the cup."""
    wall = 0.004
    parts = staved_cup(radius, height, wall, n=14, rgba=rgba)
    ri = radius - wall
    regions = (region("inside", -ri, ri, -ri, ri, 0.008, height),)
    return AreaModel(id, "pen_holder", Shape(tuple(parts)), regions, single=single)


def pen_holder_square() -> AreaModel:
    """A square mesh-style pen cup 80 x 80 x 100 mm."""
    parts = open_box(0.08, 0.08, 0.10, 0.004, rgba=BLACK)
    return AreaModel("pen-holder-square", "pen_holder", Shape(tuple(parts)),
                     (region("inside", -0.036, 0.036, -0.036, 0.036, 0.004, 0.10),))


def hook_stand() -> AreaModel:
    """The single-experiment hook: a peg with an upturned tip on a post, at 30 cm, pointing to -Y."""
    parts = [slab(-0.10, 0.10, -0.08, 0.08, 0.0, 0.015, DARK_WOOD),
             slab(-0.03, 0.03, 0.04, 0.06, 0.015, 0.36, DARK_WOOD),
             rod((0.0, 0.045, 0.30), (0.0, -0.07, 0.30), 0.005, CHROME),
             rod((0.0, -0.07, 0.295), (0.0, -0.07, 0.325), 0.005, CHROME)]
    return AreaModel("hook", "hook", Shape(tuple(parts)),
                     (region("hang", -0.006, 0.006, -0.065, 0.03, 0.305, 0.315),), single="hook")


def hook_rail(id: str, width: float, n: int, z: float, peg_len: float, base_depth: float) -> AreaModel:
    """A board standing on feet with ``n`` pegs (upturned tips) at height ``z`` pointing to -Y."""
    x = width / 2
    parts = [slab(-x, x, -base_depth / 2, base_depth / 2, 0.0, 0.03, DARK_WOOD),
             slab(-x, x, 0.0, 0.02, 0.03, z + 0.12, WOOD)]
    regions = []
    for k in range(n):
        px = (k - (n - 1) / 2) * (width - 0.1) / max(n - 1, 1)
        parts.append(rod((px, 0.005, z), (px, -peg_len, z), 0.007, CHROME))
        parts.append(rod((px, -peg_len, z - 0.007), (px, -peg_len, z + 0.03), 0.007, CHROME))
        regions.append(region("hang", px - 0.008, px + 0.008, -peg_len + 0.01, -0.01, z + 0.007, z + 0.017))
    return AreaModel(id, "hook", Shape(tuple(parts)), tuple(regions))


def utensil_organizer(id: str, sx: float, sy: float, n_long: int) -> AreaModel:
    """A drawer tray (50 mm deep) with ``n_long`` long compartments and one at the back.

    Utensils lie along Y in the long ones; one "inside" region per compartment.
    """
    wall, h = 0.006, 0.05
    parts = open_box(sx, sy, h, wall, rgba=PLASTIC_GREEN)
    x, y = sx / 2, sy / 2
    y_cross = y - 0.09
    parts.append(slab(-x + wall, x - wall, y_cross - wall / 2, y_cross + wall / 2, wall, h, PLASTIC_GREEN))
    inner = sx - 2 * wall
    w = inner / n_long
    regions: list[Region] = []
    for k in range(n_long):
        a = -x + wall + k * w
        if k > 0:
            parts.append(slab(a - wall / 2, a + wall / 2, -y + wall, y_cross, wall, h, PLASTIC_GREEN))
        regions.append(region("inside", a + 0.008, a + w - 0.008, -y + wall + 0.01, y_cross - 0.01, wall, h))
    regions.append(region("inside", -x + 0.015, x - 0.015, y_cross + 0.01, y - wall - 0.01, wall, h))
    return AreaModel(id, "utensil_organizer", Shape(tuple(parts)), tuple(regions))


def flat() -> AreaModel:
    """The single-experiment flat surface: a 60 x 60 cm board, 3 cm thick."""
    return AreaModel("flat", "table", Shape((box((0.6, 0.6, 0.03), (0, 0, 0.015), rgba=GREY),)),
                     (region("surface", -0.29, 0.29, -0.29, 0.29, 0.03, 0.4),), single="flat")


def holder_areas() -> list[AreaModel]:
    """All small holders, racks, hooks and organizers."""
    return [
        dish_rack("rack1", 0.44, 0.32, 0.04, 0.11, (-0.07, 0.07), 0.065, WHITE),
        dish_rack("rack2", 0.40, 0.30, 0.035, 0.14, (-0.10, 0.0, 0.10), 0.09, PLASTIC_BLUE),
        rack3(),
        stemware_holder("stemware-holder", 3, 0.30, 0.34, "stemware_holder"),
        stemware_holder("stemware-holder-wide", 5, 0.36, 0.36, None),
        pen_holder_round("pen-holder", 0.04, 0.11, BLACK, "pen_holder"),
        pen_holder_round("pen-holder-wide", 0.055, 0.09, (0.75, 0.65, 0.45, 1.0)),
        pen_holder_square(),
        hook_stand(),
        hook_rail("hook-rail", 0.45, 3, 0.30, 0.08, 0.14),
        hook_rail("hook-coat", 0.70, 4, 1.60, 0.10, 0.40),
        utensil_organizer("utensil-organizer", 0.32, 0.40, 3),
        utensil_organizer("utensil-organizer-wide", 0.45, 0.45, 5),
        flat(),
    ]
