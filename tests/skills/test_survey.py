"""Surveying a room: floor coverage, the next-best view, and segment sweeps from several poses.

The sweeps render a synthetic room (raycast Kinect, skills.perception.synthetic) from a fake
robot standing where the test puts it; no simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from placer_core.geometry import rot_z, transform_from
from placer_core.shapes import Shape, box, cylinder
from skills.goals import NextViewGoal, SegmentGoal
from skills.knowledge import Knowledge, MapArea, ObjectModelInfo
from skills.navigation.footprint import FootprintMap
from skills.perception.coverage import CoverageConfig, CoverageGrid, next_view, view_gain
from skills.perception.synthetic import _shape_mesh, look_at, synthetic_room
from skills.segment import SegmentConfig, SegmentSkill
from skills.survey import NextViewSkill

ROOM = np.array([[-3.0, -2.5], [3.0, 2.5]])


def _at(x: float, y: float, yaw: float = 0.0) -> np.ndarray:
    return transform_from(rot_z(yaw), (x, y, 0.0))


# -- the coverage grid and the next view -------------------------------------------------------
def test_coverage_counts_only_points_seen_from_close_enough() -> None:
    g = CoverageGrid(ROOM, CoverageConfig(resolution=0.5, good_range=2.0, min_points=3))
    near = np.array([[0.1, 0.1, 0.0]] * 5)
    far = np.array([[2.6, 2.1, 0.0]] * 50)      # 3.4 m from the origin below
    assert g.observe(np.vstack([near, far]), np.array([0.0, 0.0, 0.0]), view=(0.0, 0.0, 0.0)) == 5
    assert g.seen().sum() == 1 and g.seen()[6, 5]
    assert g.views == [(0.0, 0.0, 0.0)]
    with pytest.raises(ValueError, match="bounds"):
        CoverageGrid(np.array([[1.0, 0.0], [0.0, 1.0]]))


def test_next_view_faces_the_unseen_floor_and_skips_blocked_and_visited_poses() -> None:
    cfg = CoverageConfig(resolution=0.25, good_range=2.0, travel_cost=0.0)
    g = CoverageGrid(ROOM, cfg)
    xy = g.centres()
    target = np.ones(g.shape, dtype=bool)
    g.counts[xy[..., 0] < 0.0] = 100            # the -x half is seen
    pose, gain = next_view(g, target, lambda p: True, (-2.0, 0.0, 0.0))
    assert pose is not None and pose[0] > 0.0 and gain >= cfg.min_gain_cells
    assert gain == view_gain(g, pose, xy[target & ~g.seen()])
    # where the base may not stand, no view is offered
    pose2, _ = next_view(g, target, lambda p: p[0] < 0.0, (-2.0, 0.0, 0.0))
    assert pose2 is not None and pose2[0] < 0.0
    # a pose already looked from is not offered again
    g.views.append(pose)
    pose3, _ = next_view(g, target, lambda p: True, (-2.0, 0.0, 0.0))
    assert pose3 is not None and np.hypot(pose3[0] - pose[0], pose3[1] - pose[1]) >= cfg.visited_radius
    # nor one offered before (avoid: the robot could not drive there)
    pose4, _ = next_view(g, target, lambda p: True, (-2.0, 0.0, 0.0), avoid=[pose3])
    assert pose4 is not None and all(np.hypot(pose4[0] - v[0], pose4[1] - v[1]) >= cfg.visited_radius
                                     for v in (pose, pose3))
    g.counts[:] = 100
    assert next_view(g, target, lambda p: True, (0.0, 0.0, 0.0)) == (None, 0)


def test_the_next_view_skill_never_offers_a_view_twice() -> None:
    # a view the navigation could not reach: nothing was seen from it, yet it is not offered again
    K = Knowledge(areas={}, models={}, room_size=(6.0, 5.0))
    K.coverage = CoverageGrid(ROOM, CoverageConfig(travel_cost=0.0))
    K.coverage.counts[K.coverage.centres()[..., 0] < 0.0] = 100
    robot = _Robot(None)
    sk = NextViewSkill(robot, K, FootprintMap.from_geometry([], ROOM))   # type: ignore[arg-type]
    views = [_run(sk, NextViewGoal()).data["view"] for _ in range(3)]
    assert all(v is not None for v in views)
    radius = K.coverage.config.visited_radius
    for i in range(3):
        for j in range(i):
            assert np.hypot(views[i][0] - views[j][0], views[i][1] - views[j][1]) >= radius


def test_the_next_view_skill_offers_only_views_the_base_can_drive_to() -> None:
    # a row of perceived boxes across x = 0.5 leaves 0.4 m gaps (the base is 0.55 m wide): the
    # unseen +x side is worth more, yet no view beyond the row is offered while the boxes stand;
    # once they are moved away (tidied), a view there is offered, also one offered before
    K = Knowledge(areas={}, models={}, room_size=(6.0, 5.0))
    K.coverage = CoverageGrid(ROOM, CoverageConfig(travel_cost=0.0))
    K.coverage.counts[K.coverage.centres()[..., 0] < 0.5] = 100
    cube = Shape((box((0.2, 0.2, 0.1), at=(0.0, 0.0, 0.05)),))
    row = [(cube, _at(0.5, y)) for y in np.arange(-2.4, 2.5, 0.6)]
    pieces = list(row)
    robot = _Robot(None)
    robot.pose = _at(-2.0, 0.0)
    sk = NextViewSkill(robot, K, FootprintMap.from_geometry([], ROOM), obstacles=lambda: pieces)  # type: ignore[arg-type]
    first = [_run(sk, NextViewGoal()).data["view"] for _ in range(3)]
    assert all(v is not None and v[0] < 0.5 for v in first), first
    pieces = [(cube, _at(-2.5, 2.2))]     # tidied into a corner
    later = [_run(sk, NextViewGoal()).data["view"] for _ in range(3)]
    assert any(v is not None and v[0] > 0.5 for v in later), later
    # without the row, the best view lies beyond it
    sk2 = NextViewSkill(robot, K, FootprintMap.from_geometry([], ROOM))   # type: ignore[arg-type]
    assert _run(sk2, NextViewGoal()).data["view"][0] > 0.5


def test_a_goals_min_gain_cells_asks_for_a_view_showing_more() -> None:
    # a strip of unseen floor 1.5 m wide (about 120 cells): a view shows some of it, never 200
    K = Knowledge(areas={}, models={}, room_size=(6.0, 5.0))
    K.coverage = CoverageGrid(ROOM, CoverageConfig(travel_cost=0.0))
    K.coverage.counts[K.coverage.centres()[..., 0] < 1.5] = 100
    def skill() -> NextViewSkill:   # a fresh one each time: a skill never offers a view twice
        return NextViewSkill(_Robot(None), K, FootprintMap.from_geometry([], ROOM))   # type: ignore[arg-type]

    some = _run(skill(), NextViewGoal())
    assert some.data["view"] is not None and K.coverage.config.min_gain_cells <= some.data["gain"] < 200
    assert _run(skill(), NextViewGoal(min_gain_cells=200)).data["view"] is None
    same = _run(skill(), NextViewGoal(min_gain_cells=some.data["gain"]))
    assert same.data["view"] == some.data["view"]
    with pytest.raises(ValueError, match="min_gain_cells"):
        NextViewGoal(min_gain_cells=0)


# -- segment sweeps from two poses, and the next_view skill ---------------------------------------
@dataclass
class _Frame:
    points: np.ndarray
    colors: np.ndarray
    world2camera: np.ndarray


class _Robot:
    """Base, head and Kinect over a raycast room: the head looks along pan/tilt from 1.4 m up."""

    def __init__(self, room: object) -> None:
        self.room = room
        self.pose = np.eye(4)
        self.pan_tilt = (0.0, 0.0)
        self.rng = np.random.default_rng(0)
        self.base = self
        self.camera = self

    def odometry(self) -> np.ndarray:
        return self.pose.copy()

    def set_pan_tilt(self, pan: float, tilt: float) -> None:
        self.pan_tilt = (pan, tilt)

    def at_target(self) -> bool:
        return True

    def sim_step(self, n: int = 1) -> None:
        pass

    def capture(self) -> _Frame:
        pan, tilt = self.pan_tilt
        yaw = np.arctan2(self.pose[1, 0], self.pose[0, 0]) + pan
        eye = self.pose[:3, 3] + np.array([0.0, 0.0, 1.4])
        d = np.array([np.cos(yaw) * np.cos(tilt), np.sin(yaw) * np.cos(tilt), -np.sin(tilt)])
        W = look_at(eye, eye + d)
        v = self.room.scene.render(W, self.rng)   # type: ignore[attr-defined]
        return _Frame(v.points_world, v.colors, W)


@pytest.fixture()
def surveyed_room() -> tuple:
    room = synthetic_room()
    # three boxes on the floor: two seen from the start pose, the third behind the robot
    for label, (x, y) in zip((40, 41, 42), ((0.3, -1.2), (-1.0, -1.6), (-2.4, 1.0)), strict=True):
        room.scene.add(_shape_mesh([box((0.14, 0.1, 0.08), at=(0, 0, 0.04))], _at(x, y)), label, (0.8, 0.2, 0.2))
    room.scene.add(_shape_mesh([cylinder(0.04, 0.2, at=(0, 0, 0.1))], _at(-2.0, -1.8)), 43, (0.2, 0.2, 0.8))
    K = Knowledge(areas={}, models={}, room_size=(6.0, 5.0))
    robot = _Robot(room)
    robot.pose = _at(-0.8, -0.4, -0.6)
    # a coarse sweep: the test is about merging, not resolution
    cfg = SegmentConfig(pans_deg=(-60.0, -20.0, 20.0, 60.0), tilts_deg=(45.0,), settle_steps=1)
    return room, K, robot, SegmentSkill(robot, K, None, cfg)   # type: ignore[arg-type]


def _run(skill: object, goal: object) -> object:
    skill.start(goal)   # type: ignore[attr-defined]
    for _ in range(500):
        r = skill.step()   # type: ignore[attr-defined]
        if r.done:
            return r
    raise AssertionError("skill did not finish")


def _ids_near(K: Knowledge, xy: tuple[float, float]) -> list[str]:
    return [k for k, o in K.objects.items() if np.hypot(*(o.cloud.mean(axis=0)[:2] - np.array(xy))) < 0.15]


def test_second_sweep_adds_what_the_first_missed_and_merges_what_both_saw(surveyed_room: tuple) -> None:
    room, K, robot, seg = surveyed_room
    r1 = _run(seg, SegmentGoal())
    assert r1.ok and _ids_near(K, (0.3, -1.2)) and not _ids_near(K, (-2.4, 1.0))
    first = dict(K.objects)
    seen1 = int(K.coverage.seen().sum())
    # the next view is chosen where the unseen floor is; the robot goes there and looks again
    fmap = FootprintMap.from_geometry([], ROOM)
    nv = _run(NextViewSkill(robot, K, fmap), NextViewGoal())   # type: ignore[arg-type]
    assert nv.ok and nv.data["view"] is not None and 0.0 < nv.data["seen"] < 0.9
    robot.pose = _at(-1.3, 0.2, 2.4)   # facing the objects the first sweep could not see
    r2 = _run(seg, SegmentGoal())
    assert r2.ok and K.coverage.seen().sum() > seen1
    assert len(_ids_near(K, (-2.4, 1.0))) == 1            # new
    for xy in ((0.3, -1.2), (-1.0, -1.6)):
        assert len(_ids_near(K, xy)) <= 1                 # seen twice, perceived once
    assert set(first) <= set(K.objects)                   # the first sweep's ids are kept
    assert r2.data["objects"] == list(K.objects)          # the result lists everything perceived
    assert len(set(r2.data["objects"])) == len(r2.data["objects"])
    # where each is believed to be, and where the base stood (the executive's order of travel)
    for oid in r2.data["objects"]:
        assert r2.data["positions"][oid] == pytest.approx(tuple(K.objects[oid].world2obj[:2, 3]))
    assert len(_ids_near(K, (-2.4, 1.0))) == 1
    new = _ids_near(K, (-2.4, 1.0))[0]
    assert np.hypot(*(np.subtract(r2.data["positions"][new], (-2.4, 1.0)))) < 0.1
    assert r2.data["base_xy"] == pytest.approx((-1.3, 0.2))


def test_the_sweep_lists_only_the_missions_objects_and_those_not_identified_yet(surveyed_room: tuple) -> None:
    room, K, robot, seg = surveyed_room
    r1 = _run(seg, SegmentGoal())
    assert r1.ok and len(r1.data["objects"]) >= 3
    mug, book, unknown = r1.data["objects"][:3]
    shape = Shape((box((0.1, 0.1, 0.1)),))
    K.models.update({"mug-01": ObjectModelInfo("mug-01", "mug", shape, 0.3),
                     "book-01": ObjectModelInfo("book-01", "book", shape, 0.3)})
    K.objects[mug].model_id, K.objects[book].model_id = "mug-01", "book-01"   # as if recognised
    r2 = _run(seg, SegmentGoal(objects=("book",)))
    assert r2.ok and book in r2.data["objects"] and unknown in r2.data["objects"]
    assert mug not in r2.data["objects"] and mug in K.objects            # left alone, still known
    r3 = _run(seg, SegmentGoal(objects=("dishware",)))
    assert r3.ok and not {mug, book} & set(r3.data["objects"]) and unknown in r3.data["objects"]


def test_a_source_area_is_named_by_its_id_or_its_type() -> None:
    # clear_table's source: "table-dining" (the id) or "table" (its type); the sweep compared
    # the id with the type and kept nothing
    table = MapArea("table-dining", "table", Shape((box((1.0, 0.6, 0.75)),)), np.eye(4), ())
    K = Knowledge(areas={"table-dining": table}, models={}, room_size=(6.0, 5.0))
    seg = SegmentSkill(_Robot(None), K, None, SegmentConfig())   # type: ignore[arg-type]
    for src, expect in (("table-dining", True), ("table", True), ("counter", False), ("dish_rack", False)):
        seg._goal = SegmentGoal(source_area=src)
        assert seg._on_source("table-dining") is expect, src
        assert seg._on_source("floor") is False


def test_next_view_needs_a_sweep_first() -> None:
    K = Knowledge(areas={}, models={}, room_size=(6.0, 5.0))
    r = _run(NextViewSkill(_Robot(None), K, FootprintMap.from_geometry([], ROOM)), NextViewGoal())   # type: ignore[arg-type]
    assert not r.ok and r.reason.value == "perception_failed"
