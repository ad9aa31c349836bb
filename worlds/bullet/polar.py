"""The simulated POLAR robot in pybullet, implementing :mod:`worlds.robot.interface`.

Base: the URDF's planar chain (prismatic x, prismatic y, revolute yaw) is driven by joint
motors towards a moving set-point that follows the commanded body velocity. This was chosen
over teleporting the root each step because the physics then stays consistent: the base
pushes (or is stopped by) what it meets, and a held object is carried by the contacts and the
grasp constraint rather than dragged after a teleport. The real RMP 50 reaches a goal only to
about 10 cm, so each motion segment (from the first command after a ``stop()`` to the next)
draws a seeded pose error that is blended in over the first ``pose_error_ramp_m`` travelled;
odometry reports the commanded motion only (plus optional injected drift).

Arm: position motors with the WAM's limits; FK/IK from :mod:`worlds.robot.kinematics` (the
URDF reproduces the DH chain exactly). Hand: position motors with force limits close each
finger until it stalls on the object (the distal link keeps closing after the proximal one
stalls, like the BarrettHand's breakaway clutch); once all three fingers touch the same
movable body a fixed constraint palm->object is made (``grasp_constraint``), released by
``open()``. Faults from :class:`FaultPlan` are applied in :meth:`PolarRobot.sim_step`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pybullet as p
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import invert_transform, matrix_to_quat, quat_to_matrix, rot_z, yaw_of
from worlds.bullet.client import BulletClient
from worlds.bullet.kinect import Kinect, KinectConfig
from worlds.robot import kinematics as kin
from worlds.robot import urdf
from worlds.robot.interface import (
    CameraFrame,
    CameraIntrinsics,
    FaultPlan,
    FloatArray,
    HandState,
    HeldObjectViews,
    IKResult,
)

HOME_Q: FloatArray = np.array([0.0, -1.9, 0.0, 2.9, 0.0, 0.6, 0.0])


class PolarConfig(BaseModel):
    """Settings of the simulated robot.

    Attributes:
        seed: seeds the base pose error, slip draws and the Kinect noise.
        pose_sigma_xy: per-axis std of the base's final position error per motion segment, m
            (0.07 gives an RMS planar error of about 10 cm).
        pose_sigma_yaw_deg: std of the final heading error per segment, degrees.
        pose_error_ramp_m: travelled distance over which the error is blended in, m.
        base_force: planar joint motor force, N (N m for yaw).
        finger_force: proximal finger motor torque limit, N m (distal gets 60 %).
        finger_speed: proximal closing speed, rad/s (distal closes at 1/3 of it).
        grasp_constraint: make a fixed palm->object constraint once all fingers touch.
        release_hold_s: on opening, the constraint holds the object this long at most, while
            the fingers open through it (see :meth:`PolarHand.open`).
        arm_forces: (7,) joint torque limits, N m.
        kinect: sensor model.
    """

    model_config = ConfigDict(extra="forbid")
    seed: int = 0
    pose_sigma_xy: float = 0.07
    pose_sigma_yaw_deg: float = 3.0
    pose_error_ramp_m: float = 0.3
    base_force: float = 5000.0
    finger_force: float = 3.0
    finger_speed: float = 1.5
    grasp_constraint: bool = True
    release_hold_s: float = 0.4
    arm_forces: tuple[float, float, float, float, float, float, float] = (150, 150, 100, 100, 40, 40, 15)
    kinect: KinectConfig = KinectConfig()


def _planar(T: FloatArray) -> tuple[float, float, float]:
    return float(T[0, 3]), float(T[1, 3]), yaw_of(T)


def _from_planar(x: float, y: float, yaw: float) -> FloatArray:
    M = np.eye(4)
    M[:3, :3] = rot_z(yaw)
    M[0, 3], M[1, 3] = x, y
    return M


class _Joints:
    """Name -> index maps of the loaded URDF."""

    def __init__(self, client: BulletClient, body: int) -> None:
        self.joint: dict[str, int] = {}
        self.link: dict[str, int] = {}
        for j in range(client.getNumJoints(body)):
            info = client.getJointInfo(body, j)
            self.joint[info[1].decode()] = j
            self.link[info[12].decode()] = j


class PolarBase:
    """Velocity-controlled holonomic base (see the module docstring)."""

    def __init__(self, robot: PolarRobot) -> None:
        self._r = robot
        c, J = robot.client, robot.joints
        self._idx = [J.joint["base_x"], J.joint["base_y"], J.joint["base_yaw"]]
        self._cmd = np.zeros(3)
        self._odom = np.array(_planar(robot.true_world2base()))
        self._ideal = self._odom.copy()     # error-free set-point of the current segment
        self._err = np.zeros(3)             # this segment's final pose error (x, y, yaw) in the world
        self._travel = 0.0                  # distance commanded in this segment
        self._in_segment = False
        self._blocked = False
        self._target = self._odom.copy()
        for j in self._idx:
            c.setJointMotorControl2(robot.body, j, p.POSITION_CONTROL, targetPosition=0.0,
                                    force=robot.config.base_force)
        self._drive(np.zeros(3))

    def command_velocity(self, vx: float, vy: float, wz: float) -> None:
        """Hold a body-frame velocity (m/s, m/s, rad/s)."""
        if not self._in_segment and (vx, vy, wz) != (0.0, 0.0, 0.0):
            cfg = self._r.config
            rng = self._r.rng
            # the yaw joint is continuous (it keeps its turns): the set-point must start from the
            # joint's own value, not the wrapped pose, or a base at -209 deg told to go to +151
            # deg spins a full turn at full force (it flung a held book across the room)
            self._ideal = self._joint_pose()
            self._err = np.array([rng.normal(0, cfg.pose_sigma_xy), rng.normal(0, cfg.pose_sigma_xy),
                                  rng.normal(0, np.radians(cfg.pose_sigma_yaw_deg))])
            self._travel, self._in_segment, self._blocked = 0.0, True, False
        self._cmd = np.array([vx, vy, wz], dtype=np.float64)

    def _joint_pose(self) -> FloatArray:
        """(x, y, yaw) of the base joints: the true pose, yaw unwrapped (as the joint holds it)."""
        return np.array([s[0] for s in self._r.client.getJointStates(self._r.body, self._idx)], dtype=np.float64)

    def stop(self) -> None:
        """Zero the velocity; the next command starts a new segment (a new pose error)."""
        self._cmd = np.zeros(3)
        self._in_segment = False

    def odometry(self) -> FloatArray:
        """(4, 4) estimated world2base."""
        return _from_planar(*self._odom)

    def reset_odometry(self, world2base: FloatArray) -> None:
        """Overwrite the estimate (e.g. with localisation)."""
        self._odom = np.array(_planar(np.asarray(world2base, dtype=np.float64)))

    def is_stalled(self) -> bool:
        """Commanded to move, but the base is blocked (by the world or an injected fault)."""
        if not np.any(self._cmd):
            return False
        true = np.array(_planar(self._r.true_world2base()))
        return self._blocked or float(np.linalg.norm(true[:2] - self._target[:2])) > 0.05

    def _drive(self, vel_world: FloatArray) -> None:
        c, r = self._r.client, self._r
        for j, t, v in zip(self._idx, self._target, vel_world, strict=True):
            c.setJointMotorControl2(r.body, j, p.POSITION_CONTROL, targetPosition=float(t), targetVelocity=float(v),
                                    force=r.config.base_force, positionGain=0.2, velocityGain=1.0)

    def update(self, dt: float) -> None:
        """Advance odometry and the set-point by one physics step."""
        vx, vy, wz = self._cmd
        f = self._r.faults
        if not np.any(self._cmd) and not self._in_segment:
            self._drive(np.zeros(3))
            return
        speed = float(np.hypot(vx, vy))
        # odometry: commanded motion, with injected scale and yaw drift
        yo = self._odom[2]
        s = 1.0 + f.odom_scale_error
        self._odom += dt * np.array([s * (np.cos(yo) * vx - np.sin(yo) * vy), s * (np.sin(yo) * vx + np.cos(yo) * vy),
                                     wz + f.odom_yaw_drift_per_m * speed])
        if f.base_blocked_after_m is not None and self._travel >= f.base_blocked_after_m:
            self._blocked = True
        vel = np.zeros(3)
        if not self._blocked:
            yi = self._ideal[2]
            vel = np.array([np.cos(yi) * vx - np.sin(yi) * vy, np.sin(yi) * vx + np.cos(yi) * vy, wz])
            self._ideal += dt * vel
            self._travel += dt * (speed + 0.3 * abs(wz))
            ramp = min(1.0, self._travel / max(self._r.config.pose_error_ramp_m, 1e-6))
            self._target = self._ideal + ramp * self._err
        self._drive(vel)


class PolarArm:
    """The WAM, position controlled; ``fk``/``ik`` give ``base2hand`` (the palm frame)."""

    def __init__(self, robot: PolarRobot) -> None:
        self._r = robot
        self._idx = [robot.joints.joint[f"wam_j{i}"] for i in range(1, 8)]
        self._target = HOME_Q.copy()
        self._b2s = urdf.base2shoulder()
        self._f2h = urdf.flange2hand()
        self._rng = np.random.default_rng(robot.config.seed + 1)

    @property
    def lower(self) -> FloatArray:
        """(7,) lower limits, rad."""
        return kin.WAM_LOWER.copy()

    @property
    def upper(self) -> FloatArray:
        """(7,) upper limits, rad."""
        return kin.WAM_UPPER.copy()

    @property
    def max_velocity(self) -> FloatArray:
        """(7,) speed limits, rad/s."""
        return kin.WAM_MAX_VELOCITY.copy()

    @property
    def base2shoulder(self) -> FloatArray:
        """(4, 4) DH frame 0 on the base."""
        return self._b2s.copy()

    @property
    def flange2hand(self) -> FloatArray:
        """(4, 4) palm frame on the flange."""
        return self._f2h.copy()

    def joint_positions(self) -> FloatArray:
        """(7,) measured angles."""
        return np.array([s[0] for s in self._r.client.getJointStates(self._r.body, self._idx)])

    def joint_velocities(self) -> FloatArray:
        """(7,) measured speeds."""
        return np.array([s[1] for s in self._r.client.getJointStates(self._r.body, self._idx)])

    def set_joint_targets(self, q: FloatArray) -> None:
        """Command (7,) angles, clipped to the limits; joints move at most at ``max_velocity``."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise ValueError(f"polar.arm.set_joint_targets: q: expected 7 finite angles, got shape {q.shape}")
        q = np.clip(q, kin.WAM_LOWER, kin.WAM_UPPER)
        self._target = q
        c, r = self._r.client, self._r
        for j, t, f, v in zip(self._idx, q, r.config.arm_forces, kin.WAM_MAX_VELOCITY, strict=True):
            c.setJointMotorControl2(r.body, j, p.POSITION_CONTROL, targetPosition=float(t), force=float(f),
                                    maxVelocity=float(v), positionGain=0.3, velocityGain=1.0)

    def target(self) -> FloatArray:
        """(7,) the current joint target."""
        return self._target.copy()

    def at_target(self, tol: float = 0.01) -> bool:
        """Within ``tol`` rad of the target on every joint and slower than 0.05 rad/s."""
        return bool(np.all(np.abs(self.joint_positions() - self._target) < tol)
                    and np.all(np.abs(self.joint_velocities()) < 0.05))

    def reset(self, q: FloatArray) -> None:
        """Teleport the joints to ``q`` at rest and make it the target (set-up only)."""
        for j, v in zip(self._idx, q, strict=True):
            self._r.client.resetJointState(self._r.body, j, float(v), 0.0)
        self.set_joint_targets(q)

    def fk(self, q: FloatArray | None = None) -> FloatArray:
        """(4, 4) base2hand at ``q`` (default measured)."""
        return kin.fk(self.joint_positions() if q is None else np.asarray(q, dtype=np.float64), self._b2s, self._f2h)

    def ik(self, base2hand: FloatArray, q0: FloatArray | None = None) -> IKResult:
        """Numeric IK for the palm pose ``base2hand`` (seeded by ``q0``, default measured)."""
        return kin.ik(invert_transform(self._b2s) @ np.asarray(base2hand, dtype=np.float64),
                      self.joint_positions() if q0 is None else q0, flange2tool=self._f2h, rng=self._rng)


