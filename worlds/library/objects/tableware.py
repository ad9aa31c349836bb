"""Dishware, mugs and martini glasses: thin walls of revolution around open cavities.

Construction frame: +Z up through the opening, the object standing on z = 0; handles point
to +X.  :func:`worlds.library.objects.parts.make` moves each into the canonical frame.
"""

from __future__ import annotations

import numpy as np

from worlds.library.objects.parts import (
    Entry,
    Rgba,
    arc,
    cylinder,
    frustum,
    jitter,
    make,
    pick,
    revolved_shell,
    rng_for,
    wall_boxes,
)

CERAMIC: list[Rgba] = [(0.95, 0.95, 0.93, 1.0), (0.93, 0.89, 0.80, 1.0), (0.30, 0.45, 0.70, 1.0),
                       (0.75, 0.25, 0.20, 1.0), (0.35, 0.55, 0.40, 1.0), (0.20, 0.20, 0.22, 1.0),
                       (0.90, 0.75, 0.30, 1.0)]
GLASS: list[Rgba] = [(0.85, 0.92, 0.95, 0.45), (0.80, 0.90, 0.85, 0.45), (0.92, 0.88, 0.95, 0.45)]


def plate(object_id: str, radius: float, height: float, rgba: Rgba, mass: float, *, thickness: float = 0.004,
          base_frac: float = 0.6, n: int = 14, single: str | None = None) -> Entry:
    """A shallow dish: a base disc and a two-tier rim ring of angled convex segments.

    Args:
        object_id: id.
        radius: outer radius (m).
        height: total height (m), rim top above the table.
        rgba: colour.
        mass: kg.
        thickness: base and rim thickness (m).
        base_frac: base disc radius / radius.
        n: rim segments per tier.
        single: single-experiment name.
    """
    rb = base_frac * radius
    t = thickness
    parts = [cylinder(rb, t, at=(0, 0, t / 2), rgba=rgba)]
    profile = [(0.92 * rb, t), (rb + 0.55 * (radius - rb), t + 0.45 * (height - t)), (radius, height)]
    parts += revolved_shell(profile, t, n, rgba)
    return make(object_id, "dishware", parts, mass, single=single)


def bowl(object_id: str, radius: float, height: float, rgba: Rgba, mass: float, *, thickness: float = 0.005,
         foot_frac: float = 0.45, n: int = 14, single: str | None = None) -> Entry:
    """A bowl: a foot disc and a rounded two-tier wall around an open cavity."""
    rf, t = foot_frac * radius, thickness
    parts = [cylinder(rf, t, at=(0, 0, t / 2), rgba=rgba)]
    profile = [(0.9 * rf, t), (rf + 0.7 * (radius - rf), t + 0.45 * (height - t)), (radius, height)]
    parts += revolved_shell(profile, t, n, rgba)
    return make(object_id, "dishware", parts, mass, single=single)


def mug(object_id: str, r_in: float, height: float, rgba: Rgba, mass: float, *, wall: float = 0.005,
        handle_r: float = 0.03, wire: float = 0.006, n: int = 20, category: str = "mug",
        flare: float = 0.0, single: str | None = None) -> Entry:
    """A mug or cup: a bottom disc, a wall of ``n`` thin boxes, a handle of arc capsules.

    The handle is a half circle in the XZ plane on the +X side; its inside top is the hang point.
    ``flare`` > 0 makes a teacup: the wall is a revolved shell widening by ``flare`` (m).
    """
    r_out = r_in + wall
    parts = [cylinder(r_out, wall, at=(0, 0, wall / 2), rgba=rgba)]
    if flare > 0:
        parts += revolved_shell([(r_in, wall * 0.5), (r_in + flare, height)], wall, 16, rgba)
    else:
        parts += wall_boxes(r_in, wall, 0.0, height, n, rgba)
    hr = min(handle_r, 0.42 * height)
    cz = 0.52 * height
    cx = r_out + 0.5 * flare - wire
    parts += arc((cx, 0.0, cz), hr, -np.pi / 2, np.pi / 2, 6, wire, rgba)
    a, rr = np.pi / 4, hr * np.cos(np.pi / 12) - wire  # inner face of the chord from 30 to 60 deg
    hang = (cx + rr * np.cos(a), 0.0, cz + rr * np.sin(a))
    return make(object_id, category, parts, mass, single=single, hang_point=hang)


def tumbler(object_id: str, r_in: float, height: float, rgba: Rgba, mass: float, *, wall: float = 0.004) -> Entry:
    """A drinking glass without handle: a thick bottom and a wall of thin boxes."""
    bottom = 3 * wall
    parts = [cylinder(r_in + wall, bottom, at=(0, 0, bottom / 2), rgba=rgba)]
    parts += wall_boxes(r_in, wall, 0.0, height, 18, rgba)
    return make(object_id, "dishware", parts, mass)


