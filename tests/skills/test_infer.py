"""The strategy skill on a small map (no simulator): the held object's grasp-aware re-inference."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import FloatArray, invert_transform
from skills.goals import InferStrategyGoal
from skills.infer import InferStrategySkill, MapAreaModel
from skills.knowledge import Knowledge, MapArea, ObjectModelInfo, PerceivedObject
from skills.result import SkillResult
from worlds.library.objects import all_objects
from worlds.sampling import sampler_for, sampling_boxes
from worlds.scene import load_scene


@pytest.fixture(scope="module")
def world():  # type: ignore[no-untyped-def]
    from executive.cli.tidy import strategy_models  # noqa: PLC0415

    scene = load_scene("tidy-small")
    stab, pref, _ = strategy_models({o.model.id for o in scene.objects}, 0, log=lambda *a: None)
    lib = {k: v for k, v in all_objects().items() if v.category is not None}
    probe = next(iter(lib.values()))
    areas = {a.id: MapAreaModel(a.id, a.model, a.world2area) for a in scene.areas}
    map_areas = {a.id: MapArea(a.id, a.model.type, a.model.shape, a.world2area, tuple(sampling_boxes(a.model, probe)))
                 for a in scene.areas}
    infos = {k: ObjectModelInfo(k, v.category, v.shape, v.mass) for k, v in lib.items()}
    book = lib["book-01"]
    W = np.eye(4)
    W[:3, 3] = (0.4, -0.1, book.shape.extents()[2] / 2)
    cloud = book.shape.sample_surface(800, np.random.default_rng(0))[0] + W[:3, 3]
    K = Knowledge(map_areas, infos, room_size=(4.0, 4.0))
    K.objects["obj-01"] = PerceivedObject("obj-01", cloud, np.full_like(cloud, 0.5), W, "book-01", 0.99)
    return K, areas, stab, pref


def _run(sk: InferStrategySkill, goal: InferStrategyGoal) -> SkillResult:
    sk.start(goal)
    for _ in range(50):
        res = sk.step()
        if res.done:
            return res
    raise AssertionError("infer did not finish")


def test_in_hand_reinference_searches_every_area_for_what_the_grasp_can_make(  # type: ignore[no-untyped-def]
        world) -> None:
    K, areas, stab, pref = world
    free = InferStrategySkill(K, areas, stab, pref)
    base = _run(free, InferStrategyGoal(("obj-01",)))
    assert base.ok
    blocked_area = base.data["placements"]["obj-01"][0].area_id   # the strategy's first choice ...
    asked: list[str] = []
    made: list[FloatArray] = []
    lift = np.eye(4)
    lift[2, 3] = 1e-3
    centres = {a: m.world2area[:2, 3] for a, m in areas.items()}

    def area_of(W: FloatArray) -> str:
        return min(centres, key=lambda a: float(np.linalg.norm(W[:2, 3] - centres[a])))

    def fit_for(oid: str):  # type: ignore[no-untyped-def]
        def fit(W: FloatArray) -> FloatArray | None:   # ... is one the grasp cannot make
            asked.append(area_of(W))
            if asked[-1] == blocked_area:
                return None
            made.append(lift @ W)
            return made[-1]
        return fit if oid == "obj-01" else None

    aware = InferStrategySkill(K, areas, stab, pref, grasp_fit=fit_for)
    res = _run(aware, InferStrategyGoal(("obj-01",), in_hand=True))
    got = res.data["placements"]["obj-01"]
    assert res.ok and len(got) == aware.config.alternatives
    assert all(p.area_id != blocked_area for p in got)
    assert blocked_area in asked   # it searched past the blocked ones, and kept them as the fit turned them
    assert all(any(np.allclose(p.world2obj, M) for M in made) for p in got)
    # not in the hand: the fit is not used
    assert _run(aware, InferStrategyGoal(("obj-01",))).data["placements"]["obj-01"][0].area_id == blocked_area


def test_grasp_filtered_sampler_keeps_up_to_n_of_what_the_grasp_makes_turned() -> None:
    from skills.infer import GraspFilteredSampler  # noqa: PLC0415

    lib = all_objects()
    area = load_scene("tidy-small").areas[0]
    inner = sampler_for(lib["book-01"], area.model, area.world2area, seed=0)
    upright = lambda W: W if W[2, 2] > 0.99 else None  # noqa: E731 - only standing up (z up)
    s = GraspFilteredSampler(inner, upright, factor=6)
    c = s.sample(20, np.random.default_rng(0))
    assert 0 < len(c) <= 20 and all(W[2, 2] > 0.99 for W in c.world2obj)
    assert len(c.box) == len(c.kind) == len(c.drop) == len(c)
    none = GraspFilteredSampler(inner, lambda W: None).sample(20, np.random.default_rng(0))
    assert len(none) == 0 and none.world2obj.shape == (0, 4, 4)


def test_simulated_check_re_solves_the_strategy_so_the_first_choice_passes(world) -> None:  # type: ignore[no-untyped-def]
    """The rigid-body pre-check rejects the strategy's first spot (within 15 cm): infer re-solves."""
    K, areas, stab, pref = world
    first = _run(InferStrategySkill(K, areas, stab, pref), InferStrategyGoal(("obj-01",)))
    spot = first.data["placements"]["obj-01"][0].world2obj[:3, 3]
    bad_area = first.data["placements"]["obj-01"][0].area_id
    calls: list[tuple[str, str]] = []
    poses: list[bytes] = []

    def near(W: FloatArray) -> bool:
        return float(np.linalg.norm(W[:3, 3] - spot)) < 0.15

    def check(model_id: str, W: FloatArray, area_id: str) -> bool:
        calls.append((model_id, area_id))
        poses.append(np.asarray(W, dtype=np.float64).tobytes())
        return not near(W)

    sk = InferStrategySkill(K, areas, stab, pref, check_placement=check)
    res = _run(sk, InferStrategyGoal(("obj-01",)))
    got = res.data["placements"]["obj-01"]
    assert res.ok and not near(got[0].world2obj) and got[0].extra["how"] == "ilp"
    assert ("book-01", bad_area) in calls   # the first solution was tested, failed and was re-solved
    stats = res.data["stats"][0]["check"]
    assert stats["rounds"] >= 1 and stats["banned"] >= 1 and stats["failing"] == []
    assert len(poses) == len(set(poses))   # each pose simulated once (the re-solves and the ranking share)
    # without the re-solve the failing choice is only moved to the back of the list
    sk0 = InferStrategySkill(K, areas, stab, pref, check_placement=check)
    sk0.config = sk0.config.model_copy(update={"check_rounds": 0})
    poses.clear()
    got0 = _run(sk0, InferStrategyGoal(("obj-01",))).data["placements"]["obj-01"]
    # (behind every passing one; alternatives within 15 cm of it that were simulated fail too
    # and follow it there: how many depends on the models trained on this machine's data)
    simulated = set(poses)
    tail = [p.id for p in got0 if near(p.world2obj) and np.asarray(p.world2obj, dtype=np.float64).tobytes()
            in simulated]
    assert tail and [p.id for p in got0[-len(tail):]] == tail
    assert next(p for p in got0 if p.id == tail[0]).extra["how"] == "ilp"


