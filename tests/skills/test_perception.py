"""Perception layer on synthetic raycast clouds (no simulator)."""

import numpy as np
import pytest

from placer_core.geometry import invert_transform, random_rotation, rot_x, rot_y, rot_z, transform_points
from placer_core.shapes import Shape, box, cylinder
from skills.perception.capture import CaptureConfig, CaptureView, HandGeometry, capture_object, fuse_views
from skills.perception.evaluation import (
    LocalisationCase,
    RegistrationCase,
    SegmentationCase,
    evaluate_localisation,
    evaluate_registration,
    evaluate_segmentation,
    perception_report,
)
from skills.perception.localisation import MapLocaliser, RoomMap, ScanOdometry, pose_error
from skills.perception.registration import ModelLibrary, complete_object
from skills.perception.results import Reason
from skills.perception.segmentation import area_iou, object_recall, segment_scene
from skills.perception.symmetry import detect_symmetry, rotation_error_deg
from skills.perception.synthetic import PinholeCamera, RaycastScene, look_at, synthetic_room
from skills.perception.verification import compare_placement, observe_area

SHAPES = {
    "mug": Shape((cylinder(0.04, 0.10), box((0.03, 0.012, 0.06), at=(0.052, 0, 0)))),
    "box": Shape((box((0.12, 0.07, 0.04)), box((0.03, 0.03, 0.02), at=(0.03, 0.01, 0.03)))),
    "bottle": Shape((cylinder(0.035, 0.16, at=(0, 0, -0.02)), cylinder(0.015, 0.05, at=(0, 0, 0.085)))),
    "lshape": Shape((box((0.15, 0.03, 0.03)), box((0.03, 0.03, 0.10), at=(0.06, 0, 0.065)))),
}
CAM = look_at((0.8, 0.0, 1.2), (0.0, 0.0, 1.0))
HAND = Shape((box((0.08, 0.08, 0.03), at=(0, 0, -0.09)), box((0.015, 0.015, 0.06), at=(0.0, 0.06, -0.05))))


