"""Semantic scores of a strategy instance: one theta_p for all objects, or one per object."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest

from placer_core.evaluation.semantic import CloudDescriptors
from placer_core.multi.build import semantic_scores
from placer_core.multi.learn import Pair, PreferenceModel


def _desc(v: float, top: float = 0.0) -> CloudDescriptors:
    return CloudDescriptors(np.full(37, v), np.zeros(46), np.zeros(12), np.zeros(5), np.zeros((4, 33)),
                            np.ones(3), top)


class _Offset(PreferenceModel):
    """A stand-in theta_p: object value + 10 * base value + height + offset; counts its calls."""

    def __init__(self, offset: float) -> None:
        super().__init__()
        self.offset = offset
        self.calls = 0

    def decision(self, pairs: Sequence[Pair]) -> np.ndarray:
        self.calls += 1
        return np.array([o.zernike[0] + 10 * b.zernike[0] + h + self.offset for o, b, h in pairs])


def test_per_object_models_score_their_own_rows_in_one_batch_per_model() -> None:
    od = [_desc(1.0), _desc(2.0), _desc(3.0)]
    ad = [_desc(0.5), _desc(0.7)]
    heights = [0.0, 0.4]
    single = _Offset(0.0)
    a1, o1 = semantic_scores(single, od, ad, heights)
    assert a1 == pytest.approx(np.array([[1 + 5, 1 + 7.4], [2 + 5, 2 + 7.4], [3 + 5, 3 + 7.4]]))
    assert o1[0] == pytest.approx([11, 21, 31])
    m_a, m_b = _Offset(100.0), _Offset(200.0)
    a2, o2 = semantic_scores([m_a, m_b, m_a], od, ad, heights)
    assert a2[[0, 2]] == pytest.approx(a1[[0, 2]] + 100) and a2[1] == pytest.approx(a1[1] + 200)
    assert o2[[0, 2]] == pytest.approx(o1[[0, 2]] + 100) and o2[1] == pytest.approx(o1[1] + 200)
    assert (m_a.calls, m_b.calls) == (2, 2)   # area pairs and object pairs, objects 0 and 2 together
    _, no_stack = semantic_scores(single, od, ad, heights, stacking=False)
    assert np.all(np.isneginf(no_stack))


def test_a_model_list_of_the_wrong_length_is_refused() -> None:
    with pytest.raises(ValueError, match="one per object"):
        semantic_scores([_Offset(0.0)] * 2, [_desc(1.0)] * 3, [_desc(0.5)], [0.0])



def test_the_trees_learner_ranks_what_it_was_taught_above_the_rest() -> None:
    rng = np.random.default_rng(0)

    def desc(v: float) -> CloudDescriptors:
        # FPFH signatures for the vocabulary; the kind (v) shows in the Zernike family
        return CloudDescriptors(np.full(37, v) + 0.01 * rng.normal(size=37), np.zeros(46), np.zeros(12),
                                np.zeros(5), rng.normal(size=(40, 33)) + v, np.ones(3), 0.0)

    objs = [desc(float(k % 2)) for k in range(60)]   # two kinds of object (trees need >= 20 per leaf)
    areas = [desc(5.0), desc(9.0)]                   # a low area and a high one
    pairs: list[Pair] = [(o, a, h) for o in objs for a, h in zip(areas, (0.0, 0.8), strict=True)]
    y = np.array([(k % 2 == 0) == (j == 0) for k in range(60) for j in range(2)])   # kind 0 low, kind 1 high
    model = PreferenceModel("trees", n_words=4, random_state=0).fit(pairs, y)
    test_a, _ = semantic_scores(model, [desc(0.0), desc(1.0)], areas, [0.0, 0.8], stacking=False)
    assert test_a[0, 0] > test_a[0, 1] and test_a[1, 1] > test_a[1, 0]