def test_filtered_sampler_keeps_up_to_n_reachable_candidates() -> None:
    from skills.candidate_filters import FilteredSampler, reach_keep  # noqa: PLC0415

    lib = all_objects()
    area = load_scene("tidy-small").areas[0]
    inner = sampler_for(lib["book-01"], area.model, area.world2area, seed=0)
    cx = float(area.world2area[0, 3])
    asked: list[int] = []

    def west(P: FloatArray) -> np.ndarray:
        asked.append(len(P))
        return P[:, 0] < cx

    c = FilteredSampler(inner, reach_keep(west), factor=3).sample(20, np.random.default_rng(0))
    assert 0 < len(c) <= 20 and all(W[0, 3] < cx for W in c.world2obj)
    assert asked and asked[0] > 20   # drawn three times over
    none = FilteredSampler(inner, reach_keep(lambda P: np.zeros(len(P), bool))).sample(20, np.random.default_rng(0))
    assert len(none) == 0


def test_the_reach_filter_asks_about_the_object_s_top_where_the_hand_holds_it() -> None:
    from skills.candidate_filters import reach_keep  # noqa: PLC0415

    lib = all_objects()
    area = load_scene("tidy-small").areas[0]
    m = lib["big_bottle-01"]
    c = sampler_for(m, area.model, area.world2area, seed=0).sample(40, np.random.default_rng(0))
    assert len(c) > 5
    V = np.concatenate([np.asarray(p.mesh().vertices) for p in m.shape.parts])
    asked: list[np.ndarray] = []

    def low(P: FloatArray) -> np.ndarray:
        asked.append(P.copy())
        return P[:, 2] < float(area.world2area[2, 3]) + 0.9

    kept_top = reach_keep(low, V)(c)
    tops = np.array([(W[:3, :3] @ V.T)[2].max() + W[2, 3] for W in c.world2obj])
    assert np.allclose(asked[-1][:, 2], tops) and np.allclose(asked[-1][:, :2], c.world2obj[:, :2, 3])
    kept_origin = reach_keep(low)(c)
    assert np.allclose(asked[-1], c.world2obj[:, :3, 3])
    # a bottle standing is taller over its origin than one lying: only the top test tells them apart
    assert kept_top.sum() <= kept_origin.sum()
    assert np.array_equal(kept_top, tops < float(area.world2area[2, 3]) + 0.9)