def martini(object_id: str, rgba: Rgba, mass: float, *, foot_r: float = 0.04, stem_h: float = 0.085,
            stem_r: float = 0.004, bowl_r: float = 0.06, bowl_h: float = 0.065, wall: float = 0.0025,
            n: int = 16, single: str | None = None) -> Entry:
    """A martini glass: a foot disc, a thin stem and an open conical bowl of convex wall segments."""
    foot_t = 0.004
    z_stem = foot_t + stem_h
    parts = [cylinder(foot_r, foot_t, at=(0, 0, foot_t / 2), rgba=rgba),
             frustum(2.5 * stem_r, stem_r, foot_t * 0.5, foot_t + 0.012, rgba, n=12),
             cylinder(stem_r, stem_h, at=(0, 0, foot_t + stem_h / 2), rgba=rgba)]
    tip_h = 0.12 * bowl_h
    r_tip = bowl_r * tip_h / bowl_h
    parts.append(frustum(stem_r, r_tip + wall, z_stem - 0.002, z_stem + tip_h, rgba, n=12))
    parts += revolved_shell([(r_tip, z_stem + tip_h), (bowl_r, z_stem + bowl_h)], wall, n, rgba)
    return make(object_id, "martini_glass", parts, mass, single=single)


def dishware() -> list[Entry]:
    """The 10 dishware instances: plates of four sizes, a saucer, bowls, a teacup, a tumbler."""
    out: list[Entry] = []
    plates = {"01": (0.13, 0.024, 0.55), "02": (0.105, 0.021, 0.40), "03": (0.085, 0.018, 0.25),
              "04": (0.095, 0.020, 0.30), "09": (0.07, 0.015, 0.15)}
    for nn, (r, h, m) in plates.items():
        oid = f"dishware-{nn}"
        g = rng_for(oid)
        out.append(plate(oid, jitter(g, r, 0.04), jitter(g, h, 0.08), pick(g, CERAMIC), jitter(g, m)))
    bowls = {"05": (0.09, 0.055, 0.40), "06": (0.075, 0.06, 0.30), "07": (0.12, 0.075, 0.70)}
    for nn, (r, h, m) in bowls.items():
        oid = f"dishware-{nn}"
        g = rng_for(oid)
        out.append(bowl(oid, jitter(g, r, 0.05), jitter(g, h, 0.08), pick(g, CERAMIC), jitter(g, m)))
    g = rng_for("dishware-08")
    out.append(mug("dishware-08", jitter(g, 0.036, 0.05), jitter(g, 0.06, 0.05), pick(g, CERAMIC), jitter(g, 0.2),
                   wall=0.004, handle_r=0.02, wire=0.004, category="dishware", flare=0.01))
    g = rng_for("dishware-10")
    out.append(tumbler("dishware-10", jitter(g, 0.035, 0.05), jitter(g, 0.11, 0.05), pick(g, GLASS), jitter(g, 0.25)))
    return sorted(out, key=lambda e: e.model.id)


def mugs() -> list[Entry]:
    """The 6 mugs: varied radius, height, handle and colour."""
    out = []
    for i in range(1, 7):
        oid = f"mug-{i:02d}"
        g = rng_for(oid)
        r_in = g.uniform(0.033, 0.045)
        h = g.uniform(0.08, 0.12)
        out.append(mug(oid, r_in, h, pick(g, CERAMIC), g.uniform(0.28, 0.42),
                       wall=g.uniform(0.004, 0.006), handle_r=g.uniform(0.024, 0.034)))
    return out


def martini_glasses() -> list[Entry]:
    """The 5 martini glasses."""
    out = []
    for i in range(1, 6):
        oid = f"martini_glass-{i:02d}"
        g = rng_for(oid)
        out.append(martini(oid, pick(g, GLASS), g.uniform(0.14, 0.2), foot_r=g.uniform(0.035, 0.043),
                           stem_h=g.uniform(0.07, 0.1), stem_r=g.uniform(0.0035, 0.005),
                           bowl_r=g.uniform(0.052, 0.064), bowl_h=g.uniform(0.055, 0.072)))
    return out


def singles() -> list[Entry]:
    """The single-experiment plate, bowl, mug and martini glass (fixed, typical sizes)."""
    return [plate("plate", 0.125, 0.023, (0.96, 0.96, 0.94, 1.0), 0.5, single="plate"),
            bowl("bowl", 0.08, 0.06, (0.85, 0.35, 0.25, 1.0), 0.35, single="bowl"),
            mug("mug", 0.04, 0.095, (0.25, 0.45, 0.75, 1.0), 0.33, handle_r=0.03, single="mug"),
            martini("martini_glass", (0.85, 0.92, 0.95, 0.45), 0.17, single="martini_glass")]
