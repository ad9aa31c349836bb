"""Synthetic depth views for tests and simulator-free evaluation (no pybullet).

A :class:`RaycastScene` holds labelled triangle meshes in the world frame and renders what a
Kinect-like pinhole depth camera at ``world2camera`` sees: the first surface along each ray
(occlusion is exact), Kinect depth noise ``sigma_z = 1.425e-3 * z^2`` along the ray (z the
depth along the optical axis, Khoshelham & Elberink 2012), random dropouts, grazing-angle
dropouts and a range window.

Camera (sensor) frame: the optical frame, +Z forward along the optical axis, +X right,
+Y down (the image's u, v).  :func:`look_at` builds such a pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d
import trimesh
from numpy.typing import ArrayLike, NDArray

from placer_core.geometry import FloatArray, check_points, check_transform, transform_points

KINECT_SIGMA_COEFF = 1.425e-3
"""Kinect v1 axial depth noise coefficient: sigma_z = KINECT_SIGMA_COEFF * z^2 (metres)."""


@dataclass(frozen=True)
class PinholeCamera:
    """Pinhole intrinsics of a depth camera (pixels)."""

    width: int = 640
    height: int = 480
    fx: float = 525.0
    fy: float = 525.0
    cx: float = 319.5
    cy: float = 239.5

    def decimated(self, stride: int) -> PinholeCamera:
        """The same field of view at 1/stride resolution (stride 4 -> 160 x 120)."""
        s = float(stride)
        return PinholeCamera(self.width // stride, self.height // stride, self.fx / s, self.fy / s,
                             (self.cx + 0.5) / s - 0.5, (self.cy + 0.5) / s - 0.5)


@dataclass(frozen=True)
class DepthView:
    """One rendered view.

    Attributes:
        points_camera: (N, 3) points in the camera (optical) frame.
        points_world: (N, 3) the same points in the world frame.
        labels: (N,) label of the mesh each point lies on (the scene's labels).
        colors: (N, 3) colours in [0, 1] of those meshes.
        world2camera: (4, 4) camera pose used.
    """

    points_camera: FloatArray
    points_world: FloatArray
    labels: NDArray[np.int64]
    colors: FloatArray
    world2camera: FloatArray


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> FloatArray:
    """world2camera (4, 4) of an optical-frame camera at ``eye`` looking at ``target`` (world)."""
    e = np.asarray(eye, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - e
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, np.array([1.0, 0.0, 0.0]))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = e
    return T


@dataclass
class RaycastScene:
    """Labelled world-frame meshes to render depth views of.

    Attributes:
        meshes: list of (mesh in world frame, label, rgb) added with :meth:`add`.
    """

    meshes: list[tuple[trimesh.Trimesh, int, tuple[float, float, float]]] = field(default_factory=list)

    def add(self, mesh_world: trimesh.Trimesh, label: int, rgb: tuple[float, float, float] = (0.7, 0.7, 0.7)) -> None:
        """Add a mesh (vertices in the world frame) with an integer label and a colour."""
        self.meshes.append((mesh_world, int(label), rgb))

    def render(self, world2camera: ArrayLike, rng: np.random.Generator, camera: PinholeCamera | None = None,
               noise_coeff: float = KINECT_SIGMA_COEFF, dropout: float = 0.02, grazing_deg: float = 80.0,
               min_range: float = 0.4, max_range: float = 4.0) -> DepthView:
        """Render one depth view.

        Args:
            world2camera: (4, 4) pose of the optical frame in the world.
            rng: random generator for noise and dropouts.
            camera: intrinsics (default Kinect 640 x 480, fx = fy = 525).
            noise_coeff: sigma_z = noise_coeff * z^2 along the ray; 0 for no noise.
            dropout: fraction of valid pixels dropped at random.
            grazing_deg: pixels whose surface normal is further than this from the ray are dropped.
            min_range: depth (z) below which pixels are invalid.
            max_range: depth (z) above which pixels are invalid.
        """
        T = check_transform(world2camera, "world2camera")
        cam = camera or PinholeCamera()
        scene = o3d.t.geometry.RaycastingScene()
        cpu = o3d.core.Device("CPU:0")  # dtype and device passed explicitly: open3d's stub lacks their defaults
        ids: list[int] = []
        for m, _, _ in self.meshes:
            ids.append(scene.add_triangles(
                o3d.core.Tensor(np.asarray(m.vertices, dtype=np.float32), o3d.core.float32, cpu),
                o3d.core.Tensor(np.asarray(m.faces, dtype=np.uint32), o3d.core.uint32, cpu)))
        u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
        d_cam = np.stack([(u.ravel() - cam.cx) / cam.fx, (v.ravel() - cam.cy) / cam.fy, np.ones(u.size)], 1)
        d_world = d_cam @ T[:3, :3].T
        rays = np.hstack([np.tile(T[:3, 3], (len(d_world), 1)), d_world]).astype(np.float32)
        ans = scene.cast_rays(o3d.core.Tensor(rays, o3d.core.float32, cpu))
        t = ans["t_hit"].numpy().astype(np.float64)  # ray parameter == depth z since d_cam.z == 1
        gid = ans["geometry_ids"].numpy().astype(np.int64)
        normals = ans["primitive_normals"].numpy().astype(np.float64)
        ok = np.isfinite(t) & (t >= min_range) & (t <= max_range)
        cosang = np.abs(np.einsum("ij,ij->i", normals, d_world)) / np.linalg.norm(d_world, axis=1)
        ok &= cosang >= np.cos(np.radians(grazing_deg))
        ok &= rng.random(len(t)) >= dropout
        z = t[ok]
        if noise_coeff > 0:
            z = z + rng.normal(0.0, 1.0, len(z)) * noise_coeff * z**2
        P_cam = d_cam[ok] * z[:, None]
        lookup = {g: i for i, g in enumerate(ids)}
        which = np.array([lookup[g] for g in gid[ok]], dtype=np.int64)
        labels = np.array([self.meshes[i][1] for i in range(len(self.meshes))], dtype=np.int64)[which] \
            if len(which) else np.zeros(0, dtype=np.int64)
        cols = np.array([self.meshes[i][2] for i in range(len(self.meshes))], dtype=np.float64).reshape(-1, 3)
        colors = cols[which] if len(which) else np.zeros((0, 3))
        return DepthView(P_cam, transform_points(T, P_cam), labels, colors, T)


def hidden_point_removal(points: ArrayLike, viewpoint: ArrayLike, radius_factor: float = 100.0) -> NDArray[np.int64]:
    """Indices of the points visible from ``viewpoint`` (open3d's HPR, Katz et al. 2007).

    Args:
        points: (N, 3) points (any frame).
        viewpoint: (3,) camera position in the same frame.
        radius_factor: spherical-flip radius as a multiple of the cloud's farthest distance.
    """
    P = check_points(points)
    if len(P) < 4:
        return np.arange(len(P), dtype=np.int64)
    vp = np.asarray(viewpoint, dtype=np.float64)
    radius = radius_factor * float(np.max(np.linalg.norm(P - vp, axis=1)))
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(P))
    _, idx = pc.hidden_point_removal(vp, radius)
    return np.sort(np.asarray(idx, dtype=np.int64))


@dataclass(frozen=True)
class SyntheticRoom:
    """A labelled synthetic room for tests and simulator-free evaluation.

    Attributes:
        scene: the raycast scene (labels: 0 floor, 1..4 walls, then areas, then objects).
        kinds: label -> "floor", "wall", "area" or "object".
        names: label -> a readable name.
    """

    scene: RaycastScene
    kinds: dict[int, str]
    names: dict[int, str]


def _shape_mesh(parts: list, world2shape: FloatArray) -> trimesh.Trimesh:
    from placer_core.shapes import Shape

    m = Shape(tuple(parts)).mesh()
    m.apply_transform(world2shape)
    return m


def synthetic_room(size: tuple[float, float] = (6.0, 5.0), wall_height: float = 2.4) -> SyntheticRoom:
    """A walled room (origin at the floor centre, Z up) with a table, a floor rack, a shelf and objects.

    Areas: a table (top at 0.72 m on four legs), a dish-rack-like structure on the floor (base
    plate with a row of spikes), a two-level shelf, and a small rack standing on the table.
    Objects: a mug and a box on the table, a bottle on the floor, a book on the shelf.
    """
    from placer_core.shapes import box, cylinder

    def at(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> FloatArray:
        T = np.eye(4)
        c, s = np.cos(yaw), np.sin(yaw)
        T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        T[:3, 3] = (x, y, z)
        return T

    sx, sy = size
    sc = RaycastScene()
    kinds: dict[int, str] = {}
    names: dict[int, str] = {}

    def add(label: int, kind: str, name: str, parts: list, pose: FloatArray, rgb: tuple[float, float, float]) -> None:
        sc.add(_shape_mesh(parts, pose), label, rgb)
        kinds[label], names[label] = kind, name

    add(0, "floor", "floor", [box((sx, sy, 0.02), at=(0, 0, -0.01))], np.eye(4), (0.6, 0.6, 0.55))
    t = 0.05
    white, grey = (0.9, 0.9, 0.9), (0.85, 0.85, 0.85)
    add(1, "wall", "wall+x", [box((t, sy, wall_height), at=(sx / 2 + t / 2, 0, wall_height / 2))], np.eye(4), white)
    add(2, "wall", "wall-x", [box((t, sy, wall_height), at=(-sx / 2 - t / 2, 0, wall_height / 2))], np.eye(4), white)
    add(3, "wall", "wall+y", [box((sx, t, wall_height), at=(0, sy / 2 + t / 2, wall_height / 2))], np.eye(4), grey)
    add(4, "wall", "wall-y", [box((sx, t, wall_height), at=(0, -sy / 2 - t / 2, wall_height / 2))], np.eye(4), grey)
    legs = [box((0.05, 0.05, 0.70), at=(x, y, 0.35)) for x in (-0.55, 0.55) for y in (-0.3, 0.3)]
    add(10, "area", "table", [box((1.2, 0.7, 0.03), at=(0, 0, 0.705)), *legs], at(1.5, 1.2, yaw=0.3), (0.55, 0.35, 0.2))
    spikes = [cylinder(0.006, 0.14, at=(x, y, 0.09)) for x in np.linspace(-0.2, 0.2, 9) for y in (-0.08, 0.08)]
    add(11, "area", "floor_rack", [box((0.5, 0.3, 0.02), at=(0, 0, 0.01)), *spikes,
                                   box((0.5, 0.02, 0.2), at=(0, 0.16, 0.1))], at(-1.8, 1.5, yaw=-0.4), (0.3, 0.3, 0.8))
    sides = [box((0.02, 0.35, 1.2), at=(x, 0, 0.6)) for x in (-0.4, 0.4)]
    add(12, "area", "shelf", [box((0.8, 0.35, 0.02), at=(0, 0, z)) for z in (0.3, 0.75, 1.19)] + sides
        + [box((0.8, 0.02, 1.2), at=(0, 0.175, 0.6))], at(0.5, 2.25, yaw=np.pi), (0.7, 0.6, 0.4))
    rack2 = [box((0.42, 0.25, 0.02), at=(0, 0, 0.01))] + [box((0.01, 0.25, 0.12), at=(x, 0, 0.08))
                                                            for x in np.linspace(-0.19, 0.19, 7)]
    table = at(1.5, 1.2, yaw=0.3)
    add(13, "area", "table_rack", rack2, table @ at(0.35, 0.1, 0.72), (0.2, 0.6, 0.3))
    mug = [cylinder(0.04, 0.10, at=(0, 0, 0.05)), box((0.03, 0.012, 0.06), at=(0.052, 0, 0.05))]
    add(20, "object", "mug", mug,
        table @ at(-0.3, -0.1, 0.72), (0.9, 0.1, 0.1))
    add(21, "object", "box", [box((0.16, 0.1, 0.06), at=(0, 0, 0.03))], table @ at(0.0, 0.15, 0.72, 0.5),
        (0.1, 0.8, 0.2))
    add(22, "object", "bottle", [cylinder(0.04, 0.25, at=(0, 0, 0.125))], at(-0.5, -1.0), (0.1, 0.3, 0.9))
    add(23, "object", "book", [box((0.22, 0.16, 0.04), at=(0, 0, 0.02))], at(0.5, 2.25, 0.76, 0.2),
        (0.8, 0.8, 0.1))
    return SyntheticRoom(sc, kinds, names)
