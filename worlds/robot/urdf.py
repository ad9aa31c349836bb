"""Generate the POLAR robot's URDF: RMP 50 Omni base, Kinect mast with pan/tilt, WAM arm, BarrettHand.

The base is a planar joint chain (prismatic x, prismatic y, revolute yaw) on a fixed world
root, so a velocity-commanded base is simulated by joint motors: the base pushes (and is
stopped by) what it meets, and whatever the hand holds moves with it through the physics.

The WAM chain reproduces the standard DH table of :mod:`worlds.robot.kinematics` exactly: the
URDF frame of ``wam_link{i}`` is DH frame ``i-1`` rotated by ``q_i`` about its z, joint ``i+1``
sits at ``Tz(d_i) Tx(a_i) Rx(alpha_i)`` in it, and the fixed ``wam_flange`` link is DH frame 7.
Sizes and masses are primitives chosen to be plausible (WAM link masses from its manual).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from worlds.robot.kinematics import WAM_DH, WAM_LOWER, WAM_UPPER

#: base box (x, y, z) full size and its clearance above the floor, metres.  The box is the
#: RMP's deck between its 8-inch wheels (visual only).  With 1 cm of clearance the deck caught
#: a pen (1.5 cm) that the survey had not seen and pushed it for metres, and the pen pushed
#: five objects 0.5-1.2 m ahead of it (an office-2 replay); at 4 cm the deck passes over what
#: the static map already calls traversable (FootprintConfig.min_height, 3 cm).  The top, and
#: so the arm's mount, stays at 0.31 m.
BASE_SIZE = (0.65, 0.55, 0.27)
BASE_CLEARANCE = 0.04
BASE_TOP = BASE_CLEARANCE + BASE_SIZE[2]
#: WAM mount on the base top and shoulder height above it (SL: ZSFE = 0.346 m)
ARM_MOUNT_XY = (0.17, 0.0)
# The WAM's own base puts its shoulder 0.346 m above its mount (SL code).  A riser trades floor
# reach for counter reach; measured palm-down IK reach (palm height, 0.5-0.9 m ahead of the base
# centre): no riser 0.1-1.05 m, 0.15 m riser 0.1-1.2 m (floor only 0.6-0.7 m ahead), 0.25 m
# riser 0.3-1.35 m.  Tidying starts from objects on the floor, so POLAR has none; a rack on a
# 0.9 m counter is then reached with tilted grasps or not at all (reported by the skills).
ARM_RISER = 0.0
SHOULDER_ABOVE_MOUNT = 0.346 + ARM_RISER
#: mast and head: pan axis position on the base, tilt axis above it, optical centre offset
MAST_XY = (-0.22, 0.0)
PAN_HEIGHT = 1.45
TILT_ABOVE_PAN = 0.05
OPTICAL_FORWARD = 0.045
#: palm: flange to palm surface (the hand frame), finger geometry (BH8-280 dims, simplified)
PALM_HEIGHT = 0.08
PALM_RADIUS = 0.045
FINGER_X = 0.055          # proximal axes at x = +-FINGER_X in the hand frame
SPREAD_Y = 0.028          # F1 / F2 spread axes at y = +-SPREAD_Y
KNUCKLE = 0.025           # F1/F2 knuckle length from spread axis to proximal axis
PROXIMAL_LEN = 0.07
DISTAL_LEN = 0.05
FINGER_THICK = 0.018      # along the closing direction
FINGER_WIDTH = 0.024
PROXIMAL_MAX = 2.44
#: the proximal joints open this far past straight (rad, outwards): the BarrettHand's fingers
#: open flat into the palm's plane, and a pre-shape between straight and flat straddles parts
#: wider than the straight fingers' 9.2 cm gap (skills.grasps.splay_for)
SPLAY_MAX = 1.0
DISTAL_RATIO = 1.0 / 3.0
SPREAD_MAX = np.pi

WAM_MASSES = (10.77, 3.87, 1.80, 2.40, 0.35, 0.42, 0.07)
_CACHE = Path.home() / ".cache" / "polar-tidy" / "robot"


def base2shoulder() -> np.ndarray:
    """(4, 4) pose of WAM DH frame 0 in the base frame (pure translation)."""
    T = np.eye(4)
    T[:3, 3] = (ARM_MOUNT_XY[0], ARM_MOUNT_XY[1], BASE_TOP + SHOULDER_ABOVE_MOUNT)
    return T


def flange2hand() -> np.ndarray:
    """(4, 4) pose of the hand (palm surface) frame in the flange frame."""
    T = np.eye(4)
    T[2, 3] = PALM_HEIGHT
    return T


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(y) Ry(p) Rx(r)) of a rotation matrix."""
    p = float(np.arcsin(-np.clip(R[2, 0], -1.0, 1.0)))
    if abs(np.cos(p)) < 1e-9:
        return float(np.arctan2(-R[1, 2], R[1, 1])), p, 0.0
    return float(np.arctan2(R[2, 1], R[2, 2])), p, float(np.arctan2(R[1, 0], R[0, 0]))


