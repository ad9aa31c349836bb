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
    # a doubted belief is re-detected from few points too; an undoubted one is kept
    assert redetect_reason(st, "obj-1", lying[:39], believed, tol=0.02) == "doubted after a failed grasp"
    assert redetect_reason(st, "obj-1", away[:39], believed, tol=0.02) == "doubted after a failed grasp"
    assert redetect_reason(TidyState(), "obj-1", away[:39], believed, tol=0.02) is None
    # fewer than doubted_min_points: nothing to re-detect from (the caller gives it up as lost)
    assert redetect_reason(st, "obj-1", lying[:9], believed, tol=0.02, doubted_min_points=10) is None


def test_an_object_whose_place_the_close_view_saw_empty_is_forgotten() -> None:
    from skills.knowledge import Knowledge, PerceivedObject  # noqa: PLC0415
    from skills.registry import forget_lost  # noqa: PLC0415

    W = np.eye(4)
    W[:3, 3] = (1.0, 0.5, 0.05)
    K = Knowledge(areas={}, models={})
    for oid in ("obj-1", "obj-2"):
        K.objects[oid] = PerceivedObject(oid, _box_cloud((1.0, 0.5, 0.05), (0.1, 0.1, 0.1)), np.zeros((400, 3)), W)
    st = TidyState(doubted={"obj-1"})
    empty = SkillResult.failure(FailureReason.OBJECT_LOST, "obj-1's place is seen empty", place_empty=True)
    assert forget_lost(K, st, "obj-1", empty)
    assert "obj-1" not in K.objects and "obj-1" not in st.doubted and "forgotten" in st.events[-1]
    # lost for want of a belief, or another failure: nothing is forgotten
    assert not forget_lost(K, st, "obj-2", SkillResult.failure(FailureReason.OBJECT_LOST, "no belief about obj-2"))
    assert not forget_lost(K, st, "obj-2", SkillResult.failure(FailureReason.GRASP_FAILED, "closed on nothing"))
    assert not forget_lost(K, st, "obj-1", empty)   # twice: already forgotten
    assert list(K.objects) == ["obj-2"]
