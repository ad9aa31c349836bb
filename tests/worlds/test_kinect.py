"""The virtual Kinect: intrinsics, metric depth, noise statistics, dropouts, the robot's head camera."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from placer_core.geometry import matrix_to_quat, rot_z
from placer_core.shapes import Shape, box
from worlds.bullet.bodies import create_body
from worlds.bullet.client import BulletClient
from worlds.bullet.kinect import Kinect, KinectConfig, backproject, incidence_angles, incidence_within, look_at
from worlds.bullet.polar import PolarConfig, PolarRobot
from worlds.robot.interface import CameraIntrinsics

pytestmark = pytest.mark.sim

EYE = np.array([0.0, 0.0, 1.0])
CAM = look_at(EYE, EYE + [1.0, 0.0, 0.0])  # optical axis along world +x, image x = world -y


@pytest.fixture
def client() -> Iterator[BulletClient]:
    with BulletClient() as c:
        yield c


def _wall(client: BulletClient, distance: float, yaw: float = 0.0) -> int:
    """A 6 m x 6 m wall whose face crosses the optical axis at ``distance``, turned by ``yaw`` about z."""
    R = rot_z(yaw)
    centre = EYE + [distance, 0, 0] + R @ [0.05, 0, 0]
    col = client.createCollisionShape(client.GEOM_BOX, halfExtents=[0.05, 3, 3])
    vis = client.createVisualShape(client.GEOM_BOX, halfExtents=[0.05, 3, 3], rgbaColor=[0.6, 0.6, 0.5, 1])
    return int(client.createMultiBody(0, col, vis, centre.tolist(), matrix_to_quat(R).tolist()))


def _sphere(client: BulletClient, centre: list[float], r: float) -> int:
    return int(client.createMultiBody(0, client.createCollisionShape(client.GEOM_SPHERE, radius=r),
                                      client.createVisualShape(client.GEOM_SPHERE, radius=r, rgbaColor=[1, 0, 0, 1]),
                                      centre))


def test_intrinsics_recovered_from_the_projection(client: BulletClient) -> None:
    _wall(client, 2.5)
    centre = [1.5, 0.3, 1.2]  # camera frame (X, Y, Z) = (-0.3, -0.2, 1.5)
    s = _sphere(client, centre, 0.03)
    kin = Kinect(client, config=KinectConfig(noise_coeff=0.0))
    f = kin.capture(CAM)
    assert f.depth.shape == (480, 640) and f.rgb.shape == (480, 640, 3) and f.rgb.dtype == np.uint8
    assert f.intrinsics == CameraIntrinsics()
    v, u = np.nonzero(f.gt_segmentation == s)
    assert u.mean() == pytest.approx(525 * -0.3 / 1.5 + 319.5, abs=0.3)
    assert v.mean() == pytest.approx(525 * -0.2 / 1.5 + 239.5, abs=0.3)
    # the world cloud of the sphere lies on the sphere
    on = f.gt_segmentation.ravel()[f.pixel_index] == s
    r = np.linalg.norm(f.points[on] - centre, axis=1)
    assert np.median(r) == pytest.approx(0.03, abs=2e-3)  # pybullet tessellates the visual sphere
    # points, colours and pixel indices agree with the depth image
    assert f.points.shape == f.colors.shape and f.points.shape[0] == f.pixel_index.shape[0]
    cam = backproject(f.depth, f.intrinsics).reshape(-1, 3)[f.pixel_index]
    assert np.allclose(cam @ CAM[:3, :3].T + CAM[:3, 3], f.points)
    assert np.all(f.depth.ravel()[f.pixel_index] > 0) and np.all((f.colors >= 0) & (f.colors <= 1))


def test_half_resolution_scales_the_intrinsics(client: BulletClient) -> None:
    _wall(client, 2.5)
    s = _sphere(client, [1.5, 0.3, 1.2], 0.03)
    f = Kinect(client, config=KinectConfig(noise_coeff=0.0, resolution_scale=0.5)).capture(CAM)
    assert f.depth.shape == (240, 320) and f.intrinsics.fx == 262.5 and f.intrinsics.cx == 159.5
    v, u = np.nonzero(f.gt_segmentation == s)
    assert u.mean() == pytest.approx(262.5 * -0.3 / 1.5 + 159.5, abs=0.3)
    assert v.mean() == pytest.approx(262.5 * -0.2 / 1.5 + 119.5, abs=0.3)


@pytest.mark.parametrize("z", [1.0, 2.0])
def test_plane_depth_and_noise_statistics(client: BulletClient, z: float) -> None:
    _wall(client, z)
    f = Kinect(client, config=KinectConfig(resolution_scale=0.5), rng=np.random.default_rng(7)).capture(CAM)
    d = f.depth[f.depth > 0]
    assert d.size > 0.95 * f.depth.size
    assert np.median(d) == pytest.approx(z, abs=3e-3)
    assert np.std(d - z) == pytest.approx(1.425e-3 * z**2, rel=0.2)


def test_grazing_angles_are_dropped(client: BulletClient) -> None:
    yaw, d_axis = np.radians(75.0), 1.35   # incidence 75 deg on the axis, 64..84 deg where in range
    _wall(client, d_axis, yaw)
    f = Kinect(client, config=KinectConfig(noise_coeff=0.0, resolution_scale=0.5)).capture(CAM)
    intr = f.intrinsics
    # analytic incidence angle per pixel: normal of the wall in the camera frame
    n_cam = CAM[:3, :3].T @ (rot_z(yaw) @ [-1.0, 0.0, 0.0])
    u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u, dtype=float)], -1)
    inc = np.degrees(np.arccos(np.abs(rays @ n_cam) / np.linalg.norm(rays, axis=-1)))
    in_range = np.zeros_like(f.depth, dtype=bool)
    true_d = backproject(np.ones_like(f.depth), intr)  # ray directions with z = 1
    t = d_axis * (n_cam @ [0, 0, 1.0]) / (true_d @ n_cam)  # depth of the plane along each pixel
    in_range[1:-1, 1:-1] = ((t > 0.85) & (t < 3.4))[1:-1, 1:-1]
    valid = f.depth > 0
    low, high = in_range & (inc < 74), in_range & (inc > 81)
    assert low.sum() > 1000 and high.sum() > 500
    assert valid[low].mean() > 0.98
    assert valid[high].mean() < 0.02


def test_the_capture_mask_keeps_exactly_the_pixels_within_the_incidence_limit() -> None:
    # a floor seen at an angle (incidence up to ~87 deg), a slanted box face and a depth edge
    intr = CameraIntrinsics()
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    z = np.minimum(1.3 / np.maximum((v - 200) / intr.fy, 0.05), 4.0)
    z[150:300, 250:400] = 1.2 + 0.004 * (u[150:300, 250:400] - 250)
    z += np.random.default_rng(0).normal(0.0, 2e-4, z.shape)
    for deg in (60.0, 78.0, 85.0):
        ok = incidence_within(z, intr, np.radians(deg))
        ref = incidence_angles(z, intr) <= np.radians(deg)
        assert np.array_equal(ok, ref), deg
        assert 0 < ok.sum() < ok.size and not ok[0].any() and not ok[:, -1].any()



def test_the_mask_computed_on_a_window_agrees_with_the_whole_frame_where_asked() -> None:
    # a plane whose incidence falls from 84 to 47 deg across the frame (the limit is crossed
    # near its middle, so a window placed wrongly in the image changes the answer) before a
    # far wall; windows on the image border (no margin there), one pixel and none
    intr = CameraIntrinsics()
    v, u = np.mgrid[0:intr.height, 0:intr.width]
    nr = np.sin(np.radians(75.0)) * (u - intr.cx) / intr.fx + np.cos(np.radians(75.0))   # normal . ray
    z = np.where(nr > 0.02, 0.5 / np.maximum(nr, 0.02), 10.0)
    z += np.random.default_rng(1).normal(0.0, 2e-4, z.shape)
    full = incidence_within(z, intr, np.radians(78.0))
    windows = ((u > 250) & (u < 350) & (v > 100) & (v < 300), (u > 600) & (v < 30), (u < 50) & (v > 400),
               (u == 310) & (v == 250), np.zeros_like(full))
    for where in windows:
        ok = incidence_within(z, intr, np.radians(78.0), where=where)
        assert np.array_equal(ok[where], full[where])
        rows, cols = np.flatnonzero(where.any(axis=1)), np.flatnonzero(where.any(axis=0))
        outside = np.ones_like(where)
        if len(rows):
            outside[max(rows[0] - 1, 0):rows[-1] + 2, max(cols[0] - 1, 0):cols[-1] + 2] = False
        assert not ok[outside].any()
    # both answers occur in the first window: the limit is crossed inside it
    assert 1000 < full[windows[0]].sum() < windows[0].sum() - 1000


def test_out_of_range_and_too_near_give_no_return(client: BulletClient) -> None:
    _wall(client, 2.0)
    T = np.eye(4)
    T[:3, 3] = EYE + [0.5, 0, 0]
    blocker = create_body(client, Shape((box((0.1, 0.4, 0.4)),)), 0.0, T)[0]
    kin = Kinect(client, config=KinectConfig(resolution_scale=0.5))
    f = kin.capture(CAM)
    on_block = f.gt_segmentation == blocker
    assert on_block.sum() > 1000
    assert np.all(f.depth[on_block] == 0)  # 0.45 m: too near, and it hides the wall behind it
    assert np.median(f.depth[~on_block & (f.depth > 0)]) == pytest.approx(2.0, abs=3e-3)
    with BulletClient() as far:
        _wall(far, 4.0)
        g = Kinect(far, config=KinectConfig(resolution_scale=0.5)).capture(CAM)
        assert np.all(g.depth == 0) and g.points.shape == (0, 3)
        assert np.all(g.gt_segmentation >= 0)  # the wall is there, just out of range


def test_robot_head_camera_sees_a_table_in_its_believed_frame(client: BulletClient) -> None:
    robot = PolarRobot(client, config=PolarConfig(kinect=KinectConfig(resolution_scale=0.5)))
    top = np.array([1.4, 0.3, 0.75])
    T = np.eye(4)
    T[:3, 3] = top - [0, 0, 0.02]
    table = create_body(client, Shape((box((0.8, 0.8, 0.04)),)), 0.0, T)[0]  # a table top slab
    f = robot.capture_area(top)
    on = f.gt_segmentation.ravel()[f.pixel_index] == table
    assert on.sum() > 2000
    assert np.median(f.points[on][:, 2]) == pytest.approx(0.75, abs=3e-3)
    # the head points at the target: it projects near the image centre
    p = np.linalg.inv(f.world2camera) @ np.append(top, 1.0)
    assert abs(f.intrinsics.fx * p[0] / p[2] + f.intrinsics.cx - f.intrinsics.cx) < 10
    assert abs(f.intrinsics.fy * p[1] / p[2]) < 10
    assert np.allclose(f.world2camera, f.gt_world2camera, atol=1e-6)  # odometry exact at start
    # a wrong odometry belief moves the cloud with it (perception must localise)
    wrong = np.eye(4)
    wrong[:3, :3], wrong[:3, 3] = rot_z(0.0), [0.1, 0.0, 0.0]
    robot.base.reset_odometry(wrong)
    g = robot.camera.capture()
    on_g = g.gt_segmentation.ravel()[g.pixel_index] == table
    shift = np.median(g.points[on_g], axis=0) - np.median(f.points[on], axis=0)
    assert np.allclose(shift, [0.1, 0.0, 0.0], atol=0.01)
    assert np.allclose(g.gt_world2camera, f.gt_world2camera, atol=1e-6)


def test_sensor_dropout_fault(client: BulletClient) -> None:
    from worlds.robot.interface import FaultPlan

    robot = PolarRobot(client, config=PolarConfig(kinect=KinectConfig(resolution_scale=0.25)),
                       faults=FaultPlan(sensor_dropout_prob=1.0))
    _wall(client, 2.0)
    f = robot.camera.capture()
    assert f.points.shape == (0, 3) and np.all(f.depth == 0)
