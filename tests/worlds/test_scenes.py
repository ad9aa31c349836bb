"""Scene files: paper counts, validation, bad-file errors, the seeded scatter and the room builder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from worlds.bullet.client import BulletClient
from worlds.bullet.room import build_room
from worlds.labels import semantic_preferences
from worlds.scene import (
    SCENE_DIR,
    SceneError,
    _corners,
    _Loader,
    _overlap,
    initial_object_poses,
    list_scenes,
    load_scene,
)

PAPER = {"office-1": (7, 29), "office-2": (4, 29), "office-3": (5, 29), "apt-1": (13, 51), "apt-2": (8, 50)}
SINGLE = {"dish-rack", "dish-racks", "stemware-holder", "closet-rod", "pen-holder", "table-small", "bookshelf",
          "fridge", "kitchen"}


def test_scene_list_has_the_paper_scenes_and_the_single_area_scenes() -> None:
    assert set(PAPER) | SINGLE <= set(list_scenes())


@pytest.mark.parametrize("name", sorted(PAPER))
def test_paper_scene_counts(name: str) -> None:
    s = load_scene(name)
    assert (s.n_areas, s.n_objects) == PAPER[name]


@pytest.mark.parametrize("name", list_scenes())
def test_every_scene_loads_and_every_object_has_a_good_area(name: str) -> None:
    s = load_scene(name)
    assert s.name == name
    types = {a.model.type for a in s.areas}
    prefs = semantic_preferences()
    for o in s.objects:
        cat = o.model.category
        if cat is None:
            continue
        best = max(prefs.get((cat, t), 0) for t in types)
        assert best >= 2, f"{name}: {o.id} ({cat}) has no area scoring >= 2 in {sorted(types)}"
    # areas on top of others stand on their surface
    for a in s.areas:
        if a.on is not None:
            assert a.world2area[2, 3] > 0.3
        else:
            assert a.world2area[2, 3] == 0.0


def _write(tmp_path: Path, mutate) -> Path:  # noqa: ANN001
    data = yaml.load((SCENE_DIR / "office-1.yaml").read_text(), Loader=_Loader)  # noqa: S506 (safe subclass)
    mutate(data)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def _nan(d: dict) -> None:
    d["areas"][3]["pose"][1] = float("nan")


CASES = [
    ("unknown key", lambda d: d["areas"][3].update(colour="red"), "bad.yaml: areas[3].colour: unknown key"),
    ("unknown top key", lambda d: d.update(lights=3), "bad.yaml: lights: unknown key"),
    ("unknown model", lambda d: d["areas"][3].update(model="rack9"),
     "bad.yaml: areas[3].model: unknown area 'rack9' (did you mean 'rack"),
    ("unknown object", lambda d: d["objects"][2].update(model="book-99"), "bad.yaml: objects[2].model: unknown object"),
    ("missing mesh", lambda d: d["objects"].append({"mesh": "nowhere/duck.obj"}),
     "bad.yaml: objects[29].mesh: mesh file not found"),
    ("outside the room", lambda d: d["areas"][3].update(pose=[2.9, 2.3, 0]),
     "bad.yaml: areas[3].pose: area 'bookshelf-tall' footprint lies outside the room"),
    ("overlap", lambda d: d["areas"][5].update(pose=[-1.0, 2.0, 0]),
     "bad.yaml: areas[5].pose: area 'table-small' overlaps area 'desk'"),
    ("nan pose", _nan, "bad.yaml: areas[3].pose[1]:"),
    ("missing field", lambda d: d["areas"][3].pop("model"), "bad.yaml: areas[3].model: missing required field"),
    ("robot in furniture", lambda d: d["robot"].update(pose=[-1.2, 2.0, 0]),
     "bad.yaml: robot.pose: robot base overlaps"),
    ("scatter off room", lambda d: d["scatter"].update(rect=[[-9, -1], [0, 1]]),
     "bad.yaml: scatter.rect: lies outside"),
]


@pytest.mark.parametrize(("label", "mutate", "expected"), CASES, ids=[c[0] for c in CASES])
def test_bad_file_gives_one_error_naming_file_and_field(tmp_path: Path, label: str, mutate, expected: str) -> None:  # noqa: ANN001
    p = _write(tmp_path, mutate)
    with pytest.raises(SceneError) as err:
        load_scene(p)
    msg = str(err.value)
    assert msg.startswith(expected), msg
    assert "\n" not in msg


def test_the_unmodified_copy_loads(tmp_path: Path) -> None:
    s = load_scene(_write(tmp_path, lambda d: None))
    assert (s.n_areas, s.n_objects) == (7, 29)


def test_on_child_overlapping_its_parent_is_fine_but_siblings_are_not(tmp_path: Path) -> None:
    def two_racks(d: dict) -> None:
        d["areas"].append({"model": "rack1", "on": "desk", "pose": [0.45, 0.0, 0]})
    with pytest.raises(SceneError, match=r"bad.yaml: areas\[7\].pose: area 'rack1' overlaps area 'pen-holder'"):
        load_scene(_write(tmp_path, two_racks))


def _footprints(scene, poses):  # noqa: ANN001, ANN202
    out = []
    for o in scene.objects:
        V = np.asarray(o.model.shape.mesh().vertices)
        P = V @ poses[o.id][:3, :3].T + poses[o.id][:3, 3]
        out.append(P)
    return out


@pytest.mark.parametrize("name", ["apt-1", "kitchen"])
def test_scatter_is_seeded_non_overlapping_and_resting(name: str) -> None:
    s = load_scene(name)
    a, b, c = initial_object_poses(s, 7), initial_object_poses(s, 7), initial_object_poses(s, 8)
    assert a.keys() == {o.id for o in s.objects}
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not all(np.allclose(a[k], c[k]) for k in a)
    inv = np.linalg.inv(s.scatter.world2surface)
    clouds = [P @ inv[:3, :3].T + inv[:3, 3] for P in _footprints(s, a)]
    for P in clouds:
        assert abs(P[:, 2].min() - 0.001) < 1e-6  # resting 1 mm above the surface
        assert np.all(P[:, :2] >= s.scatter.rect[0] - 1e-6) and np.all(P[:, :2] <= s.scatter.rect[1] + 1e-6)
    for o in s.objects:  # rest orientation with a yaw only
        R = a[o.id][:3, :3] @ o.rest.T
        assert abs(R[2, 2] - 1.0) < 1e-9
    hulls = []
    for P in clouds:  # XY bounding rectangles in each object's own yaw
        hulls.append(P[:, :2])
    for i in range(len(hulls)):
        for j in range(i):
            assert not _xy_hulls_overlap(hulls[i], hulls[j]), (s.objects[i].id, s.objects[j].id)
    for area_fp in s.scatter.obstacles:
        for h in hulls:
            assert not _overlap(_hull(h), area_fp, tol=0.0)


def _hull(P: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull  # noqa: PLC0415

    return P[ConvexHull(P).vertices]


def _xy_hulls_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return _overlap(_hull(a), _hull(b), tol=0.0)


def test_corners_and_overlap_helpers() -> None:
    T = np.eye(4)
    sq = _corners(np.array([[0.0, 0.0], [1.0, 1.0]]), T)
    T2 = np.eye(4)
    T2[:3, 3] = (0.99, 0.0, 0.0)
    assert _overlap(sq, _corners(np.array([[0.0, 0.0], [1.0, 1.0]]), T2), tol=0.0)
    T2[:3, 3] = (1.01, 0.0, 0.0)
    assert not _overlap(sq, _corners(np.array([[0.0, 0.0], [1.0, 1.0]]), T2), tol=0.0)


def test_build_room_office_2() -> None:
    s = load_scene("office-2")
    client = BulletClient()
    try:
        room = build_room(client, s, seed=1, visual=False)
        assert len(room.area_bodies) == s.n_areas and len(room.object_bodies) == s.n_objects
        assert len(room.static_geometry()) == 1 + 4 + s.n_areas
        for a in s.areas:
            assert client.getDynamicsInfo(room.area_bodies[a.id], -1)[0] == 0.0  # fixed
        moved = []
        for o in s.objects:
            T = room.object_pose(o.id)
            assert T[2, 3] > 0.0, o.id  # above the floor
            moved.append(np.linalg.norm(T[:3, 3] - room.initial_poses[o.id][:3, 3]))
            v, w = client.getBaseVelocity(room.object_bodies[o.id])
            assert np.linalg.norm(v) < 0.05, o.id
        assert np.median(moved) < 0.01  # settling barely moves a resting object
        empty = build_room(client, s, seed=1, objects=False, visual=False)
        assert not empty.object_bodies
    finally:
        client.close()
