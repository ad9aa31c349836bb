"""The paper's three heuristic baselines (Section "Baseline Methods"), as candidate scorers.

Each baseline maps plain per-candidate arrays to scores (higher = better) that the metrics in
:mod:`placer_core.learning.metrics` rank. Inputs are robot- and simulator-independent; they are
computed from the candidate pose and the area's point cloud by the caller:

- ``up_angle`` (n,) radians in [0, pi]: angle between the object's *pre-defined upright* axis
  (the canonical object frame's +Z, see ``../shared/labels/README.md``) at the candidate
  orientation and the world up axis (``placer_core.geometry.axis_angle_to_up``).
- ``flatness`` (n,) in [0, 1]: how flat the area's support surface is under the candidate's
  placing point (e.g. 1 - the normalised residual of a plane fit to the area points below the
  object's footprint; 1 = perfectly flat and horizontal).
- ``height`` (n,) metres: height of the candidate's placing point, i.e. the z of the placed
  object's lowest point, in the area frame (any frame whose z is up works: only the order counts).

Every baseline breaks ties with a seeded uniform draw, which is what "pick a random one among
the equally good" means, so metrics with pessimistic tie-breaking are not biased against them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["chance_scores", "flat_upright_scores", "lowest_point_scores"]


def _rng(random_state: int | np.random.Generator | None) -> np.random.Generator:
    return random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(random_state)


def _vector(name: str, x: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise ValueError(f"baselines: {name} must be 1-D, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"baselines: {name} must be finite")
    return a


def _with_ties_broken(primary: NDArray[np.float64], rng: np.random.Generator) -> NDArray[np.float64]:
    """Scores with the order of ``primary`` and random order within its ties, in [0, n_levels)."""
    _, level = np.unique(primary, return_inverse=True)
    return level.astype(np.float64) + rng.uniform(0.0, 0.999, size=primary.size)


def chance_scores(n: int, random_state: int | np.random.Generator | None = None) -> NDArray[np.float64]:
    """Chance: uniform random scores (the paper samples a random collision-free placement).

    Args:
        n: number of candidates (already collision-free).
        random_state: seed or generator.

    Returns:
        (n,) scores in [0, 1).
    """
    if n < 0:
        raise ValueError(f"baselines: n must be >= 0, got {n}")
    return _rng(random_state).uniform(0.0, 1.0, size=n)


def flat_upright_scores(
    up_angle: ArrayLike,
    flatness: ArrayLike,
    flat_threshold: float = 0.9,
    upright_tolerance: float = np.deg2rad(10.0),
    random_state: int | np.random.Generator | None = None,
) -> NDArray[np.float64]:
    """Flat-surface-upright rule: upright placements on a flat surface first, else random.

    The paper places the object "with pre-defined upright orientation" on a detected flat
    surface and picks a random placement "when no flat surface can be found". As a ranking:

    1. candidates on a flat spot (``flatness >= flat_threshold``) and upright
       (``up_angle <= upright_tolerance``), randomly ordered among themselves;
    2. other candidates on a flat spot, by increasing ``up_angle`` (closest to upright first);
    3. candidates not on a flat spot, in random order.

    If no candidate is on a flat spot, the ranking is entirely random (the paper's fallback).

    Args:
        up_angle: (n,) radians, angle between the object's upright axis and world up.
        flatness: (n,) in [0, 1], flatness of the support under the placing point.
        flat_threshold: flatness at or above which a spot counts as flat.
        upright_tolerance: radians within which a candidate counts as upright.
        random_state: seed or generator for the random parts.

    Returns:
        (n,) scores.
    """
    ang = _vector("up_angle", up_angle)
    flat = _vector("flatness", flatness)
    if ang.shape != flat.shape:
        raise ValueError(f"baselines: up_angle {ang.shape} and flatness {flat.shape} differ in shape")
    rng = _rng(random_state)
    is_flat = flat >= flat_threshold
    upright = ang <= upright_tolerance
    primary = np.zeros(ang.size)
    # Levels: non-flat 0; flat & tilted in (1, 2] growing as the tilt shrinks; flat & upright 3.
    primary[is_flat] = 1.0 + (np.pi - np.clip(ang[is_flat], 0.0, np.pi)) / np.pi
    primary[is_flat & upright] = 3.0
    return _with_ties_broken(primary, rng)


def lowest_point_scores(
    height: ArrayLike, random_state: int | np.random.Generator | None = None
) -> NDArray[np.float64]:
    """Lowest placing point rule: the lower the placing point, the better (ties random).

    Args:
        height: (n,) metres, height of each candidate's placing point (the placed object's
            lowest point) in a z-up frame.
        random_state: seed or generator for tie-breaking.

    Returns:
        (n,) scores, ordered like ``-height``.
    """
    h = _vector("height", height)
    return _with_ties_broken(-h, _rng(random_state))
