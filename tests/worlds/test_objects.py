"""The object library: counts, canonical frames, shapes, and rigid-body rest on a table / rod."""

from __future__ import annotations

import collections
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from placer_core.geometry import rot_x, rot_z, rotation_angle, transform_from
from placer_core.shapes import Shape, box, cylinder
from worlds.bullet.client import BulletClient
from worlds.catalog import CATEGORIES, SINGLE_OBJECTS, ObjectModel
from worlds.library.objects import (
    all_objects,
    canonicalise,
    get_object,
    hang_point,
    recentre,
    rest_rotation,
    shape_bounds,
)

MIN_COUNTS = {"big_bottle": 6, "book": 8, "box": 6, "clothes": 6, "computer_accessory": 6, "hat_glove": 6,
              "dishware": 10, "food": 6, "misc_household": 6, "martini_glass": 5, "mug": 6, "shoe": 6,
              "small_bottle": 6, "stationery": 7, "toy": 6, "utensil": 6}
SINGLE_CATEGORY = {"plate": "dishware", "bowl": "dishware", "mug": "mug", "martini_glass": "martini_glass",
                   "spoon": "utensil", "candy_cane": "food", "disc": "computer_accessory",
                   "tuning_fork": "misc_household"}
OBJECTS = all_objects()


# Library contents -----------------------------------------------------------------------------


def test_counts_per_category_and_ids() -> None:
    numbered = [k for k, m in OBJECTS.items() if m.single is None]
    counts = collections.Counter(OBJECTS[k].category for k in numbered)
    for cat, n in MIN_COUNTS.items():
        assert counts[cat] >= n, cat
        ids = sorted(k for k in numbered if OBJECTS[k].category == cat)
        assert ids == [f"{cat}-{i:02d}" for i in range(1, len(ids) + 1)]
    assert set(counts) == set(CATEGORIES)
    assert len(numbered) >= 102
    for name in SINGLE_OBJECTS:
        m = OBJECTS[name]
        assert m.single == name and m.id == name and m.category == SINGLE_CATEGORY[name]
    assert len(OBJECTS) == len(numbered) + len(SINGLE_OBJECTS)
    assert all(k == m.id for k, m in OBJECTS.items())


def test_build_is_cached_and_deterministic() -> None:
    # (build speed is a benchmark figure, not a unit-test assertion)
    import worlds.library.objects as lib

    fresh = {k: e.model for k, e in lib._entries.__wrapped__().items()}  # a build from scratch
    assert list(fresh) == list(OBJECTS)
    assert all_objects() is not OBJECTS and all_objects()["mug-03"] is OBJECTS["mug-03"]  # cached models
    for k in ("mug-03", "clothes-02", "book-05"):
        a, b = OBJECTS[k], fresh[k]
        assert a.mass == b.mass and len(a.shape.parts) == len(b.shape.parts)
        assert np.allclose(shape_bounds(a.shape), shape_bounds(b.shape))
        assert [p.rgba for p in a.shape.parts] == [p.rgba for p in b.shape.parts]
    assert OBJECTS["mug-01"].mass != OBJECTS["mug-02"].mass  # instances differ


def test_get_object_unknown_lists_close_ids() -> None:
    assert get_object("book-03") is OBJECTS["book-03"]
    with pytest.raises(KeyError, match="mug-01"):
        get_object("mug-1")
    with pytest.raises(KeyError, match="unknown object id 'zzz'"):
        get_object("zzz")


def test_recentre_and_canonicalise() -> None:
    s = Shape((box((0.1, 0.3, 0.2), at=(1.0, 2.0, 3.0)), cylinder(0.05, 0.4, at=(1.0, 2.3, 3.0), R=rot_x(0.3))))
    moved, T = recentre(s)
    b = shape_bounds(moved)
    assert np.allclose(b[0] + b[1], 0.0, atol=1e-12)
    assert np.allclose(b[1] - b[0], np.diff(shape_bounds(s), axis=0)[0])
    assert np.allclose(moved.bounds(), b, atol=1e-9)  # analytic bounds agree with the mesh's
    canon, T2 = canonicalise(s)
    ext = np.diff(shape_bounds(canon), axis=0)[0]
    assert ext[0] > ext[1] and np.allclose(shape_bounds(canon).sum(0), 0.0, atol=1e-12)
    assert np.allclose(T2[:3, :3], rot_z(np.pi / 2))  # Y was longer: a quarter turn about Z
    assert np.allclose(T2 @ s.parts[0].shape2part, canon.parts[0].shape2part)


