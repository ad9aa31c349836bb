"""Grasps defined in advance per object model (as the paper did), in the object's canonical frame.

A :class:`Grasp` is the hand's pose in the object frame (``obj2hand``; its inverse is the
held object's pose in the hand, ``hand2obj``) plus how to approach it.  The hand frame is the
BarrettHand palm frame: z out of the palm along the fingers (the approach direction), x from
finger F3 towards F1/F2, i.e. the fingers close along hand x, so x goes across the part that
is gripped (at most ~0.1 m wide).  Families:

- ``top``: mugs and cups: palm 3 cm above the rim, centred on the body's axis, fingers closing
  across the body (hand x perpendicular to the handle); two yaws.
- ``rim``: bowls and plates (too wide for the hand): a pinch of the wall at the rim, hand x
  radial so one finger is inside and one outside; any yaw about the object's z.
- ``side``: tall bottles and glasses: palm facing the axis at 60 % height; any yaw.
- ``top`` (generic): everything else: a top-down grasp at the bounding-box centre closing
  across the narrower horizontal extent, palm 3 cm above the top but never lower than keeps
  the open fingertips ``FLOOR_CLEARANCE`` above the support; objects thinner than ``NARROW``
  both ways get a yaw-free tripod (F1/F2 spread ``TRIPOD_SPREAD``).
- ``edge``: objects wider than the hand both ways (big boxes, shoes lying flat): a top-down
  pinch of the +x / -x end, fingers across the end face.

``yaw_free`` grasps may be rotated about the object's z by any angle (the grasp skill tries
several).  Only geometry of the model is used (no simulator).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from placer_core.geometry import FloatArray, invert_transform, rot_z
from worlds.catalog import ObjectModel
from worlds.robot import urdf

#: palm surface to the open fingertips, m: the finger hinges sit 12 mm beyond the palm, then the
#: proximal (7 cm) and distal (5 cm) links (worlds.robot.urdf; until 2026-12 this read 0.12,
#: leaving out the hinge offset, and every clearance below was 12 mm smaller than it said)
FINGER_REACH = 0.132
MAX_SPAN = 0.10  # m, widest part the open fingers straddle
NARROW = 0.06  # m, objects thinner than this are gripped from the side first (see grasps_for)
TRIPOD_SPREAD = np.pi / 3  # rad, F1/F2 spread of the tripod grasp of small objects
#: open fingertips above the support of a top grasp, m: 8 mm is what the grasps were tuned at
#: (polar bench grasp: a 2 cm thick phone and a 1.2 cm food pack are lifted from the floor;
#: fingertips pushed into the floor stall the arm's descent)
FLOOR_CLEARANCE = 0.008
#: the open fingertips of a rim or edge pinch start this far *below* the support's top, m: the
#: descent ends on contact with the support and the fingers close from there, scraping under
#: the rim (measured on three plates with the rim grasp: 6 of 9 lifted; starting 5 mm above
#: the support instead, 2 of 9)
PINCH_PRESS = 0.007
#: objects lower than this (m; a pen, a spoon, an eraser lying flat; not an unmodelled one, whose
#: box is at least 2 cm each way, :func:`skills.infer.box_geometry`) are gripped by a top grasp
#: whose open fingertips start ``FLAT_CLEARANCE`` above the support: from ``FLOOR_CLEARANCE``
#: above it they closed over them. polar bench grasp --modes model on the 13 stationery and
#: utensils: 1 lifted at 8 mm (12 "closed on nothing"), 3 at 3 mm, 5 at 1.5 mm and at 0, 1 with
#: the tips 2 mm and 7 mm into the floor (the descent stops on it; 11-12 slipped on the lift)
FLAT = 0.02
FLAT_CLEARANCE = 0.001
#: the straight open fingers' inner faces stand this far either side of the palm's axis, m
#: (proximal hinges at +-``urdf.FINGER_X``, fingers ``urdf.FINGER_THICK`` thick: a 9.2 cm gap)
INNER_GAP_HALF = urdf.FINGER_X - urdf.FINGER_THICK / 2
#: the finger hinges sit this far beyond the palm's surface, along the approach, m
HINGE_DEPTH = FINGER_REACH - urdf.PROXIMAL_LEN - urdf.DISTAL_LEN
#: a part that leaves the straight open fingers less than this either side (m) is straddled by
#: splayed fingers (:func:`splay_for`); with more, the fingers stay straight, as they were tuned
SPLAY_FROM = 0.01
#: the splayed open fingers' inner faces clear the part by this much either side, m (the belief
#: of an object's pose is within ~2 cm after the close view)
SPLAY_CLEAR = 0.025
#: a splayed top grasp's fingertips meet the part's sides at least this far below its top, m
#: (higher, they slide over the top edge)
SPLAY_BITE = 0.015


def splay_for(depths: FloatArray, half_widths: FloatArray, clear: float = SPLAY_CLEAR) -> float | None:
    """How far the open fingers must splay (rad past straight) to straddle a part, or None if they cannot.

    Args:
        depths: (N,) depths of the part's cross-sections below the finger hinges, along the
            approach (hand z), m; > 0.
        half_widths: (N,) the part's half-width across the fingers (hand x) at those depths, m.
        clear: clearance of the fingers' inner faces from the part, m.

    Returns:
        0 when the straight fingers leave ``SPLAY_FROM`` either side; else the smallest splay
        whose inner faces (straight lines from the hinges, outwards at that angle) clear every
        cross-section by ``clear``; None when that is more than ``urdf.SPLAY_MAX``.
    """
    d = np.asarray(depths, dtype=np.float64)
    w = np.asarray(half_widths, dtype=np.float64)
    if not len(w) or float(w.max()) + SPLAY_FROM <= INNER_GAP_HALF:
        return 0.0
    need = w + clear - INNER_GAP_HALF
    s = float(np.max(np.arctan2(need, np.maximum(d, 1e-4))))
    return max(s, 0.0) if s <= urdf.SPLAY_MAX else None


def tip_contact_depth(half_width: float) -> float:
    """Depth below the hinges (m) where a closing finger's tip meets a side ``half_width`` from the axis."""
    reach = urdf.PROXIMAL_LEN + urdf.DISTAL_LEN
    out = max(half_width - INNER_GAP_HALF, 0.0)
    return float(reach * np.cos(np.arcsin(min(out / reach, 1.0))))


