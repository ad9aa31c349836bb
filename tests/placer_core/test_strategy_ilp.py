import dataclasses
import itertools

import numpy as np
import pytest

from placer_core.strategy import (
    StrategyInfeasible,
    StrategyInstance,
    add_neighbour_conflicts,
    bench_strategy,
    check_assignment,
    matching_optimum,
    objective_of,
    one_pile_optimum,
    pile_bottoms,
    prune_top_k,
    pruning_bound,
    random_instance,
    solve_ilp,
    solve_lp_round,
)


def _from_rows(n_obj, n_area, rows, area, conflicts=()):
    c = list(zip(*rows, strict=True))
    return StrategyInstance(
        n_obj,
        n_area,
        np.array(c[0]),
        np.array(c[1]),
        np.array(c[2], dtype=bool),
        np.array(c[3]),
        np.array(c[4]),
        np.array(c[5]),
        np.array(c[6], dtype=float),
        np.asarray(area, dtype=float),
        np.asarray(conflicts, dtype=np.int64).reshape(-1, 2),
    )


def _brute_force(inst):
    adm = np.flatnonzero(inst.admissible())
    per_obj = [adm[inst.obj[adm] == i] for i in range(inst.n_objects)]
    best = -np.inf
    for combo in itertools.product(*per_obj):
        if not check_assignment(inst, combo):
            best = max(best, objective_of(inst, combo))
    return best


def test_constraints_on_a_hand_built_instance():
    # object 0 big, 1 small; one area with one slot. Stacking 0 on 1 is inadmissible.
    rows = [
        (0, 0, False, 0, -1, 0, 1.0),
        (1, 0, False, 0, -1, 0, 5.0),
        (1, 0, True, 0, 0, 0, 2.0),
        (0, 0, True, 1, 0, 0, 9.0),  # big on small: never allowed
    ]
    inst = _from_rows(2, 1, rows, [[0.1], [0.01]])
    assert list(inst.admissible()) == [True, True, True, False]
    for s in ("cbc", "highs"):
        a = solve_ilp(inst, s)
        assert a.feasible and a.variables == [0, 2] and a.objective == pytest.approx(3.0)
        assert a.placements[1].on_object and a.placements[1].base == 0
    assert check_assignment(inst, [1, 0])  # same slot twice
    assert check_assignment(inst, [2])  # object 0 missing, base not placed
    with pytest.raises(StrategyInfeasible):
        solve_ilp(_from_rows(2, 1, rows[:2], [[0.1], [0.01]]), "highs")


def test_equal_areas_cannot_form_a_cycle():
    rows = [
        (0, 0, True, 1, 0, 0, 5.0),
        (1, 0, True, 0, 0, 0, 5.0),
        (0, 0, False, 0, -1, 0, 0.0),
        (1, 0, False, 0, -1, 1, 0.0),
    ]
    inst = _from_rows(2, 1, rows, [[0.05], [0.05]])
    a = solve_ilp(inst, "highs")
    assert a.feasible and a.objective == pytest.approx(5.0)  # one stacks on the other, not both


@pytest.mark.parametrize("seed", range(4))
def test_no_stacking_equals_matching(seed):
    inst = random_instance(
        7, 3, n_configs=2, n_locations=3, area_fraction=0.6, stack_fraction=0.0, conflict_prob=0.0, seed=seed
    )
    ref, chosen = matching_optimum(inst)
    assert not check_assignment(inst, chosen)
    for s in ("cbc", "highs"):
        assert solve_ilp(inst, s).objective == pytest.approx(ref, abs=1e-7)


@pytest.mark.parametrize("seed", range(4))
def test_one_pile_equals_dynamic_programming(seed):
    rng = np.random.default_rng(seed)
    n, n_cfg = 6, 3
    # nested projected areas: object k's every configuration is smaller than object k-1's
    area = np.array([[(n - k) + 0.1 * c for c in range(n_cfg)] for k in range(n)])[rng.permutation(n)]
    rows = []
    for i in range(n):
        for c in range(n_cfg):
            rows.append((i, c, False, 0, -1, 0, rng.normal()))
            for r in range(n):
                for t in range(n_cfg):
                    if r != i and rng.random() < 0.8:
                        rows.append((i, c, True, r, t, 0, rng.normal()))
    inst = _from_rows(n, 1, rows, area)
    ref, chosen = one_pile_optimum(inst)
    assert not check_assignment(inst, chosen)
    for s in ("cbc", "highs"):
        a = solve_ilp(inst, s)
        assert a.objective == pytest.approx(ref, abs=1e-7)
        assert sum(p.on_object for p in a.placements) == n - 1


@pytest.mark.parametrize("seed", range(6))
def test_random_small_instances_bounds_and_brute_force(seed):
    inst = random_instance(
        4, 2, n_configs=2, n_locations=2, area_fraction=0.5, stack_fraction=0.3, conflict_prob=0.5, seed=seed
    )
    try:
        opt = solve_ilp(inst, "cbc")
    except StrategyInfeasible:
        assert _brute_force(inst) == -np.inf
        return
    hi = solve_ilp(inst, "highs")
    lp = solve_lp_round(inst, "highs")
    assert opt.feasible and hi.objective == pytest.approx(opt.objective, abs=1e-7)
    assert opt.objective == pytest.approx(_brute_force(inst), abs=1e-7)
    assert lp.lp_bound >= opt.objective - 1e-7 >= lp.objective - 2e-7
    if lp.feasible:
        assert not check_assignment(inst, lp.variables)
    assert lp.gap == pytest.approx(lp.lp_bound - lp.objective)