def test_inside_filter_keeps_a_drawer_s_placements_in_the_drawer_not_on_the_chest() -> None:
    # the open drawer is sampled from above its top; where it is still under the chest's top the
    # drop ends on the chest (office-1 seed 0 at 4b6f062: two books stood there, "drawer" to the labels)
    from skills.candidate_filters import FilteredSampler, inside_keep  # noqa: PLC0415
    from worlds.library.areas import get_area  # noqa: PLC0415

    area, book = get_area("drawer-desk"), all_objects()["book-01"]
    V = np.concatenate([np.asarray(p.mesh().vertices) for p in book.shape.parts])
    W = np.eye(4)
    W[:3, 3] = (0.4, 1.9, 0.0)
    sampler = sampler_for(book, area, W, seed=0)
    chest_top = float(area.shape.bounds()[1][2]) + W[2, 3]

    def lowest(c: object) -> np.ndarray:
        return np.array([(V @ T[:3, :3].T + T[:3, 3])[:, 2].min() for T in c.world2obj])  # type: ignore[attr-defined]

    raw = sampler.sample(400, np.random.default_rng(0))
    assert np.sum(lowest(raw) > chest_top - 0.01) >= 5          # the sampler alone puts books on the chest
    keep = inside_keep(area.regions, W, V)
    kept = FilteredSampler(sampler, keep, factor=3).sample(40, np.random.default_rng(1))
    region_top = max((W @ r.area2region)[2, 3] + r.size[2] / 2 for r in area.regions)
    assert len(kept) >= 10 and np.all(lowest(kept) <= region_top + 0.005)
    assert np.all(keep(raw) == (lowest(raw) <= region_top + 0.005))


def test_edge_filter_keeps_whole_objects_over_the_table_top() -> None:
    from skills.candidate_filters import edge_keep  # noqa: PLC0415

    mug = all_objects()["mug-01"]
    area = load_scene("tidy-small").areas[0]   # table-small: one surface region
    reg = area.model.regions[0]
    assert reg.kind == "surface"
    c = sampler_for(mug, area.model, area.world2area, seed=0).sample(300, np.random.default_rng(0))
    V = np.concatenate([np.asarray(p.mesh().vertices) for p in mug.shape.parts])
    kept = edge_keep(area.model.regions, area.world2area, V, 0.01)(c)
    inv = invert_transform(area.world2area @ reg.area2region)

    def overhang(W: FloatArray) -> float:   # how far the mug reaches past the region's sides, m
        T = inv @ W
        P = V @ T[:3, :3].T + T[:3, 3]
        return float(max(np.abs(P[:, 0]).max() - reg.size[0] / 2, np.abs(P[:, 1]).max() - reg.size[1] / 2))

    over = np.array([overhang(W) for W in c.world2obj])
    assert 0 < kept.sum() < len(c)
    assert np.all(over[kept] <= -0.01 + 1e-9) and np.all(over[~kept] > -0.01)


def test_the_strategy_leaves_out_placements_no_base_pose_reaches(world) -> None:  # type: ignore[no-untyped-def]
    K, areas, stab, pref = world
    first = _run(InferStrategySkill(K, areas, stab, pref), InferStrategyGoal(("obj-01",)))
    chosen = first.data["placements"]["obj-01"][0].area_id
    lo = areas[chosen].world2area[:2, 3]
    # the chosen area's points within 0.8 m of its centre are out of reach (against a wall, say)
    unreachable = lambda P: np.hypot(*(P[:, :2] - lo).T) > 0.8  # noqa: E731
    res = _run(InferStrategySkill(K, areas, stab, pref, reachable=lambda goal: unreachable),
               InferStrategyGoal(("obj-01",)))
    got = res.data["placements"]["obj-01"]
    assert res.ok and got
    assert all(float(np.hypot(*(p.world2obj[:2, 3] - lo))) > 0.8 for p in got)
    assert got[0].area_id != chosen


def test_areas_are_described_as_the_preference_model_was_trained(world) -> None:  # type: ignore[no-untyped-def]
    # the curvature histogram depends on the cloud's density: an area sampled sparser than
    # theta_p's training areas got other scores (office-3's rug rose above its tables for books)
    from worlds.datasets.multi import library_area_descriptors, object_descriptors  # noqa: PLC0415

    K, areas, stab, pref = world
    sk = InferStrategySkill(K, areas, stab, pref)
    book = object_descriptors(all_objects()["book-01"])
    for aid, a in areas.items():
        _, d = sk._area_input(aid)
        lib = library_area_descriptors(a.model)
        assert float(np.abs(d.curv - lib.curv).sum()) < 0.1, aid
        got, want = pref.decision([(book, d, d.top), (book, lib, lib.top)])
        assert got == pytest.approx(want, abs=0.02), aid   # to rounding (the FPFH of a round trip to the world)
