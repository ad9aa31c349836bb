"""The robotic experiment: one short trial in pybullet, and the aggregation into the robot.json contract."""

from __future__ import annotations

import numpy as np
import pytest

from executive.cli.robot_trials import TASKS
from placer_core.evaluation.robot_summary import summarise_trials

CONTRACT = {"object", "area", "scenario", "models", "R0", "P_s", "P_p", "failures"}


def test_the_paper_tasks() -> None:
    assert len(TASKS) == 10 and len(set(TASKS)) == 10
    assert sum(o == "martini_glass" for o, _ in TASKS) == 4 and ("plate", "stemware-holder") not in TASKS


def _trial(stable: bool, preferred: bool, r0: int | None, failure: str | None = None, models: str = "with"
           ) -> dict[str, object]:
    return {"object": "plate", "area": "flat", "scenario": "SESO", "models": models, "stable": stable,
            "preferred": preferred, "R0": r0, "executed_rank": r0, "failure": failure,
            "stage": "plan" if failure else None, "stability_reason": "stable" if stable else "moved"}


def test_summarise_rates_r0_and_failures() -> None:
    ts = [_trial(True, True, 1), _trial(True, False, 3), _trial(False, False, None, "no_ik"),
          _trial(False, False, 2), _trial(True, True, None, models="without")]
    out = summarise_trials(ts, [("plate", "flat")])
    with_row = next(r for r in out["tasks"] if r["models"] == "with")
    assert CONTRACT <= set(with_row)
    assert with_row["P_s"] == pytest.approx(50.0) and with_row["P_p"] == pytest.approx(25.0)
    assert with_row["R0"] == pytest.approx(2.0)
    assert with_row["failures"] == {"plan:no_ik": 1, "ground_truth:moved": 1, "ground_truth:not_preferred": 1}
    assert with_row["P_p_settled"] == pytest.approx(25.0)      # no preferred_settled recorded: P_p's
    without = next(r for r in out["tasks"] if r["models"] == "without")
    assert without["R0"] is None and without["P_s"] == 100.0
    assert set(out["average"]) == {"with/SESO", "without/SESO"}


def test_p_p_judges_the_released_pose_and_p_p_settled_the_pose_after_the_2_s() -> None:
    turned = {**_trial(True, True, 1), "preferred_settled": False}   # settled out of the rule's range
    out = summarise_trials([turned, _trial(True, True, 1)], [("plate", "flat")])
    row = out["tasks"][0]
    assert row["P_p"] == pytest.approx(100.0) and row["P_p_settled"] == pytest.approx(50.0)
    assert out["average"]["with/SESO"]["P_p_settled"] == pytest.approx(50.0)


class _Upright:
    """Scores candidates by how upright the object's z axis is (a stand-in for a trained scorer)."""

    def __init__(self) -> None:
        self.calls = 0

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        self.calls += 1
        return -np.arange(len(X), dtype=np.float64)


@pytest.mark.sim
def test_one_trial_of_plate_on_flat_returns_the_contract_keys() -> None:
    from executive.cli.robot_trials import TrialJob, run_trial  # noqa: PLC0415

    out = run_trial(TrialJob("plate", "flat", "SESO", "without", 3, _Upright()))
    assert {"object", "area", "scenario", "models", "R0", "stable", "preferred", "failure", "seconds"} <= set(out)
    assert out["object"] == "plate" and out["models"] == "without" and out["R0"] is None
    assert out["failure"] is not None or out["verify"] == "ok"
    assert out["preferred"] <= out["stable"]            # preferred counts only stable placements
    if out["stage"] not in ("grasp", "perceive", "plan", "check"):   # placed: where, against the plan
        assert set(out["settle"]) == {"mm", "deg"}
        assert out["release_offset_mm"] < 20.0              # released where it was believed to go, roughly
        if out["stable"]:                               # the labels' limits: 2 cm, 15 deg from the release
            assert out["settle"]["mm"] <= 20.0 and out["settle"]["deg"] <= 15.0
    row = summarise_trials([out], [("plate", "flat")])["tasks"][0]
    assert CONTRACT <= set(row) and row["P_s"] in (0.0, 100.0)


