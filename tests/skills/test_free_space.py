"""The free-space test and the close-range recognition that uses it, on ray-cast depth images."""

from __future__ import annotations

import pickle
from collections.abc import Callable

import numpy as np
import pytest

from placer_core.geometry import FloatArray
from placer_core.shapes import Shape, box
from skills.close_recognition import clouds_to_try, recognise_close, recognise_excluding, seen_through, support_gap
from skills.perception.free_space import depth_margin, free_space
from skills.perception.registration import Candidate, ModelLibrary, RegistrationConfig
from worlds.robot.interface import CameraFrame, CameraIntrinsics

INTR = CameraIntrinsics().scaled(0.5)   # the tidy's Kinect: 320 x 240


def _camera(height: float = 0.9, back: float = 0.45) -> FloatArray:
    """(4, 4) world2camera: ``back`` behind the origin (-x), ``height`` up, looking at the origin."""
    eye = np.array([-back, 0.0, height])
    z = -eye / np.linalg.norm(eye)                 # optical axis towards the origin
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.column_stack([x, np.cross(z, x), z]), eye
    return T


def _render(world2camera: FloatArray, boxes: list[tuple[FloatArray, FloatArray]]) -> FloatArray:
    """(H, W) depth along the optical axis of the floor (z = 0) and axis-aligned boxes (lo, hi)."""
    v, u = np.mgrid[0:INTR.height, 0:INTR.width].astype(np.float64)
    d_cam = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u)], axis=-1).reshape(-1, 3)
    R, o = world2camera[:3, :3], world2camera[:3, 3]
    d = d_cam @ R.T                                   # world ray per pixel, scaled so camera z = 1
    t = np.where(d[:, 2] < -1e-9, -o[2] / np.minimum(d[:, 2], -1e-9), np.inf)   # the floor
    for lo, hi in boxes:                              # slab intersection
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (lo - o) / d, (hi - o) / d
        near = np.nanmax(np.minimum(t1, t2), axis=1)
        far = np.nanmin(np.maximum(t1, t2), axis=1)
        hit = (near <= far) & (near > 0)
        t = np.where(hit & (near < t), near, t)
    return np.where(np.isfinite(t), t, 0.0).reshape(INTR.height, INTR.width)   # t is the camera-z depth


def _frame(world2camera: FloatArray, depth: FloatArray) -> CameraFrame:
    idx, cam = INTR.unproject(depth, depth > 0)
    pts = cam @ world2camera[:3, :3].T + world2camera[:3, 3]
    z = np.zeros(depth.shape, np.int64)
    return CameraFrame(depth, np.zeros((*depth.shape, 3), np.uint8), pts, np.zeros_like(pts), idx, world2camera,
                       np.eye(4), INTR, 0.0, z, z, world2camera)


DRIVE = (np.array([-0.065, -0.045, 0.0]), np.array([0.065, 0.045, 0.02]))    # 13 x 9 x 2 cm on the floor
BOOK = (np.array([-0.09, -0.055, 0.0]), np.array([0.09, 0.055, 0.022]))     # 18 x 11 x 2.2 cm
#: 15 x 10 x 2 cm: from above it explains the drive's points (fitness 1, coverage 0.41 of its
#: surface: accepted), and 19 % of its pixels are seen through
LOOKALIKE = (np.array([-0.075, -0.05, 0.0]), np.array([0.075, 0.05, 0.02]))


def _surface(lo: FloatArray, hi: FloatArray, shift: tuple[float, float] = (0.0, 0.0)) -> FloatArray:
    pts = Shape((box(tuple(hi - lo), at=tuple((lo + hi) / 2)),)).sample_surface(6000, np.random.default_rng(0))[0]
    return pts + np.array([*shift, 0.0])


def test_the_right_box_is_not_seen_through_a_bigger_or_shifted_one_is() -> None:
    T = _camera()
    depth = _render(T, [DRIVE])
    right = free_space(depth, INTR, T, _surface(*DRIVE))
    assert right.pixels > 300 and right.fraction < 0.02
    bigger = free_space(depth, INTR, T, _surface(*BOOK))
    assert bigger.fraction > 0.25          # its extra part stands where the floor is seen
    shifted = free_space(depth, INTR, T, _surface(*DRIVE, shift=(0.06, 0.0)))
    assert shifted.fraction > 0.3
    # pixels without a return say nothing: with the floor giving none, only the book's near edge,
    # standing in front of the drive's near side (which is seen), is seen through
    floor = _render(T, [])
    blind = np.where(np.isclose(depth, floor), 0.0, depth)
    dark = free_space(blind, INTR, T, _surface(*BOOK))
    assert dark.pixels < bigger.pixels and dark.seen_through < bigger.seen_through / 4 and dark.fraction < 0.08


def test_a_model_behind_what_is_seen_is_occluded_not_seen_through() -> None:
    T = _camera()
    wall = (np.array([-0.3, -0.3, 0.0]), np.array([-0.2, 0.3, 0.6]))      # between the camera and the drive
    depth = _render(T, [DRIVE, wall])
    assert free_space(depth, INTR, T, _surface(*BOOK)).fraction < 0.02


