"""Recognising an object from the grasp's close view: which clouds to register, which fit to believe.

The grasp skill looks at the object from about 0.65 m before it chooses a grasp, and the
registry's ``recognise`` callback registers what it sees against the model library
(:mod:`skills.registry`). Two rules here, both measured on office-1's floor objects (the
bench's navigate approach, seed 0, the Kinect at half resolution):

- **The close view alone first**, when it has ``close_min_points``: the survey's cluster of a
  small object, seen from 1-3 m, is bloated by noise and mixed pixels (a 10.8 x 6 x 4.4 cm
  mouse: 10 x 7.6 x 7.3 cm; fused with the close view, 12.5 x 8.2 x 7.3 cm), so its
  registration ranks look-alikes first and the right model often not at all (the extent
  prefilter kept it for none of 8 objects). From the close view alone the right model came
  first for 4 of 5 objects with 100 points or more (the fifth second, a pad behind book-02).
  Fewer points (a sliver past the arm), and the fused cloud, then the cluster alone, are tried
  as before.
- **No fit the camera sees through** (:mod:`skills.perception.free_space`): a fit whose model
  covers pixels where the close frame's depth lies beyond it, more than ``max_seen_through``
  of them, is not believed; among the believed fits within ``fitness_tie`` of the best, the
  least seen through is taken. A wrong model makes the grasp skill grasp a shape that is not
  there: in office-1 seed 0 at 4b6f062 a mouse taken for toy-05, a drive for book-01 and a
  webcam for toy-06 were each given up ``no_grasp``, while the grasp of their observed box
  lifted all three (polar bench grasp --modes kinect).
- **No fit that sinks into its support or floats over it**: an object found resting on a
  known support (the floor) rests on it, so a fit whose model's lowest point lies more than
  ``support_tol`` above or below the support's height is not believed
  (:func:`support_gap`). Measured with polar bench grasp --modes recognise at 377acd0 (all 91
  models, one trial each): the accepted fits of the right model lay within 5 mm of the
  floor for 66 of 68 (the other two 5.4 mm, a mug, and 20 mm, a toy's second fit), those of
  other models within 10 mm for 115 of 177. The wrong picks grasped at their fit and lost
  sank 28-35 mm into the floor (a spoon taken for a lying bottle, two forks for a
  flashlight), as in office-1 seed 0 (a highlighter's fit as a bottle 25 mm under the floor,
  a USB dongle's 15 mm, a stapler's as a hat 89 mm, a book's as a glove 15 mm over it: each
  missed or slipped).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform, transform_points
from skills.perceive import crop_whole_object
from skills.perception.clouds import nearest_distances, tight_extents
from skills.perception.free_space import FreeSpace, free_space
from skills.perception.registration import Candidate, ModelLibrary, register_candidates, unmodelled_pose
from skills.perception.results import ObjectObservation, Reason
from skills.perception.self_filter import robot_points_mask
from worlds.robot.interface import CameraFrame, Robot

#: the object's crop in the close view: a vertical cylinder this wide (m) and +- this high (m)
#: around its believed centre (:func:`skills.perceive.crop_object`)
CROP_RADIUS, CROP_HEIGHT = 0.25, 0.3
#: an object reaching the crop's wall is cropped again, wider, up to this radius (m):
#: :func:`skills.perceive.crop_whole_object` (the library's longest, a garment, is 1.07 m)
MAX_CROP_RADIUS = 0.6


class CloseRecognitionConfig(BaseModel):
    """Parameters of the close-range recognition (see the module docstring)."""

    model_config = ConfigDict(extra="forbid")
    #: the close view is registered alone when it has this many object points
    close_min_points: int = 80
    #: measured depth this far beyond the model's surface is seen through it, m
    free_space_tol: float = 0.01
    #: a fit whose model is seen through on more than this fraction of its pixels is not believed
    max_seen_through: float = 0.15
    #: believed fits within this fitness of the best are told apart by how little is seen through
    fitness_tie: float = 0.02
    #: a fit whose model's lowest point lies farther than this (m) from the known support is not believed
    support_tol: float = 0.01


def close_view_points(robot: Robot, view: FloatArray, colors: FloatArray, centre: FloatArray, self_margin: float,
                      known: FloatArray | None = None, known_tol: float = 0.02
                      ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The object's points in a close view (N, 3, world, with (N, 3) colours) around ``centre`` (3,).

    The robot's own arm and hand (``self_margin``) go first, then what lies within ``known_tol``
    of the ``known`` (M, 3) points (the furniture, the other objects), then the crop (widened
    while the object reaches its wall, :func:`skills.perceive.crop_whole_object`); the
    colours keep a thin object lying on the floor, which the support's cut would take.

    Returns:
        ``(points, view, colors)``: the object's points, and the view and its colours less the
        robot and the known points.
    """
    if len(view):
        mine = robot_points_mask(view, robot.base.odometry(), robot.arm.joint_positions(),
                                 robot.hand.state().finger_angles, margin=self_margin)
        view, colors = view[~mine], colors[~mine]
    if known is not None and len(view) and len(known):
        away = nearest_distances(view, known) > known_tol
        view, colors = view[away], colors[away]
    return crop_whole_object(view, centre, CROP_RADIUS, CROP_HEIGHT, MAX_CROP_RADIUS, colors=colors), view, colors


def seen_through(frame: CameraFrame, library: ModelLibrary, c: Candidate, tol: float) -> FreeSpace:
    """The free-space test of candidate ``c`` (its ``obj2hand`` maps the world into its model frame) in ``frame``."""
    world2obj = invert_transform(c.obj2hand)
    surface = transform_points(world2obj, library.prepared(c.model_id).points)
    camera2obj = invert_transform(np.asarray(frame.world2camera, dtype=np.float64)) @ world2obj
    centre_depth = None
    if library.has_shape(c.model_id):   # the model's own surface along each pixel's centre ray
        def centre_depth(rays: FloatArray) -> FloatArray:
            return library.ray_depth(c.model_id, camera2obj, rays)
    return free_space(frame.depth, frame.intrinsics, frame.world2camera, surface, tol, centre_depth)


