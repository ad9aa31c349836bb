"""A virtual Kinect v1: pybullet TinyRenderer images turned into a noisy, incomplete RGB-D frame.

Model (see the notes, section 9): pinhole fx = fy = 525, cx = 319.5, cy = 239.5 at 640x480;
returns only within 0.8-3.5 m; axial noise sigma = 1.425e-3 z^2 m (Khoshelham & Elberink);
no return where the surface is seen at a grazing angle (incidence > ``max_incidence_deg``, the
angle between the viewing ray and the surface normal estimated on the depth image).

The scene is rendered with near/far planes well outside the sensor range (0.1 / 8 m), so a
surface closer than 0.8 m still occludes what is behind it and simply gives no return, as a
real Kinect does.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict

from worlds.bullet.client import BulletClient
from worlds.robot.interface import CameraFrame, CameraIntrinsics, FloatArray

#: OpenCV camera frame (x right, y down, z forward) <-> OpenGL camera frame (x right, y up, z back)
_CV2GL = np.diag([1.0, -1.0, -1.0, 1.0])


class KinectConfig(BaseModel):
    """Sensor model parameters.

    Attributes:
        noise_coeff: axial noise sigma = noise_coeff * z^2 (m, z in m); 0 disables noise.
        max_incidence_deg: returns seen at a larger incidence angle are dropped.
        resolution_scale: 1.0 = 640x480, 0.5 = 320x240 (about 4x faster to render).
        render_near, render_far: renderer clip planes, m (outside the sensor range).
        shadows: let TinyRenderer draw shadows in the RGB image.
    """

    model_config = ConfigDict(extra="forbid")
    noise_coeff: float = 1.425e-3
    max_incidence_deg: float = 78.0
    resolution_scale: float = 1.0
    render_near: float = 0.1
    render_far: float = 8.0
    shadows: bool = False


def projection_matrix(intr: CameraIntrinsics, near: float, far: float) -> list[float]:
    """OpenGL projection (column-major 16 floats) that reproduces the pinhole intrinsics exactly.

    TinyRenderer samples pixel (u, v) at NDC x = 2 u / W - 1, y = 1 - 2 (v + 1) / H (measured:
    a half-pixel shift from the textbook pixel-centre convention), so the principal point is
    placed accordingly.
    """
    W, H = intr.width, intr.height
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * intr.fx / W
    P[1, 1] = 2.0 * intr.fy / H
    P[0, 2] = 1.0 - 2.0 * intr.cx / W
    P[1, 2] = 2.0 * (intr.cy + 1.0) / H - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P.flatten(order="F").tolist()


def view_matrix(world2camera: FloatArray) -> list[float]:
    """OpenGL view matrix (column-major 16 floats) for an OpenCV-convention camera pose."""
    V = _CV2GL @ np.linalg.inv(world2camera)
    return V.flatten(order="F").tolist()


def backproject(depth: FloatArray, intr: CameraIntrinsics) -> FloatArray:
    """(H, W, 3) camera-frame points of a depth image (z = depth)."""
    H, W = depth.shape
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    return np.stack([(u - intr.cx) * depth / intr.fx, (v - intr.cy) * depth / intr.fy, depth], axis=-1)


def _normal_terms(depth: FloatArray, intr: CameraIntrinsics, u0: int = 0, v0: int = 0
                  ) -> tuple[FloatArray, FloatArray]:
    """``(n . r)^2`` and ``|n|^2 |r|^2`` per pixel (H, W) for the unnormalised normal ``n`` below.

    ``depth`` may be a window of the image whose top-left pixel is column ``u0``, row ``v0``.

    With ``P = z r``, ``r = ((u - cx) / fx, (v - cy) / fy, 1)``, the normal ``P_u x P_v`` is
    ``z (-z_u / fy, -z_v / fx, z_u r_x / fy + z_v r_y / fx + z / (fx fy))`` and ``n . r = z^2 / (fx fy)``,
    so only the depth gradients are needed (the common factor ``z`` is dropped from both).
    Along each image axis the one-sided difference with the smaller jump is used (the forward
    one on a tie), so a surface next to a depth edge keeps its own normal.
    """
    z = depth
    H, W = z.shape

    def grad(axis: int) -> FloatArray:
        zt = np.moveaxis(z, axis, 0)          # differences along the first axis of this view
        d = zt[1:] - zt[:-1]                  # d[j] = z[j + 1] - z[j]: forward at j, backward at j + 1
        g = np.empty_like(zt)
        fwd, bwd = d[1:], d[:-1]
        g[1:-1] = np.where(np.abs(fwd) <= np.abs(bwd), fwd, bwd)
        g[0], g[-1] = d[0], d[-1]
        return np.moveaxis(g, 0, axis)

    zu, zv = grad(1), grad(0)
    rx = ((np.arange(u0, u0 + W) - intr.cx) / intr.fx)[None, :]
    ry = ((np.arange(v0, v0 + H) - intr.cy) / intr.fy)[:, None]
    nx, ny = -zu / intr.fy, -zv / intr.fx
    nz = zu * rx / intr.fy + zv * ry / intr.fx + z / (intr.fx * intr.fy)
    dot2 = (z / (intr.fx * intr.fy)) ** 2
    return dot2, (nx * nx + ny * ny + nz * nz) * (rx * rx + ry * ry + 1.0)


def incidence_angles(depth: FloatArray, intr: CameraIntrinsics) -> FloatArray:
    """(H, W) angle (rad) between each pixel's viewing ray and the surface normal.

    See :func:`_normal_terms`. Border pixels get pi/2.
    """
    dot2, norm2 = _normal_terms(depth, intr)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.sqrt(dot2 / norm2)
    ang = np.arccos(np.clip(np.nan_to_num(cos, nan=0.0), 0.0, 1.0))
    ang[0, :] = ang[-1, :] = ang[:, 0] = ang[:, -1] = np.pi / 2
    return ang


def incidence_within(depth: FloatArray, intr: CameraIntrinsics, max_angle: float,
                     where: NDArray[np.bool_] | None = None) -> NDArray[np.bool_]:
    """(H, W) bool: the pixel's incidence angle is at most ``max_angle`` (rad, < pi/2); borders False.

    ``incidence_angles(...) <= max_angle`` without the square root and arccos of every pixel
    (compared squared: ``(n . r)^2 >= cos^2 * |n|^2 |r|^2``): measured 72 -> 59 ms a frame at
    640 x 480 (median of 10, the same pixels kept).

    Args:
        depth: (H, W) depth image, metres, finite everywhere.
        intr: its camera.
        max_angle: the largest incidence kept, rad.
        where: (H, W) bool, the pixels whose answer is needed, or None for all. Only their
            bounding box and a one-pixel margin (each pixel's gradients read its neighbours
            only) are computed, and every pixel outside that is False: the same answer on
            ``where`` as without it. An object held before the camera fills a few per cent of
            the frame, and the whole frame's normals were half of a capture's time.
    """
    H, W = depth.shape
    ok: NDArray[np.bool_] = np.zeros((H, W), dtype=bool)
    if where is None:
        v0, v1, u0, u1 = 0, H, 0, W
    else:
        rows, cols = np.flatnonzero(where.any(axis=1)), np.flatnonzero(where.any(axis=0))
        if not len(rows):
            return ok
        v0, v1 = max(int(rows[0]) - 1, 0), min(int(rows[-1]) + 2, H)
        u0, u1 = max(int(cols[0]) - 1, 0), min(int(cols[-1]) + 2, W)
    if v1 - v0 < 3 or u1 - u0 < 3:
        return ok   # every pixel is on the image border or next to the window's edge
    dot2, norm2 = _normal_terms(depth[v0:v1, u0:u1], intr, u0, v0)
    win = dot2 >= np.cos(max_angle) ** 2 * norm2
    # the window's own edge rows and columns have one-sided gradients: margin pixels (not in
    # ``where``) or the image border, False either way
    win[0, :] = win[-1, :] = win[:, 0] = win[:, -1] = False
    ok[v0:v1, u0:u1] = win
    return ok


class Kinect:
    """Renders and models a Kinect at a given pose (robot-independent).

    Args:
        client: physics client whose bodies are rendered.
        intrinsics: the full-resolution camera (scaled by ``config.resolution_scale``).
        config: sensor model.
        rng: generator for noise and dropouts (default seed 0).
    """

    def __init__(self, client: BulletClient, intrinsics: CameraIntrinsics | None = None,
                 config: KinectConfig | None = None, rng: np.random.Generator | None = None) -> None:
        self.client = client
        self.config = config if config is not None else KinectConfig()
        base = intrinsics if intrinsics is not None else CameraIntrinsics()
        self.intrinsics = base if self.config.resolution_scale == 1.0 else base.scaled(self.config.resolution_scale)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self._proj = projection_matrix(self.intrinsics, self.config.render_near, self.config.render_far)

    def render(self, world2camera: FloatArray) -> tuple[FloatArray, np.ndarray, np.ndarray, np.ndarray]:
        """Noise-free render from the true camera pose.

        Returns:
            (depth (H, W) metres, inf where nothing is hit; rgb (H, W, 3) uint8;
            body id (H, W) int64, -1 = none; link index (H, W) int64).
        """
        intr, cfg = self.intrinsics, self.config
        W, H = intr.width, intr.height
        _, _, rgba, zbuf, seg = self.client.getCameraImage(
            W, H, viewMatrix=view_matrix(world2camera), projectionMatrix=self._proj, shadow=int(cfg.shadows),
            renderer=p.ER_TINY_RENDERER, flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(H, W, 4)[..., :3].copy()
        zb = np.asarray(zbuf, dtype=np.float64).reshape(H, W)
        n, f = cfg.render_near, cfg.render_far
        depth = f * n / (f - (f - n) * zb)
        depth[zb >= 1.0 - 1e-7] = np.inf
        s = np.asarray(seg, dtype=np.int64).reshape(H, W)
        body = np.where(s >= 0, s & ((1 << 24) - 1), -1)
        link = np.where(s >= 0, (s >> 24) - 1, -1)
        return depth, rgb, body, link

    def capture(self, world2camera: FloatArray, believed_world2camera: FloatArray | None = None,
                base2camera: FloatArray | None = None, time: float = 0.0, dropout: bool = False) -> CameraFrame:
        """Render and apply the sensor model.

        Args:
            world2camera: (4, 4) TRUE camera pose (OpenCV optical frame) used to render.
            believed_world2camera: (4, 4) pose the points are expressed with (default: the true one).
            base2camera: (4, 4) camera pose on its robot (default identity).
            time: timestamp for the frame.
            dropout: return a frame with no depth at all (fault injection).

        Returns:
            The :class:`CameraFrame`.
        """
        intr, cfg = self.intrinsics, self.config
        true_depth, rgb, body, link = self.render(world2camera)
        finite = np.isfinite(true_depth)
        depth = np.where(finite, true_depth, 0.0)
        valid = finite & (true_depth >= intr.min_range) & (true_depth <= intr.max_range)
        if cfg.max_incidence_deg < 90.0:
            valid &= incidence_within(np.where(finite, true_depth, cfg.render_far), intr,
                                      float(np.radians(cfg.max_incidence_deg)), where=valid)
        if dropout:
            valid[:] = False
        depth = np.where(valid, depth, 0.0)
        if cfg.noise_coeff > 0:
            z = depth[valid]
            depth[valid] = z + self.rng.standard_normal(z.shape) * cfg.noise_coeff * z**2
        belief = world2camera if believed_world2camera is None else believed_world2camera
        idx = np.flatnonzero(valid.ravel())
        u, v = (idx % intr.width).astype(np.float64), (idx // intr.width).astype(np.float64)
        z = depth.ravel()[idx]
        cam = np.stack([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z], axis=-1)
        points = cam @ belief[:3, :3].T + belief[:3, 3]
        colors = rgb.reshape(-1, 3)[idx].astype(np.float64) / 255.0
        return CameraFrame(depth=depth, rgb=rgb, points=points, colors=colors, pixel_index=idx.astype(np.int64),
                           world2camera=np.array(belief, dtype=np.float64),
                           base2camera=np.eye(4) if base2camera is None else np.array(base2camera, dtype=np.float64),
                           intrinsics=intr, time=float(time), gt_segmentation=body, gt_link_index=link,
                           gt_world2camera=np.array(world2camera, dtype=np.float64))


def look_at(eye: FloatArray, target: FloatArray, up: FloatArray | None = None) -> FloatArray:
    """(4, 4) OpenCV-convention ``world2camera`` at ``eye`` looking at ``target`` (image up ~ ``up``)."""
    eye, target = np.asarray(eye, dtype=np.float64), np.asarray(target, dtype=np.float64)
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=np.float64)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T
