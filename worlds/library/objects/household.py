"""Books, boxes, computer accessories, misc household things, stationery and toys.

Construction frames stand each object on z = 0 with +Z up (books: +Z along the spine's
length, standing as on a shelf).  Sticks (pens, pencils, markers, rulers, the tuning fork) run
along +Z towards the head (tip), width along X, thickness along Y, and lie on their -Y face.
"""

from __future__ import annotations

import numpy as np

from placer_core.shapes import sphere
from worlds.library.objects.parts import (
    Entry,
    Rgba,
    blob,
    box,
    convex,
    cylinder,
    frustum,
    jitter,
    make,
    ngon_stick,
    pick,
    prism,
    revolved_shell,
    rng_for,
    rod,
)

BRIGHT: list[Rgba] = [(0.85, 0.2, 0.2, 1.0), (0.2, 0.45, 0.85, 1.0), (0.2, 0.65, 0.3, 1.0), (0.95, 0.75, 0.15, 1.0),
                      (0.55, 0.3, 0.7, 1.0), (0.95, 0.5, 0.15, 1.0), (0.1, 0.6, 0.65, 1.0)]
DARK: list[Rgba] = [(0.15, 0.15, 0.17, 1.0), (0.35, 0.35, 0.38, 1.0), (0.9, 0.9, 0.9, 1.0), (0.25, 0.25, 0.3, 1.0)]
CARDBOARD: list[Rgba] = [(0.72, 0.55, 0.36, 1.0), (0.8, 0.65, 0.45, 1.0), (0.93, 0.93, 0.9, 1.0)]
PAPER: Rgba = (0.96, 0.94, 0.88, 1.0)


def book(object_id: str, width: float, thickness: float, height: float, rgba: Rgba, mass: float) -> Entry:
    """A book standing on its bottom edge: page block, two covers and a spine; +Z along the spine."""
    c = 0.002
    parts = [box((width - 2 * c, thickness - 2 * c, height - 0.004), at=(c / 2, 0, height / 2), rgba=PAPER),
             box((width, c, height), at=(0, thickness / 2 - c / 2, height / 2), rgba=rgba),
             box((width, c, height), at=(0, -thickness / 2 + c / 2, height / 2), rgba=rgba),
             box((c, thickness, height), at=(-width / 2 + c / 2, 0, height / 2), rgba=rgba)]
    return make(object_id, "book", parts, mass)


def books() -> list[Entry]:
    """The 8 books: paperbacks, hardcovers, a thin notebook, a big atlas."""
    sizes = [(0.11, 0.02, 0.18), (0.13, 0.03, 0.2), (0.155, 0.035, 0.235), (0.17, 0.045, 0.245),
             (0.15, 0.012, 0.21), (0.21, 0.02, 0.297), (0.135, 0.05, 0.21), (0.24, 0.025, 0.31)]
    out = []
    for i, (w, t, h) in enumerate(sizes, start=1):
        oid = f"book-{i:02d}"
        g = rng_for(oid)
        w, t, h = jitter(g, w, 0.05), jitter(g, t, 0.1), jitter(g, h, 0.04)
        out.append(book(oid, w, t, h, pick(g, BRIGHT + DARK), 650.0 * w * t * h))
    return out


def boxes() -> list[Entry]:
    """The 6 boxes: shoe box, cereal box, tissue box, gift box, cardboard cube, pizza box."""
    out = []
    specs = {"01": ((0.33, 0.2, 0.12), True, 0.45), "02": ((0.2, 0.07, 0.29), False, 0.5),
             "03": ((0.24, 0.12, 0.09), False, 0.2), "04": ((0.15, 0.15, 0.1), True, 0.3),
             "05": ((0.25, 0.25, 0.25), False, 0.35), "06": ((0.33, 0.33, 0.045), False, 0.4)}
    for nn, (size, lid, m) in specs.items():
        oid = f"box-{nn}"
        g = rng_for(oid)
        w, d, h = (jitter(g, s, 0.06) for s in size)
        col = pick(g, CARDBOARD + BRIGHT)
        if lid:
            parts = [box((w, d, 0.8 * h), at=(0, 0, 0.4 * h), rgba=col),
                     box((w + 0.006, d + 0.006, 0.25 * h), at=(0, 0, 0.875 * h), rgba=shade_dark(col))]
        else:
            parts = [box((w, d, h), at=(0, 0, h / 2), rgba=col)]
        if nn == "03":  # a tissue sticking out of the slot
            parts.append(blob((0.03, 0.015, 0.02), (0, 0, h), (0.98, 0.98, 0.98, 1.0), z_min=h - 0.005, n=8))
        out.append(make(oid, "box", parts, jitter(g, m)))
    return out