def fingertip_rise(theta: float) -> float:
    """How far a finger's lowest point has risen along the approach axis at proximal angle ``theta``, m.

    The finger as :mod:`worlds.robot.urdf` builds it: the proximal link (``PROXIMAL_LEN``) turns
    by ``theta`` about its hinge, the distal (``DISTAL_LEN``, ``0.9 * FINGER_THICK`` thick) by
    ``theta * (1 + DISTAL_RATIO)`` in all; the lowest point is the distal's outer bottom corner.
    Slightly negative for small angles (the corner swings out and down first), 0 open. At 0.33
    rad, where the fingers' inner faces reach an 8 mm pen under the palm's centre, 5.0 mm, and
    the inner bottom corners are 7.0 mm above it: from 1 mm above the floor the fingers close
    over the pen.
    """
    th = float(np.clip(theta, 0.0, np.pi / 2))
    phi = th * (1.0 + urdf.DISTAL_RATIO)
    half = 0.45 * urdf.FINGER_THICK
    deepest = urdf.PROXIMAL_LEN * np.cos(th) + urdf.DISTAL_LEN * np.cos(phi) + half * np.sin(phi)
    return float(urdf.PROXIMAL_LEN + urdf.DISTAL_LEN - deepest)


#: hand z down (-z_obj), hand x along +y_obj
_TOP = np.column_stack([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: hand z along +x_obj (approach from -x), hand x along +y_obj
_SIDE = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class Grasp:
    """One predefined grasp.

    Attributes:
        name: e.g. "top", "rim", "side".
        obj2hand: (4, 4) palm pose in the object's canonical frame.
        yaw_free: may be rotated about the object's z.
        approach: distance of the pre-grasp pose back along hand z, m.
        lift: lift height after closing, m.
        spread: F1/F2 spread, rad (0: both opposite F3; pi/3: a tripod around small round
            objects, which slip through between F1 and F2 otherwise).
        sweep: while the fingers close, the palm follows them down along the approach by
            :func:`fingertip_rise` of the least closed finger, so the fingertips sweep along the
            support instead of rising off it (the flat grasps of objects lower than ``FLAT``).
        splay: the open fingers' pre-shape, rad past straight (outwards): parts wider than the
            straight fingers' gap are straddled by splayed fingers (:func:`splay_for`).
    """

    name: str
    obj2hand: FloatArray
    yaw_free: bool = False
    approach: float = 0.12
    lift: float = 0.15
    spread: float = 0.0
    sweep: bool = False
    splay: float = 0.0

    @property
    def hand2obj(self) -> FloatArray:
        """(4, 4) object pose in the hand when the grasp is made."""
        return invert_transform(self.obj2hand)

    def rotated(self, yaw: float) -> Grasp:
        """The grasp turned by ``yaw`` about the object's z axis."""
        T = np.eye(4)
        T[:3, :3] = rot_z(yaw)
        return replace(self, obj2hand=T @ self.obj2hand)

    def variants(self, n_yaw: int = 8) -> list[Grasp]:
        """The grasp and, when ``yaw_free``, its turns about z (``n_yaw`` in all)."""
        if not self.yaw_free:
            return [self]
        return [self.rotated(2 * np.pi * k / n_yaw) for k in range(n_yaw)]


def _pose(R: FloatArray, p: tuple[float, float, float] | FloatArray) -> FloatArray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _body_axis(model: ObjectModel) -> tuple[float, float, float]:
    """(x, y, radius) of the widest cylinder part (a mug's bottom disc), else the bbox centre."""
    cyl = [p for p in model.shape.parts if p.kind == "cylinder"]
    if cyl:
        p = max(cyl, key=lambda c: c.size[0])
        return float(p.shape2part[0, 3]), float(p.shape2part[1, 3]), float(p.size[0])
    e = model.shape.extents()
    return 0.0, 0.0, float(min(e[0], e[1]) / 2)


def _box_grasps(lo: FloatArray, hi: FloatArray, edge: bool = True) -> list[Grasp]:
    """Top-down grasps of the box ``lo``..``hi`` (its frame: z up), see the module docstring.

    ``top`` closing across the narrower horizontal side (a yaw-free tripod when both are
    under ``NARROW``), else, if ``edge``, an ``edge`` pinch of each x end.
    """
    e, c = hi - lo, (lo + hi) / 2
    # palm 3 cm above the top, but never so low that the open fingertips hit the support
    # (an 8 cm bottle: 3 cm above its top puts them 2 cm into the floor, the arm stalls there)
    z_top = max(hi[2] + 0.03, lo[2] + FINGER_REACH + FLOOR_CLEARANCE)
    if e[2] < FLAT:   # the fingertips close along the support, under the object's equator
        z_top = lo[2] + FINGER_REACH + FLAT_CLEARANCE
    out: list[Grasp] = []
    if max(e[0], e[1]) < NARROW:  # small and round-ish: a tripod, any yaw
        out.append(Grasp("top", _pose(_TOP, (float(c[0]), float(c[1]), float(z_top))), yaw_free=True,
                         spread=TRIPOD_SPREAD))
    else:   # close across the narrower side (across y on a tie), splayed if it is wider than the gap
        across = 1 if e[1] <= e[0] else 0
        fit = _top_fit(float(e[across]), float(e[2]), float(z_top - hi[2]))
        if fit is not None:
            R = _TOP if across == 1 else _TOP @ np.column_stack([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
            at = (float(c[0]), float(c[1]), float(hi[2] + fit[0]))
            out.append(Grasp("top", _pose(R, at), splay=fit[1]))
            out.append(Grasp("top", _pose(R @ np.diag([-1.0, -1.0, 1.0]), at), splay=fit[1]))
    if e[2] < FLAT:
        out = [replace(g, sweep=True) for g in out]
    if edge and min(e[0], e[1]) > MAX_SPAN:  # wider than the straight hand both ways: pinch an end
        R = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
        z = max(hi[2] + 0.02, lo[2] + FINGER_REACH - PINCH_PRESS)
        for s in (1.0, -1.0):
            Rs = R if s > 0 else rot_z(np.pi) @ R
            out.append(Grasp("edge", _pose(Rs, (float(c[0] + s * (e[0] / 2 - 0.01)), float(c[1]), float(z)))))
    return out


def _side(r: float, height: float) -> Grasp:
    """The side grasp of an upright round part of radius ``r``: palm 2 cm off its surface at 60 % height.

    The fingers straddle it splayed when it is near the straight fingers' gap (a 9.2-10.2 cm
    bottle, :func:`splay_for` over its circular cross-section).
    """
    d = np.linspace(0.0, 2 * r, 21)
    hw = np.sqrt(np.maximum(r * r - (d - r) ** 2, 0.0))
    s = splay_for(d + 0.02 - HINGE_DEPTH, hw)
    return Grasp("side", _pose(_SIDE, (-(r + 0.02), 0.0, 0.1 * height)), yaw_free=True, splay=s or 0.0)


def _top_fit(width: float, height: float, gap: float) -> tuple[float, float] | None:
    """(palm height above the part's top, splay) of a top grasp across ``width``, or None.

    ``gap``: the palm's height above the top as :func:`_box_grasps` sets it. Parts up to
    ``MAX_SPAN`` wide keep it (splayed as :func:`splay_for` needs); wider ones, not flat, are
    straddled by splayed fingers, the palm raised until the splay is within ``urdf.SPLAY_MAX``, if
    the closing fingertips still meet the sides ``SPLAY_BITE`` below the top (up to about 24 cm).
    """
    hw = width / 2
    if height < FLAT:   # swept along the support by straight fingers; a wide one is pinched at an edge
        return (gap, 0.0) if width <= MAX_SPAN else None
    depth = gap - HINGE_DEPTH   # the part's top below the hinges
    s = splay_for(np.array([depth]), np.array([hw]))
    if width <= MAX_SPAN and s is not None:
        return gap, s
    need = hw + SPLAY_CLEAR - INNER_GAP_HALF
    depth = max(depth, need / float(np.tan(urdf.SPLAY_MAX)) + 1e-4)
    if tip_contact_depth(hw) < depth + min(SPLAY_BITE, 0.5 * height):
        return None
    s = splay_for(np.array([depth]), np.array([hw]))
    return None if s is None else (depth + HINGE_DEPTH, s)


def grasps_for(model: ObjectModel) -> list[Grasp]:
    """The predefined grasps of an object model, preferred first."""
    e = np.asarray(model.shape.extents(), dtype=np.float64)
    top = e[2] / 2
    kind = model.single or model.category or ""
    out: list[Grasp] = []
    if kind in ("mug",) or (model.category == "dishware" and e[0] <= 0.13 and e[2] > 0.04):
        x, y, r = _body_axis(model)
        for s in (1.0, -1.0):
            R = _TOP if s > 0 else _TOP @ np.diag([-1.0, -1.0, 1.0])
            out.append(Grasp("top", _pose(R, (x, y, top + 0.03))))
        return out
    if kind in ("bowl", "plate") or model.category == "dishware":
        x, y, _ = _body_axis(model)
        r_rim = float(min(e[0], e[1]) / 2) - 0.01
        # hand x radial (towards the centre is -x_obj here), palm over the wall
        R = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
        z = max(top + 0.02, -top + FINGER_REACH - PINCH_PRESS)  # fingertips pressed to the support
        out.append(Grasp("rim", _pose(R, (x + r_rim, y, z)), yaw_free=True))
        return out
    if e[2] > 0.2 and max(e[0], e[1]) <= 0.12:
        out.append(_side(float(max(e[0], e[1]) / 2), float(e[2])))
    # the shape's own bounds: an unmodelled object's box reaches down to the floor under its
    # cloud's centre (skills.infer.box_geometry), the library's models are centred (same as +-e/2)
    b = model.shape.bounds()
    out.extend(_box_grasps(b[0], b[1], edge=not out))
    if model.category in ("martini_glass", "big_bottle", "small_bottle") and not any(g.name == "side" for g in out):
        side = _side(float(max(e[0], e[1]) / 2), float(e[2]))
        # thinner than the F1-F2 gap (their inner edges are 2 * (SPREAD_Y - FINGER_WIDTH / 2) =
        # 3.2 cm apart, plus play): from above F1 and F2 straddle it and only two fingers touch
        # (measured on the 4.4 cm small bottle: no grasp constraint), from the side they are
        # stacked along its axis and all three touch
        out.insert(0, side) if max(e[0], e[1]) < NARROW else out.append(side)
    return out


def grasps_for_pose(model: ObjectModel, world2obj: FloatArray, upright_deg: float = 30.0,
                    n_yaw: int = 8) -> list[Grasp]:
    """The grasps of ``model`` resting at ``world2obj`` (4, 4), preferred first.

    Upright (its z within ``upright_deg`` of the world's): :func:`grasps_for`.  Otherwise (a
    bottle or a book fallen on its side, a mug upside down) the predefined grasps would come
    in sideways or from below (measured in tidy-small: a fallen small bottle, all 16 without
    IK), so the top-down grasps of its box as it lies now: in a frame with z up and x along
    its longest lying axis.  Yaw-free grasps come expanded (``n_yaw`` turns about the world's
    vertical), since ``Grasp.rotated`` turns about the object's own z.
    """
    up = np.asarray(world2obj, dtype=np.float64)[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # world up, object frame
    if up[2] >= np.cos(np.radians(upright_deg)):
        return grasps_for(model)
    verts = np.concatenate([p.mesh().vertices for p in model.shape.parts])
    e = verts.max(axis=0) - verts.min(axis=0)
    k = int(np.argmax(e * (1.0 - np.abs(up))))  # the longest axis lying flattest
    x = np.eye(3)[k] - up[k] * up
    x /= np.linalg.norm(x)
    obj2rest = np.eye(4)
    obj2rest[:3, :3] = np.column_stack([x, np.cross(up, x), up])
    P = verts @ obj2rest[:3, :3]
    out: list[Grasp] = []
    for g in _box_grasps(P.min(axis=0), P.max(axis=0)):
        turns = [2 * np.pi * j / n_yaw for j in range(n_yaw)] if g.yaw_free else [0.0]
        for a in turns:
            T = np.eye(4)
            T[:3, :3] = rot_z(a)
            c = np.array([*((P.min(axis=0) + P.max(axis=0)) / 2)[:2], 0.0])
            T[:3, 3] = c - T[:3, :3] @ c  # about the box's vertical axis
            out.append(replace(g, obj2hand=obj2rest @ T @ g.obj2hand, yaw_free=False))
    return out


__all__ = ["FINGER_REACH", "FLAT", "FLAT_CLEARANCE", "FLOOR_CLEARANCE", "Grasp", "HINGE_DEPTH", "INNER_GAP_HALF",
           "MAX_SPAN", "NARROW", "PINCH_PRESS", "SPLAY_CLEAR", "TRIPOD_SPREAD", "fingertip_rise", "grasps_for",
           "grasps_for_pose", "splay_for", "tip_contact_depth"]