def _camera_at(eye: tuple[float, float, float], target: tuple[float, float, float]) -> FloatArray:
    """(4, 4) world2camera at ``eye`` looking at ``target``."""
    e = np.asarray(eye, dtype=np.float64)
    z = np.asarray(target, dtype=np.float64) - e
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.column_stack([x, np.cross(z, x), z]), e
    return T


def test_a_surface_seen_at_a_slant_is_not_seen_through_by_its_centre_rays() -> None:
    # a book standing on its edge (2.2 x 11 x 18 cm), its big faces seen nearly edge-on from 1.4 m
    # to the side and 1.46 m up, as the head sees one on the floor
    slab = (np.array([-0.011, -0.055, 0.0]), np.array([0.011, 0.055, 0.18]))
    wider = (np.array([-0.011, -0.075, 0.0]), np.array([0.011, 0.075, 0.2]))
    lib = _library({"slab": slab, "wider": wider})
    T = _camera_at((-0.3, 1.4, 1.46), (0.0, 0.0, 0.09))
    depth = _render(T, [slab])

    def rays_of(model: str, lo_hi: tuple[FloatArray, FloatArray]) -> Callable[[FloatArray], FloatArray]:
        world2obj = np.eye(4)
        world2obj[:3, 3] = (lo_hi[0] + lo_hi[1]) / 2   # the library's boxes are centred
        return lambda r: lib.ray_depth(model, np.linalg.inv(T) @ world2obj, r)

    assert lib.has_shape("slab") and not ModelLibrary({"pts": np.ones((20, 3))}).has_shape("pts")
    # the nearest surface point of each pixel: the slant puts it a centimetre before the centre
    # ray's, and the right model is "seen through" on about a third of its pixels
    nearest = free_space(depth, INTR, T, _surface(*slab))
    assert nearest.fraction > 0.2
    right = free_space(depth, INTR, T, _surface(*slab), centre_depth=rays_of("slab", slab))
    assert right.pixels > 50 and right.fraction < 0.02
    too_big = free_space(depth, INTR, T, _surface(*wider), centre_depth=rays_of("wider", wider))
    assert too_big.fraction > 0.3
    # the library still pickles once it has ray-cast (its open3d scenes are rebuilt on use)
    ray, at_centre = np.array([[0.0, 0.0, 1.0]]), np.eye(4)   # the optical axis meets the slab's centre
    at_centre[2, 3] = 0.09
    hit = lib.ray_depth("slab", np.linalg.inv(T) @ at_centre, ray)
    assert np.isfinite(hit).all()
    assert np.allclose(pickle.loads(pickle.dumps(lib)).ray_depth("slab", np.linalg.inv(T) @ at_centre, ray), hit)


def test_depth_margin_says_whether_a_point_is_seen_seen_through_or_hidden() -> None:
    # a camera at the origin looking along +z at a wall 1 m away, one pixel with no return
    intr = CameraIntrinsics(40, 30, 40.0, 40.0, 19.5, 14.5)
    D = np.ones((30, 40))
    D[14, 29] = 0.0   # (v = 14: the row of pixel centre 14.5, rounded to even)
    P = np.array([[0.0, 0.0, 1.0],     # on the wall: seen
                  [0.0, 0.0, 0.8],     # in front of it: the camera sees through it (+0.2)
                  [0.0, 0.0, 1.3],     # behind it: hidden (-0.3)
                  [0.2375, 0.0, 1.0],  # the pixel without a return (u = 29)
                  [5.0, 0.0, 1.0],     # outside the image
                  [0.0, 0.0, -1.0]])   # behind the camera
    m = depth_margin(D, intr, np.eye(4), P)
    assert m[:3] == pytest.approx([0.0, 0.2, -0.3])
    assert np.all(np.isnan(m[3:]))
    with pytest.raises(ValueError, match="depth_margin: depth is"):
        depth_margin(np.ones((3, 3)), intr, np.eye(4), P)


def test_free_space_checks_its_input() -> None:
    with pytest.raises(ValueError, match="depth is"):
        free_space(np.zeros((10, 10)), INTR, np.eye(4), np.zeros((3, 3)))
    with pytest.raises(ValueError):
        free_space(np.zeros((INTR.height, INTR.width)), INTR, np.eye(4), np.array([[np.nan, 0.0, 0.0]]))
    assert free_space(np.zeros((INTR.height, INTR.width)), INTR, _camera(), _surface(*DRIVE)).pixels == 0


def test_clouds_to_try_prefers_a_big_enough_close_view() -> None:
    close, cluster = np.zeros((100, 3)), np.ones((300, 3))
    tries = clouds_to_try(close, cluster, moved=False, close_min_points=80)
    assert [len(t) for t in tries] == [100, 400, 300]
    assert [len(t) for t in clouds_to_try(close[:30], cluster, False, 80)] == [330, 300]
    assert [len(t) for t in clouds_to_try(close, cluster, True, 80)] == [100]    # re-detected: the cluster is stale
    assert [len(t) for t in clouds_to_try(close, None, False, 80)] == [100]


