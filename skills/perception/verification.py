"""Area re-observation: crop a view to an area's box and compare with what was planned.

:func:`observe_area` crops a world-frame cloud to the area's box (given in the area frame)
and returns an :class:`~skills.perception.results.AreaObservation` (cloud in the area frame).
:func:`compare_placement` checks an expected object cloud at its planned pose against the
observation: the fraction of expected points (optionally only those visible from the
camera) with an observed neighbour within ``tolerance``, and the ICP pose of the object.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike

from placer_core.geometry import (
    FloatArray,
    check_points,
    check_transform,
    invert_transform,
    rot_x,
    rot_y,
    transform_from,
    transform_points,
)
from skills.perception.clouds import nearest_distances, o3d_threads, to_o3d, with_normals
from skills.perception.results import AreaObservation, Reason
from skills.perception.synthetic import hidden_point_removal

_reg = o3d.pipelines.registration


@dataclass(frozen=True)
class PlacementCheck:
    """How well the observed area matches an object placed at its planned pose.

    Attributes:
        matched_fraction: fraction of expected (visible) points with an observed point within tolerance.
        world2obj_observed: (4, 4) object pose after ICP of the expected cloud to the observation.
        shift_m: translation between planned and observed pose (m).
        rot_deg: rotation between planned and observed pose (deg).
        icp_fitness: fraction of expected points within tolerance after ICP.
        reason: None, ``empty_area``, ``not_found`` or ``occluded`` (hidden from this view).
    """

    matched_fraction: float
    world2obj_observed: FloatArray
    shift_m: float
    rot_deg: float
    icp_fitness: float
    reason: str | None = None

    @property
    def ok(self) -> bool:
        """True when the object was found near its planned pose."""
        return self.reason is None


def crop_box(points_world: ArrayLike, world2box: ArrayLike, box_min: ArrayLike, box_max: ArrayLike) -> np.ndarray:
    """Boolean (N,) mask of world points (N, 3) inside a box given by min/max (3,) in the box frame."""
    P = transform_points(invert_transform(check_transform(world2box, "world2box")), check_points(points_world))
    return np.all((P >= np.asarray(box_min)) & (P <= np.asarray(box_max)), axis=1)


def observe_area(area_id: str, points_world: ArrayLike, world2area: ArrayLike, box_min: ArrayLike,
                 box_max: ArrayLike, min_points: int = 30) -> AreaObservation:
    """Crop a world-frame view (N, 3) to the area's box (min/max (3,), area frame)."""
    P = check_points(points_world, "points_world")
    T = check_transform(world2area, "world2area")
    inside = transform_points(invert_transform(T), P[crop_box(P, T, box_min, box_max)])
    return AreaObservation(area_id, inside, T, None if len(inside) >= min_points else Reason.EMPTY_AREA)


def _icp_starts(centre: FloatArray, tilt_deg: float = 25.0) -> list[FloatArray]:
    """ICP initial guesses (world corrections): none, then tilts about world x and y at ``centre``."""
    a = np.radians(tilt_deg)
    return [np.eye(4)] + [transform_from(R, centre - R @ centre)
                          for R in (rot_x(a), rot_x(-a), rot_y(a), rot_y(-a))]


