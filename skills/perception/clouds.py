"""Point-cloud plumbing shared by the perception modules: numpy <-> open3d and basic filters.

All functions take and return numpy arrays in whatever frame the caller uses (the frame is
preserved); open3d objects stay inside this package.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import open3d as o3d
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import ConvexHull, QhullError

from placer_core.geometry import FloatArray, check_points, invert_transform, transform_points

IntArray = NDArray[np.int64]


@contextmanager
def o3d_threads(n: int | None) -> Iterator[None]:
    """Run open3d with at most ``n`` worker threads inside the block (None: leave it as it is).

    open3d's ICP and registration scores sum over points in parallel, in an order that varies
    from call to call; the last digits differ and a poor fit's ICP amplifies that (measured:
    the same partial, init and model gave three different rival fits in five runs, and a
    replayed mission's log parted at its first in-hand perception). One thread sums in a fixed
    order. ``OMP_NUM_THREADS`` does not reach open3d's pool; this does.
    """
    if n is None:
        yield
        return
    old = o3d.utility.get_max_threads()
    o3d.utility.set_max_threads(int(n))
    try:
        yield
    finally:
        o3d.utility.set_max_threads(old)


def to_o3d(points: ArrayLike, colors: ArrayLike | None = None,
           normals: ArrayLike | None = None) -> o3d.geometry.PointCloud:
    """An open3d cloud from (N, 3) points (and optional (N, 3) colours in [0, 1] / normals)."""
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    C = None if colors is None else np.asarray(colors, dtype=np.float64)
    N = None if normals is None else np.asarray(normals, dtype=np.float64)
    if C is not None and len(C):
        pc.colors = o3d.utility.Vector3dVector(np.clip(C, 0.0, 1.0))
    if N is not None and len(N):
        pc.normals = o3d.utility.Vector3dVector(N)
    return pc


def points_of(pc: o3d.geometry.PointCloud) -> FloatArray:
    """(N, 3) float64 copy of an open3d cloud's points."""
    return np.asarray(pc.points, dtype=np.float64).copy()


def colors_of(pc: o3d.geometry.PointCloud) -> FloatArray:
    """(N, 3) colours of an open3d cloud, zeros when it has none."""
    if pc.has_colors():
        return np.asarray(pc.colors, dtype=np.float64).copy()
    return np.zeros((len(pc.points), 3))


def voxel_down(points: ArrayLike, colors: ArrayLike | None, voxel: float) -> tuple[FloatArray, FloatArray]:
    """Voxel-grid downsample (centroid per voxel).

    Args:
        points: (N, 3) points, any frame.
        colors: (N, 3) colours or None.
        voxel: voxel edge in metres (> 0).

    Returns:
        points (M, 3) and colours (M, 3) (zeros without input colours), same frame.
    """
    P = check_points(points)
    if len(P) == 0:
        return P.copy(), np.zeros((0, 3))
    pc = to_o3d(P, colors).voxel_down_sample(voxel)
    return points_of(pc), colors_of(pc)


def voxel_down_indices(points: ArrayLike, voxel: float) -> IntArray:
    """Indices (M,) of one representative input point per occupied voxel (a subset, no averaging)."""
    return voxel_down_counts(points, voxel)[0]


def voxel_down_counts(points: ArrayLike, voxel: float) -> tuple[IntArray, IntArray]:
    """One representative input point per occupied voxel, and how many points each voxel holds.

    Returns:
        (M,) indices into ``points``, ascending; (M,) the input points in each of those voxels.
    """
    P = check_points(points)
    if len(P) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    k = np.floor(P / voxel).astype(np.int64)
    k -= k.min(axis=0)
    span = k.max(axis=0) + 1
    flat = (k[:, 0] * span[1] + k[:, 1]) * span[2] + k[:, 2]  # one int64 key per voxel
    _, idx, counts = np.unique(flat, return_index=True, return_counts=True)
    order = np.argsort(idx)
    return idx[order].astype(np.int64), counts[order].astype(np.int64)


def statistical_inliers(points: ArrayLike, nb_neighbors: int = 20, std_ratio: float = 2.0) -> IntArray:
    """Indices of points kept by statistical outlier removal (mean k-NN distance test)."""
    P = check_points(points)
    if len(P) <= nb_neighbors:
        return np.arange(len(P), dtype=np.int64)
    _, idx = to_o3d(P).remove_statistical_outlier(nb_neighbors=nb_neighbors, std_ratio=std_ratio)
    return np.asarray(idx, dtype=np.int64)


