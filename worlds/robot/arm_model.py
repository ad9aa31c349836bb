"""The POLAR arm's collision geometry as placer_core Shapes, with forward kinematics per link (numpy only).

This mirrors the collision primitives of :mod:`worlds.robot.urdf` exactly (same sizes, same
offsets), so a checker built from it (e.g. ``skills.motion.collision``) sees the robot the way
pybullet does, without pybullet.

Frames:

- ``base``: the mobile base frame (see :mod:`worlds.robot.interface`).
- ``link_i`` (i = 1..7): the URDF frame of ``wam_link{i}``, which is WAM DH frame ``i-1``
  rotated by ``q_i`` about its z, i.e. ``shoulder2link_i = F_{i-1} @ Rz(q_i)`` with
  ``F = kinematics.fk_frames(q)``.
- ``flange``: DH frame 7 (the palm cylinder and the finger bases live here).
- ``hand``: the palm surface (``flange2hand``), where a held object is attached.

A robot "part" is one rigid body of the checker: the fixed body parts (base box, arm
pedestal, mast, a sphere bounding the pan/tilt head), the seven arm links, the palm and the
eight finger links. Each part has a chain index used to skip adjacent pairs in self-collision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from placer_core.geometry import FloatArray, transform_from
from placer_core.shapes import Shape, box, cylinder, sphere
from worlds.robot import kinematics as kin
from worlds.robot import urdf

#: chain index of the parts fixed on the base, of arm link i (= i), and of the hand (palm + fingers)
BODY_CHAIN = 0
HAND_CHAIN = 8


@dataclass(frozen=True)
class RobotPart:
    """One rigid piece of the robot's collision model.

    Attributes:
        name: "base", "pedestal", "mast", "head", "link1".."link7", "palm", "f1_knuckle", ...
        chain: 0 for parts fixed on the base, i for arm link i, 8 for the hand (palm, fingers).
        shape: geometry in the part's own frame.
    """

    name: str
    chain: int
    shape: Shape


def _rot_axis(axis: tuple[float, float, float], a: float) -> FloatArray:
    """(4, 4) rotation by ``a`` about ``axis``, one of +-y, +-z."""
    T = np.eye(4)
    if a == 0.0:
        return T
    c, s = np.cos(a), np.sin(a)
    if axis[2] != 0.0:
        s = s * axis[2]
        T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    else:
        s = s * axis[1]
        T[0, 0], T[0, 2], T[2, 0], T[2, 2] = c, s, -s, c
    return T


def _tr(x: float, y: float, z: float) -> FloatArray:
    return transform_from(np.eye(3), (x, y, z))


class ArmModel:
    """Link shapes of the POLAR robot and their poses in the base frame for a joint vector.

    Args:
        head_radius: radius of the sphere bounding the Kinect head at any pan/tilt, m.
    """

    def __init__(self, head_radius: float = 0.16) -> None:
        self.head_radius = head_radius
        self.base2shoulder = urdf.base2shoulder()
        self.flange2hand = urdf.flange2hand()
        self._dh_fixed = [kin.dh_transform(a, alpha, d, 0.0) for a, alpha, d in kin.WAM_DH]
        self._finger_cache: dict[tuple[tuple[float, ...], float, float, tuple[float, ...] | None], FloatArray] = {}
        bx, by, bz = urdf.BASE_SIZE
        mast_len = urdf.PAN_HEIGHT - urdf.BASE_TOP - 0.03
        ped_len = urdf.SHOULDER_ABOVE_MOUNT - 0.09
        mx, my = urdf.MAST_XY
        ax, ay = urdf.ARM_MOUNT_XY
        #: parts fixed on the base, shapes in the BASE frame
        self.body_parts: tuple[RobotPart, ...] = (
            RobotPart("base", BODY_CHAIN, Shape((box((bx, by, bz), at=(0, 0, urdf.BASE_CLEARANCE + bz / 2)),))),
            RobotPart("pedestal", BODY_CHAIN,
                      Shape((cylinder(0.09, ped_len, at=(ax, ay, urdf.BASE_TOP + ped_len / 2)),))),
            RobotPart("mast", BODY_CHAIN,
                      Shape((cylinder(0.025, mast_len, at=(mx, my, urdf.BASE_TOP + mast_len / 2)),))),
            RobotPart("head", BODY_CHAIN,
                      Shape((sphere(head_radius, at=(mx, my, urdf.PAN_HEIGHT + urdf.TILT_ABOVE_PAN / 2)),))),
        )
        #: arm links 1..7, shapes in the URDF link frames
        self.arm_parts: tuple[RobotPart, ...] = (
            RobotPart("link1", 1, Shape((cylinder(0.085, 0.16),))),
            RobotPart("link2", 2, Shape((sphere(0.075),))),
            RobotPart("link3", 3, Shape((cylinder(0.045, 0.47, at=(0, 0, 0.31)),
                                         box((0.09, 0.08, 0.08), at=(0.0225, 0, 0.55))))),
            RobotPart("link4", 4, Shape((sphere(0.05, at=(-0.0225, 0, 0)),))),
            RobotPart("link5", 5, Shape((cylinder(0.038, 0.22, at=(0, 0, 0.16)),))),
            RobotPart("link6", 6, Shape((sphere(0.045),))),
            RobotPart("link7", 7, Shape((cylinder(0.04, 0.04, at=(0, 0, 0.03)),))),
        )
        T, W = urdf.FINGER_THICK, urdf.FINGER_WIDTH
        PL, DL, KN = urdf.PROXIMAL_LEN, urdf.DISTAL_LEN, urdf.KNUCKLE
        #: hand parts (palm in the flange frame, fingers in their URDF link frames)
        self.hand_parts: tuple[RobotPart, ...] = (
            RobotPart("palm", HAND_CHAIN, Shape((cylinder(urdf.PALM_RADIUS, urdf.PALM_HEIGHT,
                                                          at=(0, 0, urdf.PALM_HEIGHT / 2)),))),
            RobotPart("f1_knuckle", HAND_CHAIN, Shape((box((KN, W, 0.012), at=(KN / 2, 0, 0.006)),))),
            RobotPart("f2_knuckle", HAND_CHAIN, Shape((box((KN, W, 0.012), at=(KN / 2, 0, 0.006)),))),
            *(RobotPart(f"f{k}_proximal", HAND_CHAIN, Shape((box((T, W, PL), at=(0, 0, PL / 2)),))) for k in (1, 2, 3)),
            *(RobotPart(f"f{k}_distal", HAND_CHAIN, Shape((box((0.9 * T, 0.9 * W, DL), at=(0, 0, DL / 2)),)))
              for k in (1, 2, 3)),
        )

    @property
    def moving_parts(self) -> tuple[RobotPart, ...]:
        """Arm links then hand parts, the order of :meth:`moving_poses`."""
        return self.arm_parts + self.hand_parts

    def link_frames(self, q: FloatArray) -> FloatArray:
        """URDF frames of the arm links and the flange in the base frame.

        Args:
            q: (7,) joint angles, rad.

        Returns:
            (8, 4, 4): ``base2link_1`` .. ``base2link_7``, then ``base2flange``.
        """
        out = np.empty((8, 4, 4))
        F = self.base2shoulder
        Rz = np.eye(4)
        for i in range(7):
            c, s = math.cos(q[i]), math.sin(q[i])
            Rz[0, 0], Rz[0, 1], Rz[1, 0], Rz[1, 1] = c, -s, s, c
            out[i] = F @ Rz
            F = out[i] @ self._dh_fixed[i]
        out[7] = F
        return out

    def flange2fingers(self, finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0), spread: float = 0.0,
                       distal_ratio: float = urdf.DISTAL_RATIO,
                       distal_angles: tuple[float, float, float] | None = None) -> FloatArray:
        """(8, 4, 4) finger link frames in the flange frame (cached per hand configuration)."""
        a1, a2, a3 = (float(a) for a in finger_angles)
        dist = None if distal_angles is None else (float(distal_angles[0]), float(distal_angles[1]),
                                                   float(distal_angles[2]))
        key = ((a1, a2, a3), float(spread), float(distal_ratio), dist)
        F = self._finger_cache.get(key)
        if F is None:
            F = self.finger_frames(np.eye(4), (a1, a2, a3), key[1], key[2], dist)
            self._finger_cache[key] = F
        return F

    def finger_frames(self, base2flange: FloatArray, finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0),
                      spread: float = 0.0, distal_ratio: float = urdf.DISTAL_RATIO,
                      distal_angles: tuple[float, float, float] | None = None) -> FloatArray:
        """Frames of the finger links in the base frame.

        Args:
            base2flange: (4, 4) flange pose.
            finger_angles: proximal angles of F1, F2, F3, rad (0 open).
            spread: F1/F2 spread angle, rad.
            distal_ratio: distal angle = ratio * proximal angle (the BarrettHand's coupling), used
                when ``distal_angles`` is None.
            distal_angles: (3,) the distal joints' angles relative to their proximal links, rad,
                as the hand reports them: once a proximal link is stopped by the object, the
                breakaway clutch lets the distal one close on (measured in a handover of the
                plate: proximal 0.09 / -0.31 / 0.27, distal 1.17 / 1.08 / 0.18 rad, not a third).

        Returns:
            (8, 4, 4) in the order of :attr:`hand_parts` after the palm: f1/f2 knuckle,
            f1/f2/f3 proximal, f1/f2/f3 distal.
        """
        KN, PL = urdf.KNUCKLE, urdf.PROXIMAL_LEN
        out = np.empty((8, 4, 4))
        prox: list[FloatArray] = []
        for k, sy in ((0, 1.0), (1, -1.0)):
            knuckle = base2flange @ _tr(urdf.FINGER_X - KN, sy * urdf.SPREAD_Y, urdf.PALM_HEIGHT) @ _rot_axis(
                (0.0, 0.0, sy), spread)
            out[k] = knuckle
            prox.append(knuckle @ _tr(KN, 0.0, 0.012) @ _rot_axis((0.0, -1.0, 0.0), finger_angles[k]))
        prox.append(base2flange @ _tr(-urdf.FINGER_X, 0.0, urdf.PALM_HEIGHT + 0.012)
                    @ _rot_axis((0.0, 1.0, 0.0), finger_angles[2]))
        axes = ((0.0, -1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 1.0, 0.0))
        for k in range(3):
            out[2 + k] = prox[k]
            d = distal_ratio * finger_angles[k] if distal_angles is None else distal_angles[k]
            out[5 + k] = prox[k] @ _tr(0.0, 0.0, PL) @ _rot_axis(axes[k], d)
        return out

    def moving_poses(self, q: FloatArray, finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0),
                     spread: float = 0.0, distal_angles: tuple[float, float, float] | None = None) -> FloatArray:
        """Poses of every moving part in the base frame.

        Args:
            q: (7,) joint angles.
            finger_angles: proximal angles of F1, F2, F3, rad.
            spread: F1/F2 spread, rad.
            distal_angles: the distal joints' angles (None: coupled, see :meth:`finger_frames`).

        Returns:
            (16, 4, 4) ``base2part`` in the order of :attr:`moving_parts` (7 links, palm, 8 finger links).
        """
        out = np.empty((16, 4, 4))
        out[:8] = self.link_frames(q)
        out[8:] = out[7] @ self.flange2fingers(finger_angles, spread, distal_angles=distal_angles)
        return out

    def base2hand(self, q: FloatArray) -> FloatArray:
        """(4, 4) the palm frame in the base frame."""
        return kin.fk(np.asarray(q, dtype=np.float64), self.base2shoulder, self.flange2hand)

    def parts_in_hand(self, q: FloatArray, finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0),
                      first_link: int = 1, spread: float = 0.0,
                      distal_angles: tuple[float, float, float] | None = None) -> tuple[tuple[Shape, FloatArray], ...]:
        """The moving parts from ``link{first_link}`` on as ``(shape, hand2part)``, HAND frame.

        With ``first_link=7`` the result (link 7, palm, fingers) does not depend on ``q``: it
        is the hand's own geometry around a grasp.

        Args:
            q: (7,) joint angles, rad.
            finger_angles: proximal angles of F1, F2, F3, rad.
            first_link: first arm link (1-7) included; the palm and fingers always are.
            spread: F1/F2 spread, rad.
            distal_angles: the distal joints' angles (None: coupled, see :meth:`finger_frames`).
        """
        qa = np.asarray(q, dtype=np.float64)
        poses = self.moving_poses(qa, finger_angles, spread, distal_angles)
        hand2base = np.linalg.inv(poses[7] @ self.flange2hand)
        return tuple((part.shape, hand2base @ T) for k, (part, T) in enumerate(zip(self.moving_parts, poses,
                                                                                     strict=True))
                     if k >= first_link - 1)


__all__ = ["ArmModel", "RobotPart", "BODY_CHAIN", "HAND_CHAIN"]