def shade_dark(rgba: Rgba) -> Rgba:
    """A darker version of a colour (lids, trims)."""
    return (0.75 * rgba[0], 0.75 * rgba[1], 0.75 * rgba[2], rgba[3])


def disc(object_id: str, radius: float, hole: float, rgba: Rgba, mass: float, *, thickness: float = 0.0012,
         n: int = 14, single: str | None = None) -> Entry:
    """A CD/DVD: a thin annulus of ``n`` convex sectors around an open centre hole.

    The hang point is the hole's rim on +X at mid-thickness (hang the disc with +X up).
    """
    parts = revolved_shell([(hole, thickness), (radius, thickness)], thickness, n, rgba, overlap=0.05)
    return make(object_id, "computer_accessory", parts, mass, single=single, hang_point=(hole, 0.0, thickness / 2))


def computer_accessories() -> list[Entry]:
    """The 6 computer accessories: mouse, keyboard, hard drive, USB stick, CD case, webcam."""
    g = [rng_for(f"computer_accessory-{i:02d}") for i in range(1, 7)]
    c = [pick(x, DARK) for x in g]
    ml = jitter(g[0], 0.11, 0.06)
    mouse = make("computer_accessory-01", "computer_accessory",
                 [blob((ml / 2, 0.03, 0.04), (0, 0, 0.0), c[0], z_min=0.0, n=12),
                  cylinder(0.006, 0.004, at=(0.022, 0, 0.037), R=_rot_y90(), rgba=(0.3, 0.3, 0.3, 1.0))],
                 jitter(g[0], 0.09))
    kw = jitter(g[1], 0.44, 0.05)
    keyboard = make("computer_accessory-02", "computer_accessory",
                    [convex(_swap_xz(np.array([[-0.07, 0.0], [0.07, 0.0], [0.07, 0.028], [-0.07, 0.014]]), kw),
                            c[1])]
                    + [box((kw * 0.9, 0.02, 0.006), at=(0, -0.05 + 0.025 * k, 0.016 + 0.0035 * k),
                           rgba=shade_dark(c[1])) for k in range(4)],
                    jitter(g[1], 0.7))
    hdd = make("computer_accessory-03", "computer_accessory",
               [box((jitter(g[2], 0.12), jitter(g[2], 0.08), 0.02), at=(0, 0, 0.01), rgba=c[2])], jitter(g[2], 0.2))
    usb = make("computer_accessory-04", "computer_accessory",
               [box((0.045, 0.018, 0.008), at=(0, 0, 0.004), rgba=pick(g[3], BRIGHT)),
                box((0.013, 0.012, 0.0045), at=(0.0285, 0, 0.004), rgba=(0.8, 0.8, 0.82, 1.0))], 0.01)
    case = make("computer_accessory-05", "computer_accessory",
                [box((0.142, 0.125, 0.0104), at=(0, 0, 0.0052), rgba=(0.85, 0.88, 0.9, 0.6))], 0.08)
    cam = make("computer_accessory-06", "computer_accessory",
               [box((0.07, 0.045, 0.01), at=(0, 0, 0.005), rgba=c[5]),
                box((0.012, 0.012, 0.03), at=(0, 0, 0.025), rgba=c[5]),
                blob((0.045, 0.025, 0.025), (0, 0, 0.062), c[5], n=10),
                cylinder(0.009, 0.006, at=(0, -0.026, 0.062), R=_rot_x90(), rgba=(0.05, 0.05, 0.1, 1.0))],
               jitter(g[5], 0.12))
    return [mouse, keyboard, hdd, usb, case, cam]


def _rot_y90() -> np.ndarray:
    return np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def _rot_x90() -> np.ndarray:
    return np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _swap_xz(profile_yz: np.ndarray, length: float) -> np.ndarray:
    """Vertices of a (y, z) profile extruded along X over ``length`` (a wedge along X)."""
    return np.array([[sx * length / 2, y, z] for sx in (-1, 1) for y, z in profile_yz])


