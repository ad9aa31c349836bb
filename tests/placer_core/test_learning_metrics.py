import numpy as np
import pytest

from placer_core.learning import (
    SCENARIOS,
    ScenarioSplit,
    auc,
    chance_scores,
    evaluate_tasks,
    flat_upright_scores,
    lowest_point_scores,
    precision_at_k,
    r0,
    scenario_folds,
)


def test_r0_counts_from_one_and_ties_are_pessimistic():
    y = np.array([-1, 1, -1, 1, -1])
    assert r0(y, [0.1, 0.9, 0.3, 0.2, 0.0]) == 1.0
    assert r0(y, [0.9, 0.5, 0.8, 0.1, 0.0]) == 3.0
    assert r0(y, np.zeros(5)) == 4.0  # constant scorer: all 3 negatives ahead
    assert np.isnan(r0([-1, -1], [1.0, 2.0]))


def test_precision_at_5_and_auc():
    y = np.array([1, 1, -1, 1, -1, -1, 1])
    s = np.array([7, 6, 5, 4, 3, 2, 1], dtype=float)
    assert precision_at_k(y, s) == pytest.approx(3 / 5)
    assert precision_at_k([1, -1], [1.0, 0.0]) == 0.5  # fewer than 5 candidates
    assert auc(y, s) == pytest.approx(8 / 12)  # 8 of 12 (pos, neg) pairs ordered
    assert np.isnan(auc([1, 1], [0.0, 1.0]))


def test_evaluate_tasks_averages_and_skips_undefined():
    y = np.array([1, -1, -1, -1, -1, -1])
    s = np.array([0.0, 1.0, 0.5, 0.9, 0.1, 0.2])
    t = np.array([0, 0, 0, 1, 1, 1])
    res = evaluate_tasks(y, s, t)
    assert res["per_task"][0]["R0"] == 3.0
    assert np.isnan(res["per_task"][1]["R0"])
    assert res["mean"]["R0"] == 3.0 and res["mean"]["n_R0"] == 1.0


def test_baselines_order():
    rng = 0
    sc = chance_scores(1000, rng)
    assert sc.shape == (1000,) and np.array_equal(sc, chance_scores(1000, 0))
    h = np.array([0.3, 0.1, 0.2, 0.1])
    low = lowest_point_scores(h, random_state=1)
    assert np.argmax(low) in (1, 3) and np.argmin(low) == 0
    ang = np.array([0.0, 0.0, 1.0, 0.0, 2.0])
    flat = np.array([1.0, 0.2, 1.0, 0.5, 1.0])
    fu = flat_upright_scores(ang, flat, random_state=2)
    assert np.argmax(fu) == 0 and fu[2] > fu[4] > max(fu[1], fu[3])
    # no flat spot: a random order, different seeds give different orders
    a = flat_upright_scores(np.zeros(50), np.zeros(50), random_state=3)
    b = flat_upright_scores(np.zeros(50), np.zeros(50), random_state=4)
    assert not np.array_equal(np.argsort(a), np.argsort(b))
    # on a chance-level problem the chance baseline's AUC is about 0.5
    y = np.random.default_rng(5).integers(0, 2, 5000) * 2 - 1
    assert abs(auc(y, chance_scores(5000, 6)) - 0.5) < 0.03


def _table():
    objs, areas = [], []
    for o in range(3):
        for a in range(3):
            if (o, a) == (2, 2):
                continue
            objs += [o] * 10
            areas += [a] * 10
    return np.array(objs), np.array(areas)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_scenarios_train_on_the_right_pairs(scenario):
    objs, areas = _table()
    folds = list(scenario_folds(scenario, objs, areas, random_state=0))
    assert folds
    for f in folds:
        assert np.intersect1d(f.train, f.test).size == 0
        assert np.all(objs[f.test] == f.object) and np.all(areas[f.test] == f.area)
        to, ta = objs[f.train], areas[f.train]
        if scenario == "SESO":
            assert np.all((to == f.object) & (ta == f.area))
        if scenario == "NENO":
            assert np.all((to != f.object) & (ta != f.area))
        if scenario == "SENO":
            assert np.all((to != f.object) & (ta == f.area))
        if scenario == "NESO":
            assert np.all((to == f.object) & (ta != f.area))
    if scenario == "NENO":
        # pair (0, 0) trains on (1, 1), (1, 2), (2, 1): three pairs' training halves
        f00 = next(f for f in folds if (f.object, f.area) == (0, 0))
        assert f00.train.size == 15 and f00.test.size == 5


def test_scenario_split_sklearn_style():
    objs, areas = _table()
    groups = np.stack([objs, areas], axis=1)
    sp = ScenarioSplit("NENO")
    skipped: list = []
    n = sum(1 for _ in scenario_folds("NENO", objs, areas, skipped=skipped))
    assert sp.get_n_splits(groups=groups) == n == 8 - len(skipped)
    with pytest.raises(ValueError, match="scenario"):
        list(scenario_folds("XYZ", objs, areas))