def _f(*v: float) -> str:
    return " ".join(f"{x:.9g}" for x in v)


@dataclass(frozen=True)
class _Geom:
    kind: str                     # box | cylinder | sphere
    size: tuple[float, ...]       # box (x, y, z); cylinder (r, length); sphere (r,)
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0)
    collide: bool = True

    def xml(self) -> str:
        if self.kind == "box":
            g = f'<box size="{_f(*self.size)}"/>'
        elif self.kind == "cylinder":
            g = f'<cylinder radius="{self.size[0]:.9g}" length="{self.size[1]:.9g}"/>'
        else:
            g = f'<sphere radius="{self.size[0]:.9g}"/>'
        o = f'<origin xyz="{_f(*self.xyz)}" rpy="{_f(*self.rpy)}"/>'
        s = (f'<visual>{o}<geometry>{g}</geometry><material name="c{abs(hash(self.rgba)) % 10**8}">'
             f'<color rgba="{_f(*self.rgba)}"/></material></visual>')
        if self.collide:
            s += f"<collision>{o}<geometry>{g}</geometry></collision>"
        return s


def _inertia(mass: float, geoms: tuple[_Geom, ...]) -> str:
    """Inertial element: mass at the link origin, a box-like diagonal inertia from the first geometry."""
    if mass <= 0:
        return '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'
    if geoms:
        g = geoms[0]
        ext = g.size if g.kind == "box" else (2 * g.size[0], 2 * g.size[0], g.size[1] if g.kind == "cylinder"
                                              else 2 * g.size[0])
        com = g.xyz
    else:
        ext, com = (0.05, 0.05, 0.05), (0.0, 0.0, 0.0)
    x, y, z = (max(e, 0.02) for e in ext)
    ixx, iyy, izz = (mass / 12 * (y * y + z * z), mass / 12 * (x * x + z * z), mass / 12 * (x * x + y * y))
    return (f'<inertial><origin xyz="{_f(*com)}" rpy="{_f(*g.rpy) if geoms else "0 0 0"}"/>'
            f'<mass value="{mass:.9g}"/><inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0"'
            f' izz="{izz:.9g}"/></inertial>')


def _link(name: str, mass: float, *geoms: _Geom) -> str:
    return f'<link name="{name}">{_inertia(mass, geoms)}{"".join(g.xml() for g in geoms)}</link>'


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, ...] = (0, 0, 0),
           rpy: tuple[float, ...] = (0, 0, 0), axis: tuple[float, ...] = (0, 0, 1),
           limits: tuple[float, float] | None = None, effort: float = 100.0, velocity: float = 2.0) -> str:
    s = (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
         f'<origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/>')
    if kind != "fixed":
        s += f'<axis xyz="{_f(*axis)}"/>'
    if limits is not None:
        s += f'<limit lower="{limits[0]:.9g}" upper="{limits[1]:.9g}" effort="{effort:.9g}" velocity="{velocity:.9g}"/>'
    s += '<dynamics damping="0.0" friction="0.0"/>' if kind != "fixed" else ""
    return s + "</joint>"


