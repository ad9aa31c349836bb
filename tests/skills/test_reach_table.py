"""The arm's tabulated reach: the shipped table against the IK, lookups, and points a free base pose reaches."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.shapes import Shape, box
from skills.navigation.footprint import FootprintMap
from skills.navigation.reach import ReachConfig, select_base_pose
from skills.navigation.reach_table import (
    REACH_HEIGHTS,
    ExcludingReachability,
    PointReachability,
    ReachTable,
    kinematics_key,
    load_reach_table,
    topdown_reaches,
)


def _table(max_d: float) -> ReachTable:
    D = np.round(np.arange(0.40, 1.1001, 0.05), 3)
    Z = np.round(np.arange(0.0, 1.6001, 0.05), 3)
    R = np.repeat((D <= max_d + 1e-9)[:, None], len(Z), axis=1)
    R[:, Z > 1.0] = False
    return ReachTable(D, Z, R, REACH_HEIGHTS, "test")


def test_shipped_table_is_for_these_kinematics_and_agrees_with_the_ik_at_its_edges() -> None:
    table = load_reach_table(REACH_HEIGHTS)
    assert table.key == kinematics_key(REACH_HEIGHTS)
    # cells on both sides of the reachable region's edge (the IK is run here, a few seconds)
    for d, z in ((0.80, 0.75), (0.85, 0.75), (0.40, 0.0), (0.45, 0.0), (0.60, 0.95), (0.65, 0.95)):
        i = int(np.argmin(np.abs(table.distances - d)))
        j = int(np.argmin(np.abs(table.heights - z)))
        assert bool(table.reachable[i, j]) == topdown_reaches((d, z, REACH_HEIGHTS)), (d, z)
    assert table.reachable.any() and not table.reachable.all()


def test_the_reach_heights_cover_a_place_and_its_pre_place_on_a_table() -> None:
    # a box 12 cm tall lying on a 0.74 m table: its top at 0.86 m, the place palm a few cm over
    # it and the pre-place (and the retreat) 10 cm higher; the palm rises straight from 5 to
    # 15 cm over the top at 0.75 m (with palms up to 20 cm over it, as first tabulated, only
    # within 0.7 m)
    assert REACH_HEIGHTS[0] <= 0.05 and 0.10 + 0.03 <= REACH_HEIGHTS[-1] <= 0.15
    table = load_reach_table(REACH_HEIGHTS)
    assert table.reaches(0.75, 0.86) and table.reaches(0.60, 0.95)
    assert topdown_reaches((0.75, 0.85, REACH_HEIGHTS)) and not topdown_reaches((0.75, 0.85, (0.05, 0.2)))


def test_the_reach_test_asks_for_the_straight_rise_not_only_each_height() -> None:
    # at the reach's edge each palm has IK on its own, but the hand cannot rise straight from
    # the lower to the higher one: the cell is not reachable (the plan's retreat would fail)
    from skills.navigation.reach_table import topdown_targets  # noqa: PLC0415
    from worlds.robot import kinematics as kin  # noqa: PLC0415
    from worlds.robot.urdf import base2shoulder, flange2hand  # noqa: PLC0415

    s2b = np.linalg.inv(base2shoulder())
    each = [all(kin.ik(s2b @ T, None, flange2tool=flange2hand(), rng=np.random.default_rng(0)).success for T in poses)
            for poses in topdown_targets(np.array([0.85, 0.0, 0.75]), REACH_HEIGHTS)]
    assert any(each) and not topdown_reaches((0.85, 0.75, REACH_HEIGHTS))


def test_load_rebuilds_a_stale_table_into_the_cache(tmp_path) -> None:  # type: ignore[no-untyped-def]
    stale = tmp_path / "stale.json"
    stale.write_text(ReachTable(np.array([0.5, 0.6]), np.array([0.0, 0.1]), np.ones((2, 2), bool),
                                REACH_HEIGHTS, "not-this-arm").to_json())
    cached = tmp_path / "cache" / f"reach-{kinematics_key(REACH_HEIGHTS)}.json"
    cached.parent.mkdir()
    fresh = _table(0.7)
    cached.write_text(ReachTable(fresh.distances, fresh.heights, fresh.reachable, REACH_HEIGHTS,
                                 kinematics_key(REACH_HEIGHTS)).to_json())
    got = load_reach_table(REACH_HEIGHTS, path=stale, cache_dir=cached.parent)
    np.testing.assert_array_equal(got.reachable, fresh.reachable)   # the cached rebuild, not the stale one


def test_lookup_is_optimistic_between_cells_and_false_outside() -> None:
    t = _table(0.70)
    assert t.reaches(0.70, 0.5) and t.reaches(0.72, 0.5)   # 0.72: next to the 0.70 cell
    assert not t.reaches(0.76, 0.5)                        # both neighbours (0.75, 0.80) out
    assert t.reaches(0.6, 1.02) and not t.reaches(0.6, 1.06)
    assert not t.reaches(0.2, 0.5) and not t.reaches(1.3, 0.5) and not t.reaches(0.6, 2.0)
    assert t.reaches(0.6, -0.1)   # below the floor row: the floor row
    t2 = ReachTable.from_json(t.to_json())
    np.testing.assert_array_equal(t2.reachable, t.reachable)
    assert t2.hand_heights == t.hand_heights and t2.key == "test"


@pytest.fixture(scope="module")
def block_map() -> FootprintMap:
    # a 1 m square block (a table) in the middle of a 6 x 6 m room
    return FootprintMap.from_geometry([(Shape((box((1.0, 1.0, 0.7), at=(0.0, 0.0, 0.35)),)), np.eye(4))],
                                      np.array([[-3.0, -3.0], [3.0, 3.0]]))


def test_a_point_is_reachable_when_a_free_base_pose_on_a_ring_the_table_reaches_faces_it(
        block_map: FootprintMap) -> None:
    reach = PointReachability(block_map, _table(0.85))
    # the block's centre: the base stands at least 0.5 + 0.325 + 0.065 m away, beyond every ring
    # near its edge: the 0.55 m ring has free poses
    got = reach(np.array([[0.0, 0.0, 0.75], [0.42, 0.0, 0.75], [0.42, 0.0, 1.2]]))
    assert got.tolist() == [False, True, False]   # too high for the table at 1.2 m
    assert PointReachability(block_map, _table(0.50))(np.array([[0.42, 0.0, 0.75]])).tolist() == [False]


def test_points_near_where_the_navigation_found_no_base_pose_are_not_reachable(block_map: FootprintMap) -> None:
    inner = PointReachability(block_map, _table(0.85))
    asked: list[np.ndarray] = []

    def spy(P: np.ndarray) -> np.ndarray:
        asked.append(np.asarray(P).copy())
        return inner(P)

    reach = ExcludingReachability(spy, np.array([[0.42, 0.0, 0.75]]), radius=0.12)
    P = np.array([[0.42, 0.05, 0.75],    # 5 cm from the unreachable one: out, not asked
                  [0.42, 0.05, 0.60],    # same spot 15 cm lower (another shelf): asked, reachable
                  [0.0, 0.42, 0.75],     # elsewhere on the block's edge: asked, reachable
                  [0.0, 0.0, 0.75]])     # the block's centre: asked, unreachable by the table
    assert reach(P).tolist() == [False, True, True, False]
    assert np.vstack(asked).round(2).tolist() == P[1:].round(2).tolist()
    assert reach(np.zeros((0, 3))).tolist() == []
    with pytest.raises(ValueError, match="finite"):
        ExcludingReachability(spy, np.array([[np.nan, 0.0, 0.0]]), 0.1)
    with pytest.raises(ValueError, match=">= 0"):
        ExcludingReachability(spy, np.zeros((1, 3)), -0.1)


def test_select_base_pose_skips_prefiltered_candidates_without_counting_them(block_map: FootprintMap) -> None:
    cfg = ReachConfig(max_ik_checks=3)
    tested: list[np.ndarray] = []

    def ik(T: np.ndarray) -> bool:
        tested.append(T)
        return bool(T[0, 3] < -0.5)   # only poses west of the block reach

    east = lambda T: bool(T[0, 3] > 0.5)   # noqa: E731 - the prefilter rules the west out
    found, checks = select_base_pose((0.42, 0.0), block_map, (2.0, 0.0, np.pi), ik, cfg, prefilter=east)
    assert found is None and checks == 3 and all(T[0, 3] > 0.5 for T in tested)
    # near the block's north-east corner, from the north: the north poses come first (less
    # travel) and are ruled out; one IK check is enough for the first east one
    one = ReachConfig(max_ik_checks=1)
    tested.clear()
    found, checks = select_base_pose((0.42, 0.42), block_map, (0.0, 2.0, -np.pi / 2), lambda T: True, one,
                                     prefilter=east)
    assert found is not None and found[0] > 0.5 and checks == 1
    first, _ = select_base_pose((0.42, 0.42), block_map, (0.0, 2.0, -np.pi / 2), lambda T: True, one)
    assert first is not None and first[0] < 0.5   # without the prefilter the first is a north one


def test_points_found_unreachable_holding_one_object_are_kept_clear_of_for_all() -> None:
    from skills.registry import TidyState, remembered_unreachable  # noqa: PLC0415

    st = TidyState()
    assert remembered_unreachable(st).shape == (0, 3)
    st.unreachable_at["box"] = [np.array([0.4, 1.82, 0.74]), np.array([0.35, 1.98, 0.8])]
    st.unreachable_at["book"] = [np.array([-2.47, -1.48, 0.81])]
    known = remembered_unreachable(st)
    assert known.shape == (3, 3)
    # what the strategy asks for a third object: the drawer points ruled out, elsewhere asked
    asked: list[np.ndarray] = []
    reach = ExcludingReachability(lambda P: asked.append(P) or np.ones(len(P), bool), known, 0.12)
    out = reach(np.array([[0.42, 1.85, 0.76], [-2.4, -1.5, 0.8], [1.0, 0.0, 0.75]]))
    assert out.tolist() == [False, False, True] and len(asked[0]) == 1


def test_a_point_reachable_only_from_a_walled_off_part_of_the_room_is_not_reachable() -> None:
    from skills.navigate import NavigateConfig  # noqa: PLC0415
    from skills.navigation.connectivity import Reachable  # noqa: PLC0415

    # a full-height wall across the room at x = 1 (no gap) and a 1 m table east of it
    pieces = [(Shape((box((0.1, 6.0, 1.0), at=(1.0, 0.0, 0.5)),)), np.eye(4)),
              (Shape((box((1.0, 1.0, 0.7), at=(2.0, 0.0, 0.35)),)), np.eye(4))]
    fmap = FootprintMap.from_geometry(pieces, np.array([[-3.0, -3.0], [3.0, 3.0]]))
    nav = NavigateConfig()
    assert nav.connectivity is not None
    extra = nav.planner.plan_extra_margin - nav.connectivity.slack
    point = np.array([[2.0, 0.45, 0.75]])   # the table's north edge: free base poses north of it
    assert PointReachability(fmap, _table(0.85), nav.reach)(point).tolist() == [True]
    west = Reachable(fmap, (-2.0, 0.0, 0.0), extra, nav.connectivity)
    east = Reachable(fmap, (2.0, 2.0, 0.0), extra, nav.connectivity)
    assert west.start_found and east.start_found and 0.5 < west.fraction() < 0.9   # the west 4 m of 6
    assert PointReachability(fmap, _table(0.85), nav.reach, connected=west.place_reachable)(point).tolist() == [False]
    assert PointReachability(fmap, _table(0.85), nav.reach, connected=east.place_reachable)(point).tolist() == [True]


def test_a_point_reachable_only_from_near_poses_the_planner_found_no_path_to_is_not_reachable() -> None:
    from skills.navigate import NavigateConfig  # noqa: PLC0415
    from skills.navigation.reach import near_no_path  # noqa: PLC0415

    blocked = near_no_path([np.array([0.0, 1.1, -np.pi / 2])], 0.3)
    assert blocked((0.1, 1.2, 0.0)) and not blocked((0.0, 1.6, 0.0)) and not near_no_path([], 0.3)((0, 0, 0))
    # a 1 m table against a wall at y = -0.6, in a 1.1 m wide alcove 1.7 m deep: its north
    # edge's middle is reached only by the ring's poses in the alcove, 0.55-0.85 m north of it
    pieces = [(Shape((box((1.0, 1.0, 0.7), at=(0.0, 0.0, 0.35)),)), np.eye(4)),
              (Shape((box((4.0, 0.1, 1.0), at=(0.0, -0.55, 0.5)),)), np.eye(4)),
              (Shape((box((0.1, 1.7, 1.0), at=(0.6, 0.35, 0.5)),)), np.eye(4)),
              (Shape((box((0.1, 1.7, 1.0), at=(-0.6, 0.35, 0.5)),)), np.eye(4))]
    fmap = FootprintMap.from_geometry(pieces, np.array([[-3.0, -3.0], [3.0, 3.0]]))
    nav = NavigateConfig()
    point = np.array([[0.0, 0.45, 0.75]])
    assert PointReachability(fmap, _table(0.85), nav.reach)(point).tolist() == [True]
    # the planner found no path to a pose just north of it (the navigation then rules out every
    # pose within its unreachable_radius): the reach test rules them out too
    near = near_no_path([np.array([-0.15, 1.15, -np.pi / 2]), np.array([0.15, 1.15, -np.pi / 2])],
                        nav.unreachable_radius)
    far = near_no_path([np.array([0.0, 2.5, -np.pi / 2])], nav.unreachable_radius)
    assert PointReachability(fmap, _table(0.85), nav.reach, connected=lambda q: not near(q))(point).tolist() == [False]
    assert PointReachability(fmap, _table(0.85), nav.reach, connected=lambda q: not far(q))(point).tolist() == [True]


def test_no_path_poses_are_kept_from_unreachable_navigations_and_ruled_out_until_forgotten() -> None:
    from skills.registry import TidyState, clear_of_no_path, remember_no_path  # noqa: PLC0415
    from skills.result import FailureReason, SkillResult  # noqa: PLC0415

    st = TidyState()
    anywhere = lambda pose: True   # noqa: E731
    assert clear_of_no_path(anywhere, st, 0.3) is anywhere   # nothing remembered: the lattice's answer
    remember_no_path(st, SkillResult.failure(FailureReason.PLANNING_TIMEOUT, "no path", no_path_poses=[[9, 9, 0]]))
    remember_no_path(st, SkillResult.success("at goal", no_path_poses=[[9, 9, 0]]))
    assert st.no_path_poses == []   # only an unreachable navigation's poses count
    remember_no_path(st, SkillResult.failure(FailureReason.UNREACHABLE, "no free base pose reaches ...",
                                             no_path_poses=[[1.0, 2.0, 0.5], [1.2, 2.0, 0.5]]))
    test = clear_of_no_path(anywhere, st, 0.3)
    assert not test((1.1, 2.25, 0.0)) and test((1.1, 2.35, 0.0)) and test((3.0, 0.0, 0.0))
    st.no_path_poses.clear()   # what a place or a put-back does (the floor changed)
    assert clear_of_no_path(anywhere, st, 0.3)((1.1, 2.25, 0.0))


def test_clear_of_base_drops_the_objects_under_the_base_and_keeps_the_rest(block_map: FootprintMap) -> None:
    from skills.navigation.footprint import clear_of_base  # noqa: PLC0415
    from skills.navigation.reach import se2_matrix  # noqa: PLC0415

    cube = Shape((box((0.1, 0.1, 0.1), at=(0.0, 0.0, 0.05)),))

    def at(x: float, y: float) -> np.ndarray:
        T = np.eye(4)
        T[:2, 3] = (x, y)
        return T

    base = se2_matrix(np.array([-2.0, 0.0, np.pi / 2]))   # facing +y: the base's length along y
    under, near, far = (cube, at(-2.0, 0.3)), (cube, at(-1.45, 0.0)), (cube, at(0.0, -2.0))
    keep, fmap = clear_of_base(block_map, [under, near, far], base, 0.05, 0.015)
    # the one under the footprint goes; the one 17 cm beside its edge stays (the pose is free of it)
    assert [id(p[1]) for p in keep] == [id(near[1]), id(far[1])]   # nearest first
    assert fmap is not None and fmap.is_free((-2.0, 0.0, np.pi / 2), 0.015)
    # 3 cm from the edge: within the margins, so it goes too
    touching = (cube, at(-1.65, 0.0))
    keep, fmap = clear_of_base(block_map, [touching, far], base, 0.05, 0.015)
    assert [id(p[1]) for p in keep] == [id(far[1])] and fmap is not None
    # a base the static map itself does not let stand there (inside the block): the pieces
    # are not what blocks it, and only those under it go
    keep, fmap = clear_of_base(block_map, [(cube, at(0.1, 0.0)), far], se2_matrix(np.zeros(3)), 0.05, 0.015)
    assert fmap is None and [id(p[1]) for p in keep] == [id(far[1])]
