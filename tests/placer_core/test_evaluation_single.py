"""The single-object study pipeline on small synthetic datasets (pure, no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

import placer_core.evaluation.single as ev
from placer_core.evaluation.single import (
    CONTRACT_METHODS,
    PairData,
    SingleEvalConfig,
    Split,
    allowed,
    run_single,
    summarise,
)

OBJECTS = ("o1", "o2", "o3")
AREAS = ("a1", "a2", "a3")
PAIRS = [(o, a) for o in OBJECTS for a in AREAS if (o, a) != ("o3", "a3")]


def _split(rng: np.random.Generator, n: int) -> Split:
    X = rng.normal(size=(n, 145))
    # one shared rule, with a signal in every feature family (contact 0, caging 12, histogram 49)
    score = X[:, 0] + X[:, 12] + X[:, 49]
    y = score > 1.0
    return Split(X, y, rng.uniform(0, np.pi, n), rng.uniform(0, 1, n), rng.uniform(0, 0.3, n))


def _pairs(seed: int = 0, n: int = 150) -> list[PairData]:
    rng = np.random.default_rng(seed)
    return [PairData(o, a, _split(rng, n), _split(rng, n)) for o, a in PAIRS]


FAST = SingleEvalConfig(kernels=("linear",), c_linear=(0.1, 1.0), neno_kernels=("linear",), neno_c_linear=(0.1, 1.0),
                        shared_lambda_s=(0.05,),
                        shared_lambda_b=(0.5,), shared_max_iter=500, inner_pairs=2, max_train_per_task=100,
                        kernel_report=False)


@pytest.fixture(scope="module")
def result() -> dict:
    pairs = _pairs()
    return summarise(run_single(pairs, FAST), pairs)


def test_output_has_the_contract_keys(result: dict) -> None:
    assert set(result) >= {"per_object", "per_area", "average", "features"}
    assert set(result["per_object"]) == set(OBJECTS)
    assert set(result["per_area"]) == set(AREAS)
    for m in CONTRACT_METHODS:
        assert set(result["average"][m]) >= {"R0", "P@5", "AUC"}
    assert set(result["features"]) >= {"contact", "caging", "histogram", "all"}
    # per-object means are over that object's pairs only
    o3 = [k for k in result["per_pair"] if k.startswith("o3/")]
    want = np.mean([result["per_pair"][k]["seso"]["AUC"] for k in o3])
    assert result["per_object"]["o3"]["seso"]["AUC"] == pytest.approx(want)


def test_learners_beat_chance_on_separable_data(result: dict) -> None:
    avg = result["average"]
    assert avg["chance"]["AUC"] < 0.65
    for m in ("seso", "neno_joint", "neno_indep", "neno_shared"):
        # SESO learns 145 weights from one pair's 150 samples; the cross-task learners see more
        assert avg[m]["AUC"] > (0.75 if m == "seso" else 0.85), m
        assert avg[m]["AUC"] > avg["chance"]["AUC"] + 0.25, m
        assert avg[m]["P@5"] > avg["chance"]["P@5"], m


def test_neno_training_never_sees_the_test_object_or_area(monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[tuple[tuple[str, str], list[tuple[str, str]]]] = []
    real = ev.fit_score
    pairs = _pairs(1, 40)
    by_x = {id(p.test.X): (p.object, p.area) for p in pairs} | {id(p.train.X): (p.object, p.area) for p in pairs}

    def spy(learner, params, train, X_test, cfg, seed):  # type: ignore[no-untyped-def]
        seen.append((by_x[id(X_test)], [(q.object, q.area) for q in train]))
        return real(learner, params, train, X_test, cfg, seed)

    monkeypatch.setattr(ev, "fit_score", spy)
    for nested in (False, True):
        ev.cross_task_metrics("joint", "NENO", pairs, FAST.model_copy(update={"nested": nested}))
    assert len(seen) > len(pairs)
    for (o, a), train in seen:
        assert train and all(to != o and ta != a for to, ta in train)
    # nested selection never uses the outer test pair's object or area, even for validation
    assert allowed("NENO", ("o1", "a1"), ("o2", "a2")) and not allowed("NENO", ("o1", "a1"), ("o1", "a2"))
    assert allowed("SENO", ("o1", "a1"), ("o2", "a1")) and allowed("NESO", ("o1", "a1"), ("o1", "a2"))


def test_deterministic_for_a_seed() -> None:
    pairs = _pairs(2, 40)
    cfg = FAST.model_copy(update={"ablation": False, "extra_scenarios": False})
    a = summarise(run_single(pairs, cfg), pairs)["average"]
    b = summarise(run_single(pairs, cfg), pairs)["average"]
    assert a == b


def test_pair_without_test_positives_is_left_out_of_means() -> None:
    pairs = _pairs(3, 40)
    p0 = pairs[0]
    t = p0.test
    pairs[0] = PairData(p0.object, p0.area, p0.train, Split(t.X, np.zeros_like(t.y), t.up_angle, t.flatness, t.height))
    cfg = FAST.model_copy(update={"ablation": False, "extra_scenarios": False})
    res = summarise(run_single(pairs, cfg), pairs)
    assert np.isnan(res["per_pair"][pairs[0].key]["seso"]["R0"])
    assert res["average"]["seso"]["n_R0"] == len(pairs) - 1


def test_split_rejects_mismatched_rows() -> None:
    with pytest.raises(ValueError, match="Split.flatness"):
        Split(np.zeros((3, 145)), np.zeros(3, bool), np.zeros(3), np.zeros(2), np.zeros(3))


def test_capped_indices_keep_the_class_ratio_and_both_classes() -> None:
    rng = np.random.default_rng(0)
    y = np.zeros(1000, bool)
    y[:800] = True   # more positives than the cap: the old rule kept 300 positives and no negative
    idx = ev.capped_indices(y, 300, rng)
    assert len(idx) == 300 and len(np.unique(idx)) == 300
    assert y[idx].sum() == 240 and (~y[idx]).sum() == 60
    y2 = np.zeros(1000, bool)
    y2[3] = True     # a rare class keeps a sample
    assert y2[ev.capped_indices(y2, 50, rng)].sum() == 1
    np.testing.assert_array_equal(ev.capped_indices(y, None, rng), np.arange(1000))
    np.testing.assert_array_equal(ev.capped_indices(y[:10], 300, rng), np.arange(10))


def _convention_pairs(seed: int = 0, n: int = 200) -> list[PairData]:
    """Stability from feature 0 everywhere; the preferred side of feature 1 flips with the area."""
    rng = np.random.default_rng(seed)
    sign = {"a1": 1.0, "a2": -1.0, "a3": -1.0}

    def split(area: str) -> Split:
        X = rng.normal(size=(n, 145))
        stable = X[:, 0] > 0.0
        y = stable & (sign[area] * X[:, 1] > 0.0)
        return Split(X, y, rng.uniform(0, np.pi, n), rng.uniform(0, 1, n), rng.uniform(0, 0.3, n), stable)

    return [PairData(o, a, split(a), split(a)) for o, a in PAIRS]


def test_cross_task_learners_may_train_on_stability_when_preference_does_not_transfer() -> None:
    pairs = _convention_pairs()
    cfg = FAST.model_copy(update={"inner_pairs": 8})
    both, chosen = ev.cross_task_metrics("joint", "NENO", pairs, cfg)
    only_y, _ = ev.cross_task_metrics("joint", "NENO", pairs, cfg.model_copy(update={"targets": ("y",)}))
    auc = {name: np.nanmean([m["AUC"] for m in res.values()]) for name, res in (("both", both), ("y", only_y))}
    assert chosen["params"]["target"] == "stable"
    # ranking every stable placement first is worth AUC 0.75 here; learning the flipped preference is worse
    assert auc["both"] > 0.7 > auc["y"]
    # without stability labels the grid falls back to the labels alone
    bare = [PairData(p.object, p.area, Split(p.train.X, p.train.y, p.train.up_angle, p.train.flatness,
                                             p.train.height), p.test) for p in pairs]
    assert {g["target"] for g in ev.learner_grid("joint", cfg, ev._has_stable(bare))} == {"y"}