@pytest.mark.parametrize("object_id", sorted(OBJECTS))
def test_canonical_frame_and_plausible(object_id: str) -> None:
    m = OBJECTS[object_id]
    b = m.shape.bounds()  # trimesh's bounds of the real meshes
    assert np.allclose(b[0] + b[1], 0.0, atol=2e-3), b
    ext = b[1] - b[0]
    assert ext[0] >= ext[1] - 1e-3
    assert 0.005 <= ext.max() <= 1.2 and ext.min() >= 0.0009
    assert 0.004 <= m.mass <= 3.0
    assert 1 <= len(m.shape.parts) <= 40
    for p in m.shape.parts:
        assert all(0.0 <= c <= 1.0 for c in p.rgba)
    # density between 10 kg/m3 (hollow) and 8000 (steel), against the bounding box
    assert 10 < m.mass / np.prod(ext) < 8000


# Shapes -------------------------------------------------------------------------------------------


def _inside_any(m: ObjectModel, P: np.ndarray) -> np.ndarray:
    return np.any([p.contains(P) for p in m.shape.parts], axis=0)


@pytest.mark.parametrize("object_id", ["mug", "mug-01", "mug-04", "dishware-08", "dishware-10"])
def test_mug_has_open_cavity_and_handle(object_id: str) -> None:
    m = OBJECTS[object_id]
    b = shape_bounds(m.shape)
    bottom = [p for p in m.shape.parts if p.kind == "cylinder"][0]
    axis_xy = bottom.shape2part[:2, 3]
    z = np.linspace(b[0, 2] + 0.3 * (b[1, 2] - b[0, 2]), b[1, 2] + 0.01, 20)
    P = np.column_stack([np.full(20, axis_xy[0]), np.full(20, axis_xy[1]), z])
    assert not _inside_any(m, P).any()  # open from mid-height out through the top
    Pw = np.array([[axis_xy[0] + bottom.size[0] - 0.001, axis_xy[1], b[0, 2] + 0.001]])  # in the bottom, near its rim
    assert _inside_any(m, Pw).all()
    if object_id != "dishware-10":
        assert b[1, 0] - axis_xy[0] > bottom.size[0] + 0.015  # a handle sticks out along +X
        hp = hang_point(object_id)
        assert hp is not None and hp[0] > axis_xy[0] + bottom.size[0] and not _inside_any(m, hp[None])[0]


@pytest.mark.parametrize("object_id", ["bowl", "dishware-05", "dishware-07", "plate"])
def test_bowls_and_plates_are_dishes(object_id: str) -> None:
    m = OBJECTS[object_id]
    b = shape_bounds(m.shape)
    h = b[1, 2] - b[0, 2]
    P = np.array([[0.0, 0.0, b[0, 2] + f * h] for f in (0.35, 0.6, 0.9)])
    assert not _inside_any(m, P).any()
    assert _inside_any(m, np.array([[0.0, 0.0, b[0, 2] + 0.001]]))[0]  # a floor under the cavity
    if object_id == "plate":
        assert h < 0.03 and b[1, 0] - b[0, 0] > 0.2  # thin enough for a rack slot


@pytest.mark.parametrize("object_id", ["martini_glass"] + [f"martini_glass-{i:02d}" for i in range(1, 6)])
def test_martini_glass_stem_narrower_than_bowl(object_id: str) -> None:
    m = OBJECTS[object_id]
    P, _ = m.shape.sample_surface(4000, np.random.default_rng(0))
    b = shape_bounds(m.shape)
    h = b[1, 2] - b[0, 2]
    r = np.hypot(P[:, 0], P[:, 1])
    stem = r[np.abs(P[:, 2] - (b[0, 2] + 0.3 * h)) < 0.01]
    rim = r[P[:, 2] > b[1, 2] - 0.01]
    assert stem.max() < 0.007 and rim.max() > 0.05 and rim.max() > 6 * stem.max()
    foot = r[P[:, 2] < b[0, 2] + 0.003]
    assert foot.max() > 0.03
    assert not _inside_any(m, np.array([[0.0, 0.0, b[1, 2] - 0.2 * h]]))[0]  # open conical bowl


