"""The semantic-preference experiment: folds, feature layout, baselines, learners, JSON contract."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.evaluation import semantic as sem
from placer_core.evaluation.semantic import (
    CONTRACT_METHODS,
    CloudDescriptors,
    SemanticConfig,
    SemanticData,
    Vocabulary,
    baseline_scores,
    describe_cloud,
    object_folds,
    pair_features,
    run_semantic,
    summarise,
)
from placer_core.features.semantic import Cloud, SemanticFeaturizer, SemanticPair

AREA_TYPES = ["table", "floor", "dish_rack", "hanging_rod"]


def _desc(rng: np.random.Generator, kind: int, extent: float) -> CloudDescriptors:
    """Synthetic descriptors whose families all carry the object's kind (separable data)."""
    onehot = np.zeros(4)
    onehot[kind] = 1.0
    sig = rng.normal(size=(60, 33)) + 5.0 * kind
    return CloudDescriptors(
        zernike=np.concatenate([np.tile(onehot, 9), [extent]]) + 0.05 * rng.normal(size=37),
        color=np.concatenate([np.tile(onehot, 11), [0.0, 0.0]]) + 0.05 * rng.normal(size=46),
        curv=np.tile(onehot, 3) + 0.05 * rng.normal(size=12),
        eigen=np.concatenate([onehot, [0.0]]) + 0.05 * rng.normal(size=5),
        fpfh=sig, extent=np.array([extent, extent * 0.8, extent]), top=0.5 * kind)


def _synthetic(n_per_cat: int = 5, seed: int = 0) -> SemanticData:
    rng = np.random.default_rng(seed)
    cats = [f"cat{k}" for k in range(4) for _ in range(n_per_cat)]
    objects = [_desc(rng, int(c[-1]), 0.1 + 0.02 * i) for i, c in enumerate(cats)]
    areas = [_desc(rng, k, 1.0 if k < 2 else 0.05) for k in range(4)]
    labels = np.array([[int(c[-1]) == k or (k == 0 and int(c[-1]) == 1) for k in range(4)] for c in cats])
    ids = [f"{c}-{i:02d}" for i, c in enumerate(cats)]
    return SemanticData(ids, cats, ["t", "f", "r", "h"], AREA_TYPES, objects, areas, labels)


def _cfg(**kw: object) -> SemanticConfig:
    base = {"n_folds": 5, "inner_folds": 2, "c_linear": (0.01, 0.1), "c_poly": (1.0,), "n_words": 8,
            "kmeans_init": 1, "methods": ("chance", "table", "size", "lin_bow", "lin_all", "poly_all")}
    base.update(kw)
    return SemanticConfig(**base)  # type: ignore[arg-type]


def test_object_folds_partition_by_category() -> None:
    cats = ["a"] * 6 + ["b"] * 4
    folds = object_folds(cats, 3, seed=1)
    allidx = np.sort(np.concatenate(folds))
    assert allidx.tolist() == list(range(10))
    # round-robin within category: every fold gets 2 of the 6 "a" objects
    assert [int(np.sum(np.asarray(cats)[f] == "a")) for f in folds] == [2, 2, 2]
    loo = object_folds(cats, None)
    assert len(loo) == 10 and all(len(f) == 1 for f in loo)


def test_pair_features_match_semantic_featurizer_layout() -> None:
    rng = np.random.default_rng(0)
    obj = Cloud(rng.uniform(-0.05, 0.05, (800, 3)), rng.uniform(0, 1, (800, 3)))
    pts = np.column_stack([rng.uniform(-0.4, 0.4, (2000, 2)), rng.uniform(0.7, 0.72, 2000)])
    base = Cloud(pts, rng.uniform(0, 1, (2000, 3)))
    fz = SemanticFeaturizer(n_words=10).fit([SemanticPair(obj, base)])
    ref = fz.pair_features(SemanticPair(obj, base))
    do, db = describe_cloud(obj.points, obj.colors), describe_cloud(base.points, base.colors)
    voc = fz.vocabulary_

    def fam(d: CloudDescriptors, cloud: Cloud) -> dict[str, np.ndarray]:
        return {"zernike": d.zernike, "bow": voc.transform(cloud.points), "color": d.color, "curv": d.curv,
                "eigen": d.eigen}

    ours = pair_features(fam(do, obj), fam(db, base), db.top)
    assert ours.shape == ref.shape == (10 * 4 + 1 + (37 + 46 + 12 + 5) * 4,)
    np.testing.assert_allclose(ours, ref, atol=1e-9)
    assert ours[-1] == pytest.approx(np.percentile(pts[:, 2], 99))


