"""The narrow robot interfaces that skills program against (no pybullet here).

Frames (all transforms are ``A2B`` = pose of frame B in frame A, see ``placer_core.geometry``):

- ``world``: the room, z up.
- ``base``: the mobile base, origin on the floor under the base centre, x forward, z up.
  The base moves in the plane (x, y, yaw). ``world2base`` from :meth:`Base.odometry` is an
  *estimate* (commanded motion integrated, plus whatever localisation wrote back with
  :meth:`Base.reset_odometry`); the true pose is simulator ground truth.
- ``shoulder``: WAM DH frame 0, fixed on the base (``base2shoulder``).
- ``flange``: WAM DH frame 7 (tool flange); ``hand``: the BarrettHand palm frame, z out of
  the palm along the fingers (the approach direction), x from finger F3 towards F1/F2.
- ``camera``: the Kinect optical frame, OpenCV convention (x right, y down, z forward).

Shapes: joint vectors are (7,) float64 radians; points (N, 3) metres; colours (N, 3) in [0, 1];
depth images (H, W) metres with 0 meaning "no return".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


# --- results -------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of the depth/RGB camera (registered, one camera model).

    A point (X, Y, Z) in the camera frame projects to pixel centre
    ``u = fx X / Z + cx``, ``v = fy Y / Z + cy`` (u = column, v = row, 0-based).
    """

    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5
    min_range: float = 0.8
    max_range: float = 3.5

    def scaled(self, factor: float) -> CameraIntrinsics:
        """The same camera at ``factor`` times the resolution (0.5 -> 320x240)."""
        w, h = int(round(self.width * factor)), int(round(self.height * factor))
        sx, sy = w / self.width, h / self.height
        return CameraIntrinsics(w, h, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                                (self.cy + 0.5) * sy - 0.5, self.min_range, self.max_range)

    def matrix(self) -> FloatArray:
        """The (3, 3) camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def unproject(self, depth: FloatArray, valid: NDArray[np.bool_]) -> tuple[IntArray, FloatArray]:
        """The valid pixels of a depth image as camera-frame points.

        Args:
            depth: (H, W) metres along the optical axis.
            valid: (H, W) which pixels to return.

        Returns:
            ``(idx, points)``: (N,) flat pixel indices ``v * W + u`` and (N, 3) camera-frame points.
        """
        idx = np.flatnonzero(np.asarray(valid).ravel())
        u, v = (idx % self.width).astype(np.float64), (idx // self.width).astype(np.float64)
        z = np.asarray(depth, dtype=np.float64).ravel()[idx]
        return idx.astype(np.int64), np.stack([(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z], axis=-1)


@dataclass(frozen=True, eq=False)
class CameraFrame:
    """One Kinect capture.

    Attributes:
        depth: (H, W) metres along the optical axis, noisy; 0 where no return (out of range,
            grazing angle, sensor dropout).
        rgb: (H, W, 3) uint8.
        points: (N, 3) world-frame points of the valid depth pixels, computed with
            ``world2camera`` (the robot's belief, see below).
        colors: (N, 3) float64 in [0, 1], the RGB of each point.
        pixel_index: (N,) flat index ``v * W + u`` of each point's pixel.
        world2camera: (4, 4) camera pose the robot *believes* (odometry estimate times the
            exact kinematic ``base2camera``); for a free-standing camera, its true pose.
        base2camera: (4, 4) exact camera pose on the base from the joint encoders (identity
            for a free-standing camera).
        intrinsics: the camera model.
        time: simulation time of the capture, s.
        gt_segmentation: (H, W) int64 pybullet body id per pixel (-1 = none). GROUND TRUTH:
            for labelling and scoring only, never an input to perception or decisions.
        gt_link_index: (H, W) int64 link index per pixel (-1 = base link). GROUND TRUTH.
        gt_world2camera: (4, 4) true camera pose. GROUND TRUTH.
    """

    depth: FloatArray
    rgb: NDArray[np.uint8]
    points: FloatArray
    colors: FloatArray
    pixel_index: IntArray
    world2camera: FloatArray
    base2camera: FloatArray
    intrinsics: CameraIntrinsics
    time: float
    gt_segmentation: IntArray = field(repr=False)
    gt_link_index: IntArray = field(repr=False)
    gt_world2camera: FloatArray = field(repr=False)

    def points_camera(self) -> FloatArray:
        """(N, 3) the valid points in the camera frame."""
        T = np.linalg.inv(self.world2camera)
        return self.points @ T[:3, :3].T + T[:3, 3]


@dataclass(frozen=True, eq=False)
class HeldObjectViews:
    """Captures of the object held in the hand from several wrist angles (the paper used 5).

    ``world2hand[i]`` is the hand pose at ``frames[i]`` in the same (believed) world frame as
    that frame's points, so ``inv(world2hand[i]) @ p`` brings every view into the hand frame.
    """

    frames: tuple[CameraFrame, ...]
    world2hand: tuple[FloatArray, ...]


@dataclass(frozen=True)
class HandState:
    """What the hand's own sensors report.

    Attributes:
        closed: a close command is active (the fingers were told to close).
        finger_angles: (3,) proximal joint angles of F1, F2, F3, rad (0 open, 2.44 fully closed).
        contacts: per finger (F1, F2, F3), whether any of its links touches something.
        holding: closed, every finger in contact and none fully closed (an object is in the
            hand, from the finger sensing alone).
        distal_angles: (3,) distal joint angles relative to the proximal links, rad, or None
            when the hand does not report them (then they are taken as coupled to the proximal
            ones; after the breakaway they are not, see
            :meth:`worlds.robot.arm_model.ArmModel.finger_frames`).
    """

    closed: bool
    finger_angles: tuple[float, float, float]
    contacts: tuple[bool, bool, bool]
    holding: bool
    distal_angles: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class IKResult:
    """Outcome of inverse kinematics.

    Attributes:
        q: (7,) joint vector (the best found, within the limits, even on failure).
        success: position and orientation errors within the tolerances.
        pos_err: metres.
        rot_err: radians.
        iterations: solver iterations used.
    """

    q: FloatArray
    success: bool
    pos_err: float
    rot_err: float
    iterations: int


# --- fault injection -------------------------------------------------------------------------


@dataclass(frozen=True)
class FaultPlan:
    """Faults the simulated robot injects, for testing the executive's failure handling.

    All default to "no fault". Times are simulation seconds (``Robot.time()``).

    Attributes:
        grasp_slip_prob: probability that a grasp, once made, slips ``slip_delay_s`` later
            (the grasp constraint is dropped and the grip force falls to ``slip_force``).
        slip_at_time: the held object slips at this time.
        slip_delay_s: delay from grasp to slip for ``grasp_slip_prob``.
        slip_force: finger force (N) left after a slip.
        drop_at_time: the hand lets go at this time (constraint dropped, fingers open).
        sensor_dropout_prob: probability that a capture returns no depth at all.
        odom_scale_error: odometry over-reports travelled distance by this fraction.
        odom_yaw_drift_per_m: extra odometry yaw error, rad per metre travelled.
        base_blocked_after_m: the base stalls after travelling this far in a motion segment
            (between two ``stop()``), as if the path were blocked; odometry keeps integrating.
    """

    grasp_slip_prob: float = 0.0
    slip_at_time: float | None = None
    slip_delay_s: float = 0.5
    slip_force: float = 0.3
    drop_at_time: float | None = None
    sensor_dropout_prob: float = 0.0
    odom_scale_error: float = 0.0
    odom_yaw_drift_per_m: float = 0.0
    base_blocked_after_m: float | None = None


# --- protocols -------------------------------------------------------------------------------


@runtime_checkable
class Base(Protocol):
    """The holonomic base, velocity controlled in its own frame."""

    def command_velocity(self, vx: float, vy: float, wz: float) -> None:
        """Hold a body-frame velocity (m/s, m/s, rad/s) until the next command or stop()."""
        ...

    def stop(self) -> None:
        """Zero the velocity and end the motion segment (the base settles where it is)."""
        ...

    def odometry(self) -> FloatArray:
        """(4, 4) estimated ``world2base`` (not ground truth)."""
        ...

    def reset_odometry(self, world2base: FloatArray) -> None:
        """Overwrite the estimate, e.g. with a localisation result."""
        ...

    def is_stalled(self) -> bool:
        """Commanded to move but not moving (blocked)."""
        ...


@runtime_checkable
class Arm(Protocol):
    """The 7-DOF WAM, position controlled."""

    @property
    def lower(self) -> FloatArray:
        """(7,) lower joint limits, rad."""
        ...

    @property
    def upper(self) -> FloatArray:
        """(7,) upper joint limits, rad."""
        ...

    @property
    def max_velocity(self) -> FloatArray:
        """(7,) joint speed limits, rad/s."""
        ...

    @property
    def base2shoulder(self) -> FloatArray:
        """(4, 4) pose of DH frame 0 on the base."""
        ...

    def joint_positions(self) -> FloatArray:
        """(7,) measured joint angles."""
        ...

    def set_joint_targets(self, q: FloatArray) -> None:
        """Command (7,) joint angles (clipped to the limits); the arm moves there over steps."""
        ...

    def at_target(self, tol: float = 0.01) -> bool:
        """Every joint within ``tol`` rad of its target and nearly still."""
        ...

    def fk(self, q: FloatArray | None = None) -> FloatArray:
        """(4, 4) ``base2hand`` at ``q`` (default: the measured angles)."""
        ...

    def ik(self, base2hand: FloatArray, q0: FloatArray | None = None) -> IKResult:
        """Joint angles that put the hand at ``base2hand`` (no collision checking)."""
        ...


@runtime_checkable
class Hand(Protocol):
    """The three-fingered BarrettHand."""

    def open(self) -> None:
        """Open the fingers (and let go of anything held)."""
        ...

    def close(self) -> None:
        """Close the fingers until they meet resistance."""
        ...

    def is_closed(self) -> bool:
        """A close command is active."""
        ...

    def state(self) -> HandState:
        """Finger angles and contact sensing."""
        ...

    def finger_contacts(self) -> tuple[bool, bool, bool]:
        """Per finger (F1, F2, F3): touching something."""
        ...

    def grasped(self) -> bool:
        """Something is held (finger sensing: all fingers in contact, none fully closed)."""
        ...


@runtime_checkable
class Camera(Protocol):
    """The Kinect on the pan/tilt mast head."""

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """The camera model of the frames captured."""
        ...

    def set_pan_tilt(self, pan: float, tilt: float) -> None:
        """Command the head (rad; tilt > 0 looks down)."""
        ...

    def at_target(self, tol: float = 0.005) -> bool:
        """The head is within ``tol`` rad of its commanded pan/tilt."""
        ...

    def look_at(self, world_point: FloatArray) -> None:
        """Command the head to point the optical axis at a (3,) point in the believed world frame."""
        ...

    def capture(self) -> CameraFrame:
        """One frame from the current head pose."""
        ...


@runtime_checkable
class Robot(Protocol):
    """The whole robot: parts, the clock, and the two capture protocols."""

    # Read-only members: skills use the parts but never replace them. As properties they are
    # covariant, so an implementation may expose its concrete classes (``PolarArm`` ...); plain
    # mutable attributes would be invariant and demand exactly ``Arm`` etc.

    @property
    def base(self) -> Base:
        """The mobile base."""
        ...

    @property
    def arm(self) -> Arm:
        """The arm."""
        ...

    @property
    def hand(self) -> Hand:
        """The hand."""
        ...

    @property
    def camera(self) -> Camera:
        """The head camera."""
        ...

    def sim_step(self, n: int = 1) -> None:
        """Advance the simulation ``n`` physics steps (controllers, faults included)."""
        ...

    def time(self) -> float:
        """Simulation time, s."""
        ...

    def capture_held_object(self, n_views: int = 5) -> HeldObjectViews:
        """Present the held object to the camera and capture it from ``n_views`` wrist angles."""
        ...

    def capture_area(self, world_point: FloatArray) -> CameraFrame:
        """Point the head at ``world_point`` (believed world frame) and capture one frame."""
        ...
