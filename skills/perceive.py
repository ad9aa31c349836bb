"""The ``perceive_object`` skill (held object from 5 views) and single-view object/area perception.

:class:`PerceiveObjectSkill` presents the held object to the Kinect: the palm axis is held
horizontal across the view, ``present`` ahead of the mast, and each view turns the hand about
its approach axis (``-90 .. 90`` deg); the head looks at the object.  The arm is stepped
towards each view pose (bounded physics steps per tick), one frame is captured there, and the
views are fused in the HAND frame with the hand's own points removed
(:func:`skills.perception.capture.capture_object`), then completed against the model library
("with models") or kept raw (``library=None``, "without models").  No frame (sensor dropout),
or too few points with no prior belief of the grasp -> ``perception_failed``; too few points
of an object the fingers hide, with a prior -> success with that prior (``kept_prior``); the
hand holding nothing -> ``object_lost``.

:func:`estimate_object_pose` refines a believed object pose from one world-frame view (crop
around the belief, drop the support plane, keep the nearest cluster, ICP of the model cloud
from a few yaw hypotheses): what the grasp skill uses instead of ground truth.
:func:`observe_area_frame` crops a view to an area's box (an ``AreaObservation``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, check_points, invert_transform, rot_z, transform_points, yaw_of
from skills.base import FaultInjector, SkillBase
from skills.goals import PerceiveObjectGoal
from skills.perception.capture import CaptureConfig, CaptureView, HandGeometry, capture_object
from skills.perception.clouds import o3d_threads, to_o3d
from skills.perception.floor_colour import check_colours
from skills.perception.registration import ModelLibrary
from skills.perception.results import AreaObservation, ObjectObservation, Reason
from skills.perception.verification import observe_area
from skills.result import FailureReason, SkillResult
from worlds.robot import urdf
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import CameraFrame, Robot

_reg = o3d.pipelines.registration


def hand_geometry(finger_angles: tuple[float, float, float], spread: float = 0.0, n: int = 8,
                  distal_angles: tuple[float, float, float] | None = None) -> HandGeometry:
    """The BarrettHand's palm and fingers in the hand frame (for removing them from views).

    Args:
        finger_angles: proximal angles of F1, F2, F3 (rad); distal links follow at 1/3.
        spread: F1/F2 spread angle (rad).
        n: samples along each link.
        distal_angles: the distal joints' angles relative to the proximal links (None: coupled
            to them by the hand's ratio; after the breakaway they close further).
    """
    from placer_core.shapes import Shape, cylinder  # noqa: PLC0415

    palm = Shape((cylinder(urdf.PALM_RADIUS + 0.01, urdf.PALM_HEIGHT + 0.04,
                           at=(0.0, 0.0, -urdf.PALM_HEIGHT / 2 - 0.02)),))
    pts = []
    bases = [(urdf.FINGER_X, urdf.SPREAD_Y, 1.0), (urdf.FINGER_X, -urdf.SPREAD_Y, 1.0), (-urdf.FINGER_X, 0.0, -1.0)]
    dist = distal_angles if distal_angles is not None else tuple(urdf.DISTAL_RATIO * a for a in finger_angles)
    for (x0, y0, side), a, ad in zip(bases, finger_angles, dist, strict=True):
        d1 = np.array([-side * np.sin(a), 0.0, np.cos(a)])
        a2 = a + ad
        d2 = np.array([-side * np.sin(a2), 0.0, np.cos(a2)])
        o = np.array([x0, y0, 0.0])
        for t in np.linspace(0, urdf.PROXIMAL_LEN, n):
            pts.append(o + t * d1)
        k = o + urdf.PROXIMAL_LEN * d1
        for t in np.linspace(0, urdf.DISTAL_LEN, n):
            pts.append(k + t * d2)
    _ = spread
    return HandGeometry(shape=palm, link_points=np.array(pts))


class PerceiveConfig(BaseModel):
    """Held-object capture parameters.

    Attributes:
        present: (3,) presentation point in the BASE frame, m.
        max_steps_per_tick: physics steps per :meth:`step`.
        view_timeout_s: give a view up after this long without reaching its pose.
        settle_s: wait after reaching a view pose, s.
        physics_hz: physics steps per second.
        joint_tol: joint tolerance for "reached", rad.
        min_views: fewer captured views is a failure.
        capture: fusion parameters.
        keep_prior_when_hidden: when the views show too few of a held object's points and the
            goal or the grasp gives a prior (model, hand2obj), succeed with that prior
            (``kept_prior``) instead of failing ``perception_failed``.
    """

    model_config = ConfigDict(extra="forbid")
    present: tuple[float, float, float] = (0.73, -0.06, 1.15)
    max_steps_per_tick: int = 24
    view_timeout_s: float = 3.0
    settle_s: float = 0.2
    physics_hz: float = 240.0
    joint_tol: float = 0.01
    min_views: int = 3
    capture: CaptureConfig = CaptureConfig()
    keep_prior_when_hidden: bool = True


class PerceiveObjectSkill(SkillBase):
    """Capture the held object from several wrist angles and complete it (see the module docstring).

    Args:
        robot: the robot.
        library: object models, or None for the "without object models" mode.
        expected_model: ``object_id -> model id or None`` (what the executive believes it holds).
        expected_grasp: ``object_id -> hand2obj (4, 4) or None`` (the grasp it believes it made);
            the registration prior unless the goal gives one (with no ``expected_model``: an
            unrecognised cluster's grasp, whose z axis only is taken, see ``refine_from_prior``).
        config: parameters.
        injector: shared fault script.
        arm_model: the arm's geometry, for removing the arm itself from the views.

    SUCCESS data: ``observation`` (:class:`ObjectObservation`), ``hand2obj``, ``model_id``,
    ``matches_expected``, ``fitness``, ``rmse``, ``views``.
    """

    name = "perceive_object"
    goal_type = PerceiveObjectGoal

    def __init__(self, robot: Robot, library: ModelLibrary | None,
                 expected_model: Callable[[str], str | None] | None = None, config: PerceiveConfig | None = None,
                 injector: FaultInjector | None = None, arm_model: ArmModel | None = None,
                 expected_grasp: Callable[[str], FloatArray | None] | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.library = library
        self.expected_model = expected_model
        self.expected_grasp = expected_grasp
        self.config = config or PerceiveConfig()
        self.arm_model = arm_model if arm_model is not None else ArmModel()

    def _start(self, goal: PerceiveObjectGoal) -> None:
        cfg = self.config
        n = max(1, goal.views)
        angles = np.linspace(-np.pi / 2, np.pi / 2, n) if n > 1 else np.zeros(1)
        R0 = np.column_stack([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # hand z along base +y
        q = self.robot.arm.joint_positions()
        self._targets: list[FloatArray] = []
        for a in angles:
            T = np.eye(4)
            T[:3, :3] = R0 @ rot_z(float(a))
            T[:3, 3] = cfg.present
            res = self.robot.arm.ik(T, q)
            if res.success:
                q = res.q
                self._targets.append(q)
        self._k = 0
        self._phase = "move"
        self._t = 0.0
        self._views: list[CaptureView] = []
        self._angles: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._distal: tuple[float, float, float] | None = None

    def _step(self) -> SkillResult:
        r, cfg = self.robot, self.config
        if self._phase == "move":
            if self._k >= len(self._targets):
                return self._finish()
            r.arm.set_joint_targets(self._targets[self._k])
            look = r.base.odometry() @ np.append(np.asarray(cfg.present) + [0.0, 0.06, 0.0], 1.0)
            r.camera.look_at(look[:3])
            self._t, self._phase = 0.0, "wait"
            return SkillResult.running(f"view {self._k + 1}/{len(self._targets)}")
        # wait for the arm, then capture
        r.sim_step(cfg.max_steps_per_tick)
        self._t += cfg.max_steps_per_tick / cfg.physics_hz
        if not r.arm.at_target(cfg.joint_tol) and self._t < cfg.view_timeout_s:
            return SkillResult.running("moving the wrist")
        r.sim_step(int(cfg.settle_s * cfg.physics_hz))
        frame = r.camera.capture()
        if len(frame.points):
            # the arm's own geometry from link 3 on (the shoulder stays outside the crop radius)
            st = r.hand.state()
            # with the distal angles the hand reports: after the breakaway they are not a third
            # of the proximal ones, and the curled fingertips stayed in the plate's cloud
            parts = self.arm_model.parts_in_hand(r.arm.joint_positions(), st.finger_angles, first_link=3,
                                                 distal_angles=st.distal_angles)
            self._views.append(CaptureView(frame.points, r.base.odometry() @ r.arm.fk(), frame.colors, parts))
        self._angles, self._distal = r.hand.state().finger_angles, r.hand.state().distal_angles
        self._k += 1
        self._phase = "move"
        return SkillResult.running(f"captured {len(self._views)}")

    def _finish(self) -> SkillResult:
        if len(self._views) < self.config.min_views:
            return SkillResult.failure(FailureReason.PERCEPTION_FAILED, f"only {len(self._views)} views captured",
                                       views=len(self._views))
        g: PerceiveObjectGoal = self.goal
        prior: tuple[str | None, FloatArray] | None = (g.prior_model, g.prior_hand2obj) \
            if g.prior_model is not None and g.prior_hand2obj is not None else None
        if prior is None and self.expected_grasp is not None:
            # an unrecognised object's grasp is a prior too: its cluster rested z up (yaw free)
            pm = self.expected_model(g.object_id) if self.expected_model is not None else None
            ph = self.expected_grasp(g.object_id)
            prior = (pm, ph) if ph is not None else None
        if not self.robot.hand.state().holding:
            # the fingers hold nothing: the object fell before or while it was shown (a capture
            # of the empty hand is not a perception failure, and another look cannot mend it)
            return SkillResult.failure(FailureReason.OBJECT_LOST, "the hand holds nothing to perceive",
                                       views=len(self._views))
        obs = capture_object(self._views, hand_geometry(self._angles, distal_angles=self._distal), self.library,
                             self.config.capture, prior=prior)
        if not obs.ok:
            if obs.reason == Reason.TOO_FEW_POINTS and prior is not None and self.config.keep_prior_when_hidden:
                # held but hidden by the fingers (a USB stick under the palm): the views cannot say
                # more than the grasp already believes, so that belief stands (measured in
                # office-2 seed 0 at 5cd73a8: a held computer accessory, 6 captures of too few
                # points, was put back and given up "perception_failed")
                return SkillResult.success(f"capture failed ({obs.reason}): the grasp's belief kept",
                                           observation=None, hand2obj=prior[1], model_id=prior[0],
                                           matches_expected=True, kept_prior=True, views=len(self._views))
            return SkillResult.failure(FailureReason.PERCEPTION_FAILED, f"capture failed ({obs.reason})",
                                       views=len(self._views))
        expected = self.expected_model(self.goal.object_id) if self.expected_model is not None else None
        matches = True if expected is None or self.library is None or expected not in self.library.ids \
            else obs.model_id == expected
        return SkillResult.success(f"perceived {obs.model_id or 'a new object'}", observation=obs,
                                   hand2obj=obs.hand2obj, model_id=obs.model_id, matches_expected=matches,
                                   fitness=obs.fitness, rmse=obs.rmse, views=len(self._views))

    def _cancel(self) -> None:
        self.robot.arm.set_joint_targets(self.robot.arm.joint_positions())


# --- single-view perception -------------------------------------------------------------------


@dataclass(frozen=True)
class PoseEstimate:
    """A refined object pose from one view.

    Attributes:
        world2obj: (4, 4) estimated pose (the prior when ``ok`` is False).
        fitness: fraction of observed cluster points within 1 cm of the model at the pose.
        n_points: observed cluster size.
        ok: enough points and a good fit.
        centroid: (3,) world mean of the observed cluster, None when it is empty (a small
            object's few points, too few to fit, still say where it is).
    """

    world2obj: FloatArray
    fitness: float
    n_points: int
    ok: bool
    centroid: FloatArray | None = None


#: clusters of the close view whose centre is this near the believed one may be the object (m) ...
NEAR_XY = 0.08
#: ... and those this near the largest of them are parts of it (m)
STACKED_XY = 0.04
#: the support-plane cut's bounds (m): 8 mm is three sigmas of one frame's floor 0.65 m ahead
CUT_MIN, CUT_MAX = 0.004, 0.008


def crop_object(points_world: FloatArray, centre: FloatArray, radius: float = 0.2, height: float = 0.2,
                min_points: int = 40, colors: FloatArray | None = None, colour_tol: float = 0.1) -> FloatArray:
    """The points of the object near ``centre`` in a world-frame view.

    Crops a vertical cylinder (``radius``, +-``height`` around ``centre``), drops a horizontal
    support plane under the object (fitted below ``centre``; what is within three noise sigmas
    of it goes, ``CUT_MIN`` to ``CUT_MAX``, unless ``colors`` are given and the point's is more
    than ``colour_tol`` from the plane's: a pen lying on the floor is inside the cut), and keeps
    the largest cluster within ``NEAR_XY`` of ``centre`` (else the nearest) with the clusters
    stacked over it (their centres within ``STACKED_XY``).

    Args:
        points_world: (N, 3) the view, world frame.
        centre: (3,) believed object centre, world frame.
        radius: horizontal crop radius around it, m.
        height: vertical crop half-height, m.
        min_points: fewer points left at a step is nothing there.
        colors: (N, 3) RGB in [0, 1] of ``points_world``, or None.
        colour_tol: RGB distance from the support's colour beyond which a point in the cut stays.

    Returns:
        (K, 3) world-frame points (possibly fewer than ``min_points``: nothing there).
    """
    P = check_points(points_world, "points_world")
    RGB = None if colors is None else check_colours(colors, len(P), "crop_object colors")
    c = np.asarray(centre, dtype=np.float64)
    in_cyl = np.hypot(P[:, 0] - c[0], P[:, 1] - c[1]) <= radius   # the vertical cylinder
    C = P[in_cyl]
    in_h = (C[:, 2] > c[2] - height) & (C[:, 2] < c[2] + height)
    Q = C[in_h]
    CC = None if RGB is None else RGB[in_cyl]   # the cylinder's colours, as C
    QC = None if CC is None else CC[in_h]
    if len(Q) < min_points:
        return Q
    # drop a horizontal support plane under the object, fitted to the points below the believed
    # centre only: over all of them, a box's broad top was the best plane and the cut above it
    # took the whole box away (measured: a 33 x 21 x 12 cm box, 6 points left, object_lost);
    # 2 cm deeper than the crop, so a thin object's crop does not truncate the support's noise
    low = C[(C[:, 2] > c[2] - height - 0.02) & (C[:, 2] < c[2])]
    if len(low) > 3 * min_points:
        o3d.utility.random.seed(0)   # RANSAC: the same view gives the same crop (replay from a seed)
        with o3d_threads(1):         # and its threads race for the best plane (see o3d_threads)
            plane, idx = to_o3d(low).segment_plane(0.006, 3, 200)
        if abs(plane[2]) > 0.95 and len(idx) > 0.2 * len(low):
            # height above the plane itself, not above its height at the world origin: the fit
            # is tilted by noise (measured: 0.005 rad), which 1.3 m from the origin moved the
            # cut 6 mm into the floor and kept the floor around a mug (fitness 0.18, no refinement)
            n = np.asarray(plane[:3], dtype=np.float64) * np.sign(plane[2])
            n_len = float(np.linalg.norm(n))
            off = float(plane[3]) * np.sign(plane[2])
            # the cut follows the view's noise (three robust sigmas of the plane's inliers, 4 to
            # 8 mm), centred on them: an averaged close view (skills.perception.temporal) keeps
            # a pen lying on the floor, 8 mm tall, that one frame's 8 mm cut took away
            # (the noise is read in a 12 mm band either side: RANSAC's 6 mm inliers, or the
            # points below the centre, would truncate it)
            r = (C @ n + off) / n_len
            near = np.abs(r) < 0.012
            r = r[near]
            mid = float(np.median(r))
            sigma = 1.4826 * float(np.median(np.abs(r - mid)))
            above = (Q @ n + off) / n_len - mid
            keep = above > float(np.clip(3.0 * sigma, CUT_MIN, CUT_MAX))
            if CC is not None and QC is not None:
                # the support's own colour: its points in the band either side (objects are a
                # small part of the crop); points of another colour in the cut are the object's
                support = np.median(CC[near], axis=0)
                keep |= (np.abs(above) <= CUT_MAX) & (np.linalg.norm(QC - support, axis=1) > colour_tol)
            Q = Q[keep]
    if len(Q) < min_points:
        return Q
    labels = np.asarray(to_o3d(Q).cluster_dbscan(eps=0.02, min_points=8))
    if labels.max() >= 0:
        ks = range(int(labels.max()) + 1)
        xy = np.array([Q[labels == k].mean(axis=0)[:2] for k in ks])
        size = np.array([int(np.sum(labels == k)) for k in ks])
        d = np.linalg.norm(xy - c[:2], axis=1)
        # the largest cluster near the centre, not the nearest one: a toy's head or a glass's
        # foot, seen apart from the rest, was nearer (measured: 10 of 221 points kept, lost)
        near = d <= NEAR_XY
        best = int(np.argmax(np.where(near, size, -1))) if near.any() else int(np.argmin(d))
        # and the parts stacked over it (the glass's bowl over its foot, the stem unseen)
        keep = np.flatnonzero(np.linalg.norm(xy - xy[best], axis=1) <= STACKED_XY)
        Q = Q[np.isin(labels, keep)]
    return Q


def crop_whole_object(points_world: FloatArray, centre: FloatArray, radius: float, height: float,
                      max_radius: float = 0.6, step: float = 0.15, edge: float = 0.03, min_points: int = 40,
                      colors: FloatArray | None = None) -> FloatArray:
    """:func:`crop_object`, its cylinder widened (by ``step``, up to ``max_radius``) while the object reaches its wall.

    An object kept within ``edge`` of the cylinder's wall goes on beyond it: the crop cut it.
    Why: a garment 1.07 m long lying on the floor, re-detected from the close view in a 0.25 m
    cylinder, became a 0.25 x 0.24 m box; the arm stowed it over the base by that box and was
    blocked with the real one pressed on the base (a replay of apt-1 seed 0 at 9f88609:
    pybullet's contacts of clothes-05 with the base link, the believed box clear of it).

    Args:
        points_world: (N, 3) the view, world frame.
        centre: (3,) believed object centre, world frame.
        radius: the first crop radius, m.
        height: vertical crop half-height, m.
        max_radius: the widest crop, m.
        step: how much wider each next crop is, m.
        edge: points this close to the wall (horizontally) mean the object was cut, m.
        min_points: see :func:`crop_object`.
        colors: see :func:`crop_object`.

    Returns:
        (K, 3) world-frame points, as :func:`crop_object`.
    """
    c = np.asarray(centre, dtype=np.float64)
    r = float(radius)
    while True:
        Q = crop_object(points_world, c, r, height, min_points, colors=colors)
        if len(Q) < min_points or r >= max_radius:
            return Q
        if float(np.max(np.hypot(Q[:, 0] - c[0], Q[:, 1] - c[1]))) < r - edge:
            return Q
        r = min(float(max_radius), r + step)


def estimate_object_pose(points_world: FloatArray, prior_world2obj: FloatArray, model_points: FloatArray,
                         radius: float = 0.2, min_points: int = 40, min_fitness: float = 0.6,
                         yaw_hypotheses: int = 4, colors: FloatArray | None = None,
                         planar_below: float = 0.0) -> PoseEstimate:
    """Refine a believed object pose from a world-frame view.

    Args:
        points_world: (N, 3) the view, world frame (believed).
        prior_world2obj: (4, 4) believed object pose (e.g. from scene segmentation).
        model_points: (M, 3) the object's model cloud in its canonical frame.
        radius: horizontal crop radius around the prior, m.
        min_points: fewer observed points is a failure.
        min_fitness: worse fits are failures.
        yaw_hypotheses: initial yaws about the world z tried around the prior.
        colors: (N, 3) RGB in [0, 1] of the view's points, or None (see :func:`crop_object`).
        planar_below: an object lower than this (m) at the prior rests on its support, so only
            its x, y and yaw are refined: each registration is projected onto the prior's height
            and tilt, and its fitness is that of the projected pose (0: never). A view of a thin
            object's top registered the box around it by its bottom face (the box sunk 1-2.4 cm
            into the floor), and a grasp tuned to the millimetre above the support closed over it.
    """
    P = check_points(points_world, "points_world")
    prior = np.asarray(prior_world2obj, dtype=np.float64)
    M = check_points(model_points, "model_points")
    h = float(np.ptp(transform_points(prior, M)[:, 2])) if len(M) else 0.2
    planar = h < planar_below
    c = prior[:3, 3]
    Q = crop_object(P, c, radius, h, min_points, colors=colors)
    if len(Q) < min_points:
        return PoseEstimate(prior, 0.0, len(Q), False, Q.mean(axis=0) if len(Q) else None)
    src = to_o3d(Q)
    out: PoseEstimate | None = None
    shift = np.eye(4)
    shift[:2, 3] = Q.mean(axis=0)[:2] - c[:2]
    for k in range(max(1, yaw_hypotheses)):
        init = prior.copy()
        init[:3, :3] = rot_z(2 * np.pi * k / max(1, yaw_hypotheses)) @ prior[:3, :3]
        init = shift @ init
        dst = to_o3d(transform_points(init, M))
        T = np.eye(4)
        for d in (0.04, 0.015, 0.006):
            res = _reg.registration_icp(src, dst, d, T, _reg.TransformationEstimationPointToPoint(),
                                        _reg.ICPConvergenceCriteria(max_iteration=30))
            T = np.asarray(res.transformation, dtype=np.float64)
        est = invert_transform(T) @ init  # observed = inv(T) @ model-at-init
        if planar:
            est = _onto_prior_plane(est, prior)
            fit = float(_reg.evaluate_registration(src, to_o3d(transform_points(est, M)), 0.01, np.eye(4)).fitness)
        else:
            fit = float(_reg.evaluate_registration(src, dst, 0.01, T).fitness)
        if out is None or fit > out.fitness:
            out = PoseEstimate(est, fit, len(Q), fit >= min_fitness, Q.mean(axis=0))
    assert out is not None
    return out


def _onto_prior_plane(world2obj: FloatArray, prior: FloatArray) -> FloatArray:
    """(4, 4) ``world2obj`` with the prior's height and tilt: its x, y and its turn about world z kept."""
    D = world2obj[:3, :3] @ prior[:3, :3].T   # the refinement's rotation, world frame
    out = prior.copy()
    out[:3, :3] = rot_z(yaw_of(D)) @ prior[:3, :3]
    out[:2, 3] = world2obj[:2, 3]
    return out


def observe_area_frame(frame: CameraFrame, area_id: str, world2area: FloatArray, box_min: FloatArray,
                       box_max: FloatArray, min_points: int = 30) -> AreaObservation:
    """Crop one captured frame to an area's box (area frame min/max (3,)) -> AreaObservation."""
    return observe_area(area_id, frame.points, world2area, box_min, box_max, min_points)


__all__ = ["PerceiveConfig", "PerceiveObjectSkill", "PoseEstimate", "ObjectObservation", "crop_object",
           "crop_whole_object", "estimate_object_pose", "hand_geometry", "observe_area_frame"]
