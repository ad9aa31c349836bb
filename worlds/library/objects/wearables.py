"""Clothes on hangers, hats and gloves, shoes.

Construction frames: clothes hang in the XZ plane (thickness along Y) with the hanger's hook
at the top, the hook's arc centred above the garment's centre so the garment hangs plumb
from a rod along Y; they lie flat on a table on their -Y side.  Hats stand crown up, gloves
lie palm down, shoes stand sole down, toes towards +X.
"""

from __future__ import annotations

import numpy as np

from placer_core.shapes import Part, sphere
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
    rng_for,
    rod,
)

FABRIC: list[Rgba] = [(0.2, 0.3, 0.6, 1.0), (0.85, 0.85, 0.85, 1.0), (0.7, 0.15, 0.2, 1.0), (0.2, 0.2, 0.22, 1.0),
                      (0.3, 0.55, 0.35, 1.0), (0.85, 0.7, 0.45, 1.0), (0.55, 0.35, 0.6, 1.0)]
LEATHER: list[Rgba] = [(0.35, 0.2, 0.1, 1.0), (0.1, 0.1, 0.1, 1.0), (0.6, 0.4, 0.25, 1.0), (0.9, 0.9, 0.9, 1.0)]
HANGER: list[Rgba] = [(0.75, 0.76, 0.78, 1.0), (0.55, 0.35, 0.18, 1.0), (0.15, 0.15, 0.15, 1.0)]
_HOOK_STEP = np.deg2rad(40.0)  # 7 chords from -90 deg to 190 deg: one chord is centred on the top


def hanger_parts(width: float, wire: float, rgba: Rgba,
                 hook_r: float = 0.022) -> tuple[list[Part], float, tuple[float, float, float]]:
    """A coat hanger in the XZ plane: a triangular bar (bottom bar at z = 0) and a hook.

    Returns:
        (parts, z of the shoulders' apex, hang point: inside top of the hook).
    """
    drop = 0.25 * width
    apex = (0.0, 0.0, drop)
    left, right = (-width / 2, 0.0, 0.0), (width / 2, 0.0, 0.0)
    parts = [rod(left, right, wire, rgba), rod(left, apex, wire, rgba), rod(right, apex, wire, rgba)]
    neck_top = drop + 0.025
    parts.append(rod(apex, (0.0, 0.0, neck_top), min(wire, 0.004), rgba))
    zc = neck_top + hook_r
    hw = 0.0035
    parts += arc((0.0, 0.0, zc), hook_r, -np.pi / 2, -np.pi / 2 + 7 * _HOOK_STEP, 7, hw, rgba)
    hang = (0.0, 0.0, zc + hook_r * np.cos(_HOOK_STEP / 2) - hw)
    return parts, drop, hang


def garment(object_id: str, kind: str, rgba: Rgba, hanger_rgba: Rgba, mass: float, *, width: float = 0.42,
            length: float = 0.6, thick: float = 0.025, wire: float = 0.003) -> Entry:
    """A garment on a hanger: ``kind`` is "shirt", "jacket", "dress" or "trousers"."""
    parts, drop, hang = hanger_parts(width, wire, hanger_rgba)
    y = thick / 2
    if kind == "trousers":  # folded over the bottom bar
        w = 0.8 * width
        V = [(sx * w / 2, sy * y, z) for sx in (-1, 1) for sy in (-1, 1) for z in (0.01, -length)]
        parts.append(convex(np.array(V), rgba))
    else:
        top, bottom = 0.96 * width, (1.25 if kind == "dress" else 0.85) * width
        V = [(sx * top / 2, sy * y, drop * 0.15) for sx in (-1, 1) for sy in (-1, 1)]
        V += [(sx * 0.22 * width, sy * y, drop * 0.9) for sx in (-1, 1) for sy in (-1, 1)]
        V += [(sx * bottom / 2, sy * y, -length) for sx in (-1, 1) for sy in (-1, 1)]
        parts.append(convex(np.array(V), rgba))
        if kind in ("shirt", "jacket"):  # sleeves hanging beside the body
            sl = 0.75 * length if kind == "jacket" else 0.3 * length
            for sx in (-1, 1):
                x0 = sx * (top / 2 - 0.02)
                S = [(x0 + sx * dx, sy * y * 0.9, z) for dx in (0.0, 0.07) for sy in (-1, 1) for z in (0.0, -sl)]
                parts.append(convex(np.array(S), rgba))
    return make(object_id, "clothes", parts, mass, rest="side", hang_point=hang)


