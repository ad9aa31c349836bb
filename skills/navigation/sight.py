"""Whether the head camera sees a point past the robot's own body: base poses to look from.

The Kinect sits on a mast behind the arm (its head 0.22 m behind the base centre, 1.5 m up)
and the WAM's pedestal and shoulder stand 0.17 m ahead of the centre, 0.66 m up. A point on
the floor straight ahead, nearer than about 0.7 m, is behind the shoulder. Measured in
pybullet (an 8 x 8 x 4 cm box on the floor, the arm stowed, visible pixels at half
resolution): at 0.65 m straight ahead 0, 9 degrees to the side 47, 17 degrees or more about
190; at 0.75 m and beyond it is seen at any bearing. The navigate skill preferred exactly
that pose (0.65 m, facing the target), so the grasp's close look at an object on the floor
saw nothing of it, and the grasp went by the far survey's box alone.

:class:`SelfOcclusion` is the robot's own collision model (:class:`worlds.robot.arm_model.
ArmModel`: base, pedestal, mast, the arm at a joint vector and the hand) and the head's
centre; :meth:`SelfOcclusion.sees` tests sample points of the line of sight against the
parts grown by a clearance. It needs no simulator.

Frames: ``base`` (the mobile base frame); points are given in it.
"""

from __future__ import annotations

import numpy as np

from placer_core.geometry import FloatArray, transform_points
from placer_core.shapes import Part
from worlds.robot.arm_model import ArmModel


class SelfOcclusion:
    """The robot's own parts that can stand between the head camera and a point.

    Args:
        arm_model: the robot's collision model.
        q: (7,) the arm's joint angles while looking (the stowed arm).
        finger_angles: proximal finger angles of F1, F2, F3, rad.
        clearance: a line of sight passing this close to a part counts as blocked, m.
        step: spacing of the sample points along the line of sight, m.
        near_target: the last stretch before the point that is not tested (what lies there is
            the object and its support, not the robot), m.
    """

    def __init__(self, arm_model: ArmModel, q: FloatArray,
                 finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 clearance: float = 0.01, step: float = 0.01, near_target: float = 0.05) -> None:
        self.clearance, self.step, self.near_target = clearance, step, near_target
        head = next(p for p in arm_model.body_parts if p.name == "head")
        self.head_radius = float(head.shape.parts[0].size[0])
        #: (3,) the camera's position in the base frame: the centre of the head's bounding sphere
        #: (the optical centre moves a few cm about it with pan and tilt)
        self.camera = np.asarray(head.shape.parts[0].shape2part[:3, 3], dtype=np.float64).copy()
        poses = arm_model.moving_poses(np.asarray(q, dtype=np.float64), finger_angles)
        self._parts: list[tuple[Part, FloatArray]] = [
            (part, np.eye(4)) for rp in arm_model.body_parts if rp.name != "head" for part in rp.shape.parts]
        self._parts += [(part, T) for rp, T in zip(arm_model.moving_parts, poses, strict=True)
                        for part in rp.shape.parts]
        # per part: base2part inverted once, and a bounding sphere (base frame) to skip it cheaply
        self._inv = [np.linalg.inv(T) for _, T in self._parts]
        self._centre = np.array([(T @ part.shape2part)[:3, 3] for part, T in self._parts])
        self._radius = np.array([float(np.linalg.norm(part.mesh().bounding_box.extents)) / 2 + clearance
                                 for part, _ in self._parts])

    def sees(self, base_point: FloatArray) -> bool:
        """Whether the line of sight from the camera to ``base_point`` (3,) clears the robot."""
        p = np.asarray(base_point, dtype=np.float64).reshape(3)
        d = p - self.camera
        L = float(np.linalg.norm(d))
        start, end = self.head_radius, L - self.near_target
        if end <= start:
            return True
        u = d / L
        # distance of each part's bounding sphere centre from the tested stretch of the ray
        s = np.clip((self._centre - self.camera) @ u, start, end)
        gap = np.linalg.norm(self.camera + s[:, None] * u - self._centre, axis=1)
        t = np.arange(start, end, self.step)
        pts = self.camera + np.outer(t, u)
        for k in np.flatnonzero(gap < self._radius):
            part = self._parts[k][0]
            if np.any(part.contains(transform_points(self._inv[k], pts), margin=-self.clearance)):
                return False
        return True

    def sees_from(self, world2base: FloatArray, world_point: FloatArray) -> bool:
        """:meth:`sees` for a world point seen from the base pose ``world2base`` (4, 4)."""
        T = np.asarray(world2base, dtype=np.float64)
        return self.sees(transform_points(np.linalg.inv(T), np.asarray(world_point, dtype=np.float64)[None])[0])


__all__ = ["SelfOcclusion"]