def misc_household() -> list[Entry]:
    """The 6 misc household things: candle, alarm clock, vase, remote control, spray can, flashlight."""
    g = [rng_for(f"misc_household-{i:02d}") for i in range(1, 7)]
    cr, ch = jitter(g[0], 0.035, 0.1), jitter(g[0], 0.12, 0.15)
    candle = make("misc_household-01", "misc_household",
                  [cylinder(cr, ch, at=(0, 0, ch / 2), rgba=pick(g[0], [PAPER, (0.9, 0.3, 0.3, 1.0)])),
                   cylinder(0.0015, 0.012, at=(0, 0, ch + 0.005), rgba=(0.1, 0.1, 0.1, 1.0))], 900 * np.pi * cr**2 * ch)
    col = pick(g[1], BRIGHT)
    clock = make("misc_household-02", "misc_household",
                 [cylinder(0.05, 0.04, at=(0, 0, 0.06), R=_rot_x90(), rgba=col),
                  cylinder(0.045, 0.002, at=(0, -0.021, 0.06), R=_rot_x90(), rgba=PAPER),
                  rod((-0.03, -0.016, 0.005), (-0.03, 0.016, 0.005), 0.005, col),
                  rod((0.03, -0.016, 0.005), (0.03, 0.016, 0.005), 0.005, col),
                  sphere(0.018, at=(-0.032, 0, 0.108), rgba=col), sphere(0.018, at=(0.032, 0, 0.108), rgba=col)],
                 jitter(g[1], 0.3))
    vr, vh = jitter(g[2], 0.06, 0.1), jitter(g[2], 0.22, 0.1)
    vcol = pick(g[2], BRIGHT)
    vase = make("misc_household-03", "misc_household",
                [cylinder(0.8 * vr, 0.01, at=(0, 0, 0.005), rgba=vcol)]
                + revolved_shell([(0.75 * vr, 0.008), (vr, 0.35 * vh), (0.55 * vr, 0.8 * vh), (0.65 * vr, vh)], 0.005,
                                 10, vcol), jitter(g[2], 0.6))
    remote = make("misc_household-04", "misc_household",
                  [box((0.17, 0.045, 0.018), at=(0, 0, 0.009), rgba=pick(g[3], DARK))]
                  + [box((0.012, 0.03, 0.003), at=(-0.05 + 0.025 * k, 0, 0.019), rgba=(0.6, 0.6, 0.65, 1.0))
                     for k in range(5)], jitter(g[3], 0.12))
    sr, sh = jitter(g[4], 0.033, 0.05), jitter(g[4], 0.19, 0.08)
    spray = make("misc_household-05", "misc_household",
                 [cylinder(sr, sh, at=(0, 0, sh / 2), rgba=pick(g[4], BRIGHT)),
                  frustum(sr, 0.6 * sr, sh - 0.001, sh + 0.015, (0.8, 0.8, 0.82, 1.0)),
                  cylinder(0.6 * sr, 0.03, at=(0, 0, sh + 0.03), rgba=pick(g[4], DARK))], jitter(g[4], 0.35))
    fr, fl = jitter(g[5], 0.016, 0.08), jitter(g[5], 0.17, 0.08)
    fcol = pick(g[5], DARK + BRIGHT)
    flashlight = make("misc_household-06", "misc_household",
                      [cylinder(fr, fl, at=(0, 0, fl / 2), rgba=fcol),
                       frustum(fr, 1.5 * fr, fl - 0.001, fl + 0.03, fcol),
                       cylinder(1.4 * fr, 0.002, at=(0, 0, fl + 0.03), rgba=(0.95, 0.95, 0.7, 1.0))],
                      jitter(g[5], 0.2))
    return [candle, clock, vase, remote, spray, flashlight]