def clothes() -> list[Entry]:
    """The 6 clothes on hangers: t-shirt, shirt, sweater, jacket, dress, trousers."""
    specs = [("shirt", 0.4, 0.55, 0.02, 0.2), ("shirt", 0.42, 0.7, 0.02, 0.25), ("shirt", 0.43, 0.6, 0.04, 0.45),
             ("jacket", 0.45, 0.72, 0.06, 0.9), ("dress", 0.4, 0.95, 0.025, 0.35), ("trousers", 0.38, 0.5, 0.03, 0.5)]
    out = []
    for i, (kind, w, length, t, m) in enumerate(specs, start=1):
        oid = f"clothes-{i:02d}"
        g = rng_for(oid)
        out.append(garment(oid, kind, pick(g, FABRIC), pick(g, HANGER), jitter(g, m) + 0.05, width=jitter(g, w, 0.04),
                           length=jitter(g, length, 0.06), thick=t, wire=0.003 if g.random() < 0.5 else 0.006))
    return out


def hats_gloves() -> list[Entry]:
    """The 6 hats and gloves: baseball cap, beanie, fedora, winter glove, work glove, mitten."""
    g = [rng_for(f"hat_glove-{i:02d}") for i in range(1, 7)]
    c = [pick(x, FABRIC) for x in g]
    cr = jitter(g[0], 0.095, 0.05)
    brim = np.array([[cr * 0.6 + 0.085 * np.cos(a), 0.09 * np.sin(a)] for a in np.linspace(-np.pi / 2, np.pi / 2, 9)])
    cap = make("hat_glove-01", "hat_glove",
               [blob((cr, 0.9 * cr, 0.85 * cr), (0, 0, 0), c[0], z_min=0.0, n=12),
                convex(np.vstack([np.column_stack([brim, np.zeros(9)]), np.column_stack([brim, np.full(9, 0.005)])]),
                       c[0]),
                sphere(0.007, at=(0, 0, 0.85 * cr), rgba=c[0])], 0.1)
    br = jitter(g[1], 0.09, 0.05)
    beanie = make("hat_glove-02", "hat_glove",
                  [cylinder(br * 1.03, 0.05, at=(0, 0, 0.025), rgba=c[1]),
                   blob((br, br, 1.1 * br), (0, 0, 0.03), c[1], z_min=0.03, n=12),
                   sphere(0.03, at=(0, 0, 0.03 + 1.1 * br + 0.015), rgba=(0.95, 0.95, 0.95, 1.0))], 0.12)
    fr = jitter(g[2], 0.15, 0.05)
    fcol = pick(g[2], LEATHER)
    fedora = make("hat_glove-03", "hat_glove",
                  [cylinder(fr, 0.006, at=(0, 0, 0.003), rgba=fcol),
                   frustum(0.09, 0.08, 0.005, 0.12, fcol), frustum(0.0905, 0.088, 0.006, 0.03, (0.1, 0.1, 0.1, 1.0))],
                  0.2)
    out = [cap, beanie, fedora]
    for idx, (nn, scale, mitten) in enumerate((("04", 1.0, False), ("05", 1.15, False), ("06", 1.0, True)), start=3):
        s = jitter(g[idx], scale, 0.05)
        col = c[idx] if nn != "05" else pick(g[idx], LEATHER)
        parts = [box((0.07 * s, 0.09 * s, 0.025 * s), at=(-0.08 * s, 0, 0.0125 * s), rgba=col),  # cuff
                 box((0.1 * s, 0.095 * s, 0.028 * s), at=(0.0, 0, 0.014 * s), rgba=col)]  # palm
        r = 0.0105 * s
        if mitten:
            parts.append(blob((0.055 * s, 0.047 * s, 0.014 * s), (0.06 * s, 0, 0.014 * s), col, z_min=0.0, n=10))
        else:
            for dy, fl in ((0.033, 0.06), (0.011, 0.075), (-0.011, 0.072), (-0.033, 0.058)):
                parts.append(rod((0.045 * s, dy * s, r), ((0.05 + fl) * s, dy * s, r), r, col))
        parts.append(rod((0.0, -0.045 * s, r), (0.05 * s, -0.075 * s, r), r, col))  # thumb
        out.append(make(f"hat_glove-{nn}", "hat_glove", parts, jitter(g[idx], 0.09 if not mitten else 0.12)))
    return out


