"""`polar eval scenes --holdout object`: the folds of theta_p over a scene's objects."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from placer_core.multi.learn import Pair


def test_object_holdout_scores_each_scene_object_with_a_model_trained_without_it(monkeypatch: pytest.MonkeyPatch
                                                                                  ) -> None:
    from executive.cli import eval_multi  # noqa: PLC0415
    from worlds.datasets import multi  # noqa: PLC0415
    from worlds.datasets.multi import problem_from_scene  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    trained: list[frozenset[str]] = []

    def fake_train(exclude: Sequence[str], seed: int = 0, kernel: str = "poly"
                   ) -> tuple[object, list[Pair], np.ndarray]:
        trained.append(frozenset(exclude))
        return frozenset(exclude), [], np.zeros(0, dtype=bool)

    monkeypatch.setattr(multi, "train_preference", fake_train)
    monkeypatch.setattr(eval_multi, "_PREFS", {})
    scene = load_scene("office-2")
    problem = problem_from_scene(scene)
    prefs, info = eval_multi._fold_preferences(scene, problem, 5, seed=0)
    model_of = {o.id: o.model for o in scene.objects}
    assert info["folds"] == 5 and len(trained) == 5
    assert len(prefs) == len(problem.objects)
    for o, excluded in zip(problem.objects, prefs, strict=True):
        assert model_of[o.id].id in excluded     # new to the model that scores it
    assert sorted(m for f in trained for m in f) == sorted({m.id for m in model_of.values()})   # a partition
    # the category is spread over the folds: every category with >= 2 objects is seen by some model
    cats: dict[str, set[str]] = {}
    for m in model_of.values():
        cats.setdefault(str(m.category), set()).add(m.id)
    for ids in (v for v in cats.values() if len(v) >= 2):
        assert any(not ids <= f for f in trained)
        assert all(len(ids & f) <= -(-len(ids) // 5) for f in trained)