def stationery() -> list[Entry]:
    """The 7 stationery items: pen, pencil, marker, highlighter, ruler, stapler, eraser."""
    g = [rng_for(f"stationery-{i:02d}") for i in range(1, 8)]
    pl = jitter(g[0], 0.135, 0.05)
    pcol = pick(g[0], BRIGHT)
    pen = make("stationery-01", "stationery",
               [ngon_stick(0.0042, 0.0, pl, 6, (0.9, 0.9, 0.92, 0.8)), frustum(0.0035, 0.0008, pl - 0.001, pl + 0.016,
                                                                              pcol, n=6),
                cylinder(0.0032, 0.01, at=(0, 0, 0.004), rgba=pcol)], 0.006, rest="side")
    ll = jitter(g[1], 0.175, 0.08)
    pencil = make("stationery-02", "stationery",
                  [ngon_stick(0.0037, 0.0, ll, 6, (0.95, 0.8, 0.1, 1.0)),
                   frustum(0.0032, 0.0006, ll - 0.001, ll + 0.018, (0.85, 0.7, 0.5, 1.0), n=6),
                   cylinder(0.0033, 0.012, at=(0, 0, 0.003), rgba=(0.95, 0.55, 0.6, 1.0))], 0.005, rest="side")
    ml = jitter(g[2], 0.12, 0.05)
    mcol = pick(g[2], BRIGHT)
    marker = make("stationery-03", "stationery",
                  [ngon_stick(0.0075, 0.0, ml, 8, (0.95, 0.95, 0.95, 1.0)),
                   ngon_stick(0.008, ml - 0.005, ml + 0.045, 8, mcol),
                   box((0.004, 0.003, 0.035), at=(0, 0.0085, ml + 0.02), rgba=mcol)], 0.015, rest="side")
    hl = jitter(g[3], 0.12, 0.05)
    hcol = pick(g[3], [(0.95, 0.95, 0.2, 1.0), (0.95, 0.45, 0.7, 1.0), (0.4, 0.95, 0.4, 1.0)])
    oval = np.array([[0.011 * np.cos(a), 0.0065 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)])
    highlighter = make("stationery-04", "stationery", [prism(oval, 0.0, hl, hcol), prism(0.95 * oval, hl - 0.002,
                                                                                       hl + 0.02, shade_dark(hcol))],
                       0.015, rest="side")
    rl = 0.3 if g[4].random() < 0.5 else 0.2
    ruler = make("stationery-05", "stationery", [box((0.032, 0.003, rl), at=(0, 0, rl / 2),
                                                     rgba=(0.9, 0.9, 0.85, 0.85))], 0.1 * rl, rest="side")
    scol = pick(g[5], BRIGHT + DARK)
    stapler = make("stationery-06", "stationery",
                   [box((0.15, 0.035, 0.012), at=(0, 0, 0.006), rgba=(0.2, 0.2, 0.22, 1.0)),
                    convex(np.array([[x, sy * 0.017, z] for x, z in ((-0.075, 0.012), (0.075, 0.012), (0.07, 0.045),
                                                                       (-0.07, 0.04)) for sy in (-1, 1)]), scol)],
                   jitter(g[5], 0.3))
    eraser = make("stationery-07", "stationery", [box((jitter(g[6], 0.05), jitter(g[6], 0.022), 0.012),
                                                      at=(0, 0, 0.006), rgba=(0.95, 0.9, 0.9, 1.0))], 0.02)
    return [pen, pencil, marker, highlighter, ruler, stapler, eraser]


def tuning_fork(object_id: str, rgba: Rgba, mass: float, *, prong_l: float = 0.09, gap: float = 0.008,
                single: str | None = None) -> Entry:
    """A tuning fork: an octagonal handle, a U base and two prongs; +Z towards the prongs."""
    t = 0.005
    parts = [ngon_stick(0.0045, 0.0, 0.06, 8, rgba), rod((0, 0, 0.058), (0, 0, 0.07), 0.0035, rgba),
             box((gap + 2 * t, t, 0.008), at=(0, 0, 0.073), rgba=rgba),
             box((t, t, prong_l), at=(-(gap + t) / 2, 0, 0.077 + prong_l / 2 - 0.004), rgba=rgba),
             box((t, t, prong_l), at=((gap + t) / 2, 0, 0.077 + prong_l / 2 - 0.004), rgba=rgba)]
    return make(object_id, "misc_household", parts, mass, single=single, rest="side")


