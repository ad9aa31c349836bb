"""Thin objects on the floor, told apart from it by their colour.

A pen, a ruler or a USB stick lying on the floor is 3-12 mm tall: inside the segmentation's
floor band at the ranges a survey sees it from, so geometry alone takes it for floor
(measured in office-1 seed 0 at 76652a5: 7 of 29 objects, five pens or pencils, an eraser and
a USB stick, were never seen by the survey; the Kinect at 1.8 m from stationery-01, a 1 cm
pen, gave points at most 8 mm over the floor, the floor's own noise there; four averaged
frames did no better). Their colour tells them apart: the floor's is the same over a cell of
floor, and the pen's is another (0.24 from it in RGB, floor 0.0 at its 90th percentile).

:func:`floor_colour_clusters` takes the points of the floor band whose colour is more than
``tol`` from their cell's floor colour (the cell's median: the loose objects cover a small
part of a cell) and clusters them; the caller decides which clusters are objects (not the
foot of a wall, not part of an area). World frame, +Z up, the floor at z = 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from placer_core.geometry import FloatArray, check_points
from skills.perception.clouds import to_o3d

IntArray = NDArray[np.int64]


class FloorColourConfig(BaseModel):
    """How a point of the floor band is found not to be floor by its colour.

    Attributes:
        tol: RGB distance (channels in [0, 1]) from the cell's floor colour beyond which a
            point is not floor; 0 turns the test off.
        cell: side of the square cells the floor colour is taken over, m (the lighting and a
            floor's pattern change slowly).
        min_cell_points: a cell with fewer band points takes the whole band's colour.
        cluster_eps: DBSCAN radius of the clustering of the odd-coloured points, m.
        cluster_min_points: DBSCAN's core-point count.
        min_points: points a cluster needs to be offered as an object.
    """

    model_config = ConfigDict(extra="forbid")
    tol: float = Field(default=0.1, ge=0)
    cell: float = Field(default=0.5, gt=0)
    min_cell_points: int = Field(default=50, ge=1)
    cluster_eps: float = Field(default=0.02, gt=0)
    cluster_min_points: int = Field(default=5, ge=1)
    min_points: int = Field(default=30, ge=1)


def check_colours(colors: ArrayLike, n: int, name: str = "colors") -> FloatArray:
    """``colors`` as an (n, 3) float array of RGB in [0, 1]; ValueError saying what was expected."""
    C = np.asarray(colors, dtype=np.float64)
    if C.shape != (n, 3):
        raise ValueError(f"{name}: expected ({n}, 3) RGB in [0, 1], one per point, got shape {C.shape}")
    if not np.all(np.isfinite(C)) or C.min(initial=0.0) < 0.0 or C.max(initial=0.0) > 1.0:
        raise ValueError(f"{name}: expected RGB in [0, 1], got values in [{C.min():.3g}, {C.max():.3g}]")
    return C


def floor_colour_outliers(points: ArrayLike, colors: ArrayLike, in_band: ArrayLike,
                          config: FloorColourConfig | None = None) -> NDArray[np.bool_]:
    """(N,) True where a point of the floor band is not the floor's colour.

    Args:
        points: (N, 3) world points.
        colors: (N, 3) their RGB in [0, 1].
        in_band: (N,) bool, True for the points low enough to be floor.
        config: parameters.
    """
    cfg = config or FloorColourConfig()
    P = check_points(points, "floor_colour_outliers points")
    C = check_colours(colors, len(P))
    band = np.asarray(in_band, dtype=bool).reshape(-1)
    if band.shape != (len(P),):
        raise ValueError(f"floor_colour_outliers in_band: expected ({len(P)},) bool, got shape {band.shape}")
    out = np.zeros(len(P), dtype=bool)
    if cfg.tol <= 0 or not band.any():
        return out
    idx = np.flatnonzero(band)
    cells = np.floor(P[idx, :2] / cfg.cell).astype(np.int64)
    cells -= cells.min(axis=0)
    key = cells[:, 0] * (int(cells[:, 1].max()) + 1) + cells[:, 1]   # one int per cell
    order = np.argsort(key, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(key[order]) != 0])
    whole = np.median(C[idx], axis=0)
    ref = np.empty((len(idx), 3))
    for a, b in zip(starts, np.r_[starts[1:], len(order)], strict=True):
        members = idx[order[a:b]]
        ref[order[a:b]] = np.median(C[members], axis=0) if b - a >= cfg.min_cell_points else whole
    out[idx] = np.linalg.norm(C[idx] - ref, axis=1) > cfg.tol
    return out


def floor_colour_clusters(points: ArrayLike, colors: ArrayLike, in_band: ArrayLike,
                          config: FloorColourConfig | None = None) -> list[IntArray]:
    """Clusters (index arrays into ``points``) of floor-band points that are not the floor's colour.

    Args and frames as :func:`floor_colour_outliers`; clusters of fewer than ``min_points``
    points are left out.
    """
    cfg = config or FloorColourConfig()
    P = check_points(points, "floor_colour_clusters points")
    odd = np.flatnonzero(floor_colour_outliers(P, colors, in_band, cfg))
    if len(odd) < cfg.min_points:
        return []
    lab = np.asarray(to_o3d(P[odd]).cluster_dbscan(eps=cfg.cluster_eps, min_points=cfg.cluster_min_points),
                     dtype=np.int64)
    found = [odd[lab == k] for k in range(int(lab.max()) + 1 if len(lab) else 0)]
    return [c for c in found if len(c) >= cfg.min_points]


__all__ = ["FloorColourConfig", "check_colours", "floor_colour_clusters", "floor_colour_outliers"]