def _finger(prefix: str, parent: str, xyz: tuple[float, float, float], closing_axis: tuple[float, float, float],
            parts: list[str]) -> None:
    """Proximal + distal link of one finger, proximal axis at ``xyz`` in ``parent``."""
    grey = (0.25, 0.25, 0.28, 1.0)
    parts.append(_joint(f"{prefix}_proximal", "revolute", parent, f"{prefix}_proximal_link", xyz, axis=closing_axis,
                        limits=(-SPLAY_MAX, PROXIMAL_MAX), effort=5.0, velocity=2.0))
    parts.append(_link(f"{prefix}_proximal_link", 0.12,
                       _Geom("box", (FINGER_THICK, FINGER_WIDTH, PROXIMAL_LEN), (0, 0, PROXIMAL_LEN / 2), rgba=grey)))
    parts.append(_joint(f"{prefix}_distal", "revolute", f"{prefix}_proximal_link", f"{prefix}_distal_link",
                        (0, 0, PROXIMAL_LEN), axis=closing_axis, limits=(0.0, PROXIMAL_MAX * DISTAL_RATIO),
                        effort=3.0, velocity=2.0))
    parts.append(_link(f"{prefix}_distal_link", 0.08,
                       _Geom("box", (FINGER_THICK * 0.9, FINGER_WIDTH * 0.9, DISTAL_LEN), (0, 0, DISTAL_LEN / 2),
                             rgba=grey)))