def toys() -> list[Entry]:
    """The 6 toys: rubber duck, teddy bear, toy car, building brick, toy robot, stacking rings."""
    g = [rng_for(f"toy-{i:02d}") for i in range(1, 7)]
    yellow: Rgba = (0.98, 0.85, 0.1, 1.0)
    s = jitter(g[0], 1.0, 0.15)
    duck = make("toy-01", "toy", [blob((0.05 * s, 0.035 * s, 0.03 * s), (0, 0, 0.028 * s), yellow, z_min=0.0),
                                  sphere(0.022 * s, at=(0.025 * s, 0, 0.065 * s), rgba=yellow),
                                  blob((0.012 * s, 0.008 * s, 0.004 * s), (0.05 * s, 0, 0.062 * s),
                                       (0.95, 0.5, 0.1, 1.0), n=8)], 0.04 * s)
    fur = pick(g[1], [(0.6, 0.4, 0.2, 1.0), (0.85, 0.75, 0.55, 1.0), (0.9, 0.9, 0.88, 1.0)])
    k = jitter(g[1], 1.0, 0.15)
    teddy = make("toy-02", "toy",
                 [blob((0.055 * k, 0.05 * k, 0.075 * k), (0, 0, 0.07 * k), fur, z_min=0.0),
                  sphere(0.045 * k, at=(0.005 * k, 0, 0.175 * k), rgba=fur),
                  sphere(0.015 * k, at=(0.0, 0.035 * k, 0.21 * k), rgba=fur),
                  sphere(0.015 * k, at=(0.0, -0.035 * k, 0.21 * k), rgba=fur),
                  rod((0.02 * k, 0.035 * k, 0.022 * k), (0.085 * k, 0.045 * k, 0.022 * k), 0.022 * k, fur),
                  rod((0.02 * k, -0.035 * k, 0.022 * k), (0.085 * k, -0.045 * k, 0.022 * k), 0.022 * k, fur),
                  rod((0.0, 0.05 * k, 0.11 * k), (0.04 * k, 0.07 * k, 0.06 * k), 0.016 * k, fur),
                  rod((0.0, -0.05 * k, 0.11 * k), (0.04 * k, -0.07 * k, 0.06 * k), 0.016 * k, fur)], 0.25 * k)
    ccol = pick(g[2], BRIGHT)
    car = make("toy-03", "toy",
               [box((0.14, 0.06, 0.025), at=(0, 0, 0.03), rgba=ccol), box((0.07, 0.055, 0.025), at=(-0.01, 0, 0.055),
                                                                          rgba=shade_dark(ccol))]
               + [cylinder(0.015, 0.012, at=(sx * 0.045, sy * 0.032, 0.015), R=_rot_x90(), rgba=(0.1, 0.1, 0.1, 1.0))
                  for sx in (-1, 1) for sy in (-1, 1)], jitter(g[2], 0.12))
    bcol = pick(g[3], BRIGHT)
    brick = make("toy-04", "toy", [box((0.064, 0.032, 0.0192), at=(0, 0, 0.0096), rgba=bcol)]
                 + [cylinder(0.0048, 0.0034, at=(-0.024 + 0.016 * i, -0.008 + 0.016 * j, 0.0209), rgba=bcol)
                    for i in range(4) for j in range(2)], 0.01)
    rcol = pick(g[4], DARK + BRIGHT)
    robot = make("toy-05", "toy",
                 [box((0.025, 0.03, 0.05), at=(-0.02, 0, 0.025), rgba=rcol), box((0.025, 0.03, 0.05),
                                                                                  at=(0.02, 0, 0.025), rgba=rcol),
                  box((0.075, 0.04, 0.06), at=(0, 0, 0.08), rgba=rcol),
                  box((0.045, 0.04, 0.04), at=(0, 0, 0.13), rgba=shade_dark(rcol)),
                  box((0.015, 0.02, 0.05), at=(-0.047, 0, 0.08), rgba=rcol),
                  box((0.015, 0.02, 0.05), at=(0.047, 0, 0.08), rgba=rcol)], jitter(g[4], 0.15))
    rings = [cylinder(0.05, 0.015, at=(0, 0, 0.0075), rgba=(0.9, 0.9, 0.2, 1.0)),
             cylinder(0.006, 0.15, at=(0, 0, 0.09), rgba=(0.9, 0.9, 0.2, 1.0))]
    for i, col in enumerate(BRIGHT[:5]):
        rings.append(cylinder(0.045 - 0.006 * i, 0.02, at=(0, 0, 0.025 + 0.02 * i), rgba=col))
    stack = make("toy-06", "toy", rings, jitter(g[5], 0.2))
    return [duck, teddy, car, brick, robot, stack]


def singles() -> list[Entry]:
    """The single-experiment disc (a CD) and tuning fork."""
    return [disc("disc", 0.06, 0.0075, (0.85, 0.85, 0.9, 1.0), 0.016, single="disc"),
            tuning_fork("tuning_fork", (0.75, 0.76, 0.78, 1.0), 0.06, single="tuning_fork")]