def test_descriptors_roundtrip() -> None:
    rng = np.random.default_rng(1)
    d = _desc(rng, 2, 0.3)
    e = CloudDescriptors.from_arrays(d.to_arrays())
    np.testing.assert_array_equal(e.fpfh, d.fpfh)
    assert e.top == d.top


def test_baselines() -> None:
    data = _synthetic(2)
    table = baseline_scores(data, "table")
    assert table[:, 0].tolist() == [1.0] * 8 and table[:, 1:].sum() == 0
    size = baseline_scores(data, "size")
    # areas 0, 1 (extent 1 m) cover every object, areas 2, 3 (5 cm) none
    assert size[:, :2].min() == 1.0 and size[:, 2:].max() == 0.0
    res = summarise(run_semantic(data, _cfg(methods=("chance", "table"))))
    assert res["average"]["chance"] == pytest.approx(0.5)
    # table is the only positive's rival for cat2/cat3 (table negative): AUC 0.5 * 2/3 ... check cat0
    # cat0: positives {table}; table scored 1, negatives tied at 0 -> AUC 1
    assert res["per_category"]["cat0"]["table"] == pytest.approx(1.0)


def test_never_trains_on_the_test_object(monkeypatch: pytest.MonkeyPatch) -> None:
    data = _synthetic(3)
    n_area = len(data.area_ids)
    full_features = {}
    seen_train: list[np.ndarray] = []
    seen_vocab: list[int] = []
    orig_fit_score, orig_vocab_fit = sem._fit_score, Vocabulary.fit

    def spy_vocab(self: Vocabulary, signatures: list[np.ndarray]) -> Vocabulary:
        seen_vocab.append(len(signatures))
        for s in signatures:  # each object's signatures are unique: find which objects are in
            for i, o in enumerate(data.objects):
                if s is o.fpfh:
                    full_features.setdefault(len(seen_vocab) - 1, set()).add(i)
        return orig_vocab_fit(self, signatures)

    def spy_fit(kernel: str, C: float, cfg: SemanticConfig, Xtr: np.ndarray, ytr: np.ndarray,
                Xte: np.ndarray) -> np.ndarray:
        seen_train.append(Xtr)
        return orig_fit_score(kernel, C, cfg, Xtr, ytr, Xte)

    monkeypatch.setattr(sem, "_fit_score", spy_fit)
    monkeypatch.setattr(Vocabulary, "fit", spy_vocab)
    cfg = _cfg(n_folds=None, methods=("lin_bow",), c_linear=(0.01,))
    run = run_semantic(data, cfg)
    n_obj = len(data.object_ids)
    assert len(run.folds) == n_obj and len(seen_vocab) == n_obj
    for k, te in enumerate(run.folds):
        assert int(te[0]) not in full_features[k]  # the test object's cloud never builds the words
        assert len(full_features[k]) == n_obj - 1
        # every training matrix has (n_obj - 1) objects' pairs
        assert seen_train[k].shape[0] == (n_obj - 1) * n_area
    assert np.isfinite(run.scores["lin_bow"]).all()


def test_learners_beat_chance_on_separable_data() -> None:
    data = _synthetic(5)
    res = summarise(run_semantic(data, _cfg()))
    for m in ("lin_bow", "lin_all", "poly_all"):
        assert res["average"][m] > 0.9, (m, res["average"][m])
    assert res["average"]["chance"] == pytest.approx(0.5)


def test_contract_keys() -> None:
    data = _synthetic(3)
    methods = tuple(CONTRACT_METHODS)
    res = summarise(run_semantic(data, _cfg(methods=methods, n_folds=3)))
    assert set(res) >= {"per_category", "average"}
    assert set(res["average"]) == set(CONTRACT_METHODS)
    assert set(res["per_category"]) == {"cat0", "cat1", "cat2", "cat3"}
    for per in res["per_category"].values():
        assert set(per) == set(CONTRACT_METHODS)
        assert all(0.0 <= v <= 1.0 for v in per.values())


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="labels shape"):
        d = _synthetic(2)
        SemanticData(d.object_ids, d.categories, d.area_ids, d.area_types, d.objects, d.areas, d.labels[:, :2])
    with pytest.raises(ValueError, match="methods"):
        run_semantic(_synthetic(2), _cfg(methods=("nope",)))


def test_the_trees_column_learns_separable_data_too() -> None:
    run = run_semantic(_synthetic(10), _cfg(methods=("chance", "trees_all")))
    res = summarise(run)
    assert res["average"]["trees_all"] > 0.9, res["average"]["trees_all"]
    assert run.chosen_c["trees_all"] == [0.0] * 5    # no C to choose
