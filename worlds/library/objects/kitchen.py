"""Utensils, bottles and food.

Construction frames: bottles and food stand on z = 0 with +Z up.  Sticks (spoons, forks,
knives, the candy cane) run along +Z with the head (crook) at the top, their width along X and
their thickness along Y; they lie on a table with their -Y side down (``rest="side"``).
"""

from __future__ import annotations

import numpy as np

from worlds.library.objects.parts import (
    Entry,
    Rgba,
    arc,
    blob,
    box,
    convex,
    cylinder,
    frustum,
    jitter,
    make,
    pick,
    prism,
    rng_for,
    rod,
)

STEEL: list[Rgba] = [(0.78, 0.79, 0.81, 1.0), (0.70, 0.70, 0.72, 1.0), (0.82, 0.80, 0.74, 1.0)]
PLASTIC: list[Rgba] = [(0.85, 0.2, 0.2, 1.0), (0.2, 0.5, 0.85, 1.0), (0.25, 0.7, 0.3, 1.0), (0.95, 0.8, 0.2, 1.0),
                       (0.95, 0.95, 0.95, 1.0), (0.15, 0.15, 0.15, 1.0), (0.6, 0.3, 0.7, 1.0)]


def spoon(object_id: str, length: float, head_w: float, head_l: float, rgba: Rgba, mass: float, *,
          depth: float = 0.008, category: str = "utensil", single: str | None = None) -> Entry:
    """A spoon: a flat handle and a bowl bulging to -Y; head towards +Z."""
    t, w = 0.0025, 0.22 * head_w + 0.006
    z_neck = length - head_l
    parts = [box((w, t, z_neck - 0.01), at=(0, 0, (z_neck - 0.01) / 2), rgba=rgba),
             convex(np.array([[sx * w / 2, sy * t / 2, z_neck - 0.012] for sx in (-1, 1) for sy in (-1, 1)]
                             + [[sx * 0.35 * head_w, sy * t / 2, z_neck + 0.1 * head_l]
                                for sx in (-1, 1) for sy in (-1, 1)]), rgba),
             blob((head_w / 2, depth, head_l / 2), (0, t / 2, length - head_l / 2), rgba, n=12, y_max=t / 2)]
    return make(object_id, category, parts, mass, single=single, rest="side")


def fork(object_id: str, length: float, head_w: float, rgba: Rgba, mass: float, tines: int = 4) -> Entry:
    """A fork: a flat handle, a flat tine base and ``tines`` thin tines; head towards +Z."""
    t, w = 0.0025, 0.014
    tine_l, base_l = 0.32 * length * 0.5, 0.022
    z_base = length - tine_l - base_l
    parts = [box((w, t, z_base - 0.008), at=(0, 0, (z_base - 0.008) / 2), rgba=rgba),
             convex(np.array([[sx * w / 2, sy * t / 2, z_base - 0.01] for sx in (-1, 1) for sy in (-1, 1)]
                             + [[sx * head_w / 2, sy * t / 2, z_base + base_l] for sx in (-1, 1) for sy in (-1, 1)]),
                    rgba)]
    tw = head_w / (2 * tines - 1)
    for i in range(tines):
        x = -head_w / 2 + tw / 2 + 2 * i * tw
        parts.append(box((tw, t, tine_l), at=(x, 0, length - tine_l / 2), rgba=rgba))
    return make(object_id, "utensil", parts, mass, rest="side")


def flat_tool(object_id: str, handle: tuple[float, float, float], head: tuple[float, float, float],
              rgba: Rgba, head_rgba: Rgba, mass: float) -> Entry:
    """A knife or spatula: a handle box and a thinner head box, bottoms flush (-Y)."""
    hw, ht, hl = handle
    bw, bt, bl = head
    parts = [box((hw, ht, hl), at=(0, 0, hl / 2), rgba=rgba),
             box((bw, bt, bl), at=(0, -ht / 2 + bt / 2, hl + bl / 2 - 0.005), rgba=head_rgba)]
    return make(object_id, "utensil", parts, mass, rest="side")


def candy_cane(object_id: str, rgba: Rgba, mass: float, *, shaft: float = 0.11, crook_r: float = 0.022,
               wire: float = 0.006, category: str = "food", single: str | None = None) -> Entry:
    """A candy cane: a straight shaft along +Z and a crook arc of capsules, striped."""
    white: Rgba = (0.97, 0.97, 0.97, 1.0)
    parts = [rod((0, 0, 0), (0, 0, shaft), wire, rgba)]
    crook = arc((crook_r, 0.0, shaft), crook_r, np.pi, -0.35, 6, wire, rgba)
    parts += [c if i % 2 else type(c)(c.kind, c.size, c.shape2part, c.vertices, white) for i, c in enumerate(crook)]
    return make(object_id, category, parts, mass, single=single, rest="side")