def test_lp_round_feasible_on_medium_instances():
    for seed in range(3):
        inst = random_instance(15, 4, n_configs=3, n_locations=5, stack_fraction=0.1, conflict_prob=0.3, seed=seed)
        lp = solve_lp_round(inst, "cbc")
        opt = solve_ilp(inst, "highs")
        assert lp.feasible and not check_assignment(inst, lp.variables)
        assert lp.lp_bound >= opt.objective - 1e-6 >= lp.objective - 1e-6
        assert (opt.objective - lp.objective) <= 0.1 * abs(opt.objective) + 1.0


def test_pruning_and_bench_on_an_apartment_sized_scene(capfd):
    big = random_instance(
        51, 13, n_configs=4, n_locations=8, area_fraction=0.5, stack_fraction=0.05, conflict_prob=0.0, seed=1
    )
    pruned = add_neighbour_conflicts(prune_top_k(big, k=30, min_area=3), 0.3, seed=2)
    assert pruned.n_variables <= 51 * 30
    kept_admissible = pruned.admissible()
    assert kept_admissible.all()
    res = bench_strategy(pruned, time_limit=60)
    assert res["variables"] == pruned.n_variables and res["constraints"] > 51
    assert set(res["ilp_seconds"]) == {"cbc", "highs"}
    assert res["ilp_status"]["highs"] == "Optimal"
    assert res["ilp_objective"]["cbc"] == pytest.approx(res["ilp_objective"]["highs"], abs=1e-6)
    assert res["gap"] >= -1e-7 and res["rounding_gap"] >= -1e-7 and res["rounded_feasible"]
    assert res["ilp_objective"]["highs"] <= pruning_bound(big) + 1e-9
    assert res["ilp_seconds"]["highs"] < 30 and res["lp_seconds"] < 30
    assert "HiGHS" not in capfd.readouterr().out  # banner silenced


def _shoe_and_book(pile_ok):
    # object 0 a book (large), 1 a shoe (small); area 0 a table, 1 the floor (one slot each).
    # The shoe on the book scores best, as the paper's object-pair preference has it.
    rows = [
        (0, 0, False, 0, -1, 0, 3.0),  # book on the table
        (0, 0, False, 1, -1, 0, 1.0),  # book on the floor
        (1, 0, False, 0, -1, 0, -1.0),  # shoe on the table
        (1, 0, False, 1, -1, 0, 1.0),  # shoe on the floor
        (1, 0, True, 0, 0, 0, 4.0),  # shoe on the book
    ]
    inst = _from_rows(2, 2, rows, [[0.06], [0.02]])
    return dataclasses.replace(inst, pile_ok=None if pile_ok is None else np.asarray(pile_ok, dtype=bool))


def test_pile_rule_keeps_a_stacked_object_off_areas_it_does_not_belong_on():
    free = _shoe_and_book(None)
    assert solve_ilp(free, "highs").variables == [0, 4]  # shoe on the book on the table: 7
    ruled = _shoe_and_book([[True, True], [False, True]])  # a shoe belongs on the floor only
    assert check_assignment(ruled, [0, 4]) == ["pile: object 1 is stacked in a pile on area 0, where it may not be"]
    assert pile_bottoms(ruled, [0, 4]) == {0: 0, 1: 0}
    for s in ("cbc", "highs"):
        a = solve_ilp(ruled, s)
        # the pile moves to the floor (1 + 4 = 5 beats book on the table, shoe on the floor: 4)
        assert a.feasible and a.variables == [1, 4] and a.objective == pytest.approx(5.0)
    lp = solve_lp_round(ruled, "highs")
    assert lp.feasible and not check_assignment(ruled, lp.variables) and lp.objective <= 5.0 + 1e-9
    # directly on an area the rule does not apply: a shoe may stand on the table
    assert not check_assignment(_shoe_and_book([[True, True], [False, False]]), [1, 2])


def test_pile_bottoms_follow_chains():
    rows = [
        (0, 0, False, 1, -1, 0, 0.0),
        (1, 0, True, 0, 0, 0, 0.0),  # 1 on 0
        (2, 0, True, 1, 0, 0, 0.0),  # 2 on 1
    ]
    inst = _from_rows(3, 2, rows, [[0.09], [0.05], [0.01]])
    assert pile_bottoms(inst, [0, 1, 2]) == {0: 1, 1: 1, 2: 1}
    assert pile_bottoms(inst, [1, 2]) == {}  # the bottom object not placed: no area below
    ruled = dataclasses.replace(inst, pile_ok=np.array([[1, 1], [1, 1], [1, 0]], dtype=bool))
    assert check_assignment(ruled, [0, 1, 2]) == ["pile: object 2 is stacked in a pile on area 1, where it may not be"]
    with pytest.raises(ValueError, match="pile_ok must have shape"):
        dataclasses.replace(inst, pile_ok=np.ones((3, 3), dtype=bool))


@pytest.mark.parametrize("seed", range(6))
def test_random_instances_with_the_pile_rule_match_brute_force(seed):
    inst = random_instance(4, 2, n_configs=2, n_locations=2, area_fraction=0.6, stack_fraction=0.6,
                           conflict_prob=0.3, seed=seed)
    rng = np.random.default_rng(100 + seed)
    inst = dataclasses.replace(inst, pile_ok=rng.random((4, 2)) < 0.5)
    best = _brute_force(inst)  # check_assignment includes the pile rule
    if best == -np.inf:
        with pytest.raises(StrategyInfeasible):
            solve_ilp(inst, "highs")
        return
    for s in ("cbc", "highs"):
        a = solve_ilp(inst, s)
        assert a.feasible and a.objective == pytest.approx(best, abs=1e-7)
    lp = solve_lp_round(inst, "highs")
    assert lp.objective <= best + 1e-7
    if lp.feasible:
        assert not check_assignment(inst, lp.variables)
