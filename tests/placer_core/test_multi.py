"""Multi-object instance construction and the ILP on real scene geometry (small, fast)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from placer_core.collision import shapes_collide
from placer_core.evaluation.semantic import describe_cloud
from placer_core.geometry import transform_from, transform_points
from placer_core.multi import (
    AreaInput,
    MultiConfig,
    PreferenceModel,
    StabilityModel,
    build_instance,
    decode,
    paper_weight,
)
from placer_core.multi.build import describe_area, describe_problem
from placer_core.strategy import check_assignment, solve_ilp
from worlds.datasets.multi import area_cloud, library_area_descriptors, problem_from_scene
from worlds.library.areas import all_areas
from worlds.scene import load_scene


def test_paper_weight_is_a_soft_and() -> None:
    w = paper_weight(np.array([3.0, 3.0, -3.0, -3.0]), np.array([3.0, -3.0, 3.0, -3.0]))
    assert w[0] > 0 > w[1]
    assert w[1] == pytest.approx(w[2])
    assert w[3] < w[1]
    # exact value: a + b - log(1 + e^a + e^b)
    assert w[0] == pytest.approx(6.0 - np.log(1 + 2 * np.exp(3.0)))
    np.testing.assert_allclose(paper_weight([1.0], [2.0], "sum"), [3.0])


def test_an_area_is_described_in_its_own_frame_as_in_training() -> None:
    # the training describes a library area standing unrotated at the origin; a scene's copy,
    # moved and turned 90 degrees, is the same cloud in the world and must describe the same
    area = all_areas()["bookshelf-low"]
    local, colors = area_cloud(area, np.eye(4), seed=0)
    world2area = transform_from([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], (1.3, -0.7, 0.0))
    d = describe_area(AreaInput("a", world2area, transform_points(world2area, local), colors, (0.1,)))
    trained = library_area_descriptors(area, seed=0)
    for f in ("zernike", "color", "curv", "eigen"):
        np.testing.assert_allclose(getattr(d, f), getattr(trained, f), atol=1e-9, err_msg=f)
    assert d.top == pytest.approx(trained.top)
    # FPFH to rounding (a few of its 640k bins move by 0.01 after the round trip to the world);
    # described in the world, its normals point to another origin: 11 per bin on average
    assert float(np.abs(d.fpfh - trained.fpfh).mean()) < 0.01
    moved = describe_cloud(transform_points(world2area, local), colors)
    assert float(np.abs(moved.fpfh - trained.fpfh).mean()) > 1.0


@pytest.fixture(scope="module")
def tiny() -> tuple:
    scene = load_scene("table-small")
    ids = ["book-01", "book-02", "box-01", "dishware-01"]
    problem = problem_from_scene(scene, ["table-small"], ids, seed=0)
    od, ad = describe_problem(problem)
    # cheap stand-ins for the learned models: theta_s prefers low placements with contacts
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 178))
    stab = StabilityModel("linear", 1.0).fit(X, X[:, 0] > 0)
    others = [(i, j) for i in range(4) for j in range(4) if i != j]
    pairs = [(od[i], ad[0], 0.5) for i in range(4)] + [(od[i], od[j], 0.0) for i, j in others]
    y = np.array([True] * 4 + [j in (0, 1, 2) for _, j in others])
    pref = PreferenceModel("linear", 1.0, n_words=8).fit(pairs, y)
    return scene, problem, stab, pref, (od, ad)


def test_instance_construction_on_a_tiny_scene(tiny: tuple) -> None:
    _, problem, stab, pref, desc = tiny
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4)
    inst, geom, stats = build_instance(problem, stab, pref, cfg, desc)
    assert inst.n_objects == 4 and inst.n_areas == 2  # the table + the virtual "unplaced" area
    assert geom.pose.shape == (inst.n_variables, 4, 4)
    real = ~inst.on_object & (inst.base == 0)
    for i in range(4):
        assert real[inst.obj == i].sum() >= 4  # every object has real placements on the table
        assert (~inst.on_object & (inst.base == 1) & (inst.obj == i)).sum() == 1
    assert inst.on_object.sum() > 0  # stacking variables exist
    assert stats["variables_pruned"] <= 4 * 20 + 4
    # area variables lie above the table top and within its footprint
    top = problem.areas[0].cloud[:, 2].max()
    z = geom.pose[real, 2, 3]
    assert np.all(z > top - 0.01)
    assert inst.conflicts.shape[1] == 2


def test_ilp_respects_non_overlap_and_chain_stacking(tiny: tuple) -> None:
    scene, problem, stab, pref, desc = tiny
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4)
    inst, geom, _ = build_instance(problem, stab, pref, cfg, desc)
    a = solve_ilp(inst, "highs", 30.0)
    assert check_assignment(inst, a.variables) == []
    world, base, order = decode(inst, geom, a)
    assert len(world) == 4
    on_area = [i for i in world if base[i][0] == "area"]
    for i, j in itertools.combinations(on_area, 2):
        assert not shapes_collide(problem.objects[i].shape, world[i], problem.objects[j].shape, world[j])
    below = [b for k, b in base.values() if k == "object"]
    assert len(below) == len(set(below))  # chain stacking: at most one object directly on another
    for i in order:  # bottom first
        if base[i][0] == "object":
            assert order.index(base[i][1]) < order.index(i)


def test_refine_by_check_re_solves_without_the_placements_that_fail(tiny: tuple) -> None:
    """A check that rejects every first choice: each object ends on another variable, all pass."""
    from placer_core.multi import plan, refine_by_check  # noqa: PLC0415

    _, problem, stab, pref, desc = tiny
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4)
    mp = plan(problem, stab, pref, cfg, desc)
    first = {p.object: p.variable for p in mp.assignment.placements if p is not None}
    calls: list[tuple[int, int, int]] = []

    def check(i: int, world2obj: np.ndarray, area: int, pile: list) -> bool:
        calls.append((i, area, len(pile)))
        assert area == 0 and world2obj.shape == (4, 4)
        # fail the first plan's pose of every object, pass anything else
        return not np.allclose(world2obj, mp.world2obj[i])

    mc = refine_by_check(mp, check, cfg)
    final = {p.object: p.variable for p in mc.assignment.placements if p is not None}
    assert len(mc.world2obj) == 4 and not mc.stats["check"]["failing"]
    assert all(final[i] != first[i] for i in range(4))
    assert mc.stats["check"]["banned"] >= 4 and mc.stats["check"]["rounds"] >= 1
    assert check_assignment(mc.instance, mc.assignment.variables) == []
    # a stacked object is tested with its pile below it, bottom first
    for i, (kind, _) in mc.base.items():
        if kind == "object":
            assert any(c[0] == i and c[2] >= 1 for c in calls)


def test_refine_by_check_leaves_an_object_unplaced_when_nothing_of_it_passes(tiny: tuple) -> None:
    from placer_core.multi import plan, refine_by_check  # noqa: PLC0415

    _, problem, stab, pref, desc = tiny
    cfg = MultiConfig(n_raw=60, max_per_pair=10, stack_raw=20, top_k=8, min_area=3)
    mp = plan(problem, stab, pref, cfg, desc)
    mc = refine_by_check(mp, lambda i, T, a, pile: i != 2, cfg, max_rounds=40)
    assert 2 not in mc.world2obj and 2 in mc.stats["unplaced"] and not mc.stats["check"]["failing"]
    assert len(mc.world2obj) >= 2  # the others still find placements that pass
    assert all(mc.base[i][1] != 2 for i in mc.world2obj if mc.base[i][0] == "object")


def test_joint_check_re_places_the_objects_that_fail_together(tiny: tuple) -> None:
    """Every placement passes alone; the joint test fails object 1 where the first plan put it."""
    from placer_core.multi import plan, refine_by_check  # noqa: PLC0415

    _, problem, stab, pref, desc = tiny
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4)
    mp = plan(problem, stab, pref, cfg, desc)
    first = {p.object: p.variable for p in mp.assignment.placements if p is not None}
    seen: list[list[tuple[int, int | None]]] = []

    def joint(placements: list) -> set[int]:
        seen.append([(i, below) for i, _, _, below in placements])
        order = [i for i, _, _, _ in placements]
        for i, _, a, below in placements:   # bottom of every pile first, on its bottom area
            assert a == 0 and (below is None or order.index(below) < order.index(i))
        return {i for i, T, _, _ in placements if i == 1 and np.allclose(T, mp.world2obj[1])}

    mc = refine_by_check(mp, lambda i, T, a, pile: True, cfg, joint=joint)
    final = {p.object: p.variable for p in mc.assignment.placements if p is not None}
    c = mc.stats["check"]
    assert (c["joint_rounds"], c["joint_tests"], c["joint_failing"]) == (1, 2, [])
    assert final[1] != first[1] and 1 in mc.world2obj
    assert check_assignment(mc.instance, mc.assignment.variables) == []
    # with no re-solve allowed, the failure is reported
    mc0 = refine_by_check(mp, lambda i, T, a, pile: True, cfg, joint=joint, joint_rounds=0)
    assert mc0.stats["check"]["joint_failing"] == [1] and mc0.world2obj[1] is not None


def test_a_failing_stacked_object_probes_its_other_stackings_in_the_same_round(tiny: tuple) -> None:
    """Every stacked placement fails: the probe tests the object's other stacking variables on the
    same base (posed on the base's planned pose) in one round, instead of one per solve."""
    from placer_core.multi import plan, refine_by_check  # noqa: PLC0415

    _, problem, stab, pref, desc = tiny
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4)
    mp = plan(problem, stab, pref, cfg, desc)
    # make stacking the solver's first choice: every stacking variable outweighs every area one
    inst = mp.instance
    score = inst.score.copy()
    score[inst.on_object] += 100.0
    import dataclasses  # noqa: PLC0415

    from placer_core.multi.build import assemble, solve_instance  # noqa: PLC0415
    inst = dataclasses.replace(inst, score=score)
    mp = assemble(inst, mp.geometry, solve_instance(inst, cfg)[0], mp.stats)
    assert mp.stats["stacked"] >= 1
    stacked_calls: list[tuple[int, np.ndarray]] = []

    def check(i: int, world2obj: np.ndarray, area: int, pile: list) -> bool:
        if pile:
            stacked_calls.append((i, world2obj))
            _, world2below = pile[-1]
            # the probed stacking pose sits on the base's planned pose (above it, within reach)
            assert world2obj[2, 3] > world2below[2, 3]
            assert np.linalg.norm(world2obj[:2, 3] - world2below[:2, 3]) < 0.4
        return not pile

    mc = refine_by_check(mp, check, cfg, max_rounds=6, probe=50)
    c = mc.stats["check"]
    assert not c["failing"] and mc.stats["stacked"] == 0
    assert len(mc.world2obj) == 4
    # more stacking placements were tested (and banned) than solves were made
    assert len(stacked_calls) > c["rounds"] + mp.stats["stacked"]