@pytest.mark.sim
def test_without_models_the_perceived_hull_is_checked_before_the_top_placement_is_executed() -> None:
    """Plate on the flat board, candidates in the sampler's order: the first ones stand it on edge."""
    from executive.cli.robot_trials import TrialConfig, TrialJob, run_trial  # noqa: PLC0415

    unchecked = run_trial(TrialJob("plate", "flat", "SESO", "without", 1, _Upright(),
                                   TrialConfig(check_unmodelled=False, grasp_candidates=0)))
    assert unchecked["checks"] == 0 and unchecked["executed_rank"] == 1
    assert not unchecked["stable"]                     # on its edge: it falls over
    checked = run_trial(TrialJob("plate", "flat", "SESO", "without", 1, _Upright(), TrialConfig(grasp_candidates=0)))
    assert checked["checks"] >= 2 and checked["executed_rank"] > 1 and checked["R0"] is None
    assert checked["stable"] and checked["preferred"] and checked["preferred_settled"]
    assert not checked.get("unchecked_fallback")


@pytest.mark.sim
def test_when_the_hull_passes_no_check_the_scorers_order_is_executed_unchecked() -> None:
    from executive.cli.robot_trials import TrialConfig, TrialJob, run_trial  # noqa: PLC0415

    cfg = TrialConfig(grasp_candidates=0)
    out = run_trial(TrialJob("plate", "flat", "SESO", "without", 2, _Upright(), cfg))
    assert out["checks"] == 2 * cfg.max_checks and out["unchecked_fallback"] is True
    assert out["stage"] != "check" and out["executed_rank"] is not None     # placed, not given up


def test_further_hand_clear_placements_join_the_clear_ones_by_score_and_the_blocked_stay_last() -> None:
    from executive.cli.robot_trials import merge_clear  # noqa: PLC0415
    from skills.goals import Placement  # noqa: PLC0415

    first = np.array([3.0, 2.0, 1.0, 0.5])      # the placer's scores: two clear, two blocked
    ranked = [Placement(f"o@a#{k}", "o", "a", world2obj=np.eye(4), score=float(s), extra={"rank": k + 1})
              for k, s in enumerate(first)]
    ranked = [ranked[0], ranked[2], ranked[1], ranked[3]]   # #1 (score 2) is blocked, #2 (score 1) clear
    out = merge_clear(ranked, 2, np.stack([np.eye(4)] * 2), np.array([2.5, 0.7]), first)
    assert [p.id for p in out] == ["o@a#0", "o@a#g0", "o@a#2", "o@a#g1", "o@a#1", "o@a#3"]
    assert [p.extra["rank"] for p in out] == [1, 2, 3, 4, 2, 4]
    assert out[1].extra["dense"] and not out[0].extra.get("dense")
    with pytest.raises(ValueError, match="2 poses but 1 scores"):
        merge_clear(ranked, 2, np.stack([np.eye(4)] * 2), np.array([1.0]), first)


class _Inverted:
    """Scores a candidate by how far its z axis points down (features replaced in the test by that)."""

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(X[:, 0], dtype=np.float64)


@pytest.mark.sim
def test_a_martini_glass_is_slid_in_to_hang_upside_down_in_the_stemware_holder(monkeypatch) -> None:
    """Hanging, its foot rests on two rails under the holder's ceiling: the hand gets it there
    only along the rails (a plan skill slide), never from above."""
    from executive.cli.robot_trials import TrialJob, run_trial  # noqa: PLC0415
    from placer_core.features.stability import StabilityFeaturizer  # noqa: PLC0415

    # a scorer that wants the glass upside down: feature 0 is -z_obj . z_world
    monkeypatch.setattr(StabilityFeaturizer, "batch",
                        lambda self, pts, W: -np.asarray(W, dtype=np.float64)[:, 2, 2][:, None])
    out = run_trial(TrialJob("martini_glass", "stemware-holder", "SESO", "with", 1, _Inverted()))
    assert out["executed_rank"] is not None and out["slide"] is True
    assert out["stable"] and out["preferred"]           # by the ground truth: hanging, at rest
    assert out["settle"]["mm"] <= 20.0 and out["settle"]["deg"] <= 15.0
