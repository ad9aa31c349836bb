"""Doubting a box belief after a grasp found nothing to hold, and when the close view re-detects it."""

from __future__ import annotations

import numpy as np

from skills.registry import TidyState, doubt_box, redetect_reason
from skills.result import FailureReason, SkillResult


def _box_cloud(centre: tuple[float, float, float], size: tuple[float, float, float], n: int = 400) -> np.ndarray:
    rng = np.random.default_rng(0)
    return np.asarray(centre) + (rng.random((n, 3)) - 0.5) * np.asarray(size)


def test_a_grasp_that_closed_on_nothing_or_slipped_doubts_a_box_not_a_recognised_model() -> None:
    st = TidyState()
    assert doubt_box(st, "obj-1", SkillResult.failure(FailureReason.GRASP_FAILED, "closed on nothing"), False)
    assert doubt_box(st, "obj-2", SkillResult.failure(FailureReason.GRASP_SLIPPED, "slipped"), False)
    # a recognised model is the recognition's to doubt; other failures say nothing of the belief
    assert not doubt_box(st, "obj-3", SkillResult.failure(FailureReason.GRASP_FAILED, "closed on nothing"), True)
    assert not doubt_box(st, "obj-4", SkillResult.failure(FailureReason.NO_IK, "no IK"), False)
    assert not doubt_box(st, "obj-5", SkillResult.success(), False)
    assert st.doubted == {"obj-1", "obj-2"}


def test_the_close_view_replaces_a_doubted_belief_even_where_it_agrees() -> None:
    # a standing box believed 0.3 m tall; the object lies there now, 9 cm tall, inside the old box
    believed = _box_cloud((0.0, 0.0, 0.15), (0.2, 0.2, 0.3))
    lying = _box_cloud((0.0, 0.0, 0.045), (0.2, 0.2, 0.09))
    st = TidyState()
    assert redetect_reason(st, "obj-1", lying, believed, tol=0.02) is None      # it explains the view
    st.doubted.add("obj-1")
    assert redetect_reason(st, "obj-1", lying, believed, tol=0.02) == "doubted after a failed grasp"
    # what the view shows elsewhere is a move, doubted or not; too few points say nothing
    away = lying + np.array([0.3, 0.0, 0.0])
    assert redetect_reason(st, "obj-1", away, believed, tol=0.02) == "moved since seen"
    assert redetect_reason(TidyState(), "obj-1", away, believed, tol=0.02) == "moved since seen"
    assert redetect_reason(st, "obj-1", lying[:39], believed, tol=0.02) is None