def bottle(object_id: str, category: str, r: float, body_h: float, rgba: Rgba, cap_rgba: Rgba, mass: float, *,
           shoulder_h: float = 0.0, neck_r: float = 0.012, neck_h: float = 0.02, cap_h: float = 0.015,
           square: bool = False) -> Entry:
    """A bottle standing on its base: body (round or square), shoulder, neck and cap."""
    parts = [box((2 * r, 1.4 * r, body_h), at=(0, 0, body_h / 2), rgba=rgba) if square
             else cylinder(r, body_h, at=(0, 0, body_h / 2), rgba=rgba)]
    z = body_h
    if shoulder_h > 0:
        parts.append(frustum(0.98 * r, neck_r, z - 0.001, z + shoulder_h, rgba))
        z += shoulder_h
    parts.append(cylinder(neck_r, neck_h + 0.002, at=(0, 0, z + neck_h / 2 - 0.001), rgba=rgba))
    z += neck_h
    parts.append(cylinder(neck_r * 1.15, cap_h, at=(0, 0, z + cap_h / 2 - 0.002), rgba=cap_rgba))
    return make(object_id, category, parts, mass)


def jug(object_id: str, w: float, d: float, h: float, rgba: Rgba, cap_rgba: Rgba, mass: float) -> Entry:
    """A detergent/milk jug: a box body, a shoulder, a spout with cap and a carry handle."""
    parts = [box((w, d, h), at=(0, 0, h / 2), rgba=rgba),
             convex(np.array([[sx * w / 2, sy * d / 2, h - 0.002] for sx in (-1, 1) for sy in (-1, 1)]
                             + [[sx * w * 0.3, sy * d * 0.3, h + 0.03] for sx in (-1, 1) for sy in (-1, 1)]), rgba),
             cylinder(0.018, 0.025, at=(-w * 0.25, 0, h + 0.04), rgba=cap_rgba)]
    parts += arc((w * 0.22, 0.0, h + 0.01), 0.035, 0.0, np.pi, 5, 0.01, rgba)
    return make(object_id, "big_bottle", parts, mass)


def utensils() -> list[Entry]:
    """The 6 utensils: two spoons, two forks, a knife, a spatula."""
    s = [pick(rng_for(f"utensil-{i:02d}"), STEEL) for i in range(1, 7)]
    g = [rng_for(f"utensil-{i:02d}") for i in range(1, 7)]
    return [spoon("utensil-01", jitter(g[0], 0.19, 0.05), 0.042, 0.062, s[0], 0.05),
            spoon("utensil-02", jitter(g[1], 0.14, 0.05), 0.03, 0.045, s[1], 0.025, depth=0.006),
            fork("utensil-03", jitter(g[2], 0.19, 0.05), 0.026, s[2], 0.05),
            fork("utensil-04", jitter(g[3], 0.165, 0.05), 0.022, s[3], 0.04, tines=3),
            flat_tool("utensil-05", (0.018, 0.009, jitter(g[4], 0.1)), (0.02, 0.002, jitter(g[4], 0.11)),
                      pick(g[4], PLASTIC), s[4], 0.08),
            flat_tool("utensil-06", (0.022, 0.012, jitter(g[5], 0.17)), (0.065, 0.002, 0.085),
                      pick(g[5], PLASTIC), s[5], 0.07)]


def big_bottles() -> list[Entry]:
    """The 6 big bottles: wine, water, soda, olive oil, detergent jug, milk jug."""
    out = []
    specs = {"01": dict(r=0.037, body_h=0.2, shoulder_h=0.05, neck_r=0.0125, neck_h=0.07, m=1.3, square=False),
             "02": dict(r=0.045, body_h=0.24, shoulder_h=0.04, neck_r=0.014, neck_h=0.015, m=1.5, square=False),
             "03": dict(r=0.052, body_h=0.23, shoulder_h=0.06, neck_r=0.014, neck_h=0.02, m=2.1, square=False),
             "04": dict(r=0.035, body_h=0.21, shoulder_h=0.03, neck_r=0.011, neck_h=0.04, m=1.0, square=True)}
    for nn, sp in specs.items():
        oid = f"big_bottle-{nn}"
        g = rng_for(oid)
        out.append(bottle(oid, "big_bottle", jitter(g, float(sp["r"]), 0.05), jitter(g, float(sp["body_h"]), 0.06),
                          pick(g, PLASTIC), pick(g, PLASTIC), jitter(g, float(sp["m"])),
                          shoulder_h=float(sp["shoulder_h"]), neck_r=float(sp["neck_r"]),
                          neck_h=float(sp["neck_h"]), square=bool(sp["square"])))
    for nn, (w, d, h, m) in {"05": (0.15, 0.09, 0.22, 2.5), "06": (0.12, 0.12, 0.2, 2.0)}.items():
        oid = f"big_bottle-{nn}"
        g = rng_for(oid)
        out.append(jug(oid, jitter(g, w, 0.05), jitter(g, d, 0.05), jitter(g, h, 0.05), pick(g, PLASTIC),
                       pick(g, PLASTIC), jitter(g, m)))
    return out