@pytest.mark.parametrize("object_id", [f"clothes-{i:02d}" for i in range(1, 7)])
def test_hanger_hook_at_top(object_id: str) -> None:
    m = OBJECTS[object_id]
    P, _ = m.shape.sample_surface(4000, np.random.default_rng(1))
    b = shape_bounds(m.shape)
    top = P[P[:, 2] > b[1, 2] - 0.04]
    assert np.ptp(top[:, 0]) < 0.06 and np.ptp(P[:, 0]) > 0.3  # a narrow hook above a wide garment
    hp = hang_point(object_id)
    assert hp is not None and hp[2] > b[1, 2] - 0.012 and abs(hp[1]) < 1e-9
    assert not _inside_any(m, hp[None] - [0, 0, 0.002])[0]  # the rod's room below the hook's top
    assert np.ptp(P[:, 2]) > 0.4  # the garment hangs below


def test_sticks_point_up_towards_the_head() -> None:
    for oid in ("spoon", "utensil-01", "utensil-03", "utensil-06", "tuning_fork"):
        m = OBJECTS[oid]
        P, _ = m.shape.sample_surface(3000, np.random.default_rng(2))
        ext = np.ptp(P, axis=0)
        assert ext[2] > 3 * ext[0] > 0  # long along Z
        upper = P[P[:, 2] > 0.3 * ext[2]]
        lower = P[P[:, 2] < -0.3 * ext[2]]
        assert np.ptp(upper[:, 0]) > np.ptp(lower[:, 0]) - 1e-4, oid  # wider (head) at the top
    for oid in ("stationery-01", "stationery-02"):  # the writing tip is the narrow top
        P, _ = OBJECTS[oid].shape.sample_surface(3000, np.random.default_rng(4))
        body = np.ptp(P[np.abs(P[:, 2]) < 0.02][:, 0])
        assert np.ptp(P[P[:, 2] > P[:, 2].max() - 0.006][:, 0]) < 0.6 * body
    cane = OBJECTS["candy_cane"]
    P, _ = cane.shape.sample_surface(3000, np.random.default_rng(3))
    assert np.ptp(P[P[:, 2] > 0.03][:, 0]) > 3 * np.ptp(P[P[:, 2] < -0.03][:, 0])  # the crook is at the top
    disc = OBJECTS["disc"]
    assert not _inside_any(disc, np.zeros((1, 3)))[0]  # a hole in the centre
    ext = np.diff(shape_bounds(disc.shape), axis=0)[0]
    assert ext[2] < 0.002 and ext[0] > 0.11


def test_books_stand_on_spine_length() -> None:
    for i in range(1, 9):
        ext = np.diff(shape_bounds(OBJECTS[f"book-{i:02d}"].shape), axis=0)[0]
        assert ext[2] > ext[0] > ext[1]


# Rigid-body rest ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim() -> Iterator[BulletClient]:
    with BulletClient() as client:
        yield client


def _settle(client: BulletClient, m: ObjectModel, world2obj: np.ndarray, fixtures: list[tuple[Shape, np.ndarray]]
            ) -> tuple[float, float, float, float]:
    """Release the object at rest, simulate 2 s at 240 Hz; (moved m, turned deg, |v| m/s, |w| deg/s)."""
    from worlds.bullet.bodies import body_pose, create_body

    fixed = [create_body(client, s, 0.0, T, friction=0.8, visual=False)[0] for s, T in fixtures]
    body, com = create_body(client, m.shape, m.mass, world2obj, friction=m.friction, visual=False)
    try:
        for _ in range(480):
            client.stepSimulation()
        T = body_pose(client, body, com)
        v, w = client.getBaseVelocity(body)
        return (float(np.linalg.norm(T[:3, 3] - world2obj[:3, 3])),
                float(np.rad2deg(rotation_angle(T[:3, :3], world2obj[:3, :3]))),
                float(np.linalg.norm(v)), float(np.rad2deg(np.linalg.norm(w))))
    finally:
        for b in [body, *fixed]:
            client.removeBody(b)


TABLE = (Shape((box((1.2, 1.2, 0.05), rgba=(0.6, 0.45, 0.3, 1.0)),)), transform_from(np.eye(3), (0, 0, 0.7)))
TABLE_TOP = 0.725


