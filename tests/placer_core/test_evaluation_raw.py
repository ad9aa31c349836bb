"""The raw-cloud stability evaluation: baselines, leave-one-object-out, summary (pure, fast)."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.evaluation.stability_raw import (
    METHODS,
    PAPER,
    RawEvalConfig,
    RawTask,
    heuristic_scores,
    run_raw,
    summarise,
    table_text,
)


def _task(scene: str, obj: str, area: str, rng: np.random.Generator, n: int = 30, signal: float = 3.0) -> RawTask:
    y = np.arange(n) < n // 2
    X = rng.normal(size=(n, 178))
    X[:, 0] += signal * y  # a contact feature carries the label
    height = np.where(y, 0.2, 0.05) + rng.uniform(0, 0.01, n)  # positives stand vertical
    width = np.full(n, 0.1)
    return RawTask(scene, obj, area, X, y, height, width)


def _tasks(seed: int = 0) -> list[RawTask]:
    rng = np.random.default_rng(seed)
    return [_task("dish-racks", f"plate{i}", a, rng) for i in range(3) for a in ("rack1", "rack2")] + [
        _task("closet", f"shirt{i}", "closet", rng) for i in range(3)]


def test_paper_table_rows() -> None:
    assert PAPER["poly_all"]["average"] == (1.2, 0.89, 0.96)
    assert PAPER["vert"]["pen-holder"] == (1.0, 1.0, 1.0)
    assert PAPER["chance"]["dish-racks"] == (1.5, 0.70, 0.50)
    assert set(PAPER) == set(METHODS)


def test_vertical_heuristic_ranks_vertical_first() -> None:
    t = _task("s", "o", "a", np.random.default_rng(1))
    v = heuristic_scores(t, "vert", 0)
    h = heuristic_scores(t, "hori", 0)
    vertical = t.height > t.width
    assert v[vertical].min() > v[~vertical].max()
    assert h[~vertical].min() > h[vertical].max()
    with pytest.raises(ValueError, match="unknown heuristic"):
        heuristic_scores(t, "diagonal", 0)


def test_run_learns_and_baselines_behave() -> None:
    tasks = _tasks()
    cfg = RawEvalConfig(c_linear=(0.1,), c_poly=(1.0,), methods=("chance", "vert", "hori", "lin_contact",
                                                                 "lin_caging", "poly_all"))
    res = summarise(run_raw(tasks, cfg), tasks)
    avg = res["average"]
    assert avg["vert"]["AUC"] == pytest.approx(1.0)  # positives are exactly the vertical ones
    assert avg["hori"]["AUC"] == pytest.approx(0.0)
    assert avg["lin_contact"]["AUC"] > 0.9  # the informative family
    assert 0.2 < avg["lin_caging"]["AUC"] < 0.8  # noise only
    assert 0.3 < avg["chance"]["AUC"] < 0.7
    assert set(res["scenes"]) == {"dish-racks", "closet"}
    # average = mean of the scene figures
    assert avg["chance"]["AUC"] == pytest.approx(np.mean([res["scenes"][s]["chance"]["AUC"] for s in res["scenes"]]))
    assert res["counts"]["closet/shirt0/closet"] == {"n": 30, "pos": 15}
    text = table_text(res)
    assert "poly_all" in text and "(paper)" in text


def test_test_object_is_new() -> None:
    """Leave-one-object-out: each object's label direction flips; with the object held out the majority
    of the *other* objects points the wrong way, so a learner that saw the test object would score
    near 1 and one that did not scores near 0."""
    rng = np.random.default_rng(2)
    tasks = []
    for i in range(4):
        t = _task("closet", f"o{i}", "closet", rng, signal=0.0)
        X = t.X.copy()
        X[:, 0] = np.where(t.y, 1.0, -1.0) * (-1.0) ** i
        tasks.append(RawTask(t.scene, t.object, t.area, X, t.y, t.height, t.width))
    cfg = RawEvalConfig(c_linear=(1.0,), methods=("lin_contact",))
    res = summarise(run_raw(tasks, cfg), tasks)
    assert res["average"]["lin_contact"]["AUC"] < 0.2


def test_bad_input() -> None:
    rng = np.random.default_rng(3)
    t = _task("s", "o", "a", rng)
    with pytest.raises(ValueError, match="RawTask.height"):
        RawTask("s", "o", "a", t.X, t.y, t.height[:-1], t.width)
    with pytest.raises(ValueError, match="duplicate"):
        run_raw([t, t], RawEvalConfig(methods=("chance",)))
    with pytest.raises(ValueError, match="unknown"):
        run_raw([t], RawEvalConfig(methods=("magic",)))
