"""Perception skills: single-view pose refinement, held-object capture failure, localisation."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import rot_z, transform_points
from skills.goals import LocaliseGoal, PerceiveObjectGoal
from skills.perceive import PerceiveConfig, PerceiveObjectSkill, crop_object, estimate_object_pose, hand_geometry
from skills.result import FailureReason, SkillResult
from worlds.library.objects import get_object
from worlds.robot import kinematics as kin
from worlds.robot import urdf
from worlds.robot.interface import CameraFrame, CameraIntrinsics, HandState, IKResult


def _run(skill, n: int = 3000) -> SkillResult:  # type: ignore[no-untyped-def]
    for _ in range(n):
        r = skill.step()
        if r.done:
            return r
    raise AssertionError


def test_estimate_object_pose_refines_a_belief_from_a_partial_view() -> None:
    mug = get_object("mug-01")
    rng = np.random.default_rng(1)
    M = mug.shape.sample_surface(3000, rng)[0]
    true = np.eye(4)
    true[:3, :3] = rot_z(0.3)
    true[:3, 3] = (0.7, 0.1, 0.5)
    P = transform_points(true, M)
    P = P[P[:, 0] < 0.71]  # the side facing the robot only
    table = np.column_stack([rng.uniform(0.5, 0.9, 800), rng.uniform(-0.1, 0.3, 800),
                             np.full(800, 0.5 - mug.shape.extents()[2] / 2)])
    P = np.vstack([P + rng.normal(0, 0.001, P.shape), table])
    prior = true.copy()
    prior[:2, 3] += (0.025, -0.02)
    prior[:3, :3] = rot_z(0.1) @ prior[:3, :3]
    est = estimate_object_pose(P, prior, M)
    assert est.ok and np.linalg.norm(est.world2obj[:3, 3] - true[:3, 3]) < 0.008
    far = estimate_object_pose(P, np.array([[1, 0, 0, 3.0], [0, 1, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1.0]]), M)
    assert not far.ok and far.n_points == 0



def test_a_planar_refinement_moves_a_thin_box_in_the_floor_plane_only() -> None:
    # a pen known only by its box: the view shows its top, the box has a bottom face too, and
    # a free registration may put one on the other (in polar bench grasp the box sank 1-2.4 cm)
    from placer_core.shapes import Shape, box  # noqa: PLC0415

    rng = np.random.default_rng(4)
    M = Shape((box((0.16, 0.03, 0.015)),)).sample_surface(3000, rng)[0]
    true = np.eye(4)
    true[:3, :3] = rot_z(0.4)
    true[:3, 3] = (0.65, 0.05, 0.0075)
    P = transform_points(true, M)
    P = P[P[:, 2] > 0.004] + rng.normal(0, 0.001, (int((P[:, 2] > 0.004).sum()), 3))   # not its underside
    floor = np.column_stack([rng.uniform(0.4, 0.9, 3000), rng.uniform(-0.2, 0.3, 3000), rng.normal(0, 0.001, 3000)])
    prior = true.copy()
    prior[:2, 3] += (0.012, -0.01)
    prior[:3, :3] = rot_z(0.12) @ prior[:3, :3]
    est = estimate_object_pose(np.vstack([P, floor]), prior, M, planar_below=0.02)   # 1.5 cm high
    W = est.world2obj
    assert est.ok and est.fitness > 0.8
    assert W[2, 3] == prior[2, 3] and W[:3, 2] == pytest.approx(prior[:3, 2], abs=1e-12)   # height and tilt kept
    assert np.linalg.norm(W[:2, 3] - true[:2, 3]) < 0.006
    assert abs(np.arctan2(W[1, 0], W[0, 0]) - 0.4) < 0.05 or abs(abs(np.arctan2(W[1, 0], W[0, 0]) - 0.4) - np.pi) < 0.05


def test_the_support_is_cut_at_its_own_height_under_a_far_object_when_its_fit_is_tilted() -> None:
    # the floor's RANSAC fit is tilted by noise; 1.3 m from the world origin its height at the
    # origin was 6 mm off, the cut kept the floor around the mug and the pose fit 0.18
    mug = get_object("mug-01")
    rng = np.random.default_rng(2)
    M = mug.shape.sample_surface(3000, rng)[0]
    true = np.eye(4)
    true[:3, 3] = (-1.3, -0.35, mug.shape.extents()[2] / 2)
    P = transform_points(true, M)
    P = P[P[:, 0] > -1.31]
    tilt = 0.006   # rad about y: the floor under the mug at z = 0, at the origin 7.8 mm lower
    xy = np.column_stack([rng.uniform(-1.5, -1.1, 3000), rng.uniform(-0.55, -0.15, 3000)])
    floor = np.column_stack([xy, -tilt * (xy[:, 0] + 1.3) + rng.normal(0, 0.0015, 3000)])
    P = np.vstack([P + rng.normal(0, 0.001, P.shape), floor])
    Q = crop_object(P, true[:3, 3], 0.2, 0.12)
    assert len(Q) > 40 and Q[:, 2].min() > 0.004   # the floor is gone, the mug is kept
    est = estimate_object_pose(P, true @ np.array([[1, 0, 0, 0.02], [0, 1, 0, -0.02], [0, 0, 1, 0], [0, 0, 0, 1.0]]),
                               M)
    assert est.ok and est.fitness > 0.9 and np.linalg.norm(est.world2obj[:2, 3] - true[:2, 3]) < 0.008


def test_a_broad_flat_top_is_not_taken_for_the_support() -> None:
    # the box's 33 x 21 cm top was the crop's best plane: the cut above it left 6 points
    rng = np.random.default_rng(3)
    from placer_core.shapes import Shape, box  # noqa: PLC0415

    shape = Shape((box((0.33, 0.21, 0.12)),))
    true = np.eye(4)
    true[:3, 3] = (1.0, 0.5, 0.06)
    M = shape.sample_surface(4000, rng)[0]
    P = transform_points(true, M)
    P = P[(P[:, 2] > 0.11) | (P[:, 0] < 0.84)]   # the top and the side facing the camera
    xy = np.column_stack([rng.uniform(0.8, 1.2, 2500), rng.uniform(0.3, 0.7, 2500)])
    xy = xy[~((np.abs(xy[:, 0] - 1.0) < 0.165) & (np.abs(xy[:, 1] - 0.5) < 0.105))]   # under the box: hidden
    P = np.vstack([P + rng.normal(0, 0.0015, P.shape), np.column_stack([xy, rng.normal(0, 0.0015, len(xy))])])
    Q = crop_object(P, true[:3, 3], 0.2, 0.12)
    assert len(Q) > 500 and Q[:, 2].min() > 0.004 and Q[:, 2].max() > 0.11   # the box, top and side


def test_the_crop_keeps_the_largest_cluster_near_the_belief_and_what_stands_over_it() -> None:
    # a glass seen as its foot (small, nearest the belief) and its bowl (the stem unseen), and a
    # neighbour 15 cm away: the nearest cluster alone was the foot (22 of 232 points)
    rng = np.random.default_rng(4)
    c = np.array([0.5, 0.2, 0.07])

    def blob(centre: tuple[float, float, float], n: int, r: float, dz: float) -> np.ndarray:
        a = rng.uniform(0, 2 * np.pi, n)
        rr = r * np.sqrt(rng.uniform(0, 1, n))
        return np.column_stack([centre[0] + rr * np.cos(a), centre[1] + rr * np.sin(a),
                                centre[2] + rng.uniform(-dz, dz, n)])

    foot = blob((0.505, 0.2, 0.02), 30, 0.025, 0.008)
    bowl = blob((0.53, 0.215, 0.12), 300, 0.05, 0.025)
    other = blob((0.5, 0.05, 0.05), 300, 0.03, 0.04)
    floor = np.column_stack([rng.uniform(0.3, 0.7, 3000), rng.uniform(0.0, 0.4, 3000), rng.normal(0, 0.0015, 3000)])
    Q = crop_object(np.vstack([foot, bowl, other, floor]), c, 0.2, 0.14)
    assert len(Q) == len(foot) + len(bowl)
    assert np.all(np.hypot(Q[:, 0] - 0.5, Q[:, 1] - 0.05) > 0.06)   # nothing of the neighbour


def test_the_crop_widens_to_take_in_an_object_longer_than_it() -> None:
    # a garment 1.0 x 0.45 m lying flat on the floor (2 cm thick), seen from above, and a small
    # box 0.12 m beyond its end: the 0.25 m crop cut the garment to a 0.5 m piece
    from skills.perceive import crop_whole_object  # noqa: PLC0415

    rng = np.random.default_rng(5)
    floor = np.column_stack([rng.uniform(-1.5, 1.5, 40000), rng.uniform(-1.5, 1.5, 40000),
                             rng.normal(0, 0.0015, 40000)])
    under = (np.abs(floor[:, 0]) < 0.5) & (np.abs(floor[:, 1]) < 0.225)
    garment = np.column_stack([rng.uniform(-0.5, 0.5, 9000), rng.uniform(-0.225, 0.225, 9000),
                               0.02 + rng.normal(0, 0.0015, 9000)])
    box = np.column_stack([rng.uniform(0.62, 0.72, 400), rng.uniform(-0.05, 0.05, 400), rng.uniform(0.0, 0.1, 400)])
    view = np.vstack([floor[~under], garment, box])
    centre = np.array([0.05, 0.0, 0.01])
    cut = crop_object(view, centre, 0.25, 0.3)
    whole = crop_whole_object(view, centre, 0.25, 0.3, max_radius=0.7)
    assert float(np.ptp(cut[:, 0])) < 0.51
    assert float(np.ptp(whole[:, 0])) > 0.97 and float(np.ptp(whole[:, 1])) > 0.43, np.ptp(whole, axis=0)
    assert not np.any(whole[:, 0] > 0.55)   # nothing of the box beyond it
    # an object well inside the first crop is cropped as before
    small = crop_whole_object(view, np.array([0.67, 0.0, 0.05]), 0.25, 0.3)
    assert len(small) == len(crop_object(view, np.array([0.67, 0.0, 0.05]), 0.25, 0.3)) > 300


def test_hand_geometry_covers_palm_and_fingers() -> None:
    g = hand_geometry((0.0, 0.0, 0.0))
    assert g.link_points is not None and g.shape is not None
    m = g.mask(np.array([[urdf.FINGER_X, urdf.SPREAD_Y, 0.05], [0.0, 0.0, -0.04], [0.0, 0.0, 0.15]]), 0.005, 0.02)
    assert m.tolist() == [True, True, False]


class _FakeRobot:
    """Arm from the real kinematics; a camera that sees nothing (sensor dropout), or with
    ``far_points`` a wall 3 m away and nothing near the hand (the held object hidden)."""

    def __init__(self, far_points: bool = False, holding: bool = True) -> None:
        b2s, f2h = urdf.base2shoulder(), urdf.flange2hand()
        outer = self

        class Arm:
            q = np.zeros(7)

            def joint_positions(self) -> np.ndarray:
                return self.q.copy()

            def set_joint_targets(self, q: np.ndarray) -> None:
                self.q = np.asarray(q).copy()

            def at_target(self, tol: float = 0.01) -> bool:
                return True

            def fk(self, q: np.ndarray | None = None) -> np.ndarray:
                return kin.fk(self.q if q is None else q, b2s, f2h)

            def ik(self, T: np.ndarray, q0: np.ndarray | None = None) -> IKResult:
                return kin.ik(np.linalg.inv(b2s) @ T, q0, flange2tool=f2h)

        class Cam:
            def look_at(self, p: np.ndarray) -> None:
                pass

            def capture(self) -> CameraFrame:
                z = np.zeros((2, 2))
                e = np.zeros((0, 3))
                P = np.random.default_rng(0).uniform((3.0, -1.0, 0.0), (3.0, 1.0, 2.0), (200, 3)) if far_points else e
                C = np.full((len(P), 3), 0.5)
                return CameraFrame(z, np.zeros((2, 2, 3), np.uint8), P, C, np.zeros(len(P), np.int64), np.eye(4),
                                   np.eye(4), CameraIntrinsics(), 0.0, np.zeros((2, 2), np.int64),
                                   np.zeros((2, 2), np.int64), np.eye(4))

        class Hand:
            def state(self) -> HandState:
                return HandState(True, (1.0, 1.0, 1.0), (holding,) * 3, holding)

        class Base:
            def odometry(self) -> np.ndarray:
                return np.eye(4)

        self.arm, self.camera, self.hand, self.base = Arm(), Cam(), Hand(), Base()
        _ = outer

    def sim_step(self, n: int = 1) -> None:
        pass


def test_perceive_reports_perception_failed_without_depth() -> None:
    sk = PerceiveObjectSkill(_FakeRobot(), None)  # type: ignore[arg-type]
    sk.start(PerceiveObjectGoal("mug-01"))
    res = _run(sk)
    assert res.reason is FailureReason.PERCEPTION_FAILED


def test_a_held_object_hidden_in_the_views_keeps_the_grasps_belief() -> None:
    prior = np.eye(4)
    prior[:3, 3] = (0.0, 0.0, 0.12)
    sk = PerceiveObjectSkill(_FakeRobot(far_points=True), None)  # type: ignore[arg-type]
    sk.start(PerceiveObjectGoal("mouse-01", prior_model="mouse-01", prior_hand2obj=prior))
    res = _run(sk)
    assert res.ok and res.data["kept_prior"] and res.data["observation"] is None
    assert res.data["model_id"] == "mouse-01" and res.data["matches_expected"]
    np.testing.assert_array_equal(res.data["hand2obj"], prior)
    assert res.data["views"] >= 3
    # no prior to keep, or the setting off: the capture's failure stands
    sk = PerceiveObjectSkill(_FakeRobot(far_points=True), None)  # type: ignore[arg-type]
    sk.start(PerceiveObjectGoal("mouse-01"))
    assert _run(sk).reason is FailureReason.PERCEPTION_FAILED
    sk = PerceiveObjectSkill(_FakeRobot(far_points=True), None,  # type: ignore[arg-type]
                             config=PerceiveConfig(keep_prior_when_hidden=False))
    sk.start(PerceiveObjectGoal("mouse-01", prior_model="mouse-01", prior_hand2obj=prior))
    assert _run(sk).reason is FailureReason.PERCEPTION_FAILED


def test_an_empty_hand_at_the_views_is_an_object_lost() -> None:
    sk = PerceiveObjectSkill(_FakeRobot(far_points=True, holding=False), None)  # type: ignore[arg-type]
    sk.start(PerceiveObjectGoal("mouse-01", prior_model="mouse-01", prior_hand2obj=np.eye(4)))
    res = _run(sk)
    assert res.reason is FailureReason.OBJECT_LOST and "holds nothing" in res.message


# --- pybullet ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def office2():  # type: ignore[no-untyped-def]
    from skills.localise import room_map_from_geometry  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.room import build_room  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    scene = load_scene("office-2")
    c = BulletClient()
    room = build_room(c, scene, 0)
    sx, sy = scene.room.size
    rmap = room_map_from_geometry([(p.shape, p.world2shape) for p in room.static],
                                  np.array([[-sx / 2, -sy / 2], [sx / 2, sy / 2]]))
    yield c, scene, rmap
    c.close()


@pytest.mark.sim
def test_localisation_recovers_injected_10cm_5deg_error(office2) -> None:  # type: ignore[no-untyped-def]
    from skills.localise import LocaliseSkill  # noqa: PLC0415
    from skills.perception.localisation import pose_error  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415

    c, scene, rmap = office2
    robot = PolarRobot(c, scene.world2robot(), PolarConfig(kinect=KinectConfig(resolution_scale=0.5)))
    true = robot.true_world2base()  # ground truth: to inject the error and to score
    guess = true.copy()
    guess[:2, 3] += (0.08, -0.06)
    guess[:3, :3] = rot_z(np.radians(5.0)) @ guess[:3, :3]
    robot.base.reset_odometry(guess)
    sk = LocaliseSkill(robot, rmap)
    sk.start(LocaliseGoal())
    res = _run(sk)
    assert res.ok, res.message
    t, r = pose_error(true, robot.base.odometry())
    assert t < 0.02 and r < 0.5
    assert pose_error(true, guess)[0] == pytest.approx(0.1)


@pytest.mark.sim
def test_localisation_fails_on_sensor_dropout(office2) -> None:  # type: ignore[no-untyped-def]
    from skills.localise import LocaliseSkill  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.robot.interface import FaultPlan  # noqa: PLC0415

    c, scene, rmap = office2
    robot = PolarRobot(c, scene.world2robot(), PolarConfig(kinect=KinectConfig(resolution_scale=0.5)),
                       faults=FaultPlan(sensor_dropout_prob=1.0))
    before = robot.base.odometry()
    sk = LocaliseSkill(robot, rmap)
    sk.start(LocaliseGoal())
    res = _run(sk)
    assert res.reason is FailureReason.LOCALISATION_FAILED
    assert np.allclose(robot.base.odometry(), before)  # odometry untouched on failure


@pytest.mark.parametrize(("floor_sigma", "kept"), [(0.0013, True), (0.0026, False)])
def test_the_support_cut_follows_the_view_noise(floor_sigma: float, kept: bool) -> None:
    # a 6 mm thick bar lying on the floor: above an averaged view's floor (1.3 mm noise, cut at
    # three sigmas, 4 mm) its top stays; one frame's floor (2.6 mm) is cut near 8 mm, it goes
    rng = np.random.default_rng(5)
    bar = np.column_stack([rng.uniform(0.4, 0.56, 200), rng.uniform(0.198, 0.202, 200),
                           0.006 + rng.normal(0, 0.001, 200)])
    floor = np.column_stack([rng.uniform(0.3, 0.7, 3000), rng.uniform(0.0, 0.4, 3000),
                             rng.normal(0, floor_sigma, 3000)])
    Q = crop_object(np.vstack([bar, floor]), np.array([0.48, 0.2, 0.003]), 0.2, 0.0075)
    n_bar = int(np.sum(np.abs(Q[:, 1] - 0.2) < 0.003))
    assert n_bar > 170 if kept else n_bar < 40, n_bar
    if kept:   # and what is kept is the bar, not the floor's noise
        assert len(Q) - n_bar < 10


def test_the_support_cut_keeps_a_thin_object_of_another_colour() -> None:
    # the same bar in one frame's noise (2.6 mm: cut near 8 mm, its top goes), now with colours:
    # blue on a beige floor it stays, beige like the floor it goes as before; no floor point kept
    rng = np.random.default_rng(5)
    bar = np.column_stack([rng.uniform(0.4, 0.56, 200), rng.uniform(0.198, 0.202, 200),
                           0.006 + rng.normal(0, 0.001, 200)])
    floor = np.column_stack([rng.uniform(0.3, 0.7, 3000), rng.uniform(0.0, 0.4, 3000),
                             rng.normal(0, 0.0026, 3000)])
    P, beige = np.vstack([bar, floor]), np.array([0.73, 0.69, 0.64])
    for bar_rgb, kept in (((0.1, 0.2, 0.8), True), (tuple(beige), False)):
        C = np.vstack([np.tile(bar_rgb, (200, 1)), np.tile(beige, (3000, 1))])
        Q = crop_object(P, np.array([0.48, 0.2, 0.003]), 0.2, 0.0075, colors=C)
        n_bar = int(np.sum(np.abs(Q[:, 1] - 0.2) < 0.003))
        assert (n_bar > 170 and len(Q) - n_bar < 10) if kept else n_bar < 40, (bar_rgb, n_bar, len(Q))
    with pytest.raises(ValueError, match="crop_object colors"):
        crop_object(P, np.array([0.48, 0.2, 0.003]), 0.2, 0.0075, colors=C[:5])


def test_a_re_detected_object_keeps_a_colour_for_each_of_its_points() -> None:
    # the segment fuses a perceived object's cloud and colours row by row: a re-detection from
    # close range that replaced the points and kept the old colours crashed office-1 (129 colours)
    from skills.registry import _colours_of  # noqa: PLC0415

    rng = np.random.default_rng(0)
    view = rng.uniform(-1, 1, size=(500, 3))
    colors = rng.uniform(0, 1, size=(500, 3))
    pick = rng.choice(500, size=37, replace=False)
    got = _colours_of(view[pick], view, colors)
    assert got.shape == (37, 3) and np.array_equal(got, colors[pick])
    assert _colours_of(np.zeros((0, 3)), view, colors).shape == (0, 3)