def _on_table(m: ObjectModel, R: np.ndarray) -> np.ndarray:
    lowest = (m.shape.mesh().vertices @ R.T)[:, 2].min()
    return transform_from(R, (0.0, 0.0, TABLE_TOP - lowest))


def _assert_rests(result: tuple[float, float, float, float], what: str) -> None:
    moved, turned, v, w = result
    assert moved < 0.02 and turned < 15.0 and v < 0.01 and w < 5.0, (what, result)


@pytest.mark.sim
def test_every_object_rests_on_a_table(sim: BulletClient) -> None:
    """Upright pose, or lying on its side for sticks and hangers (see rest_rotation)."""
    bad = []
    for oid, m in OBJECTS.items():
        r = _settle(sim, m, _on_table(m, rest_rotation(oid)), [TABLE])
        moved, turned, v, w = r
        if not (moved < 0.02 and turned < 15.0 and v < 0.01 and w < 5.0):
            bad.append((oid, np.round(r, 4).tolist()))
    assert not bad, bad


def test_rest_rotation_upright_unless_stick() -> None:
    assert np.allclose(rest_rotation("mug-01"), np.eye(3))
    assert np.allclose(rest_rotation("book-01"), np.eye(3))
    R = rest_rotation("spoon")
    assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    assert abs((R @ [0, 0, 1.0])[2]) < 1e-9  # long axis horizontal


@pytest.mark.sim
@pytest.mark.parametrize("object_id", [f"clothes-{i:02d}" for i in range(1, 7)])
def test_hanger_hangs_on_a_rod(sim: BulletClient, object_id: str) -> None:
    """A hanger cannot stand upright on a table: hang its hook on a horizontal rod (along Y)."""
    from worlds.bullet.bodies import mass_properties

    m = OBJECTS[object_id]
    hp = hang_point(object_id)
    assert hp is not None
    com, _ = mass_properties(m.shape)
    rod_r, rod_z = 0.012, 1.6
    rod_shape = Shape((cylinder(rod_r, 1.0, R=rot_x(np.pi / 2)),))
    contact = np.array([com[0], hp[1], hp[2]])  # hang plumb: contact straight above the centre of mass
    world2obj = transform_from(np.eye(3), np.array([0.0, 0.0, rod_z + rod_r]) - contact)
    _assert_rests(_settle(sim, m, world2obj, [(rod_shape, transform_from(np.eye(3), (0, 0, rod_z)))]), object_id)


# External meshes ----------------------------------------------------------------------------------


def _data(name: str) -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / name


@pytest.mark.sim
@pytest.mark.parametrize(("name", "up"), [("objects/mug.urdf", "+z"), ("duck_vhacd.urdf", "+y"),
                                          ("teddy_vhacd.urdf", "+z")])
def test_external_urdf_loads_recentred_and_rests(sim: BulletClient, name: str, up: str) -> None:
    from worlds.library.external import object_from_file

    m = object_from_file(_data(name), category="toy" if "mug" not in name else "mug", up=up)
    b = m.shape.bounds()
    assert np.allclose(b.sum(0), 0.0, atol=2e-3)
    ext = b[1] - b[0]
    assert ext[0] >= ext[1] - 1e-6 and 0.03 < ext.max() < 0.3
    assert len(m.shape.parts) > 1  # one convex hull per body of the VHACD/collision mesh
    assert m.source.endswith(name)
    _assert_rests(_settle(sim, m, _on_table(m, np.eye(3)), [TABLE]), name)


def test_external_obj_scale_and_errors(tmp_path: Path) -> None:
    from worlds.library.external import object_from_file

    m = object_from_file(_data("objects/mug_col.obj"), id="ext-mug", scale=2.0, mass=0.5)
    assert m.id == "ext-mug" and m.category is None and m.mass == 0.5
    assert np.isclose(np.ptp(m.shape.bounds()[:, 2]), 0.2, atol=1e-3)  # 10 cm mug scaled x2
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        object_from_file(tmp_path / "nope.obj")
    with pytest.raises(ValueError, match="'spaceship'"):
        object_from_file(_data("objects/mug_col.obj"), category="spaceship")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link name='a'/></robot>")
    with pytest.raises(ValueError, match="bad.urdf"):
        object_from_file(bad)