def with_normals(pc: o3d.geometry.PointCloud, radius: float, max_nn: int = 30,
                 viewpoint: ArrayLike | None = None) -> o3d.geometry.PointCloud:
    """Estimate normals in place (hybrid radius/k-NN search) and return the cloud.

    Args:
        pc: the cloud.
        radius: search radius in metres.
        max_nn: neighbour cap.
        viewpoint: (3,) point in the cloud's frame to orient the normals towards, or None.
    """
    pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=radius, max_nn=max_nn))
    if viewpoint is not None:
        pc.orient_normals_towards_camera_location(np.asarray(viewpoint, dtype=np.float64))
    return pc


def nearest_distances(query: ArrayLike, reference: ArrayLike) -> FloatArray:
    """Distance (Q,) from each query point to its nearest reference point (inf if none)."""
    Q = check_points(query, "query")
    R = check_points(reference, "reference")
    if len(R) == 0:
        return np.full(len(Q), np.inf)
    if len(Q) == 0:
        return np.zeros(0)
    return np.asarray(to_o3d(Q).compute_point_cloud_distance(to_o3d(R)), dtype=np.float64)


def _principal_coordinates(points: ArrayLike) -> tuple[FloatArray, FloatArray] | None:
    """The centred cloud in its principal frame (N, 3) and the scatter's eigenvalues (3,); None under 3 points."""
    P = check_points(points)
    if len(P) < 3:
        return None
    C = P - P.mean(axis=0)
    vals, vecs = np.linalg.eigh(C.T @ C)
    return C @ vecs, vals


def pca_extents(points: ArrayLike) -> FloatArray:
    """Side lengths (3,), descending, of the bounding box along the cloud's principal axes."""
    pc = _principal_coordinates(points)
    if pc is None:
        return np.zeros(3)
    ext = pc[0].max(axis=0) - pc[0].min(axis=0)
    return np.sort(ext)[::-1].copy()


def _hull_vertices(xy: FloatArray) -> IntArray:
    """Indices of the 2-D convex hull's vertices of ``xy`` (N, 2); every index where it is degenerate."""
    try:
        return np.asarray(ConvexHull(xy).vertices, dtype=np.int64)
    except QhullError:   # under 3 points, or all on a line
        return np.arange(len(xy), dtype=np.int64)


def tight_extents(points: ArrayLike, similar: float = 0.8, step_deg: float = 3.0) -> FloatArray:
    """Side lengths (3,), descending, of a tight box around the cloud: principal axes, turned where they are arbitrary.

    Where two principal spreads are alike (ratio over ``similar``: a cube, a mug's round body)
    the two axes are any pair in their plane, and the box along them can be up to 1.4 times
    too wide (measured: box-05's partial 0.35 m along its principal axes, 0.26 m along the
    model's sides, so the model failed the size prefilter). There the axes are turned in that
    plane, in ``step_deg`` steps over 90 degrees, to the smallest rectangle; rotation-invariant
    like :func:`pca_extents`, which it equals where the spreads differ.
    """
    pc = _principal_coordinates(points)
    if pc is None:
        return np.zeros(3)
    proj, vals = pc
    sd = np.sqrt(np.maximum(vals, 0.0))
    angles = np.radians(np.arange(0.0, 90.0, step_deg))
    cs, sn = np.cos(angles), np.sin(angles)
    for i, j in ((1, 2), (0, 1), (0, 2), (1, 2)):   # coordinate descent: a cube turns in every plane
        if min(sd[i], sd[j]) < similar * max(sd[i], sd[j]):
            continue
        # a rectangle's sides are set by the points' convex hull in that plane: the turns are
        # tried on its vertices (tens instead of thousands of points; 28 ms a call was 4 % of
        # a registration)
        h = proj[_hull_vertices(proj[:, [i, j]]), :]
        u = np.outer(h[:, i], cs) + np.outer(h[:, j], sn)     # (K, A) the turned axes' coordinates
        v = np.outer(h[:, j], cs) - np.outer(h[:, i], sn)
        k = int(np.argmin(np.ptp(u, axis=0) * np.ptp(v, axis=0)))
        a, b = proj[:, i], proj[:, j]   # both new columns are computed before either is written
        proj[:, i], proj[:, j] = a * cs[k] + b * sn[k], b * cs[k] - a * sn[k]
    ext = proj.max(axis=0) - proj.min(axis=0)
    return np.sort(ext)[::-1].copy()