def _library(models: dict[str, tuple[FloatArray, FloatArray]]) -> ModelLibrary:
    # the model frames are centred boxes (as the library's are); the tidy's rmse bound
    shapes = {k: Shape((box(tuple(hi - lo)),)) for k, (lo, hi) in models.items()}
    return ModelLibrary.from_shapes(shapes, n_points=4000, seed=0, config=RegistrationConfig(max_rmse=0.0045))


def test_a_look_alike_the_camera_sees_through_is_not_believed() -> None:
    T = _camera()
    frame = _frame(T, _render(T, [DRIVE]))
    drive = frame.points[frame.points[:, 2] > 0.004]           # the drive's points, less the floor
    only_lookalike = _library({"lookalike": LOOKALIKE})
    fooled = recognise_excluding(drive, only_lookalike, set())
    assert fooled.model_id == "lookalike"                          # the top view fits it too
    admit = lambda c: seen_through(frame, only_lookalike, c, 0.01).fraction   # noqa: E731
    assert recognise_excluding(drive, only_lookalike, set(), admit, max_seen_through=0.15).model_id is None
    both = _library({"lookalike": LOOKALIKE, "drive": DRIVE})
    obs = recognise_excluding(drive, both, set(), lambda c: seen_through(frame, both, c, 0.01).fraction,
                              max_seen_through=0.15)
    assert obs.model_id == "drive"
    assert np.allclose(obs.hand2obj[:3, 3], [0.0, 0.0, 0.01], atol=0.01)
    assert recognise_excluding(drive, both, {"drive"}, lambda c: 0.0).model_id == "lookalike"   # rejected: left out


#: 13 x 9 x 3.5 cm: its top and upper sides explain the drive's top view (fitness 1, accepted,
#: nothing seen through: what it adds lies under the floor, hidden), 15 mm sunk into the floor
DEEP = (np.array([-0.065, -0.045, 0.0]), np.array([0.065, 0.045, 0.035]))


def test_a_look_alike_sunk_into_the_floor_is_not_believed() -> None:
    T = _camera()
    frame = _frame(T, _render(T, [DRIVE]))
    drive = frame.points[frame.points[:, 2] > 0.004]
    only_deep = _library({"deep": DEEP})
    admit = lambda c: seen_through(frame, only_deep, c, 0.01).fraction   # noqa: E731
    fooled = recognise_excluding(drive, only_deep, set(), admit, max_seen_through=0.15)
    assert fooled.model_id == "deep"                                   # the free-space test cannot tell
    assert np.isclose(fooled.hand2obj[2, 3], 0.0025, atol=0.003)       # its centre 15 mm too low
    obs, _ = recognise_close(drive, None, False, only_deep, set(), frame, support_z=0.0)
    assert obs is not None and obs.model_id is None                    # on the floor: not believed
    obs, _ = recognise_close(drive, None, False, only_deep, set(), frame, support_z=None)
    assert obs is not None and obs.model_id == "deep"                  # no support known: no test
    both = _library({"deep": DEEP, "drive": DRIVE})
    obs, _ = recognise_close(drive, None, False, both, set(), frame, support_z=0.0)
    assert obs is not None and obs.model_id == "drive"
    assert abs(obs.hand2obj[2, 3] - 0.01) < 0.003


def test_support_gap_is_the_height_of_the_models_lowest_point_over_the_support() -> None:
    lib = _library({"deep": DEEP})
    world2obj = np.eye(4)
    world2obj[:3, 3] = (0.3, -0.2, 0.0175 - 0.015)                     # centred box, 15 mm sunk
    c = Candidate("deep", np.linalg.inv(world2obj), 1.0, 0.0, 1.0, 0.0)   # obj2hand maps the world in
    assert np.isclose(support_gap(lib, c, 0.0), -0.015, atol=1e-3)
    assert np.isclose(support_gap(lib, c, -0.02), 0.005, atol=1e-3)



@pytest.mark.sim
def test_the_close_view_names_a_drive_on_the_floor_not_the_book_it_looks_like() -> None:
    # polar bench grasp --modes recognise: office-1's drive (13 x 9 x 2 cm) was book-01 from the
    # close view fused with its far cluster (and grasped as the book: it slipped); from the close
    # view alone, with the free-space test, it is itself, and its own grasp lifts it
    from executive.cli.bench_grasp import grasp_trial  # noqa: PLC0415

    row = grasp_trial({"scene": "office-1", "object": "computer_accessory-03", "mode": "recognise",
                       "approach": "navigate", "see": True, "seed": 0})
    assert row["close_points"] >= 80
    assert row["recognised_as"] == "computer_accessory-03" and row["recognised_right"]
    assert row["lifted"], row["message"]