def compare_placement(observed_world: ArrayLike, expected_obj: ArrayLike, world2obj_planned: ArrayLike,
                      tolerance: float = 0.01, viewpoint_world: ArrayLike | None = None,
                      min_fraction: float = 0.5, icp_distance: float = 0.03,
                      icp_gain: float = 0.1, plan_fraction: float = 0.8,
                      margin: Callable[[FloatArray], FloatArray] | None = None,
                      occlusion_tol: float = 0.02, min_visible: float = 0.2) -> PlacementCheck:
    """Compare an observed (cropped) area cloud with an object expected at its planned pose.

    Args:
        observed_world: (N, 3) observed points in/around the area, world frame.
        expected_obj: (M, 3) the object's cloud in its own frame (model or captured cloud).
        world2obj_planned: (4, 4) planned object pose.
        tolerance: neighbour distance (m) for a match.
        viewpoint_world: (3,) camera position; when given only expected points visible from
            it (hidden point removal) are counted.
        min_fraction: below this matched fraction (after ICP) the object is ``not_found``.
        icp_distance: ICP correspondence distance (m).
        icp_gain: fitness the ICP pose must add over a plan that explains ``plan_fraction``.
        plan_fraction: when the object at its planned pose already explains this fraction of
            what it should show, the ICP pose is taken only if it explains ``icp_gain`` more
            (fitness); below it, if it explains more at all; otherwise the object is where it
            was planned. One view
            of a bowl or glass fits as well tilted by 10-60 deg (measured: a bowl resting
            upright as planned "verified" 30-64 deg off in 8 of 20 robot trials), so the view
            has to contradict the plan before the plan is doubted.
        margin: ``(K, 3) world points -> (K,)`` how far beyond each point the view's depth
            lies (:func:`skills.perception.free_space.depth_margin` on the frame), None: no
            occlusion test. Given, the expected points something nearer hides (by more than
            ``occlusion_tol``) or the view says nothing of (NaN) are not counted: what is
            hidden is no evidence either way (measured in ``polar eval robot``: a glass hanging
            in the stemware holder, behind its ceiling from the head, "not found" in 20 of 20
            trials at 0.00 while it hung where planned).
        occlusion_tol: see ``margin``, m.
        min_visible: with ``margin``, fewer of the expected points left than this share of
            those the object alone would show: ``occluded`` (this view cannot judge).
    """
    obs = check_points(observed_world, "observed_world")
    T = check_transform(world2obj_planned, "world2obj_planned")
    M = check_points(expected_obj, "expected_obj")

    def own_view(world2obj: FloatArray) -> FloatArray:
        """The expected points the object at ``world2obj`` would show, alone in the room."""
        E = transform_points(world2obj, M)
        return E[hidden_point_removal(E, viewpoint_world)] if viewpoint_world is not None and len(E) >= 4 else E

    def unhidden(E: FloatArray) -> FloatArray:
        """Of the points ``E`` an object would show, those nothing nearer hides."""
        if margin is None or len(E) == 0:
            return E
        m = np.asarray(margin(E), dtype=np.float64)
        return E[np.isfinite(m) & (m >= -occlusion_tol)]

    def shown(world2obj: FloatArray) -> FloatArray:
        """The expected points the camera would see of the object at ``world2obj`` (nothing in front)."""
        return unhidden(own_view(world2obj))

    alone = own_view(T)
    E = unhidden(alone)
    if margin is not None and len(E) < min_visible * len(alone):
        return PlacementCheck(0.0, T, 0.0, 0.0, 0.0, Reason.OCCLUDED)
    if len(obs) < 10 or len(E) == 0:
        return PlacementCheck(0.0, T, 0.0, 0.0, 0.0, Reason.EMPTY_AREA)
    frac = float(np.mean(nearest_distances(E, obs) <= tolerance))
    D, fit = np.eye(4), frac  # world correction (observed = D @ planned) and its fitness
    keeps_plan = frac >= plan_fraction
    if not (keeps_plan and frac + icp_gain > 1.0):  # else no ICP fit could gain enough
        # the ICP pose is scored on what the object would show *there* (the plan's visible
        # points moved with it undercount a real tilt: a bowl 35 deg over scored 0.37, 0.44 so),
        # and taken where it explains icp_gain more than a plan that explains plan_fraction,
        # or, below that, where it is a finding itself (min_fraction; or the plan is none).
        # Measured in tidy-small seed 0: a book partly hidden by the retreating hand, ICP slid
        # off it, verify took that pose, found none of the view on the object there and
        # reported the placed book gone.
        need = frac + icp_gain if keeps_plan else min(frac, min_fraction)
        with o3d_threads(1):  # reproducible sums (see o3d_threads)
            tgt = with_normals(to_o3d(obs), 2.5 * tolerance)
            src = to_o3d(E)
            best: tuple[float, FloatArray] | None = None
            # from the plan first; when that pose is not taken, from the plan tilted 25 deg
            # each way about the object's centre. Why: a 35 deg tilt is outside ICP's basin
            # from the plan on some machines (measured: one converged 118 deg off on an AMD
            # EPYC where another machine found the tilt), so a real tilt went unreported
            for D0 in _icp_starts(T[:3, 3]):
                res = _reg.registration_icp(src, tgt, icp_distance, D0,
                                            _reg.TransformationEstimationPointToPlane(_reg.TukeyLoss(k=icp_distance)),
                                            _reg.ICPConvergenceCriteria(max_iteration=30))
                D_icp = np.asarray(res.transformation, dtype=np.float64)
                E_icp = shown(D_icp @ T)
                fit_icp = float(np.mean(nearest_distances(E_icp, obs) <= tolerance)) if len(E_icp) else 0.0
                if best is None or fit_icp > best[0]:
                    best = (fit_icp, D_icp)
                if fit_icp >= need:
                    break
        if best is not None and best[0] >= need:
            fit, D = best
    W = D @ T
    rot = float(np.degrees(np.arccos(np.clip((np.trace(D[:3, :3]) - 1) / 2, -1, 1))))
    shift = float(np.linalg.norm(W[:3, 3] - T[:3, 3]))
    reason = None if max(frac, fit) >= min_fraction else Reason.NOT_FOUND
    return PlacementCheck(frac, W, shift, rot, fit, reason)