def small_bottles() -> list[Entry]:
    """The 6 small bottles: pill bottle, nail polish, spice jar, soy sauce, hot sauce, perfume."""
    specs = {"01": (0.02, 0.06, 0.0, 0.019, 0.004, 0.018, 0.08, False),
             "02": (0.013, 0.035, 0.0, 0.006, 0.004, 0.03, 0.05, True),
             "03": (0.022, 0.08, 0.0, 0.02, 0.005, 0.02, 0.12, False),
             "04": (0.025, 0.09, 0.03, 0.009, 0.025, 0.015, 0.2, False),
             "05": (0.018, 0.09, 0.02, 0.008, 0.03, 0.015, 0.18, False),
             "06": (0.025, 0.06, 0.0, 0.008, 0.01, 0.02, 0.15, True)}
    out = []
    for nn, (r, bh, sh, nr, nh, ch, m, sq) in specs.items():
        oid = f"small_bottle-{nn}"
        g = rng_for(oid)
        out.append(bottle(oid, "small_bottle", jitter(g, r, 0.06), jitter(g, bh, 0.06), pick(g, PLASTIC),
                          pick(g, PLASTIC), jitter(g, m), shoulder_h=sh, neck_r=nr, neck_h=nh, cap_h=ch, square=sq))
    return out


def foods() -> list[Entry]:
    """The 6 food items: apple, banana, soup can, bread loaf, cheese wedge, chocolate bar."""
    g = [rng_for(f"food-{i:02d}") for i in range(1, 7)]
    red: Rgba = (0.8, 0.1, 0.1, 1.0)
    r = jitter(g[0], 0.04, 0.08)
    apple = make("food-01", "food", [blob((r, r, 0.9 * r), (0, 0, 0.9 * r), pick(g[0], [red, (0.5, 0.8, 0.2, 1.0)]),
                                          z_min=0.25 * r, n=12),
                                     rod((0, 0, 1.7 * r), (0.004, 0, 1.95 * r), 0.002, (0.35, 0.2, 0.1, 1.0))],
                 jitter(g[0], 0.18))
    yellow: Rgba = (0.95, 0.85, 0.25, 1.0)
    br = jitter(g[1], 0.017, 0.08)
    banana = make("food-02", "food", arc((0.0, 0.0, br), 0.12, np.pi * 1.25, np.pi * 1.75, 5, br, yellow, plane="xy"),
                  jitter(g[1], 0.15))
    cr, ch = jitter(g[2], 0.038, 0.05), jitter(g[2], 0.1, 0.1)
    can = make("food-03", "food", [cylinder(cr, ch, at=(0, 0, ch / 2), rgba=pick(g[2], PLASTIC)),
                                   cylinder(cr * 0.97, 0.004, at=(0, 0, ch + 0.0015), rgba=(0.75, 0.75, 0.78, 1.0))],
                jitter(g[2], 0.4))
    lw, ld, lh = jitter(g[3], 0.24, 0.08), jitter(g[3], 0.11, 0.06), jitter(g[3], 0.1, 0.1)
    loaf = make("food-04", "food", [box((lw, ld, 0.6 * lh), at=(0, 0, 0.3 * lh), rgba=(0.8, 0.6, 0.35, 1.0)),
                                    blob((lw / 2, ld / 2, 0.45 * lh), (0, 0, 0.55 * lh), (0.7, 0.45, 0.2, 1.0),
                                         z_min=0.3 * lh, n=12)],
                jitter(g[3], 0.45))
    cw = jitter(g[4], 0.1, 0.08)
    cheese = make("food-05", "food", [prism(np.array([[-cw / 2, -0.03], [cw / 2, 0.0], [-cw / 2, 0.03]]),
                                            0.0, jitter(g[4], 0.05), (0.98, 0.82, 0.35, 1.0))], jitter(g[4], 0.2))
    bar = make("food-06", "food", [box((jitter(g[5], 0.16), jitter(g[5], 0.075), 0.012), at=(0, 0, 0.006),
                                       rgba=pick(g[5], [(0.45, 0.25, 0.12, 1.0), (0.6, 0.1, 0.5, 1.0)]))],
               jitter(g[5], 0.1))
    return [apple, banana, can, loaf, cheese, bar]


def singles() -> list[Entry]:
    """The single-experiment spoon and candy cane."""
    return [spoon("spoon", 0.18, 0.04, 0.06, (0.8, 0.8, 0.82, 1.0), 0.045, single="spoon"),
            candy_cane("candy_cane", (0.85, 0.1, 0.12, 1.0), 0.03, single="candy_cane")]