#: stray points trimmed from each side of a cluster's box, per cent per pass (see trimmed_bounds)
BOX_TRIM_PCT = 1.0
BOX_TRIM_PASSES = 2


def trimmed_bounds(local: ArrayLike, trim_pct: float = BOX_TRIM_PCT, passes: int = BOX_TRIM_PASSES
                   ) -> tuple[FloatArray, FloatArray]:
    """Bounds ``lo`` (3,), ``hi`` (3,) of points (N, 3) in their own frame, less the stray points.

    Each pass drops the points outside the ``trim_pct`` / ``100 - trim_pct`` percentiles of
    each axis, except below: the lowest points are where the object rests. Why: a cluster
    seen from 2-3 m carries a few isolated points around it (the Kinect's axial noise at its
    silhouette, floor returns just above the floor band); measured on office-1's survey (23
    clusters against the objects' true boxes), min-max boxes were 4.0 / 4.6 cm too long / too
    wide on average and 8 of them wider than the hand closes on; two 1 % passes left 0.6 /
    1.1 cm and none. Clouds of fewer than 20 points are kept whole.
    """
    Q = check_points(local)
    if not len(Q):
        return np.zeros(3), np.zeros(3)
    for _ in range(passes):
        if len(Q) < 20:
            break
        lo, hi = np.percentile(Q, [trim_pct, 100.0 - trim_pct], axis=0)
        lo[2] = Q[:, 2].min()
        Q = Q[np.all((Q >= lo) & (Q <= hi), axis=1)]
    return Q.min(axis=0), Q.max(axis=0)


def upright_box_pose(points: ArrayLike, trim_pct: float = BOX_TRIM_PCT, passes: int = BOX_TRIM_PASSES
                     ) -> FloatArray:
    """world2box (4, 4) of a cloud resting on a support: z up, x along its longest horizontal side.

    The rotation about z is that of the smallest rectangle around the XY points (over the
    directions of their convex hull's edges: the yaw of a book or a bottle lying at an angle),
    the origin the centre of the box around the points in that frame. A world-aligned box
    around a book lying at 45 deg is half again as wide as the book, so a grasp closing
    across its "narrower side" closed on nothing (measured in tidy-small). Stray points would
    turn and widen the rectangle, so each of ``passes`` fits drops them as
    :func:`trimmed_bounds` does and the next fits the rest; the box's bounds in this frame are
    ``trimmed_bounds`` of the cloud.
    """
    P0 = check_points(points)
    P = P0
    T = _min_rectangle_pose(P)
    for _ in range(passes):
        if len(P) < 20:
            break
        local = transform_points(invert_transform(T), P)
        lo, hi = trimmed_bounds(local, trim_pct, passes=1)
        P = P[np.all((local >= lo - 1e-12) & (local <= hi + 1e-12), axis=1)]
        T = _min_rectangle_pose(P)
    lo, hi = trimmed_bounds(transform_points(invert_transform(T), P0), trim_pct, passes)
    T[:3, 3] = T[:3, :3] @ ((lo + hi) / 2) + T[:3, 3]
    return T


def _min_rectangle_pose(P: FloatArray) -> FloatArray:
    """world2box (4, 4) of the smallest XY rectangle around ``P`` (N, 3), z up (see upright_box_pose)."""
    from scipy.spatial import ConvexHull, QhullError  # noqa: PLC0415

    T = np.eye(4)
    if len(P) < 3:
        T[:3, 3] = P.mean(axis=0) if len(P) else 0.0
        return T
    xy = P[:, :2]
    try:
        H = xy[ConvexHull(xy).vertices]
    except QhullError:   # collinear or degenerate: any yaw
        H = xy
    edges = np.diff(np.vstack([H, H[:1]]), axis=0)
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2).round(9))
    best = (np.inf, 0.0)
    for a in angles:
        c, s_ = np.cos(a), np.sin(a)
        u, v = H @ [c, s_], H @ [-s_, c]
        area = float(np.ptp(u) * np.ptp(v))
        if area < best[0] - 1e-12:
            best = (area, float(a))
    a = best[1]
    c, s_ = np.cos(a), np.sin(a)
    if np.ptp(H @ [c, s_]) < np.ptp(H @ [-s_, c]):   # x along the longer side
        a += np.pi / 2
    a = float(np.mod(a + np.pi / 2, np.pi) - np.pi / 2)   # one of the two equal choices: (-90, 90] deg
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    local = P @ R
    T[:3, :3] = R
    T[:3, 3] = R @ ((local.min(axis=0) + local.max(axis=0)) / 2)
    return T