class BarrettHand:
    """Three fingers with force-limited position motors, plus an optional grasp constraint."""

    FINGERS = ("bh_f1", "bh_f2", "bh_f3")

    def __init__(self, robot: PolarRobot) -> None:
        self._r = robot
        J = robot.joints
        self._prox = [J.joint[f"{f}_proximal"] for f in self.FINGERS]
        self._dist = [J.joint[f"{f}_distal"] for f in self.FINGERS]
        self._spread = [J.joint["bh_f1_spread"], J.joint["bh_f2_spread"]]
        self._links = [(J.link[f"{f}_proximal_link"], J.link[f"{f}_distal_link"]) for f in self.FINGERS]
        self._palm = J.link["wam_flange"]
        self._closed = False
        self._force_scale = 1.0
        self._constraint: int | None = None
        self.held_body: int | None = None  #: GROUND TRUTH: body under the grasp constraint
        self._slip_time: float | None = None
        self._release_at: float | None = None
        self._unfiltered: list[tuple[int, int]] = []  # (body, finger link) pairs not colliding now
        self._splay = 0.0   # rad past straight the open fingers stand (set_splay)
        for f in (*self._links, ):
            for link in f:
                robot.client.changeDynamics(robot.body, link, lateralFriction=1.2, spinningFriction=0.01)
        self.set_spread(0.0)
        self._command(0.0)

    def set_spread(self, angle: float) -> None:
        """F1/F2 spread, rad (0 = both opposite F3)."""
        a = float(np.clip(angle, 0.0, urdf.SPREAD_MAX))
        for j in self._spread:
            self._r.client.setJointMotorControl2(self._r.body, j, p.POSITION_CONTROL, targetPosition=a, force=20.0)

    @property
    def splay(self) -> float:
        """The open fingers' pre-shape, rad past straight (:meth:`set_splay`)."""
        return self._splay

    def set_splay(self, angle: float) -> None:
        """Pre-shape: the open fingers stand ``angle`` rad past straight, outwards (0 = straight).

        Applies from the next :meth:`open` (and to an open hand at once); the hand keeps it, so
        the object a splayed grasp took is let go to the same opening (opening to straight
        would push the fingers into a part wider than their straight gap).
        """
        self._splay = float(np.clip(angle, 0.0, urdf.SPLAY_MAX))
        if not self._closed:
            self._command(0.0)

    def _command(self, frac: float) -> None:
        c, r = self._r.client, self._r
        cfg = r.config
        f = cfg.finger_force * self._force_scale
        lo = -self._splay
        for jp, jd in zip(self._prox, self._dist, strict=True):
            c.setJointMotorControl2(r.body, jp, p.POSITION_CONTROL, targetPosition=lo + frac * (urdf.PROXIMAL_MAX - lo),
                                    force=f, maxVelocity=cfg.finger_speed)
            c.setJointMotorControl2(r.body, jd, p.POSITION_CONTROL,
                                    targetPosition=frac * urdf.PROXIMAL_MAX * urdf.DISTAL_RATIO, force=0.6 * f,
                                    maxVelocity=cfg.finger_speed * urdf.DISTAL_RATIO)

    def _hold_fingers(self) -> None:
        """Hold every finger joint where it stalled (the BarrettHand's clutch locks a stalled finger).

        Closing on regardless, the fingers squeeze the constrained object and the contact
        solver pushes it about in the hand (measured: a mug moved 9-14 mm / 5-9 deg between
        in-hand views).
        """
        c, r = self._r.client, self._r
        f = r.config.finger_force * self._force_scale
        for jp, jd in zip(self._prox, self._dist, strict=True):
            for j, force in ((jp, f), (jd, 0.6 * f)):
                c.setJointMotorControl2(r.body, j, p.POSITION_CONTROL, targetPosition=c.getJointState(r.body, j)[0],
                                        force=force)

    def _release(self) -> None:
        if self._constraint is not None:
            self._r.client.removeConstraint(self._constraint)
        self._constraint, self.held_body, self._slip_time, self._release_at = None, None, None, None

    def open(self) -> None:
        """Open the fingers; the object is let go without the fingers dragging it along.

        The grasp constraint holds the object against the fingers' contacts, and the closed
        fingers end up pressed into it (measured on a martini glass at the place: 270-680 N
        contact forces, the opening fingers stuck at their closed angle for 0.4 s, then
        dragging the glass 4-6 cm once free, so it fell over). A real hand opens off the
        surface it pressed on; here the fingers do not collide with the held object while they
        open (nor since the constraint was made), the constraint keeps the object where the arm
        put it until they are open (``release_hold_s`` at most), and collisions come back once
        each finger is clear of it.
        """
        if self._constraint is not None and self._release_at is None and self.held_body is not None:
            r = self._r
            self._release_at = r.time() + r.config.release_hold_s
            self._filter_fingers(self.held_body)   # already, since the constraint was made
        self._closed = False
        self._force_scale = 1.0
        self._command(0.0)

    def _filter_fingers(self, body: int) -> None:
        """Stop the finger links colliding with ``body`` (:meth:`_restore_collisions` undoes it)."""
        c, r = self._r.client, self._r
        for links in self._links:
            for link in links:
                if (body, link) not in self._unfiltered:
                    c.setCollisionFilterPair(r.body, body, link, -1, 0)
                    self._unfiltered.append((body, link))

    def _restore_collisions(self, force: bool = False) -> None:
        """Re-enable finger-object collisions for the fingers clear of the object (all if ``force``)."""
        c, r = self._r.client, self._r
        keep = []
        for body, link in self._unfiltered:
            if force or not c.getClosestPoints(r.body, body, 0.002, linkIndexA=link):
                c.setCollisionFilterPair(r.body, body, link, -1, 1)
            else:
                keep.append((body, link))
        self._unfiltered = keep

    def close(self) -> None:
        """Close until the fingers stall on something."""
        if self._release_at is not None:  # closing again before the last object was let go
            self._release()
        self._restore_collisions(force=True)
        self._closed = True
        self._force_scale = 1.0
        self._command(1.0)

    def is_closed(self) -> bool:
        """A close command is active."""
        return self._closed

    def finger_angles(self) -> tuple[float, float, float]:
        """Proximal angles of F1, F2, F3, rad."""
        st = self._r.client.getJointStates(self._r.body, self._prox)
        return (float(st[0][0]), float(st[1][0]), float(st[2][0]))

    def _touching(self) -> list[set[int]]:
        c, r = self._r.client, self._r
        held = self.held_body if self._constraint is not None else None
        out = []
        for links in self._links:
            bodies: set[int] = set()
            for link in links:
                for cp in c.getContactPoints(bodyA=r.body, linkIndexA=link):
                    if cp[2] != r.body:
                        bodies.add(int(cp[2]))
                # a held object no longer collides with the fingers (see update), so it makes no
                # contact points; the finger still presses on it, as its tactile pads would tell
                if held is not None and c.getClosestPoints(r.body, held, 0.003, linkIndexA=link):
                    bodies.add(held)
            out.append(bodies)
        return out

    def finger_contacts(self) -> tuple[bool, bool, bool]:
        """Per finger: touching something other than the robot."""
        t = self._touching()
        return (bool(t[0]), bool(t[1]), bool(t[2]))

    def state(self) -> HandState:
        """Angles, contacts, holding."""
        ang, con = self.finger_angles(), self.finger_contacts()
        # Like the real hand's encoders: closed fingers that stopped short of their limit have
        # something between them.  Requiring all three contacts at every instant made a firmly
        # held object "drop" whenever one finger's contact flickered in transit (measured: false
        # 'dropped' during place descents while the grasp constraint still held the object).
        stalled = sum(a < urdf.PROXIMAL_MAX - 0.05 for a in ang)
        holding = self._closed and stalled >= 2 and (any(con) or self._constraint is not None)
        st = self._r.client.getJointStates(self._r.body, self._dist)
        return HandState(self._closed, ang, con, holding, (float(st[0][0]), float(st[1][0]), float(st[2][0])))

    def grasped(self) -> bool:
        """Something is held, by finger sensing."""
        return self.state().holding

    def update(self) -> None:
        """Per-step: make the grasp constraint once all fingers touch one movable body; faults."""
        r = self._r
        c, f, t = r.client, r.faults, r.time()
        if self._release_at is not None:
            if t >= self._release_at or max(self.finger_angles()) < 0.1 - self._splay:   # open to the pre-shape
                self._release()
            return
        if self._unfiltered and self._constraint is None:
            self._restore_collisions()
        if self._constraint is not None:
            slip = self._slip_time is not None and t >= self._slip_time
            slip |= f.slip_at_time is not None and t >= f.slip_at_time
            if f.drop_at_time is not None and t >= f.drop_at_time:
                self._release()
                self._command(0.0)
                return
            if slip:
                self._release()
                self._force_scale = f.slip_force / max(r.config.finger_force, 1e-9)
                self._command(1.0)
            return
        if not (self._closed and r.config.grasp_constraint) or self._force_scale < 1.0:
            return
        common = set.intersection(*self._touching())
        common = {b for b in common if c.getDynamicsInfo(b, -1)[0] > 0}
        if not common:
            return
        b = min(common)
        ls = c.getLinkState(r.body, self._palm, computeForwardKinematics=True)
        w2palm = np.eye(4)
        w2palm[:3, :3], w2palm[:3, 3] = quat_to_matrix(ls[1]), ls[0]      # palm link's inertial frame
        pos, quat = c.getBasePositionAndOrientation(b)
        w2obj = np.eye(4)
        w2obj[:3, :3], w2obj[:3, 3] = quat_to_matrix(quat), pos
        rel = invert_transform(w2palm) @ w2obj
        self._constraint = int(c.createConstraint(r.body, self._palm, b, -1, p.JOINT_FIXED, [0, 0, 0],
                                                  rel[:3, 3].tolist(), [0, 0, 0],
                                                  parentFrameOrientation=matrix_to_quat(rel[:3, :3]).tolist()))
        # the finger contacts push the held object around while the wrist turns: at 300 N the
        # constraint gave way by 1-2 cm between in-hand views, at 5000 N by ~1 mm (no better above)
        c.changeConstraint(self._constraint, maxForce=5000.0)
        self._hold_fingers()
        # the constraint is the grasp from here: the finger links stop colliding with the held
        # object (held still, they stayed pressed into it and their contacts pushed it about in
        # the hand: a martini glass moved 6 mm / 3.5 deg between two in-hand views, and the
        # fused cloud of the five had a median error of 3.5 mm); they collide again once clear
        # of it after the constraint is gone (opened, slipped, dropped)
        self._filter_fingers(b)
        self.held_body = b
        if f.grasp_slip_prob > 0 and r.rng.random() < f.grasp_slip_prob:
            self._slip_time = t + f.slip_delay_s


