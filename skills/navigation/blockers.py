"""Which perceived objects stand in the way of a base path planned on the static map.

When the floor's objects cut the base off from a goal that the furniture alone leaves open,
the objects on a path planned past the furniture are the ones to move first (the executive
tidies them before it tries the goal again). A piece blocks the path when one of the
footprint's test points, at some pose along the path (densified), comes nearer to one of the
piece's occupied cells than the clearance the navigation keeps from objects: the footprint's
margin, the planner's extra margin and the objects' own margin, as
:meth:`skills.navigation.footprint.FootprintMap.with_obstacles` grows them.

Frames: world XY (m); a path is (K, 3) SE(2) poses ``(x, y, yaw)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from placer_core.geometry import FloatArray
from placer_core.shapes import Shape
from skills.navigation.footprint import FootprintMap
from skills.navigation.planner import densify


def blocking_pieces(static_map: FootprintMap, pieces: Sequence[tuple[Shape, FloatArray]], path: FloatArray,
                    margin: float, extra: float, step: float = 0.05) -> list[int]:
    """Indices of the ``pieces`` whose grown footprints the base would touch along ``path``.

    Args:
        static_map: the map the path was planned on (its footprint and grid).
        pieces: (shape, world2shape (4, 4)) of the perceived objects.
        path: (K, 3) SE(2) poses, world.
        margin: clearance grown around each piece, m (the navigation's ``object_margin``).
        extra: clearance the footprint keeps on top of the map's margin, m (the planner's).
        step: densification of the path, m.

    Returns:
        The indices, ordered by where along the path the footprint first meets each (the
        nearest the path's start first).
    """
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) == 0:
        raise ValueError(f"blockers.blocking_pieces: path: expected (K, 3) poses, got shape {path.shape}")
    poses = densify(path, step, 1.0) if len(path) > 1 else path
    per_pose = [static_map.footprint_points(p) for p in poses]
    points = np.vstack(per_pose)
    pose_of = np.repeat(np.arange(len(poses)), [len(q) for q in per_pose])   # each test point's pose
    reach = cKDTree(points)
    # the map's own need, and a cell centre lies within res / sqrt(2) of any point of its cell
    limit = static_map.need + extra + margin + static_map.config.resolution / np.sqrt(2.0)
    first: list[tuple[int, int]] = []   # (first pose that meets it, piece index)
    for k, piece in enumerate(pieces):
        cells = static_map.piece_cells([piece])
        if not len(cells):
            continue
        near = reach.query_ball_point(cells, limit)
        hits = [j for js in near for j in js]
        if hits:
            first.append((int(pose_of[hits].min()), k))
    return [k for _, k in sorted(first)]


__all__ = ["blocking_pieces"]
