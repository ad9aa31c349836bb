"""Object capture: fuse the in-hand views of a held object into one hand-frame cloud.

Each view is a world-frame cloud with the known ``world2hand`` pose at capture time (from the
arm's forward kinematics).  Fusion maps every view into the HAND frame
(``p_hand = inv(world2hand) @ p_world``), keeps what lies within ``crop_radius`` of the hand
origin, removes the hand's own points (its geometry given as a :class:`~placer_core.shapes.Shape`
in the hand frame, inflated by ``hand_padding``, and/or spheres of ``link_radius`` around
finger-link points), then voxel-downsamples and removes statistical outliers.
:func:`capture_object` then hands the fused cloud to model completion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, check_points, check_transform, invert_transform, transform_points
from placer_core.shapes import Shape
from skills.perception.clouds import nearest_distances, statistical_inliers, voxel_down
from skills.perception.registration import ModelLibrary, complete_object
from skills.perception.results import ObjectObservation, Reason


class CaptureConfig(BaseModel):
    """Parameters of in-hand capture fusion (metres)."""

    model_config = ConfigDict(extra="forbid")

    crop_radius: float = 0.35
    hand_padding: float = 0.008
    link_radius: float = 0.02
    self_padding: float = 0.012
    voxel: float = 0.003
    outlier_neighbors: int = 20
    outlier_std_ratio: float = 2.0
    min_points: int = 60


@dataclass(frozen=True)
class HandGeometry:
    """What of the hand (and wrist) shows up in the views, in the HAND frame.

    Attributes:
        shape: union of boxes/cylinders/... (placer_core Shape) in the hand frame, or None.
        link_points: (K, 3) finger-link points in the hand frame (at the capture's finger
            configuration); points within the config's ``link_radius`` of one are removed.
    """

    shape: Shape | None = None
    link_points: FloatArray | None = None

    def mask(self, points_hand: FloatArray, padding: float, link_radius: float) -> np.ndarray:
        """Boolean (N,) mask of the hand-frame points (N, 3) that belong to the hand."""
        m = np.zeros(len(points_hand), dtype=bool)
        if self.shape is not None:
            for part in self.shape.parts:
                m |= part.contains(points_hand, margin=-padding)
        if self.link_points is not None and len(self.link_points):
            m |= nearest_distances(points_hand, self.link_points) <= link_radius
        return m


@dataclass(frozen=True)
class CaptureView:
    """One in-hand view.

    Attributes:
        points_world: (N, 3) observed points, world frame.
        world2hand: (4, 4) hand pose in the world when the view was taken.
        colors: (N, 3) colours in [0, 1] or None.
        robot_parts: the robot's own rigid parts at this view, ``(shape, hand2part)`` in the
            HAND frame (arm links, palm, finger links from the arm model at the view's joint
            angles); points inside one, padded by ``CaptureConfig.self_padding``, are removed
            (a robot self-filter: the wrist and forearm fill much of every in-hand view).
    """

    points_world: FloatArray
    world2hand: FloatArray
    colors: FloatArray | None = None
    robot_parts: tuple[tuple[Shape, FloatArray], ...] = ()

    def self_mask(self, points_hand: FloatArray, padding: float) -> np.ndarray:
        """Boolean (N,) mask of hand-frame points (N, 3) inside one of :attr:`robot_parts`."""
        m = np.zeros(len(points_hand), dtype=bool)
        for shape, hand2part in self.robot_parts:
            local = transform_points(invert_transform(hand2part), points_hand)
            for part in shape.parts:
                m |= part.contains(local, margin=-padding)
        return m


@dataclass(frozen=True)
class FusedCapture:
    """The fused in-hand cloud.

    Attributes:
        points: (M, 3) object points, hand frame.
        colors: (M, 3) colours (zeros where unknown).
        n_hand_removed: how many cropped points were removed as the hand's.
        reason: None or ``too_few_points``.
    """

    points: FloatArray
    colors: FloatArray
    n_hand_removed: int
    reason: str | None = None


def fuse_views(views: Sequence[CaptureView], hand: HandGeometry | None = None,
               config: CaptureConfig | None = None) -> FusedCapture:
    """Fuse in-hand views into one filtered hand-frame cloud.

    Args:
        views: the (typically 5) views with their world2hand poses.
        hand: the hand's geometry to remove (None removes nothing).
        config: fusion parameters.
    """
    cfg = config or CaptureConfig()
    pts, cols = [], []
    removed = 0
    for i, v in enumerate(views):
        P = check_points(v.points_world, f"capture view {i} points_world")
        T = check_transform(v.world2hand, f"capture view {i} world2hand")
        C = np.zeros_like(P) if v.colors is None else check_points(v.colors, f"capture view {i} colors")
        Ph = transform_points(invert_transform(T), P)
        keep = np.linalg.norm(Ph, axis=1) <= cfg.crop_radius
        if hand is not None:
            hm = hand.mask(Ph, cfg.hand_padding, cfg.link_radius)
            removed += int(np.sum(keep & hm))
            keep &= ~hm
        if v.robot_parts:
            sm = v.self_mask(Ph, cfg.self_padding)
            removed += int(np.sum(keep & sm))
            keep &= ~sm
        pts.append(Ph[keep])
        cols.append(C[keep])
    P = np.concatenate(pts) if pts else np.zeros((0, 3))
    C = np.concatenate(cols) if cols else np.zeros((0, 3))
    if len(P) < cfg.min_points:
        return FusedCapture(P, C, removed, Reason.TOO_FEW_POINTS)
    P, C = voxel_down(P, C, cfg.voxel)
    idx = statistical_inliers(P, cfg.outlier_neighbors, cfg.outlier_std_ratio)
    P, C = P[idx], C[idx]
    reason = Reason.TOO_FEW_POINTS if len(P) < cfg.min_points else None
    return FusedCapture(P, C, removed, reason)


def capture_object(views: Sequence[CaptureView], hand: HandGeometry | None, library: ModelLibrary | None,
                   config: CaptureConfig | None = None, method: str | None = None,
                   prior: tuple[str | None, ArrayLike] | None = None) -> ObjectObservation:
    """Fuse the in-hand views and complete the object with the best library model.

    Args:
        views: in-hand views (world-frame clouds + world2hand).
        hand: the hand's geometry to remove.
        library: object models, or None for the "without object models" mode.
        config: fusion parameters.
        method: global registration override ("fgr" or "ransac").
        prior: (model id or None, hand2obj) the grasp the robot believes it made (see
            :func:`~skills.perception.registration.complete_object`).

    Returns:
        an :class:`ObjectObservation` in the hand frame (see :func:`complete_object`).
    """
    fused = fuse_views(views, hand, config)
    if fused.reason is not None:
        return ObjectObservation(fused.points, fused.colors, np.eye(4), None, 0.0, float("inf"), fused.reason)
    return complete_object(fused.points, fused.colors, library, method=method, prior=prior)


def as_views(points_world: Sequence[ArrayLike], world2hands: Sequence[ArrayLike],
             colors: Sequence[ArrayLike | None] | None = None) -> list[CaptureView]:
    """Zip parallel lists of (N_i, 3) world clouds and (4, 4) hand poses into views."""
    cols = list(colors) if colors is not None else [None] * len(points_world)
    if not (len(points_world) == len(world2hands) == len(cols)):
        raise ValueError("capture.as_views: points_world, world2hands and colors differ in length")
    return [CaptureView(check_points(p), check_transform(T), None if c is None else check_points(c))
            for p, T, c in zip(points_world, world2hands, cols, strict=True)]