def support_gap(library: ModelLibrary, c: Candidate, support_z: float) -> float:
    """Height (m) of candidate ``c``'s model's lowest point over ``support_z`` (negative: sunk into it).

    ``c.obj2hand`` maps the world into the model frame (the world is the "hand" frame here).
    """
    lowest = transform_points(invert_transform(c.obj2hand), library.prepared(c.model_id).points)[:, 2].min()
    return float(lowest) - float(support_z)


def recognise_excluding(points: FloatArray, library: ModelLibrary, rejected: set[str],
                        admit: Callable[[Candidate], float] | None = None, fitness_tie: float = 0.02,
                        max_seen_through: float = 1.0, rests: Callable[[Candidate], bool] | None = None
                        ) -> ObjectObservation:
    """The library model that fits ``points`` (N, 3, world; the world is the "hand" frame here), ``rejected`` left out.

    Args:
        points: the object's points.
        library: the model library.
        rejected: model ids not to consider (doubted after a failed grasp).
        admit: candidate -> the fraction of its model seen through (None: no free-space test).
        fitness_tie: accepted fits within this of the best accepted one are contenders.
        max_seen_through: contenders seen through more than this are dropped.
        rests: candidate -> whether its model rests on the known support (None: no test);
            those that do not are dropped with the fits that fail the registration's thresholds.

    Returns:
        the observation (model cloud and pose in the world) of the best contender, or the raw
        points with ``model_id`` None and reason ``too_few_points`` / ``no_model_fits``.
    """
    C = np.zeros_like(points)
    if len(points) < library.config.min_points:
        return ObjectObservation(points, C, unmodelled_pose(points), None, 0.0, float("inf"), Reason.TOO_FEW_POINTS)
    ids = [m for m in library.candidates(tight_extents(points)) if m not in rejected]
    cands = register_candidates(points, library, ids) if ids else []
    accepted = [c for c in cands if c.accepted(library.config) and (rests is None or rests(c))]
    best: Candidate | None = None
    if accepted and admit is None:
        best = accepted[0]
    elif accepted and admit is not None:
        scored = [(c, admit(c)) for c in accepted]
        believed = [(c, f) for c, f in scored if f <= max_seen_through]
        if believed:
            top = max(c.fitness for c, _ in believed)
            # the ranking's order among the contenders' equal seen-through fractions (min is stable)
            best = min(((c, f) for c, f in believed if c.fitness >= top - fitness_tie), key=lambda cf: cf[1])[0]
    if best is None:
        return ObjectObservation(points, C, unmodelled_pose(points), None, cands[0].fitness if cands else 0.0,
                                 float("inf"), Reason.NO_MODEL_FITS)
    m = library.prepared(best.model_id)
    w2o = invert_transform(best.obj2hand)
    return ObjectObservation(transform_points(w2o, m.points), m.colors.copy(), w2o, best.model_id, best.fitness,
                             best.rmse, None)


def clouds_to_try(close: FloatArray, cluster: FloatArray | None, moved: bool,
                  close_min_points: int) -> list[FloatArray]:
    """The clouds (N, 3, world) registered in turn: the close view alone, if big enough; fused; the cluster.

    ``moved``: the object was re-detected from this view (its cluster is stale): the view alone.
    """
    if moved or cluster is None or not len(cluster):
        return [close]
    tries = [close] if len(close) >= close_min_points else []
    if len(close):
        tries.append(np.vstack([close, cluster]))
    tries.append(np.asarray(cluster))
    return tries


def recognise_close(close: FloatArray, cluster: FloatArray | None, moved: bool, library: ModelLibrary,
                    rejected: set[str], frame: CameraFrame | None,
                    cfg: CloseRecognitionConfig | None = None, support_z: float | None = None
                    ) -> tuple[ObjectObservation | None, FloatArray]:
    """Register the clouds of :func:`clouds_to_try` in turn until one gives a believed model.

    Args:
        close: (N, 3) the object's points in the close view, world frame.
        cluster: (M, 3) its survey cluster, or None.
        moved: re-detected from this view (the cluster is stale).
        library: the model library.
        rejected: model ids doubted on this object.
        frame: the close view's frame, for the free-space test (None: no test).
        cfg: parameters.
        support_z: the world height of the surface the object rests on, when known (the
            floor: 0): fits whose model is not within ``support_tol`` of it are not believed.

    Returns:
        ``(observation, points)``: the last registration's observation (None when no cloud had
        40 points) and the cloud it registered.
    """
    rc = cfg or CloseRecognitionConfig()
    admit = None if frame is None else (lambda c: seen_through(frame, library, c, rc.free_space_tol).fraction)
    rests = None if support_z is None else (
        lambda c: abs(support_gap(library, c, support_z)) <= rc.support_tol)
    obs, pts = None, close
    for cand in clouds_to_try(close, cluster, moved, rc.close_min_points):
        if len(cand) < 40:
            continue
        pts = cand
        obs = recognise_excluding(pts, library, rejected, admit, rc.fitness_tie, rc.max_seen_through, rests)
        if obs.model_id is not None:
            break
    return obs, pts


__all__ = ["CROP_HEIGHT", "CROP_RADIUS", "CloseRecognitionConfig", "close_view_points", "clouds_to_try",
           "recognise_close", "recognise_excluding", "seen_through", "support_gap"]
