"""Typed results of the perception layer (frozen dataclasses, no exceptions for expected failures).

Every result carries a ``reason``: ``None`` when the step worked, else one of the strings of
:class:`Reason`.  Callers branch on ``result.ok`` or on the reason, never on exceptions: bad
*input* (wrong shapes, NaNs) still raises ``ValueError``; a scene that simply does not allow an
answer (too few points, nothing fits, ICP diverged) is a result.

Frames follow docs/dev/CONVENTIONS.md: ``A2B`` is the (4, 4) pose of frame B in frame A, so
``p_A = A2B @ p_B``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from placer_core.geometry import FloatArray


class Reason(StrEnum):
    """The fixed set of failure reasons (a ``str`` subclass: compare with plain strings too)."""

    TOO_FEW_POINTS = "too_few_points"
    """The input (or what is left after cropping/filtering) is too small to work with."""
    NO_MODEL_FITS = "no_model_fits"
    """No library model passed the fitness/rmse/coverage thresholds: treated as a new object."""
    NO_CANDIDATE = "no_candidate"
    """No library model has a compatible extent; registration was not even tried."""
    DIVERGED = "registration_diverged"
    """ICP ended with too low fitness or an implausibly large correction."""
    EMPTY_AREA = "empty_area"
    """The area's box holds (almost) no observed points."""
    NOT_FOUND = "not_found"
    """The expected object is not where it was planned (too few expected points observed)."""
    OCCLUDED = "occluded"
    """Something nearer the camera hides (most of) where the expected object would be seen."""


@dataclass(frozen=True)
class ObjectObservation:
    """A held object as perceived in the hand.

    Attributes:
        cloud: (N, 3) points in the HAND frame: the complete model cloud placed at ``hand2obj``
            when a model was accepted, else the fused raw (partial) cloud.
        colors: (N, 3) colours in [0, 1] (the model's when modelled, else the observed ones);
            zeros where unknown.
        hand2obj: (4, 4) pose of the object frame in the hand.  Modelled: the model's canonical
            frame.  Unmodelled: a frame at the centre of the cloud's hand-frame bounding box
            with the hand's orientation (identity rotation).
        model_id: the accepted library model, or None for a new (unmodelled) object.
        fitness: fraction of the partial (source) points with a model point within the inlier
            distance, of the best candidate (0 when none was tried).
        rmse: RMS distance of those inliers in metres (inf when none was tried).
        reason: None, ``no_model_fits``/``no_candidate`` (raw cloud kept), or ``too_few_points``.
    """

    cloud: FloatArray
    colors: FloatArray
    hand2obj: FloatArray
    model_id: str | None
    fitness: float
    rmse: float
    reason: str | None = None

    @property
    def ok(self) -> bool:
        """True when there is a usable cloud (modelled or not)."""
        return self.reason != Reason.TOO_FEW_POINTS

    @property
    def modelled(self) -> bool:
        """True when a library model was accepted."""
        return self.model_id is not None


@dataclass(frozen=True)
class AreaObservation:
    """A placing area as (re-)observed.

    Attributes:
        area_id: the caller's name for the area.
        cloud: (N, 3) observed points inside the area's box, in the AREA frame.
        world2area: (4, 4) pose of the area frame in the world (refined by ICP when an area
            model was supplied, else the given one).
        reason: None or ``empty_area``.
    """

    area_id: str
    cloud: FloatArray
    world2area: FloatArray
    reason: str | None = None

    @property
    def ok(self) -> bool:
        """True when the area holds observed points."""
        return self.reason is None


@dataclass(frozen=True)
class Localisation:
    """A corrected base pose.

    Attributes:
        world2base: (4, 4) estimated base pose in the world (the odometry guess when failed).
        fitness: fraction of scan points with a map point within the final ICP distance.
        rmse: RMS distance of those inliers in metres.
        covariance: (6, 6) pose covariance (rotation rx, ry, rz [rad] then translation x, y, z
            [m], open3d's order) from the ICP information matrix, or None.
        reason: None, ``too_few_points`` or ``registration_diverged``.
    """

    world2base: FloatArray
    fitness: float
    rmse: float
    covariance: FloatArray | None = None
    reason: str | None = None

    @property
    def ok(self) -> bool:
        """True when the pose was corrected."""
        return self.reason is None


def identity() -> FloatArray:
    """A fresh (4, 4) identity transform (avoids shared mutable defaults)."""
    return np.eye(4)