def _sole(length: float, width: float, z0: float, z1: float, x0: float = 0.0) -> np.ndarray:
    """Vertices of a rounded sole outline between heights z0 and z1 (toes at +x)."""
    a = np.linspace(0, 2 * np.pi, 14, endpoint=False)
    x = x0 + length / 2 * np.cos(a)
    y = width / 2 * np.sin(a) * np.where(np.cos(a) > 0, 1.0, 0.85)
    return np.vstack([np.column_stack([x, y, np.full(14, z)]) for z in (z0, z1)])


def shoes() -> list[Entry]:
    """The 6 shoes: sneaker, boot, high heel, sandal, slipper, loafer (all sole down)."""
    out = []
    for i, kind in enumerate(("sneaker", "boot", "heel", "sandal", "slipper", "loafer"), start=1):
        oid = f"shoe-{i:02d}"
        g = rng_for(oid)
        L, W = jitter(g, 0.28, 0.06), jitter(g, 0.1, 0.06)
        col = pick(g, LEATHER + FABRIC)
        sole: Rgba = (0.15, 0.15, 0.15, 1.0) if kind != "sneaker" else (0.95, 0.95, 0.95, 1.0)
        t = 0.025 if kind in ("sneaker", "boot") else 0.012
        mass = {"sneaker": 0.35, "boot": 0.8, "heel": 0.3, "sandal": 0.2, "slipper": 0.15, "loafer": 0.35}[kind]
        if kind == "heel":
            hh = 0.08
            parts = [convex(_sole(0.11, 0.9 * W, 0.0, 0.01, x0=0.075), sole),
                     box((0.012, 0.012, hh), at=(-0.11, 0, hh / 2), rgba=sole),
                     convex(np.array([[x, sy * 0.035, z] for x, z in ((0.04, 0.01), (0.04, 0.018), (-0.12, hh),
                                                                       (-0.12, hh + 0.008)) for sy in (-1, 1)]), col),
                     convex(_sole(0.09, 0.85 * W, 0.009, 0.045, x0=0.085), col)]
        else:
            parts = [convex(_sole(L, W, 0.0, t), sole)]
            if kind == "sandal":
                parts += [box((0.025, W * 0.95, 0.03), at=(x, 0, t + 0.014), rgba=col) for x in (-0.07, 0.06)]
            else:
                top = {"sneaker": 0.09, "boot": 0.12, "slipper": 0.06, "loafer": 0.07}[kind]
                U = _sole(0.92 * L, 0.92 * W, t - 0.002, t)
                U2 = _sole(0.45 * L, 0.7 * W, top, top + 0.001, x0=-0.2 * L)
                parts.append(convex(np.vstack([U, U2]), col))
                if kind == "boot":
                    parts.append(cylinder(0.055, 0.2, at=(-0.08 * L / 0.28, 0, t + 0.1 + 0.08), rgba=col))
        out.append(make(oid, "shoe", parts, jitter(g, mass)))
    return out