class PolarKinect:
    """The Kinect on the pan/tilt head."""

    def __init__(self, robot: PolarRobot) -> None:
        self._r = robot
        J = robot.joints
        self._pan, self._tilt = J.joint["head_pan"], J.joint["head_tilt"]
        self._optical = J.link["kinect_optical_link"]
        self.sensor = Kinect(robot.client, config=robot.config.kinect, rng=np.random.default_rng(robot.config.seed + 2))
        self._target = (0.0, 0.5)
        self.set_pan_tilt(*self._target)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """Camera model of the frames."""
        return self.sensor.intrinsics

    def set_pan_tilt(self, pan: float, tilt: float) -> None:
        """Command the head, rad (tilt > 0 looks down)."""
        self._target = (float(np.clip(pan, -2.5, 2.5)), float(np.clip(tilt, -0.6, 1.3)))
        c, r = self._r.client, self._r
        for j, t in zip((self._pan, self._tilt), self._target, strict=True):
            c.setJointMotorControl2(r.body, j, p.POSITION_CONTROL, targetPosition=t, force=50.0, maxVelocity=2.0)

    def pan_tilt(self) -> tuple[float, float]:
        """Measured head angles."""
        st = self._r.client.getJointStates(self._r.body, [self._pan, self._tilt])
        return float(st[0][0]), float(st[1][0])

    def at_target(self, tol: float = 0.005) -> bool:
        """Head within ``tol`` rad of its command."""
        return bool(np.all(np.abs(np.subtract(self.pan_tilt(), self._target)) < tol))

    def look_at(self, world_point: FloatArray) -> None:
        """Point the optical axis at a point given in the believed world frame."""
        pb = invert_transform(self._r.base.odometry()) @ np.append(np.asarray(world_point, dtype=np.float64), 1.0)
        dx, dy = pb[0] - urdf.MAST_XY[0], pb[1] - urdf.MAST_XY[1]
        dz = pb[2] - (urdf.PAN_HEIGHT + urdf.TILT_ABOVE_PAN)
        self.set_pan_tilt(float(np.arctan2(dy, dx)), float(np.arctan2(-dz, np.hypot(dx, dy))))

    def base2camera(self) -> FloatArray:
        """(4, 4) exact optical frame on the base (joint encoders)."""
        return invert_transform(self._r.true_world2base()) @ self._r.true_world2link(self._optical)

    def capture(self) -> CameraFrame:
        """One frame from the current head pose."""
        r = self._r
        w2c = r.true_world2link(self._optical)
        b2c = invert_transform(r.true_world2base()) @ w2c
        drop = r.faults.sensor_dropout_prob > 0 and r.rng.random() < r.faults.sensor_dropout_prob
        return self.sensor.capture(w2c, r.base.odometry() @ b2c, b2c, r.time(), dropout=drop)