def _book_off_the_table(od: list, ad: list) -> PreferenceModel:
    """theta_p for the tiny scene: book-01 does not belong on the table (the others do), but likes a box below it."""
    others = [(i, j) for i in range(4) for j in range(4) if i != j]
    pairs = [(od[i], ad[0], 0.5) for i in range(4)] + [(od[i], od[j], 0.0) for i, j in others]
    y = np.array([False, True, True, True] + [j in (0, 1, 2) for _, j in others])
    return PreferenceModel("linear", 1.0, n_words=8).fit(pairs, y)


def test_pile_rule_keeps_an_object_out_of_piles_on_an_area_it_does_not_belong_on(tiny: tuple) -> None:
    _, problem, stab, _, (od, ad) = tiny
    pref = _book_off_the_table(od, ad)
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4)
    free, _, _ = build_instance(problem, stab, pref, cfg.model_copy(update={"pile_rule": False}), (od, ad))
    assert free.pile_ok is None
    a = solve_ilp(free, "highs", 30.0)
    assert a.placements[0] is not None and a.placements[0].on_object  # without the rule: piled on the box
    inst, _, stats = build_instance(problem, stab, pref, cfg, (od, ad))
    sem = stats["semantic_area_scores"]
    assert inst.pile_ok is not None and inst.pile_ok.shape == (4, 2)
    np.testing.assert_array_equal(inst.pile_ok[:, 0], sem[:, 0] > 0)
    assert not inst.pile_ok[:, 1].any()  # nothing is piled over the virtual "unplaced" area
    assert not inst.pile_ok[0, 0] and inst.pile_ok[1:, 0].all()
    assert (inst.on_object & (inst.obj == 0)).any()  # its stackings are still candidates
    a = solve_ilp(inst, "highs", 30.0)
    assert check_assignment(inst, a.variables) == []
    assert a.placements[0] is not None and not a.placements[0].on_object  # with it: on the table itself


def test_refine_by_check_probes_no_stacking_the_pile_rule_forbids(tiny: tuple) -> None:
    import dataclasses  # noqa: PLC0415

    from placer_core.multi import plan  # noqa: PLC0415
    from placer_core.multi.check import _next_variables  # noqa: PLC0415

    _, problem, stab, _, (od, ad) = tiny
    pref = _book_off_the_table(od, ad)
    cfg = MultiConfig(n_raw=80, max_per_pair=25, stack_raw=30, top_k=20, min_area=4, pile_rule=False)
    free = plan(problem, stab, pref, cfg, (od, ad))
    # without the rule object 0 is piled on the box, and its other stackings there are probed
    assert free.assignment.placements[0] is not None and free.assignment.placements[0].on_object
    assert any(free.instance.on_object[v] for v, *_ in _next_variables(free, 0, set(), 50))
    # the same plan with object 0 kept out of piles on the table: none of them is probed
    ok = np.ones((4, free.instance.n_areas), dtype=bool)
    ok[0, 0] = False
    ruled = dataclasses.replace(free, instance=dataclasses.replace(free.instance, pile_ok=ok))
    probes = _next_variables(ruled, 0, set(), 50)
    assert probes and not any(ruled.instance.on_object[v] for v, *_ in probes)