def _world2hand(k: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot_z(2 * np.pi * k / 5) @ rot_x(0.4 * (k % 2))
    T[:3, 3] = [0.0, 0.0, 1.0]
    return T


def _views(shape: Shape, hand2obj: np.ndarray, rng: np.random.Generator, noise: float = 1.425e-3,
           hand: Shape | None = None) -> list[CaptureView]:
    out = []
    for k in range(5):
        W = _world2hand(k)
        sc = RaycastScene()
        m = shape.mesh()
        m.apply_transform(W @ hand2obj)
        sc.add(m, 1)
        if hand is not None:
            h = hand.mesh()
            h.apply_transform(W)
            sc.add(h, 2)
        v = sc.render(CAM, rng, noise_coeff=noise)
        out.append(CaptureView(v.points_world, W))
    return out


def _partial(shape: Shape, hand2obj: np.ndarray, rng: np.random.Generator, noise: float = 1.425e-3) -> np.ndarray:
    return fuse_views(_views(shape, hand2obj, rng, noise)).points


@pytest.fixture(scope="module")
def library() -> ModelLibrary:
    lib = ModelLibrary.from_shapes(SHAPES)
    lib.prepare_all()
    return lib


@pytest.mark.parametrize("name", ["lshape", "mug"])
def test_registration_recovers_known_transform(library: ModelLibrary, name: str) -> None:
    rng = np.random.default_rng(3)
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = random_rotation(rng)
    hand2obj[:3, 3] = [0.01, -0.02, 0.03]
    obs = complete_object(_partial(SHAPES[name], hand2obj, rng), None, library)
    assert obs.model_id == name and obs.reason is None
    sym = detect_symmetry(library.prepared(name).points)
    assert rotation_error_deg(obs.hand2obj[:3, :3], hand2obj[:3, :3], sym) < 5.0
    assert np.linalg.norm(obs.hand2obj[:3, 3] - hand2obj[:3, 3]) < 0.01
    assert obs.fitness > 0.9 and obs.rmse < 0.003
    # completed cloud is the model in the hand frame: it covers the whole model, not just the partial
    assert len(obs.cloud) == len(library.prepared(name).points)


def test_a_large_object_registers_with_a_dense_enough_model() -> None:
    # a 0.6 m folded garment-like sheet: at a fixed 20,000 model points they are 5 mm apart and
    # the true fit's rmse (distance to the nearest model point) failed the 3 mm threshold
    sheet = Shape((box((0.6, 0.4, 0.02)), box((0.2, 0.1, 0.08), at=(0.2, 0.15, 0.05))))
    lib = ModelLibrary.from_shapes({"sheet": sheet, "mug": SHAPES["mug"]})
    assert len(lib.prepared("sheet").points) > 100_000 and len(lib.prepared("mug").points) <= 20_000
    assert lib.prepared("sheet").voxel == pytest.approx(0.006, abs=1e-3) and lib.prepared("mug").voxel == 0.005
    rng = np.random.default_rng(2)
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = rot_x(0.3) @ rot_z(0.4)
    obs = complete_object(_partial(sheet, hand2obj, rng), None, lib)
    assert obs.model_id == "sheet" and obs.rmse < 0.003
    assert np.linalg.norm(obs.hand2obj[:3, 3] - hand2obj[:3, 3]) < 0.01


def test_registration_repeats_itself_bit_for_bit(library: ModelLibrary) -> None:
    # a mission replayed from its seed must perceive the same: FGR sampled unseeded and
    # open3d's threaded sums varied, so the same partial gave a different pose every call
    from skills.perception.registration import register_candidates  # noqa: PLC0415

    hand2obj = np.eye(4)
    hand2obj[:3, :3] = rot_x(0.3) @ rot_z(0.4)
    P = _partial(SHAPES["mug"], hand2obj, np.random.default_rng(2))
    runs = [[(c.model_id, c.obj2hand.tobytes(), c.fitness) for c in register_candidates(P, library)]
            for _ in range(3)]
    assert runs[0] == runs[1] == runs[2]


def test_colour_tells_apart_models_the_geometry_cannot() -> None:
    # mug variants, pens and spoons fit one cloud equally well (fitness 1.0, RMSE within 0.3 mm)
    P, _ = SHAPES["mug"].sample_surface(20_000, np.random.default_rng(0))
    red, blue = np.tile((0.8, 0.2, 0.2), (len(P), 1)), np.tile((0.2, 0.3, 0.8), (len(P), 1))
    lib = ModelLibrary({"mug-red": (P, None, red), "mug-blue": (P.copy(), None, blue)})
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = rot_x(0.3) @ rot_z(0.4)
    partial = _partial(SHAPES["mug"], hand2obj, np.random.default_rng(2))
    shade = np.random.default_rng(3).uniform(0.5, 1.0, (len(partial), 1))  # the Kinect's lighting
    for colour, want in (((0.8, 0.2, 0.2), "mug-red"), ((0.2, 0.3, 0.8), "mug-blue")):
        obs = complete_object(partial, shade * np.asarray(colour), lib)
        assert obs.model_id == want


def test_ransac_global_registration_also_works(library: ModelLibrary) -> None:
    rng = np.random.default_rng(5)
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = rot_y(0.7) @ rot_z(2.0)
    obs = complete_object(_partial(SHAPES["lshape"], hand2obj, rng), None, library, method="ransac")
    assert obs.model_id == "lshape"
    assert rotation_error_deg(obs.hand2obj[:3, :3], hand2obj[:3, :3]) < 5.0


def test_new_object_is_reported_unmodelled(library: ModelLibrary) -> None:
    rng = np.random.default_rng(1)
    cup = Shape((cylinder(0.03, 0.08),))
    P = _partial(cup, np.eye(4), rng)
    obs = complete_object(P, None, library)
    assert obs.model_id is None and obs.reason in (Reason.NO_MODEL_FITS, Reason.NO_CANDIDATE)
    assert len(obs.cloud) == len(P)  # the raw cloud is kept
    assert np.allclose(obs.hand2obj[:3, 3], (P.min(0) + P.max(0)) / 2)
    few = complete_object(P[:10], None, library)
    assert few.reason == Reason.TOO_FEW_POINTS and not few.ok


def test_capture_fusion_removes_hand_points(library: ModelLibrary) -> None:
    rng = np.random.default_rng(2)
    views = _views(SHAPES["box"], np.eye(4), rng, hand=HAND)
    raw = np.concatenate([transform_points(invert_transform(v.world2hand), v.points_world) for v in views])
    in_hand = np.zeros(len(raw), dtype=bool)
    for p in HAND.parts:
        in_hand |= p.contains(raw, margin=-0.002)
    assert in_hand.sum() > 200  # the views do see the hand
    hand = HandGeometry(shape=HAND)
    fused = fuse_views(views, hand, CaptureConfig())
    assert fused.reason is None and fused.n_hand_removed >= in_hand.sum() * 0.9
    left = np.zeros(len(fused.points), dtype=bool)
    for p in HAND.parts:
        left |= p.contains(fused.points, margin=-0.002)
    assert left.mean() < 0.01
    # without removal the hand pollutes the cloud
    assert fuse_views(views, None).points[:, 2].min() < -0.05 < fused.points[:, 2].min()
    obs = capture_object(views, hand, library)
    assert obs.model_id == "box"
    assert np.linalg.norm(obs.hand2obj[:3, 3]) < 0.01


@pytest.fixture(scope="module")
def room_view() -> tuple:
    room = synthetic_room()
    v = room.scene.render(look_at((-0.5, -1.0, 1.5), (0.8, 1.5, 0.5)), np.random.default_rng(0))
    return room, v


def test_segmentation_finds_every_area(room_view: tuple) -> None:
    room, v = room_view
    seg = segment_scene(v.points_world)
    ious = area_iou(seg, v.labels, room.kinds)
    names = {room.names[k] for k in ious}
    assert {"floor", "table", "shelf", "table_rack"} <= names
    assert min(ious.values()) > 0.75, {room.names[k]: x for k, x in ious.items()}
    found = object_recall(seg, v.labels, room.kinds)
    assert {room.names[k] for k in found} == {"mug", "box"} and all(found.values())
    # objects rest on the table plane
    table = max(seg.areas, key=lambda s: int(np.sum(v.labels[s.indices] == 10)))
    for o in seg.objects:
        if np.mean(v.labels[o.indices] >= 20) > 0.5:
            assert seg.segments[o.support] is table
    # walls are not areas
    assert all(np.mean(v.labels[s.indices] <= 4) < 0.5 or s.structure == "floor" for s in seg.areas)


def _base(x: float, y: float, yaw: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw)
    T[:3, 3] = [x, y, 0.0]
    return T


@pytest.fixture(scope="module")
def mapped_room() -> tuple:
    room = synthetic_room()
    rng = np.random.default_rng(0)
    cam = PinholeCamera().decimated(4)
    opt = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
    b2s = np.eye(4)
    b2s[:3, :3] = rot_y(np.radians(25)) @ opt
    b2s[:3, 3] = [0.1, 0.0, 1.4]
    scans = []
    for x, y in ((0.0, 0.0), (-1.0, -0.5)):
        for yaw in np.linspace(0, 2 * np.pi, 6, endpoint=False):
            W = _base(x, y, yaw) @ b2s
            scans.append((room.scene.render(W, rng, cam).points_camera, W))
    return room, cam, b2s, RoomMap.from_scans(scans)


def test_localisation_recovers_injected_error(mapped_room: tuple) -> None:
    room, cam, b2s, rmap = mapped_room
    rng = np.random.default_rng(7)
    loc = MapLocaliser(rmap, b2s)
    cases, errs = [], []
    for yaw in (0.5, 2.2, -2.0):
        true = _base(rng.uniform(-1.2, 0.8), rng.uniform(-0.8, 0.4), yaw)
        d = rng.normal(size=2)
        d *= 0.1 / np.linalg.norm(d)
        guess = true @ _base(d[0], d[1], np.radians(5))
        scan = room.scene.render(true @ b2s, rng, cam).points_camera
        assert pose_error(true, guess)[0] == pytest.approx(0.1) and pose_error(true, guess)[1] == pytest.approx(5.0)
        L = loc.localise(scan, guess)
        assert L.ok and L.covariance is not None and np.all(np.diag(L.covariance) > 0)
        errs.append(pose_error(true, L.world2base))
        cases.append(LocalisationCase(scan, true, guess))
    # KNOWN LIMITATION: single scans from some poses are degenerate (about 1 in 5 random poses
    # converges 4-25 cm off); the majority must be within 2 cm / 1 deg.
    good = [t < 0.02 and r < 1.0 for t, r in errs]
    assert sum(good) >= 2, errs
    rep = evaluate_localisation(cases, loc)
    assert rep["odometry_err_m"] == pytest.approx(0.1) and rep["icp_err_m"] < 0.02
    assert loc.localise(np.zeros((5, 3)) + 1.0, np.eye(4)).reason == Reason.TOO_FEW_POINTS


def test_localise_many_refines_guesses_that_land_together_once(mapped_room: tuple) -> None:
    room, cam, b2s, rmap = mapped_room
    rng = np.random.default_rng(11)
    loc = MapLocaliser(rmap, b2s)
    true = _base(-0.3, -0.2, 0.5)
    guess = true @ _base(0.06, -0.05, np.radians(4))
    scan = room.scene.render(true @ b2s, rng, cam).points_camera
    near = [guess @ _base(0.0, 0.0, np.radians(dy)) for dy in (0.0, 3.0, -3.0)]
    many = loc.localise_many(scan, near, agree_m=0.03, agree_deg=1.5)
    assert len(many) == 1 and many[0].ok                        # the three land together: refined once
    assert pose_error(true, many[0].world2base)[0] < 0.02
    one = loc.localise(scan, guess)
    t, r = pose_error(one.world2base, many[0].world2base)
    assert t < 0.005 and r < 0.3                                # the same answer as a single localise
    # with no room to agree, every guess is refined and scored on its own
    assert len(loc.localise_many(scan, near, agree_m=0.0, agree_deg=0.0)) == 3
    few = loc.localise_many(np.zeros((5, 3)) + 1.0, near, 0.03, 1.5)
    assert [f.reason for f in few] == [Reason.TOO_FEW_POINTS] * 3


def test_kiss_frame_to_frame_tracks_motion(mapped_room: tuple) -> None:
    room, cam, b2s, _ = mapped_room
    rng = np.random.default_rng(9)
    true0 = _base(0.2, -0.3, 0.4)
    odo = ScanOdometry(true0, b2s)
    for k in range(3):
        true = true0 @ _base(0.1 * k, 0.0, np.radians(3) * k)
        scan = room.scene.render(true @ b2s, rng, cam).points_camera
        L = odo.update(scan, true0 @ _base(0.11 * k, 0.01 * k, 0.06 * k))
    t, r = pose_error(true, L.world2base)
    assert t < 0.02 and r < 1.0


def test_verification_measures_placement_error() -> None:
    rng = np.random.default_rng(4)
    obj = SHAPES["box"]
    planned = np.eye(4)
    planned[:3, 3] = [0.5, 0.0, 0.72 + 0.02]
    actual = planned.copy()
    actual[:3, 3] += [0.02, 0.0, 0.0]
    sc = RaycastScene()
    m = obj.mesh()
    m.apply_transform(actual)
    sc.add(m, 1)
    eye = (0.0, -0.8, 1.5)
    v = sc.render(look_at(eye, (0.5, 0.0, 0.74)), rng)
    model, _ = obj.sample_surface(8000, rng)
    chk = compare_placement(v.points_world, model, planned, viewpoint_world=eye)
    assert chk.ok and abs(chk.shift_m - 0.02) < 0.006 and chk.rot_deg < 3.0
    far = planned.copy()
    far[:3, 3] += [0.5, 0.0, 0.0]
    assert compare_placement(v.points_world, model, far, viewpoint_world=eye).reason == Reason.NOT_FOUND
    area = np.eye(4)
    area[:3, 3] = [0.5, 0.0, 0.72]
    ao = observe_area("table", v.points_world, area, (-0.3, -0.3, 0.0), (0.3, 0.3, 0.3))
    assert ao.ok and np.all(ao.cloud[:, 2] >= 0.0) and len(ao.cloud) >= 0.98 * len(v.points_world)
    assert observe_area("x", v.points_world, area, (1, 1, 1), (2, 2, 2)).reason == Reason.EMPTY_AREA


def test_verification_keeps_the_plan_unless_the_view_contradicts_it() -> None:
    # one sparse view of a bowl resting (within 1 cm) where planned fits as well tilted: ICP
    # alone reported it 10 deg off here, and 30-64 deg off in 8 of 20 robot trials
    from worlds.library.objects import get_object  # noqa: PLC0415

    bowl = get_object("bowl").shape
    lo = float(bowl.mesh().bounds[0][2])
    eye = (0.0, 0.3, 1.7)
    model, _ = bowl.sample_surface(6000, np.random.default_rng(0))

    def view(world2obj: np.ndarray) -> np.ndarray:
        sc = RaycastScene()
        table = Shape((box((0.6, 0.6, 0.02)),)).mesh()
        table.apply_transform(transform_from_xyz(0.5, 0.0, 0.71))
        sc.add(table, 2)
        m = bowl.mesh()
        m.apply_transform(world2obj)
        sc.add(m, 1)
        P = sc.render(look_at(eye, (0.5, 0.0, 0.75)), np.random.default_rng(1), noise_coeff=2.85e-3).points_world[::4]
        return P[np.linalg.norm(P - world2obj[:3, 3], axis=1) <= 0.3]

    planned = transform_from_xyz(0.5, 0.0, 0.72 - lo)
    actual = planned.copy()
    actual[:3, 3] += (0.008, 0.006, 0.0)
    chk = compare_placement(view(actual), model, planned, tolerance=0.012, viewpoint_world=eye, min_fraction=0.4)
    assert chk.ok and chk.rot_deg < 3.0
    tilted = planned.copy()
    tilted[:3, :3] = rot_x(np.radians(35.0))
    tilted[2, 3] += 0.02
    chk = compare_placement(view(tilted), model, planned, tolerance=0.012, viewpoint_world=eye, min_fraction=0.4)
    assert chk.rot_deg > 20.0  # a real tilt still shows


def transform_from_xyz(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def test_evaluate_functions_report_issue_json(library: ModelLibrary, room_view: tuple) -> None:
    rng = np.random.default_rng(11)
    cases = []
    for level in (1.0, 2.0):
        T = np.eye(4)
        T[:3, :3] = random_rotation(rng)
        cases.append(RegistrationCase(_partial(SHAPES["lshape"], T, rng, 1.425e-3 * level), "lshape", T, level))
    cases.append(RegistrationCase(_partial(Shape((cylinder(0.03, 0.08),)), np.eye(4), rng), None, np.eye(4), 1.0))
    reg = evaluate_registration(cases, library)
    assert reg["success_rate"] == 1.0 and reg["unmodelled_correct_rate"] == 1.0 and reg["failures"] == []
    wrong = evaluate_registration([RegistrationCase(cases[0].partial, "mug", cases[0].hand2obj, 1.0)], library)
    assert [f["model_id"] for f in wrong["failures"]] == ["mug"] and wrong["failures"][0]["pred"] == "lshape"
    assert [p["noise_level"] for p in reg["per_noise_level"]] == [1.0, 2.0]
    room, v = room_view
    seg = evaluate_segmentation([SegmentationCase(v.points_world, v.labels, room.kinds)])
    assert seg["area_iou"] > 0.8 and seg["object_recall"] == 1.0
    loc = {"odometry_err_m": 0.1, "icp_err_m": 0.002, "icp_err_deg": 0.02, "timing_ms": {"localisation": 100.0}}
    rep = perception_report(reg, seg, loc)
    assert set(rep) == {"registration", "segmentation", "localisation", "timing_ms"}
    assert {"registration", "segmentation", "localisation"} <= set(rep["timing_ms"])
    assert {"success_rate", "median_rmse_m", "median_rot_err_deg", "per_noise_level"} <= set(rep["registration"])


def test_capture_self_filter_removes_the_arm_it_knows_of() -> None:
    """The wrist and forearm fill much of an in-hand view; the arm model posed per view removes them."""
    from worlds.robot.arm_model import ArmModel  # noqa: PLC0415

    rng = np.random.default_rng(5)
    arm = ArmModel()
    q = np.array([0.2, 0.6, -0.1, 1.7, 0.3, 0.8, -0.4])
    parts = arm.parts_in_hand(q, (1.2, 1.2, 1.2), first_link=3)
    hand2obj = np.eye(4)
    hand2obj[2, 3] = 0.09
    views = []
    for k in range(5):
        W = _world2hand(k)
        sc = RaycastScene()
        m = SHAPES["box"].mesh()
        m.apply_transform(W @ hand2obj)
        sc.add(m, 1)
        for shape, hand2part in parts:
            pm = shape.mesh()
            pm.apply_transform(W @ hand2part)
            sc.add(pm, 2)
        v = sc.render(CAM, rng, noise_coeff=1.425e-3)
        views.append(CaptureView(v.points_world, W, None, parts))
    raw = fuse_views([CaptureView(v.points_world, v.world2hand) for v in views])
    fused = fuse_views(views)
    obj = transform_points(hand2obj, SHAPES["box"].sample_surface(4000, rng)[0])
    from skills.perception.clouds import nearest_distances  # noqa: PLC0415

    off_raw = float(np.mean(nearest_distances(raw.points, obj) > 0.01))
    off = float(np.mean(nearest_distances(fused.points, obj) > 0.01))
    assert off_raw > 0.3          # without the filter a third of the cloud or more is the arm
    assert off < 0.03 and fused.n_hand_removed > 0
    assert len(fused.points) > 200


def test_upright_box_pose_follows_a_lying_objects_yaw() -> None:
    from skills.perception.clouds import upright_box_pose  # noqa: PLC0415

    rng = np.random.default_rng(0)
    book = Shape((box((0.18, 0.11, 0.022)),))       # lying flat ...
    for yaw in (0.0, 0.6, 2.3):                     # ... at three angles
        W = np.eye(4)
        W[:3, :3] = rot_z(yaw)
        W[:3, 3] = (0.4, -0.2, 0.011)
        P = book.sample_surface(3000, rng)[0] @ W[:3, :3].T + W[:3, 3]
        T = upright_box_pose(P)
        local = (P - T[:3, 3]) @ T[:3, :3]
        assert np.allclose(local.max(0) - local.min(0), (0.18, 0.11, 0.022), atol=0.004), yaw
        assert np.allclose(T[:3, 3], W[:3, 3], atol=0.003) and T[2, 2] == 1.0
        assert abs(np.sin(np.arctan2(T[1, 0], T[0, 0]) - yaw)) < 0.03   # its x along the book's length
        assert np.allclose(upright_box_pose(P[::-1]), T)   # the same cloud, the same frame


def test_stray_points_around_a_far_cluster_neither_widen_nor_turn_its_box() -> None:
    from skills.perception.clouds import trimmed_bounds, upright_box_pose  # noqa: PLC0415

    rng = np.random.default_rng(1)
    # a book standing on its edge, 2.2 cm thick, turned 0.5 rad, as a cluster with 1 % of its
    # points strewn up to 4 cm around its foot (what a 2.5 m view leaves: office-1's survey)
    book = Shape((box((0.18, 0.022, 0.24), at=(0.0, 0.0, 0.12)),))
    W = np.eye(4)
    W[:3, :3] = rot_z(0.5)
    W[:3, 3] = (1.0, 0.5, 0.0)
    P = book.sample_surface(2000, rng)[0] @ W[:3, :3].T + W[:3, 3]
    stray = W[:3, 3] + np.column_stack([rng.uniform(-0.13, 0.13, 20), rng.uniform(-0.05, 0.05, 20),
                                        rng.uniform(0.0, 0.03, 20)]) @ W[:3, :3].T
    cloud = np.vstack([P, stray])
    T = upright_box_pose(cloud)
    lo, hi = trimmed_bounds((cloud - T[:3, 3]) @ T[:3, :3])
    assert hi[1] - lo[1] < 0.035                   # about its 2.2 cm, not the 10 cm of the strays
    assert abs((hi[0] - lo[0]) - 0.18) < 0.01
    assert abs(T[2, 3] + lo[2]) < 1e-9             # the foot stays where it rests
    assert abs(np.sin(np.arctan2(T[1, 0], T[0, 0]) - 0.5)) < 0.03
    raw = (cloud - T[:3, 3]) @ T[:3, :3]
    assert np.ptp(raw[:, 1]) > 0.07                # the strays are there: min-max is 3x too wide
    # few points: kept whole
    lo_s, hi_s = trimmed_bounds(stray[:10])
    assert np.allclose(lo_s, stray[:10].min(0)) and np.allclose(hi_s, stray[:10].max(0))


def test_an_unrecognised_grasp_tells_an_upright_cup_from_a_flipped_one() -> None:
    """A cup held from the top: the palm hides its top (a knob, here), and its handle (centred
    in height) fits it upside down as well; this real cup's handle sits 4 mm lower than the
    model's, so the cloud even prefers the flip. The grasp of the unrecognised cluster, which
    rested z up (yaw unknown: 70 degrees off here), sets it upright."""
    model = Shape((cylinder(0.04, 0.10), box((0.03, 0.012, 0.05), at=(0.052, 0, 0.002)),
                   cylinder(0.012, 0.02, at=(0, 0, 0.06))))
    real = Shape((cylinder(0.04, 0.10), box((0.03, 0.012, 0.05), at=(0.052, 0, -0.002))))
    lib = ModelLibrary.from_shapes({"cup": model})
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = rot_x(np.pi) @ rot_z(0.5)   # hanging below the palm, upright in the world
    hand2obj[:3, 3] = [0.0, 0.01, 0.09]
    rng = np.random.default_rng(0)
    partial = _partial(real, hand2obj, rng)
    partial = partial[transform_points(invert_transform(hand2obj), partial)[:, 2] < 0.045]  # under the palm
    cluster = hand2obj.copy()
    cluster[:3, :3] = hand2obj[:3, :3] @ rot_z(np.radians(70.0))   # the cluster's box frame: z up, yaw off
    cluster[:3, 3] += [0.01, -0.005, 0.01]

    def tilt(obs_hand2obj: np.ndarray) -> float:   # angle between the estimated and true z axes
        return float(np.degrees(np.arccos(np.clip(obs_hand2obj[:3, 2] @ hand2obj[:3, 2], -1.0, 1.0))))

    alone = complete_object(partial, None, lib)
    assert alone.model_id == "cup" and tilt(alone.hand2obj) > 170.0   # the data alone: upside down
    with_grasp = complete_object(partial, None, lib, prior=(None, cluster))
    assert with_grasp.model_id == "cup" and tilt(with_grasp.hand2obj) < 5.0
    assert np.linalg.norm(with_grasp.hand2obj[:3, 3] - hand2obj[:3, 3]) < 0.01


def test_a_fit_turned_over_is_turned_back_by_the_flip_hypotheses(library: ModelLibrary) -> None:
    """A box with a small block on one face: a fit turned 180 degrees about each principal axis
    (what the first good-enough fit sometimes is) is replaced by the right one."""
    from skills.perception import registration as reg  # noqa: PLC0415

    rng = np.random.default_rng(5)
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = random_rotation(rng)
    hand2obj[:3, 3] = [0.0, 0.01, 0.02]
    partial = _partial(SHAPES["box"], hand2obj, rng)
    m = library.prepared("box")
    cfg = library.config
    src, _ = reg._Partial(partial, cfg).at(m.voxel)
    c, axes = m.centre, m.axes
    for k in range(3):
        F = np.eye(4)
        F[:3, :3] = 2.0 * np.outer(axes[:, k], axes[:, k]) - np.eye(3)
        F[:3, 3] = c - F[:3, :3] @ c
        T = reg._refine(src, m.down, F @ invert_transform(hand2obj), m.voxel, cfg.icp_relative_tol)
        turned = reg.Candidate("box", T, *reg._score(src, m, T, cfg), 0.0)
        assert rotation_error_deg(invert_transform(T)[:3, :3], hand2obj[:3, :3]) > 170.0
        fixed = reg.refine_flips(src, m, turned, cfg)
        assert rotation_error_deg(invert_transform(fixed.obj2hand)[:3, :3], hand2obj[:3, :3]) < 5.0
        assert fixed.rmse < turned.rmse and fixed.accepted(cfg)


def test_tight_extents_see_a_turned_cube_as_a_cube_where_principal_axes_do_not() -> None:
    # a near-cube's principal axes are arbitrary: the box along them was 0.35 m for a 0.26 m
    # box (box-05), which then failed the size prefilter and was never tried
    from skills.perception.clouds import pca_extents, tight_extents  # noqa: PLC0415

    P, _ = Shape((box((0.26, 0.255, 0.25)),)).sample_surface(20_000, np.random.default_rng(0))
    R = random_rotation(np.random.default_rng(4))
    turned = P @ R.T
    assert np.allclose(tight_extents(turned), (0.26, 0.255, 0.25), atol=0.012)
    assert pca_extents(turned)[0] > 0.28   # what the prefilter used to see
    # elongated shapes are unchanged: tight_extents is the principal-axis box there
    L, _ = SHAPES["lshape"].sample_surface(5_000, np.random.default_rng(1))
    np.testing.assert_allclose(tight_extents(L), pca_extents(L), atol=1e-9)


def test_tight_extents_on_the_hull_equal_the_turns_tried_on_every_point() -> None:
    # the turns are chosen on each plane's convex hull only; the reference tries them on all
    # points (the previous code): the same box on a cube, a round body, a partial view
    from skills.perception.clouds import _principal_coordinates, tight_extents  # noqa: PLC0415

    def every_point(points: np.ndarray, similar: float = 0.8, step_deg: float = 3.0) -> np.ndarray:
        proj, vals = _principal_coordinates(points)  # type: ignore[misc]
        sd = np.sqrt(np.maximum(vals, 0.0))
        ang = np.radians(np.arange(0.0, 90.0, step_deg))
        for i, j in ((1, 2), (0, 1), (0, 2), (1, 2)):
            if min(sd[i], sd[j]) < similar * max(sd[i], sd[j]):
                continue
            u = np.outer(proj[:, i], np.cos(ang)) + np.outer(proj[:, j], np.sin(ang))
            v = np.outer(proj[:, j], np.cos(ang)) - np.outer(proj[:, i], np.sin(ang))
            k = int(np.argmin(np.ptp(u, axis=0) * np.ptp(v, axis=0)))
            proj[:, i], proj[:, j] = u[:, k].copy(), v[:, k].copy()
        return np.sort(np.ptp(proj, axis=0))[::-1]

    rng = np.random.default_rng(2)
    cube, _ = Shape((box((0.2, 0.19, 0.18)),)).sample_surface(8_000, rng)
    t = rng.uniform(0, 2 * np.pi, 6_000)
    drum = np.column_stack([0.05 * np.cos(t), 0.05 * np.sin(t), rng.uniform(0, 0.06, 6_000)])
    partial = cube[cube @ np.array([0.6, 0.5, 0.62]) > 0.0]
    for P in (cube, drum, partial, cube[:3]):
        P = P @ random_rotation(rng).T
        np.testing.assert_allclose(tight_extents(P), every_point(P), atol=1e-12)

def test_the_coarse_voxel_is_shared_by_models_of_one_size() -> None:
    from skills.perception.registration import RegistrationConfig  # noqa: PLC0415

    cfg = RegistrationConfig()
    assert cfg.coarse_voxel_for((0.12, 0.05, 0.03)) == cfg.voxel   # small: the global search at 5 mm
    a, b = cfg.coarse_voxel_for((0.30, 0.2, 0.03)), cfg.coarse_voxel_for((0.32, 0.2, 0.03))
    assert a == b and cfg.voxel < a <= 0.03 * 0.30   # on the ladder, never coarser than asked


def test_a_quarter_turned_fit_of_a_square_ended_box_is_turned_back(library: ModelLibrary) -> None:
    """A box with a square end and a block on one long face: a fit turned 90 degrees about its
    long axis (box-04 came out so, rmse 2.7 mm against 1.5) is replaced by the right one."""
    from skills.perception import registration as reg  # noqa: PLC0415

    shape = Shape((box((0.16, 0.06, 0.06)), box((0.04, 0.02, 0.008), at=(0.03, 0.0, 0.034))))
    lib = ModelLibrary.from_shapes({"bar": shape})
    m = lib.prepared("bar")
    cfg = lib.config
    rng = np.random.default_rng(6)
    hand2obj = np.eye(4)
    hand2obj[:3, :3] = random_rotation(rng)
    src = reg._Partial(_partial(shape, hand2obj, rng), cfg).fine(m.voxel)
    long_axis = m.axes[:, 0]
    F = np.eye(4)
    F[:3, :3] = reg._axis_rotation(long_axis, np.pi / 2)
    F[:3, 3] = m.centre - F[:3, :3] @ m.centre
    T = reg._refine(src, m.down, F @ invert_transform(hand2obj), m.voxel, cfg.icp_relative_tol)
    turned = reg.Candidate("bar", T, *reg._score(src, m, T, cfg), 0.0)
    assert rotation_error_deg(invert_transform(T)[:3, :3], hand2obj[:3, :3]) > 80.0
    fixed = reg.refine_flips(src, m, turned, cfg)
    assert rotation_error_deg(invert_transform(fixed.obj2hand)[:3, :3], hand2obj[:3, :3]) < 5.0
    assert fixed.rmse < turned.rmse


def test_a_near_tie_with_a_far_closer_colour_wins_the_tie_break() -> None:
    # thin look-alikes fit a 1 cm cloud at fitness 1.0; the right model, a little worse on
    # geometry (0.94-0.98), was told apart only by its colour (distance 0.001 against 0.04)
    from skills.perception.registration import Candidate, colour_tiebreak  # noqa: PLC0415

    P, _ = Shape((box((0.18, 0.012, 0.01)),)).sample_surface(8_000, np.random.default_rng(0))
    grey, red = np.tile((0.5, 0.5, 0.5), (len(P), 1)), np.tile((0.7, 0.2, 0.2), (len(P), 1))
    lib = ModelLibrary({"fork-grey": (P, None, grey), "pen-red": (P.copy(), None, red)})
    lib.prepare_all()
    seen = P[::4] + np.random.default_rng(1).normal(0.0, 0.001, (len(P[::4]), 3))
    look_alike = Candidate("pen-red", np.eye(4), 1.0, 0.0018, 0.9, 0.0)
    right = Candidate("fork-grey", np.eye(4), 0.95, 0.0026, 0.9, 0.0)
    assert colour_tiebreak([look_alike, right], seen, grey[::4], lib)[0].model_id == "fork-grey"
    # the same near tie with the look-alike's colour seen stays with the better geometry
    assert colour_tiebreak([look_alike, right], seen, red[::4], lib)[0].model_id == "pen-red"
    # and a worse fit than the near-tie bounds never wins on colour
    far = Candidate("fork-grey", np.eye(4), 0.90, 0.0026, 0.9, 0.0)
    assert colour_tiebreak([look_alike, far], seen, grey[::4], lib)[0].model_id == "pen-red"


def test_verification_keeps_the_plan_when_the_icp_fit_explains_less(monkeypatch: pytest.MonkeyPatch) -> None:
    # half the box hidden (the plan explains ~0.5-0.8 of what it should show) and ICP sliding
    # 8 cm off: the plan's pose is kept, not the worse fit (verify then found nothing of the
    # view on the object at the slid pose and reported a placed book gone)
    import skills.perception.verification as ver  # noqa: PLC0415

    rng = np.random.default_rng(5)
    obj = SHAPES["box"]
    planned = np.eye(4)
    planned[:3, 3] = [0.5, 0.0, 0.74]
    sc = RaycastScene()
    m = obj.mesh()
    m.apply_transform(planned)
    sc.add(m, 1)
    eye = (0.0, -0.8, 1.5)
    P = sc.render(look_at(eye, (0.5, 0.0, 0.74)), rng).points_world
    P = P[P[:, 0] < 0.5]   # the other half hidden
    model, _ = obj.sample_surface(8000, rng)
    honest = compare_placement(P, model, planned, viewpoint_world=eye)
    assert honest.ok and honest.shift_m < 0.01

    real_icp = ver._reg.registration_icp

    def slid(*args, **kwargs):  # type: ignore[no-untyped-def]
        real_icp(*args, **kwargs)
        T = np.eye(4)
        T[0, 3] = 0.08

        class _R:
            transformation = T
        return _R()

    monkeypatch.setattr(ver._reg, "registration_icp", slid)
    chk = compare_placement(P, model, planned, viewpoint_world=eye)
    assert chk.ok and chk.shift_m < 1e-9 and chk.icp_fitness == pytest.approx(chk.matched_fraction)


def test_icp_starts_tilt_about_the_planned_centre() -> None:
    from skills.perception.verification import _icp_starts  # noqa: PLC0415

    c = np.array([0.5, -0.2, 0.75])
    starts = _icp_starts(c, 25.0)
    np.testing.assert_allclose(starts[0], np.eye(4))
    assert len(starts) == 5
    for D in starts[1:]:
        np.testing.assert_allclose(D[:3, :3] @ c + D[:3, 3], c, atol=1e-12)   # the centre stays put
        angle = np.degrees(np.arccos((np.trace(D[:3, :3]) - 1) / 2))
        assert angle == pytest.approx(25.0)