class PolarRobot:
    """The POLAR robot in a pybullet world.

    Args:
        client: physics client (the world's bodies live there too).
        world2base: (4, 4) initial TRUE base pose (only x, y, yaw are used); odometry starts there.
        config: robot settings.
        faults: fault plan (see :class:`FaultPlan`); replace with :meth:`set_faults`.
    """

    def __init__(self, client: BulletClient, world2base: FloatArray | None = None, config: PolarConfig | None = None,
                 faults: FaultPlan | None = None) -> None:
        self.client = client
        self.config = config if config is not None else PolarConfig()
        self.faults = faults if faults is not None else FaultPlan()
        self.rng = np.random.default_rng(self.config.seed)
        self.body = int(client.loadURDF(str(urdf.write_polar_urdf()), useFixedBase=True,
                                        flags=p.URDF_USE_INERTIA_FROM_FILE))
        self.joints = _Joints(client, self.body)
        self._base_link = self.joints.link["base_link"]
        self._hand_link = self.joints.link["bh_hand"]
        self._t = 0.0
        self._step_hooks: list[Callable[[], None]] = []
        x, y, yaw = _planar(np.eye(4) if world2base is None else np.asarray(world2base, dtype=np.float64))
        for name, v in (("base_x", x), ("base_y", y), ("base_yaw", yaw)):
            client.resetJointState(self.body, self.joints.joint[name], v, 0.0)
        for j in range(client.getNumJoints(self.body)):   # no default velocity motors anywhere
            client.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, targetVelocity=0.0, force=0.0)
        self.base = PolarBase(self)
        self.arm = PolarArm(self)
        self.arm.reset(HOME_Q)
        self.hand = BarrettHand(self)
        self.camera = PolarKinect(self)

    # --- clock ---------------------------------------------------------------------------
    def sim_step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps with the controllers and faults."""
        dt = self.client.timestep
        for _ in range(int(n)):
            self.base.update(dt)
            self.client.stepSimulation()
            self._t += dt
            self.hand.update()
            for hook in self._step_hooks:
                hook()

    def add_step_hook(self, hook: Callable[[], None]) -> None:
        """Call ``hook()`` after every physics step (world bookkeeping: :class:`~worlds.bullet.sleeping.RestKeeper`)."""
        self._step_hooks.append(hook)

    def time(self) -> float:
        """Simulation time, s."""
        return self._t

    def set_faults(self, faults: FaultPlan) -> None:
        """Replace the fault plan."""
        self.faults = faults

    def wait(self, max_s: float, arm: bool = True, head: bool = False, tol: float = 0.01) -> bool:
        """Step until the arm (and/or head) reaches its target or ``max_s`` passes; returns reached."""
        steps = int(max_s / self.client.timestep)
        for k in range(steps):
            if k % 6 == 0 and (not arm or self.arm.at_target(tol)) and (not head or self.camera.at_target()):
                return True
            self.sim_step()
        return (not arm or self.arm.at_target(tol)) and (not head or self.camera.at_target())

    # --- ground truth (labelling / scoring / tests only) ------------------------------------
    def true_world2link(self, link: int) -> FloatArray:
        """(4, 4) TRUE URDF frame of ``link`` in the world. GROUND TRUTH."""
        ls = self.client.getLinkState(self.body, link, computeForwardKinematics=True)
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = quat_to_matrix(ls[5]), ls[4]
        return T

    def true_world2base(self) -> FloatArray:
        """(4, 4) TRUE base pose. GROUND TRUTH."""
        return self.true_world2link(self._base_link)

    def true_world2hand(self) -> FloatArray:
        """(4, 4) TRUE palm frame. GROUND TRUTH."""
        return self.true_world2link(self._hand_link)

    # --- capture protocols ----------------------------------------------------------------
    def capture_area(self, world_point: FloatArray) -> CameraFrame:
        """Point the head at ``world_point`` (believed world frame), wait for it, capture."""
        self.camera.look_at(world_point)
        self.wait(2.0, arm=False, head=True)
        return self.camera.capture()

    def capture_held_object(self, n_views: int = 5, distance: float = 1.0, max_wait_s: float = 3.0) -> HeldObjectViews:
        """Present the held object ``distance`` in front of the camera and rotate it through ``n_views``.

        The palm axis is held horizontal, across the view, and each view turns the hand about
        it (joint 7 and IK), so the object shows its sides to the camera. Views whose pose has
        no IK solution are skipped.
        """
        b2c = self.camera.base2camera()
        pan = np.arctan2(0.0 - urdf.MAST_XY[1], 1.0)
        cam_xy = b2c[:2, 3]
        present = np.array([cam_xy[0] + distance * 0.9 * np.cos(pan), cam_xy[1] - 0.06, 1.15])
        frames: list[CameraFrame] = []
        hands: list[FloatArray] = []
        angles = np.linspace(-np.pi / 2, np.pi / 2, n_views) if n_views > 1 else np.zeros(1)
        R0 = np.column_stack([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])   # hand z along base +y
        q = self.arm.joint_positions()
        for a in angles:
            T = np.eye(4)
            T[:3, :3] = R0 @ rot_z(float(a))
            T[:3, 3] = present
            res = self.arm.ik(T, q)
            if not res.success:
                continue
            q = res.q
            self.arm.set_joint_targets(q)
            self.camera.look_at((self.base.odometry() @ np.append(present + [0, 0.06, 0], 1.0))[:3])
            self.wait(max_wait_s, arm=True, head=True, tol=0.005)
            frames.append(self.camera.capture())
            hands.append(self.base.odometry() @ self.arm.fk())
        return HeldObjectViews(tuple(frames), tuple(hands))