def polar_urdf() -> str:
    """The POLAR URDF text (deterministic)."""
    dark, steel, white, black = (0.15, 0.15, 0.17, 1.0), (0.72, 0.72, 0.75, 1.0), (0.9, 0.9, 0.9, 1.0), \
        (0.05, 0.05, 0.05, 1.0)
    P: list[str] = ['<?xml version="1.0"?>', '<robot name="polar">']
    P.append(_link("world", 0.0))
    P.append(_joint("base_x", "prismatic", "world", "base_x_link", axis=(1, 0, 0), limits=(-100, 100),
                    effort=5000, velocity=2.0))
    P.append(_link("base_x_link", 1.0))
    P.append(_joint("base_y", "prismatic", "base_x_link", "base_y_link", axis=(0, 1, 0), limits=(-100, 100),
                    effort=5000, velocity=2.0))
    P.append(_link("base_y_link", 1.0))
    P.append(_joint("base_yaw", "continuous", "base_y_link", "base_link", axis=(0, 0, 1), effort=5000, velocity=2.0))
    bx, by, bz = BASE_SIZE
    mast_len = PAN_HEIGHT - BASE_TOP - 0.03
    wheels = [_Geom("cylinder", (0.1016, 0.08), (sx * 0.168, sy * 0.311, 0.1016), (np.pi / 2, 0, 0), black, False)
              for sx in (-1, 1) for sy in (-1, 1)]
    P.append(_link("base_link", 60.0,
                   _Geom("box", (bx, by, bz), (0, 0, BASE_CLEARANCE + bz / 2), rgba=dark),
                   _Geom("cylinder", (0.025, mast_len), (MAST_XY[0], MAST_XY[1], BASE_TOP + mast_len / 2), rgba=steel),
                   _Geom("cylinder", (0.09, SHOULDER_ABOVE_MOUNT - 0.09),
                         (ARM_MOUNT_XY[0], ARM_MOUNT_XY[1], BASE_TOP + (SHOULDER_ABOVE_MOUNT - 0.09) / 2), rgba=white),
                   *wheels))
    # Kinect head: pan about z, tilt about y (tilt > 0 looks down), optical frame in OpenCV convention
    P.append(_joint("head_pan", "revolute", "base_link", "head_pan_link", (MAST_XY[0], MAST_XY[1], PAN_HEIGHT),
                    axis=(0, 0, 1), limits=(-2.5, 2.5), effort=50, velocity=2.0))
    P.append(_link("head_pan_link", 0.3, _Geom("cylinder", (0.03, 0.04), (0, 0, 0.0), rgba=steel)))
    P.append(_joint("head_tilt", "revolute", "head_pan_link", "head_tilt_link", (0, 0, TILT_ABOVE_PAN),
                    axis=(0, 1, 0), limits=(-0.6, 1.3), effort=50, velocity=2.0))
    P.append(_link("head_tilt_link", 0.5, _Geom("box", (0.06, 0.28, 0.04), (0, 0, 0), rgba=black)))
    R_opt = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    P.append(_joint("kinect_optical", "fixed", "head_tilt_link", "kinect_optical_link", (OPTICAL_FORWARD, 0, 0),
                    _rpy(R_opt)))
    P.append(_link("kinect_optical_link", 0.01))
    # WAM: joint i origin is DH fixed part of joint i-1 (frame 0 for joint 1)
    sh = base2shoulder()[:3, 3]
    arm_geoms: list[tuple[_Geom, ...]] = [
        (_Geom("cylinder", (0.085, 0.16), (0, 0, 0), rgba=white),),
        (_Geom("sphere", (0.075,), rgba=white),),
        (_Geom("cylinder", (0.045, 0.47), (0, 0, 0.31), rgba=white),
         _Geom("box", (0.09, 0.08, 0.08), (0.0225, 0, 0.55), rgba=white)),
        (_Geom("sphere", (0.05,), (-0.0225, 0, 0), rgba=white),),
        (_Geom("cylinder", (0.038, 0.22), (0, 0, 0.16), rgba=white),),
        (_Geom("sphere", (0.045,), rgba=white),),
        (_Geom("cylinder", (0.04, 0.04), (0, 0, 0.03), rgba=steel),),
    ]
    efforts = (150.0, 150.0, 100.0, 100.0, 40.0, 40.0, 15.0)
    for i in range(7):
        parent = "base_link" if i == 0 else f"wam_link{i}"
        if i == 0:
            xyz, rpy = (float(sh[0]), float(sh[1]), float(sh[2])), (0.0, 0.0, 0.0)
        else:
            a, alpha, d = WAM_DH[i - 1]
            xyz, rpy = (float(a), 0.0, float(d)), (float(alpha), 0.0, 0.0)
        P.append(_joint(f"wam_j{i + 1}", "revolute", parent, f"wam_link{i + 1}", xyz, rpy,
                        limits=(float(WAM_LOWER[i]), float(WAM_UPPER[i])), effort=efforts[i], velocity=3.0))
        P.append(_link(f"wam_link{i + 1}", WAM_MASSES[i], *arm_geoms[i]))
    a7, alpha7, d7 = WAM_DH[6]
    P.append(_joint("wam_flange", "fixed", "wam_link7", "wam_flange", (float(a7), 0.0, float(d7)),
                    (float(alpha7), 0, 0)))
    # BarrettHand palm (on the flange link) and hand frame at the palm surface
    P.append(_link("wam_flange", 0.7, _Geom("cylinder", (PALM_RADIUS, PALM_HEIGHT), (0, 0, PALM_HEIGHT / 2),
                                            rgba=dark)))
    P.append(_joint("bh_hand", "fixed", "wam_flange", "bh_hand", (0, 0, PALM_HEIGHT)))
    P.append(_link("bh_hand", 0.01))
    for k, sy in ((1, 1.0), (2, -1.0)):
        P.append(_joint(f"bh_f{k}_spread", "revolute", "wam_flange", f"bh_f{k}_knuckle_link",
                        (FINGER_X - KNUCKLE, sy * SPREAD_Y, PALM_HEIGHT), axis=(0, 0, sy), limits=(0.0, SPREAD_MAX),
                        effort=5.0, velocity=2.0))
        P.append(_link(f"bh_f{k}_knuckle_link", 0.05,
                       _Geom("box", (KNUCKLE, FINGER_WIDTH, 0.012), (KNUCKLE / 2, 0, 0.006), rgba=dark)))
        _finger(f"bh_f{k}", f"bh_f{k}_knuckle_link", (KNUCKLE, 0.0, 0.012), (0, -1, 0), P)
    _finger("bh_f3", "wam_flange", (-FINGER_X, 0.0, PALM_HEIGHT + 0.012), (0, 1, 0), P)
    P.append("</robot>")
    return "\n".join(P)


def write_polar_urdf(directory: Path | None = None) -> Path:
    """Write the URDF to ``directory`` (default ``~/.cache/polar-tidy/robot``), named by content hash.

    Returns:
        The file path. Written atomically, so parallel processes never read a partial file.
    """
    text = polar_urdf()
    d = _CACHE if directory is None else Path(directory)
    path = d / f"polar-{hashlib.sha1(text.encode()).hexdigest()[:12]}.urdf"
    if not path.exists():
        d.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path
