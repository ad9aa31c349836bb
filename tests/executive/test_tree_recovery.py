"""The tidy tree against scripted skills: happy path, every recovery branch, give-up, order."""

from __future__ import annotations

import numpy as np

from executive.tree import TreeConfig
from skills.base import Fault, FaultInjector, FaultKind
from skills.goals import InferStrategyGoal
from skills.result import FailureReason, SkillResult

from .conftest import run_tidy, starts

# next_view twice: the first survey's, and the tidy round's after the queue (nothing new seen)
HAPPY = {"localise": 1, "segment": 1, "next_view": 2, "infer_strategy": 1, "navigate": 2, "grasp": 1,
         "perceive_object": 1, "rank_for_grasp": 1, "plan": 1, "place": 1, "verify": 1, "put_back": 0}


def test_happy_path_calls_each_skill_once_per_object():
    rep, skills, world, _ = run_tidy(["mug-1"], steps=3)
    assert rep.status == "SUCCESS"
    assert starts(skills) == HAPPY
    assert all(s.step_calls == 3 * s.starts for s in skills.values())
    m = rep.metrics
    assert (m["objects"], m["placed"], m["gave_up"], m["recoveries"]) == (1, 1, 0, 0)
    assert m["per_object"][0] == {"object": "mug-1", "status": "placed", "attempts": 1,
                                  "placement": "mug-1@area-A#0", "area": "area-A"}
    assert world.held is None and world.placed == {"mug-1": "mug-1@area-A#0"}


def test_three_objects_each_placed_once():
    rep, skills, world, _ = run_tidy(["a", "b", "c"])
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 3
    s = starts(skills)
    assert (s["navigate"], s["grasp"], s["place"], s["verify"], s["infer_strategy"]) == (6, 3, 3, 3, 1)
    assert [g.object_id for g in skills["grasp"].goals] == ["a", "b", "c"]


def test_navigation_failure_relocalises_then_retries():
    rep, skills, _, _ = run_tidy(scripts={"navigate": [FailureReason.BLOCKED_PATH]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["localise"], s["navigate"], s["grasp"]) == (2, 3, 1)
    assert rep.metrics["recoveries_by_kind"] == {"relocalise": 1}
    assert rep.metrics["skill_failures"] == {"blocked_path": 1}


def test_navigation_gives_up_after_navigate_tries():
    cfg = TreeConfig(navigate_tries=2, max_object_attempts=1)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"navigate": ["localisation_failed"] * 2})
    assert rep.status == "SUCCESS"  # the mission ends safely; the object is reported
    s = starts(skills)
    assert (s["navigate"], s["localise"], s["grasp"]) == (2, 3, 0)
    assert rep.metrics["failures"] == {"localisation_failed": 1}
    assert rep.metrics["per_object"][0]["status"] == "gave_up"


def test_grasp_slip_reapproaches_and_regrasps():
    inj = FaultInjector([Fault("grasp", FaultKind.GRASP_SLIP, attempt=1, at_step=2)])
    rep, skills, world, _ = run_tidy(injector=inj, steps=2)
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["grasp"], s["navigate"], s["place"]) == (2, 3, 1)
    assert [g.object_id for g in skills["navigate"].goals[:2]] == ["mug-1", "mug-1"]
    assert rep.metrics["recoveries_by_kind"] == {"regrasp": 1}
    assert inj.fired[0].reason is FailureReason.GRASP_SLIPPED
    assert world.held is None


def test_no_grasp_left_is_not_retried_and_gives_the_object_up_at_once():
    # one slip, then the grasp skill reports no grasp left: no re-approach, no second attempt
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"grasp": [FailureReason.GRASP_SLIPPED,
                                                                     FailureReason.NO_GRASP]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    # a: navigate, slip, re-approach, no_grasp; b: navigate to it and to its area
    assert (s["grasp"], s["navigate"], s["place"], s["put_back"]) == (3, 4, 1, 0)
    assert rep.metrics["recoveries_by_kind"] == {"regrasp": 1}
    outcome = {o["object"]: o for o in rep.metrics["per_object"]}
    assert outcome["a"]["status"] == "gave_up" and outcome["a"]["attempts"] == 1
    assert rep.metrics["failures"] == {"no_grasp": 1}
    assert world.held is None and set(world.placed) == {"b"}


def test_a_grasp_that_finds_the_object_gone_is_not_retried():
    # the grasp's close view sees the place empty (object_lost): no re-approach to the same
    # belief, no second attempt; the object is given up as lost and the next one tidied
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"grasp": [FailureReason.OBJECT_LOST]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    # a: navigate, lost; b: navigate to it and to its area
    assert (s["grasp"], s["navigate"], s["place"], s["put_back"]) == (2, 3, 1, 0)
    assert rep.metrics["recoveries"] == 0
    outcome = {o["object"]: o for o in rep.metrics["per_object"]}
    assert outcome["a"]["status"] == "gave_up" and outcome["a"]["attempts"] == 1
    assert rep.metrics["failures"] == {"object_lost": 1}
    assert world.held is None and set(world.placed) == {"b"}


def test_an_object_lost_after_its_placement_is_still_fetched_again():
    # verify's object_lost (it fell from the placement) is no grasp's: the next attempt grasps it
    rep, skills, world, _ = run_tidy(["a"], scripts={"verify": [FailureReason.OBJECT_LOST]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["grasp"], s["place"], s["verify"]) == (2, 2, 2)
    assert world.held is None and set(world.placed) == {"a"}


def test_an_empty_hand_at_the_in_hand_views_fetches_the_object_again_without_a_second_look():
    # the object fell after its grasp (object_lost from perceive): the hand is known empty, the
    # attempt ends at once and the next one navigates to the object and grasps it again
    rep, skills, world, _ = run_tidy(["a"], scripts={"perceive_object": [FailureReason.OBJECT_LOST]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["perceive_object"], s["grasp"], s["navigate"], s["place"], s["put_back"]) == (2, 2, 3, 1, 0)
    assert rep.metrics["skill_failures"] == {"object_lost": 1}
    assert world.held is None and set(world.placed) == {"a"}


def test_an_object_not_requested_is_skipped_at_once_without_a_failure():
    # the close view shows "a" is not one of the mission's objects: no re-approach, no second
    # attempt, nothing moved; recorded "skipped", not a give-up
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"grasp": [FailureReason.NOT_REQUESTED]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    # a: navigate, not requested; b: navigate to it and to its area
    assert (s["grasp"], s["navigate"], s["place"], s["put_back"]) == (2, 3, 1, 0)
    assert rep.metrics["recoveries"] == 0
    outcome = {o["object"]: o for o in rep.metrics["per_object"]}
    assert outcome["a"]["status"] == "skipped" and outcome["a"]["reason"] == "not_requested"
    assert (rep.metrics["gave_up"], rep.metrics["skipped"], rep.metrics["failures"]) == (0, 1, {})
    assert world.held is None and set(world.placed) == {"b"}


def test_an_object_seen_in_the_hand_not_to_be_requested_is_put_back_and_skipped():
    # grasped unidentified, the in-hand views tell it is not one of the mission's: no second
    # look, no delivery; it is put back and recorded "skipped"
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"perceive_object": [FailureReason.NOT_REQUESTED]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["grasp"], s["perceive_object"], s["put_back"], s["place"], s["plan"]) == (2, 2, 1, 1, 1)
    outcome = {o["object"]: o for o in rep.metrics["per_object"]}
    assert outcome["a"]["status"] == "skipped" and rep.metrics["failures"] == {}
    assert world.held is None and world.placed == {"a": "put_back", "b": "b@area-A#0"}


def test_the_grasp_goal_carries_the_missions_objects():
    rep, skills, _, _ = run_tidy(["a"], mission={"objects": ("book", "mug-01")})
    assert [g.requested for g in skills["grasp"].goals] == [("book", "mug-01")]
    assert [g.requested for g in skills["perceive_object"].goals] == [("book", "mug-01")]
    rep, skills, _, _ = run_tidy(["a"])
    assert [g.requested for g in skills["grasp"].goals] == [None]


def test_planning_timeout_replans_same_placement():
    inj = FaultInjector([Fault("plan", FaultKind.PLANNER_TIMEOUT, attempt=1)])
    rep, skills, _, _ = run_tidy(injector=inj)
    s = starts(skills)
    assert (s["plan"], s["place"], s["grasp"]) == (2, 1, 1)
    assert rep.metrics["recoveries_by_kind"] == {"replan": 1}
    assert skills["place"].goals[0].placement.id == "mug-1@area-A#0"


def test_planning_exhausted_moves_to_next_best_placement_without_regrasp():
    rep, skills, _, _ = run_tidy(scripts={"plan": ["no_ik", "no_ik"]})
    s = starts(skills)
    assert (s["plan"], s["grasp"], s["perceive_object"], s["navigate"], s["place"]) == (3, 1, 1, 3, 1)
    assert skills["place"].goals[0].placement.id == "mug-1@area-B#1"
    assert rep.metrics["recoveries_by_kind"] == {"replan": 1, "next_placement": 1}  # 2nd no_ik: no 3rd try
    assert rep.metrics["per_object"][0]["attempts"] == 2


def test_rank_for_grasp_sees_only_the_placements_still_selectable():
    # after the plan rejects a placement, the grasp ranking of the next attempt is not shown it:
    # "none clear" must mean none that SelectPlacement could still choose (else the blocked ones
    # are driven to and fail at the place pose, one attempt each)
    rep, skills, world, _ = run_tidy(scripts={"plan": ["no_ik", "no_ik"]})
    assert rep.status == "SUCCESS"
    goals = skills["rank_for_grasp"].goals
    assert len(goals) == 2
    first, second = ([p.id for p in g.placements] for g in goals)
    assert first[0] == "mug-1@area-A#0" and len(first) >= 2
    assert second == first[1:]
    assert world.placed == {"mug-1": "mug-1@area-B#1"}


def test_none_clear_among_the_rest_reinfers_for_the_grasp():
    # the only clear placement failed in the plan; the rest are blocked for the grasp: the
    # held object is re-inferred (grasp-aware) instead of driving to a blocked one
    rep, skills, world, _ = run_tidy(scripts={"plan": ["no_ik", "no_ik"],
                                              "rank_for_grasp": ["success", FailureReason.NO_PLACEMENT]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    goals = skills["infer_strategy"].goals
    assert len(goals) == 2 and goals[1].in_hand and goals[1].rejected == frozenset({"mug-1@area-A#0"})
    assert rep.metrics["recoveries_by_kind"] == {"replan": 1, "next_placement": 1, "reinfer_for_grasp": 1}
    s = starts(skills)
    assert (s["grasp"], s["rank_for_grasp"], s["plan"], s["place"]) == (1, 2, 3, 1)


def test_unreachable_placement_is_rejected_and_the_next_best_one_taken():
    # navigating to the chosen placement's area finds no base pose: not retried, the placement
    # is rejected, and the next attempt (still holding, no re-grasp) delivers to the next one
    rep, skills, world, _ = run_tidy(scripts={"navigate": ["success", FailureReason.UNREACHABLE]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["navigate"], s["grasp"], s["plan"], s["place"], s["verify"]) == (3, 1, 1, 1, 1)
    assert [g.placement.id for g in skills["place"].goals] == ["mug-1@area-B#1"]
    assert world.placed == {"mug-1": "mug-1@area-B#1"}
    assert rep.metrics["recoveries_by_kind"] == {"next_placement": 1}


def test_unreachable_placements_are_passed_over_within_one_attempt():
    # the first two placements (and #2, beside #0 on area-A) have no base pose: both are
    # passed over in the first attempt; with none left the object is re-inferred, and the
    # second attempt places it (before, each unreachable placement spent an attempt: given up)
    cfg = TreeConfig(max_object_attempts=2)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={
        "navigate": ["success", FailureReason.UNREACHABLE, FailureReason.UNREACHABLE]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    s = starts(skills)
    assert (s["navigate"], s["grasp"], s["infer_strategy"], s["plan"], s["place"]) == (4, 1, 2, 1, 1)
    assert [g.placement.id for g in skills["place"].goals] == ["mug-1@area-B#3"]
    assert skills["infer_strategy"].goals[1].rejected == frozenset(f"mug-1@area-{a}#{k}" for a, k in
                                                                   (("A", 0), ("B", 1), ("A", 2)))
    assert rep.metrics["recoveries_by_kind"] == {"next_placement": 2, "reinfer": 1}
    assert rep.metrics["per_object"][0]["attempts"] == 2


def test_unreachable_placements_in_one_attempt_are_bounded():
    cfg = TreeConfig(max_object_attempts=1, unreachable_placement_tries=1)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"navigate": ["success", FailureReason.UNREACHABLE]})
    assert rep.metrics["placed"] == 0 and rep.metrics["per_object"][0]["status"] == "gave_up"
    assert starts(skills)["navigate"] >= 2 and starts(skills)["plan"] == 0
    assert world.held is None   # put back


def test_a_navigation_failure_other_than_unreachable_is_retried_after_relocalising():
    rep, skills, _, _ = run_tidy(scripts={"navigate": ["success", FailureReason.BLOCKED_PATH]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["navigate"], s["localise"], s["place"]) == (3, 2, 1)
    assert [g.placement.id for g in skills["place"].goals] == ["mug-1@area-A#0"]
    assert rep.metrics["recoveries_by_kind"] == {"relocalise": 1}


def test_failed_verify_retries_with_next_best_placement():
    rep, skills, world, _ = run_tidy(scripts={"verify": [FailureReason.UNSTABLE]})
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["grasp"], s["place"], s["verify"], s["navigate"]) == (2, 2, 2, 4)
    assert [g.placement.id for g in skills["place"].goals] == ["mug-1@area-A#0", "mug-1@area-B#1"]
    assert world.placed == {"mug-1": "mug-1@area-B#1"}
    assert rep.metrics["recoveries_by_kind"] == {"next_placement": 1}


def test_unexpected_object_in_hand_reinfers_its_placement():
    unexpected = SkillResult.success("a cup, not a mug", matches_expected=False)
    rep, skills, _, _ = run_tidy(scripts={"perceive_object": [unexpected]})
    assert rep.status == "SUCCESS"
    goals = skills["infer_strategy"].goals
    assert len(goals) == 2 and goals[1] == InferStrategyGoal(("mug-1",), in_hand=True)
    assert rep.metrics["recoveries_by_kind"] == {"reinfer_in_hand": 1}


def test_full_area_marks_it_and_reinfers_remaining_objects():
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"place": [FailureReason.AREA_FULL]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 2
    goals = skills["infer_strategy"].goals
    assert len(goals) == 2
    assert goals[1].object_ids == ("a", "b") and goals[1].full_areas == frozenset({"area-A"})
    assert world.placed == {"a": "a@area-B#0", "b": "b@area-B#0"}
    assert rep.metrics["recoveries_by_kind"] == {"reinfer": 1}
    assert starts(skills)["grasp"] == 2  # still held after the area_full place: no re-grasp


def test_drop_while_carrying_regrasps():
    inj = FaultInjector([Fault("navigate", FaultKind.DROP, attempt=2)])
    rep, skills, world, _ = run_tidy(injector=inj)
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["navigate"], s["grasp"], s["localise"], s["place"]) == (4, 2, 1, 1)
    assert rep.metrics["skill_failures"] == {"dropped": 1}
    assert world.held is None


def test_gives_up_after_max_attempts_and_reports_why():
    cfg = TreeConfig(max_object_attempts=3)
    rep, skills, world, _ = run_tidy(["a", "b"], cfg=cfg, scripts={"verify": ["unstable"] * 3})
    assert rep.status == "SUCCESS"
    assert starts(skills)["verify"] == 4  # 3 for a, 1 for b
    per = {o["object"]: o for o in rep.metrics["per_object"]}
    assert per["a"]["status"] == "gave_up" and per["a"]["reason"] == "unstable" and per["a"]["attempts"] == 3
    assert per["b"]["status"] == "placed"
    assert rep.metrics["failures"] == {"unstable": 1}
    assert starts(skills)["put_back"] == 0  # not held: nothing to put back


def test_give_up_while_holding_puts_the_object_back():
    cfg = TreeConfig(max_object_attempts=2, plan_tries=2)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"plan": ["planning_timeout"] * 4})
    s = starts(skills)
    assert (s["plan"], s["place"], s["put_back"], s["grasp"]) == (4, 0, 1, 1)
    assert rep.status == "SUCCESS"
    assert rep.metrics["failures"] == {"planning_timeout": 1}
    assert rep.metrics["holding_at_end"] is None and world.held is None
    assert world.placed == {"mug-1": "put_back"}


def test_put_back_failing_here_drives_back_to_the_origin_and_puts_it_there():
    cfg = TreeConfig(max_object_attempts=1, plan_tries=1, put_back_tries=2)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"plan": ["no_ik"], "put_back": ["collision", "collision"]})
    s = starts(skills)
    assert s["put_back"] == 3 and s["navigate"] == 3    # to the object, to the area, back to the origin
    assert skills["navigate"].goals[-1].target is not None   # the origin's position
    assert rep.status == "SUCCESS" and rep.metrics["gave_up"] == 1
    assert rep.metrics["holding_at_end"] is None and world.held is None


def test_put_back_failing_at_the_origin_too_goes_to_where_the_grasp_was_made():
    cfg = TreeConfig(max_object_attempts=1, plan_tries=1, put_back_tries=2)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"plan": ["no_ik"], "put_back": ["no_ik"] * 3})
    s = starts(skills)
    assert s["put_back"] == 4 and s["navigate"] == 4   # ... and to the base pose of the grasp
    last = skills["navigate"].goals[-1]
    assert last.target is None and last.world2base_target is not None
    assert np.allclose(last.world2base_target, np.eye(4))   # the fake approach ended at the identity
    assert rep.status == "SUCCESS" and world.held is None


def test_when_no_put_back_plans_and_the_base_cannot_drive_it_is_set_down_below_the_hand():
    cfg = TreeConfig(max_object_attempts=1, plan_tries=1, put_back_tries=2)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"plan": ["no_ik"], "put_back": ["collision"] * 2,
                                                       "navigate": [("success", 1)] * 2 + ["no_ik"] * 2})
    s = starts(skills)
    assert (s["put_back"], s["navigate"]) == (3, 4)   # 2 here, none after the failed drives, the set-down
    goals = skills["put_back"].goals
    assert [g.set_down for g in goals] == [False, False, True] and not goals[-1].allow_floor
    assert rep.status == "SUCCESS" and rep.metrics["holding_at_end"] is None and world.held is None


def test_failed_put_back_fails_the_mission_rather_than_hide_it():
    cfg = TreeConfig(max_object_attempts=1, plan_tries=1, put_back_tries=2)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"plan": ["no_ik"],
                                                       "put_back": ["collision"] * 5})
    assert starts(skills)["put_back"] == 5
    assert rep.status == "FAILURE"
    assert rep.metrics["holding_at_end"] == "mug-1"


def test_no_placement_left_reinfers_the_object():
    cfg = TreeConfig(max_object_attempts=3, plan_tries=1)
    rep, skills, _, _ = run_tidy(cfg=cfg, per_object=1, scripts={"plan": ["no_ik"]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    goals = skills["infer_strategy"].goals
    assert len(goals) == 2 and goals[1].rejected == frozenset({"mug-1@area-A#0"})
    assert rep.metrics["recoveries_by_kind"] == {"next_placement": 1, "reinfer": 1}
    assert rep.metrics["per_object"][0]["attempts"] == 3


def test_object_timeout_cancels_the_running_skill_and_gives_up():
    cfg = TreeConfig(object_timeout_s=1e-9, max_object_attempts=1)
    rep, skills, world, _ = run_tidy(cfg=cfg, steps=1, scripts={"navigate": [("success", 10**6)]})
    assert rep.metrics["per_object"][0]["status"] == "gave_up"
    assert rep.metrics["per_object"][0]["reason"] == "timeout"
    assert skills["navigate"].cancel_calls == 1 and skills["navigate"].cancels == 1
    assert starts(skills)["grasp"] == 0


def test_step_budget_fails_a_skill_with_timeout():
    cfg = TreeConfig(skill_max_steps={"plan": 5}, plan_tries=1, max_object_attempts=1)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"plan": [("success", 100)]})
    assert skills["plan"].step_calls == 5 and skills["plan"].cancels == 1
    assert rep.metrics["failures"] == {"timeout": 1}
    assert world.held is None and starts(skills)["put_back"] == 1


def test_localisation_failure_at_start_fails_mission_without_moving():
    rep, skills, _, _ = run_tidy(scripts={"localise": ["localisation_failed"] * 2})
    assert rep.status == "FAILURE"
    s = starts(skills)
    assert s["localise"] == 2 and s["navigate"] == s["grasp"] == 0


def test_feasible_order_piles():
    # a rests on b in the scene (pick a first); c's placement rests on b (place b first)
    rep, skills, _, _ = run_tidy(["c", "b", "a"], piles={"a": "b"}, place_supports={"c": "b"})
    assert [g.object_id for g in skills["grasp"].goals] == ["a", "b", "c"]
    assert rep.metrics["placed"] == 3


def test_the_queue_goes_nearest_first_by_the_perceived_positions():
    # the base stood at (1, 0); each placement (the fake's) is at the origin: b, then c, then a
    seen = SkillResult.success(objects=["a", "b", "c"], positions={"a": (3.0, 0.0), "b": (0.5, 0.0), "c": (-2.0, 0.0)},
                               base_xy=(1.0, 0.0))
    rep, skills, _, _ = run_tidy(["a", "b", "c"], scripts={"segment": [seen]})
    assert rep.metrics["placed"] == 3
    assert [g.object_id for g in skills["grasp"].goals] == ["b", "c", "a"]
    # without positions (the fake's default), the perceived order
    rep, skills, _, _ = run_tidy(["a", "b", "c"])
    assert [g.object_id for g in skills["grasp"].goals] == ["a", "b", "c"]


def test_no_placement_clear_for_the_grasp_reinfers_the_held_object_once():
    rep, skills, world, _ = run_tidy(scripts={"rank_for_grasp": [FailureReason.NO_PLACEMENT]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    goals = skills["infer_strategy"].goals
    assert len(goals) == 2 and goals[1] == InferStrategyGoal(("mug-1",), in_hand=True)  # grasp-aware search
    assert rep.metrics["recoveries_by_kind"] == {"reinfer_for_grasp": 1}
    s = starts(skills)
    assert (s["grasp"], s["rank_for_grasp"], s["plan"], s["place"]) == (1, 1, 1, 1)  # no re-grasp
    assert world.held is None


def test_grasp_aware_reinference_finding_nothing_keeps_the_blocked_placements():
    rep, skills, world, _ = run_tidy(scripts={"rank_for_grasp": [FailureReason.NO_PLACEMENT],
                                              "infer_strategy": [SkillResult.success("strategy"),
                                                                 FailureReason.NO_PLACEMENT]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1  # the planner had the last word
    assert starts(skills)["infer_strategy"] == 2 and starts(skills)["plan"] == 1


def test_reapproach_after_a_failed_grasp_avoids_the_base_pose_it_failed_from():
    rep, skills, _, _ = run_tidy(scripts={"grasp": [FailureReason.NO_IK]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    navs = [g for g in skills["navigate"].goals if g.object_id == "mug-1"]
    assert len(navs) == 2 and navs[0].avoid == ()          # the first approach, then the re-approach ...
    assert navs[1].avoid == ((0.0, 0.0, 0.0),)              # ... not from the pose the grasp failed from


#: the survey tests count the first survey's calls: no tidy round after the queue
_ONE_SURVEY = TreeConfig(tidy_rounds=0)


def _view(x: float, y: float) -> SkillResult:
    return SkillResult.success(view=(x, y, 0.0), gain=20, seen=0.5)


def test_survey_looks_from_each_next_view_until_none_is_left():
    rep, skills, world, _ = run_tidy(cfg=_ONE_SURVEY, scripts={"next_view": [_view(1.0, 0.5), _view(-1.0, 0.5)]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    s = starts(skills)
    # 2 views + the one that says the survey is done; each view: drive there, localise, segment
    assert (s["next_view"], s["segment"], s["localise"], s["navigate"]) == (3, 3, 3, 2 + 2)
    targets = [g.world2base_target for g in skills["navigate"].goals[:2]]
    assert [tuple(np.round(T[:2, 3], 3)) for T in targets] == [(1.0, 0.5), (-1.0, 0.5)]
    assert skills["infer_strategy"].starts == 1 and world.held is None


def test_survey_skips_a_view_it_cannot_reach():
    rep, skills, _, _ = run_tidy(cfg=_ONE_SURVEY, scripts={"next_view": [_view(1.0, 0.5), _view(2.0, 0.5)],
                                          "navigate": [FailureReason.BLOCKED_PATH]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    s = starts(skills)
    # the first view is skipped (no localise or segment there), the second is looked from
    assert (s["next_view"], s["segment"], s["localise"], s["navigate"]) == (3, 2, 2, 2 + 2)
    assert rep.metrics["skill_failures"] == {"blocked_path": 1} and rep.metrics["recoveries"] == 0


def test_survey_stops_after_survey_views():
    views = [_view(1.0, k) for k in range(9)]
    rep, skills, _, _ = run_tidy(cfg=TreeConfig(survey_views=2, tidy_rounds=0), scripts={"next_view": views})
    assert rep.status == "SUCCESS"
    assert (skills["next_view"].starts, skills["segment"].starts) == (2, 3)


def test_survey_stops_once_the_missions_count_is_perceived():
    """A mission expecting 2 objects: the first sweep saw 1, one view sees the 2nd, no more views."""
    from executive.runner import Runner  # noqa: PLC0415
    from executive.tree import create_root  # noqa: PLC0415
    from skills.fake import make_fake_skills  # noqa: PLC0415

    seen = [SkillResult.success(objects=["a"]), SkillResult.success(objects=["a", "b"])]
    skills = make_fake_skills(("a", "b"), scripts={"next_view": [_view(1.0, k) for k in range(4)],
                                                   "segment": seen})
    runner = Runner(create_root(TreeConfig(survey_views=4, tidy_rounds=0)), skills=skills).setup()
    runner.write_mission(count=2)
    rep = runner.run()
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 2
    assert (skills["next_view"].starts, skills["segment"].starts) == (1, 2)
    # without a count the survey uses every view offered
    rep, skills, _, _ = run_tidy(["a", "b"], cfg=TreeConfig(survey_views=4, tidy_rounds=0),
                                 scripts={"next_view": [_view(1.0, k) for k in range(4)], "segment": seen})
    assert (skills["next_view"].starts, skills["segment"].starts) == (4, 5)


def test_no_survey_when_survey_views_is_zero():
    rep, skills, _, _ = run_tidy(cfg=TreeConfig(survey_views=0), scripts={"next_view": [_view(1.0, 0.5)]})
    assert rep.status == "SUCCESS" and (skills["next_view"].starts, skills["segment"].starts) == (0, 1)


def test_unreachable_object_goes_to_the_back_of_the_queue_and_is_tidied_later():
    # the first approach to "a" fails "unreachable": not retried (the same map gives the same
    # answer), the object is deferred at once
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"navigate": [FailureReason.UNREACHABLE]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 2
    assert [g.object_id for g in skills["grasp"].goals] == ["b", "a"]
    assert skills["navigate"].starts == 5   # a (unreachable), b to object and area, a to object and area
    assert rep.metrics["recoveries_by_kind"]["defer"] == 1
    assert skills["localise"].starts == 1   # no re-localising after "unreachable": the map says so
    assert all(o["status"] == "placed" for o in rep.metrics["per_object"])
    assert world.held is None


def test_the_objects_in_the_way_of_an_unreachable_one_are_tidied_first():
    # "a" is cut off by "c" (the navigation names it): "c" goes to the front of the queue, "a"
    # behind the rest; without the names the queue's order stands (b, c, a)
    cut_off = SkillResult.failure(FailureReason.UNREACHABLE, "not connected; in the way: c", blockers=["c"])
    rep, skills, world, _ = run_tidy(["a", "b", "c"], scripts={"navigate": [cut_off]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 3
    assert [g.object_id for g in skills["grasp"].goals] == ["c", "b", "a"]
    assert rep.metrics["recoveries_by_kind"]["defer"] == 1 and world.held is None
    rep, skills, _, _ = run_tidy(["a", "b", "c"], scripts={"navigate": [FailureReason.UNREACHABLE]})
    assert [g.object_id for g in skills["grasp"].goals] == ["b", "c", "a"]


def test_an_object_whose_grasps_meet_other_objects_waits_for_them_without_re_approaching():
    # every grasp of "a" has its approach meet "c": not re-approached (the same objects stand
    # there), "a" deferred behind the rest with "c" first; a collision that names nothing (the
    # furniture) is re-approached as before and never deferred
    blocked = SkillResult.failure(FailureReason.COLLISION, "the approach of 2 of 2 grasps meets objects c",
                                  blockers=("c",))
    rep, skills, world, _ = run_tidy(["a", "b", "c"], scripts={"grasp": [blocked]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 3
    assert [g.object_id for g in skills["grasp"].goals] == ["a", "c", "b", "a"]
    assert skills["navigate"].starts == 7   # to a; to c, b and a again, each then to its area
    assert rep.metrics["recoveries_by_kind"]["defer"] == 1 and "regrasp" not in rep.metrics["recoveries_by_kind"]
    assert world.held is None
    furniture = SkillResult.failure(FailureReason.COLLISION, "the approach of 2 of 2 grasps meets the furniture")
    rep, skills, _, _ = run_tidy(["a", "b", "c"], scripts={"grasp": [furniture]})
    assert [g.object_id for g in skills["grasp"].goals] == ["a", "a", "b", "c"]
    assert rep.metrics["recoveries_by_kind"]["regrasp"] == 1 and "defer" not in rep.metrics["recoveries_by_kind"]


def test_an_object_unreachable_every_time_is_deferred_max_deferrals_times_then_given_up():
    cfg = TreeConfig(max_deferrals=1, max_object_attempts=1, navigate_tries=1)
    # "a" is unreachable whenever it is approached; "b" always is reachable
    nav = [FailureReason.UNREACHABLE, "success", "success", FailureReason.UNREACHABLE]
    rep, skills, world, _ = run_tidy(["a", "b"], cfg=cfg, scripts={"navigate": nav})
    assert rep.status == "SUCCESS"
    outcomes = {o["object"]: o["status"] for o in rep.metrics["per_object"]}
    assert outcomes == {"a": "gave_up", "b": "placed"}
    assert rep.metrics["recoveries_by_kind"]["defer"] == 1
    assert [g.object_id for g in skills["grasp"].goals] == ["b"] and world.held is None


def test_the_last_object_in_the_queue_is_not_deferred():
    cfg = TreeConfig(max_object_attempts=1, navigate_tries=1)
    rep, skills, _, _ = run_tidy(["a"], cfg=cfg, scripts={"navigate": [FailureReason.UNREACHABLE]})
    assert rep.metrics["per_object"][0]["status"] == "gave_up"
    assert "defer" not in rep.metrics["recoveries_by_kind"]


def test_put_back_uses_the_origin_re_framed_by_the_in_hand_recognition():
    """Recognised as another model in the hand, the pick pose is re-expressed in the new model's
    frame (perceive's ``world2obj_origin``); the put-back must be given that one, not the grasp's."""
    reframed = np.eye(4)
    reframed[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    reframed[:3, 3] = [0.1, 0.2, 0.03]
    seen = SkillResult.success("recognised as another model", matches_expected=False, world2obj_origin=reframed)
    cfg = TreeConfig(max_object_attempts=1, plan_tries=1)
    rep, skills, world, _ = run_tidy(cfg=cfg, scripts={"perceive_object": [seen], "plan": ["no_ik"]})
    assert starts(skills)["put_back"] == 1
    np.testing.assert_allclose(skills["put_back"].goals[0].world2obj_origin, reframed)
    assert rep.status == "SUCCESS" and world.held is None


def test_an_unreachable_placement_takes_its_close_neighbours_on_the_same_area_with_it():
    import py_trees
    from py_trees.common import Access, Status

    from executive import keys
    from executive.behaviours import RejectPlacement
    from skills.goals import Placement

    def at(pid: str, area: str, x: float, y: float, support: str | None = None) -> Placement:
        T = np.eye(4)
        T[:2, 3] = (x, y)
        return Placement(pid, "mug-1", area, world2obj=T, support_id=support)

    cands = [at("p0", "table", 1.0, 2.0), at("p1", "table", 1.08, 2.05), at("p2", "table", 1.3, 2.0),
             at("p3", "shelf", 1.0, 2.0), at("p4", "table", 1.0, 2.0, support="book-1")]
    bb = py_trees.blackboard.Client(name="t")
    for k in (keys.PLACEMENTS, keys.CURRENT_PLACEMENT, keys.REJECTED):
        bb.register_key(k, access=Access.WRITE)
    for radius, want in ((0.12, {"p0", "p1"}), (0.0, {"p0"})):
        bb.set(keys.PLACEMENTS, {"mug-1": cands})
        bb.set(keys.CURRENT_PLACEMENT, cands[0])
        bb.set(keys.REJECTED, set())
        b = RejectPlacement("r", radius)
        b.tick_once()
        assert b.status == Status.SUCCESS
        # 8 cm away on the same table goes too; 30 cm away, another area or on a book stays
        assert bb.get(keys.REJECTED) == want and bb.get(keys.CURRENT_PLACEMENT) is None


def test_views_it_cannot_reach_do_not_count_as_looks():
    # 3 views with no path, then one looked from: with survey_views 2 and survey_skips 2 the
    # survey goes on past the skips (4 steps in all) and takes that look
    views = [_view(1.0, k) for k in range(9)]
    blocked = [FailureReason.UNREACHABLE] * 3
    rep, skills, _, _ = run_tidy(cfg=TreeConfig(survey_views=2, survey_skips=2, tidy_rounds=0),
                                 scripts={"next_view": views, "navigate": blocked})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 1
    assert (skills["next_view"].starts, skills["segment"].starts) == (4, 2)
    # no skips allowed: the survey ends after survey_views steps, looked from or not
    rep, skills, _, _ = run_tidy(cfg=TreeConfig(survey_views=2, survey_skips=0, tidy_rounds=0),
                                 scripts={"next_view": views, "navigate": blocked})
    assert rep.status == "SUCCESS" and (skills["next_view"].starts, skills["segment"].starts) == (2, 1)


# -- tidy rounds: survey again once the queue is handled, tidy what was seen since --------------
_DONE = SkillResult.success(view=None, gain=0, seen=1.0)


def test_a_tidy_round_tidies_the_objects_its_survey_sees_and_the_rounds_end_when_none_is_new():
    # the first look sees "a" only (the first survey has no view); after "a" is placed, the
    # round's survey looks from one view and sees "b"; the next round's survey has no view left
    seen = [SkillResult.success(objects=["a"]), SkillResult.success(objects=["a", "b"])]
    rep, skills, world, _ = run_tidy(["a", "b"], scripts={"next_view": [_DONE, _view(1.0, 0.5), _DONE],
                                                          "segment": seen})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 2 and world.held is None
    s = starts(skills)
    assert (s["next_view"], s["segment"], s["infer_strategy"], s["grasp"], s["place"]) == (4, 2, 2, 2, 2)
    assert [tuple(g.object_ids) for g in skills["infer_strategy"].goals] == [("a",), ("b",)]
    assert [g.object_id for g in skills["grasp"].goals] == ["a", "b"]
    assert world.placed.keys() == {"a", "b"}


def test_tidy_rounds_are_bounded_and_zero_rounds_is_the_old_tree():
    # each round's survey looks from one view and sees one more object
    seen = [SkillResult.success(objects=list("abc"[:k])) for k in (1, 2, 3)]
    views = [_DONE, _view(1.0, 0.5), _DONE, _view(2.0, 0.5), _DONE]
    placed, calls = {}, {}
    for rounds in (0, 1, 2):
        rep, skills, world, _ = run_tidy(["a", "b", "c"], cfg=TreeConfig(tidy_rounds=rounds),
                                         scripts={"next_view": list(views), "segment": list(seen)})
        assert rep.status == "SUCCESS" and world.held is None
        placed[rounds] = "".join(sorted(world.placed))
        calls[rounds] = (skills["next_view"].starts, skills["segment"].starts, skills["infer_strategy"].starts)
    assert placed == {0: "a", 1: "ab", 2: "abc"}
    assert calls == {0: (1, 1, 1), 1: (3, 2, 2), 2: (5, 3, 3)}


def test_a_round_after_a_given_up_object_does_not_try_it_again():
    # "a" is given up (no grasp); the round's survey sees nothing new: no second inference
    rep, skills, world, _ = run_tidy(["a"], scripts={"grasp": [FailureReason.NO_GRASP]})
    assert rep.metrics["gave_up"] == 1 and world.held is None
    assert (skills["next_view"].starts, skills["grasp"].starts, skills["infer_strategy"].starts) == (2, 1, 1)


def _no_view() -> SkillResult:
    return SkillResult.success(view=None, gain=0, seen=0.4)


def test_the_loop_looks_again_after_look_every_placements_and_queues_what_it_sees():
    """5 objects seen first; after 2 placed a view shows a 6th, which is tidied with the rest."""
    first = ["a", "b", "c", "d", "e"]
    seen = [SkillResult.success(objects=first), SkillResult.success(objects=[*first, "f"])]
    cfg = TreeConfig(look_every=2, tidy_rounds=0)
    rep, skills, world, _ = run_tidy(first, cfg=cfg, scripts={
        "next_view": [_no_view(), _view(1.0, 0.5), _no_view(), _no_view()], "segment": seen})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 6 and world.held is None
    s = starts(skills)
    # the survey's call, then one before the 3rd, the 5th and the 7th (none left) object
    assert (s["next_view"], s["segment"], s["localise"], s["infer_strategy"]) == (4, 2, 2, 2)
    assert [g.min_gain_cells for g in skills["next_view"].goals] == [None, 16, 16, 16]
    assert sorted(g.object_id for g in skills["grasp"].goals) == [*first, "f"]
    assert [g.object_id for g in skills["grasp"].goals][:2] == ["a", "b"]
    # the re-inference covers the objects not handled yet: the 3 queued and the new one
    assert sorted(skills["infer_strategy"].goals[1].object_ids) == ["c", "d", "e", "f"]


def test_a_look_that_shows_nothing_new_keeps_the_queue_and_infers_nothing():
    first = ["a", "b", "c"]
    rep, skills, _, _ = run_tidy(first, cfg=TreeConfig(look_every=1, tidy_rounds=0), scripts={
        "next_view": [_no_view(), _view(1.0, 0.5)]})
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 3
    s = starts(skills)
    assert (s["next_view"], s["segment"], s["infer_strategy"]) == (1 + 3, 2, 1)
    assert [g.object_id for g in skills["grasp"].goals] == first


def test_no_look_between_objects_when_look_every_is_zero():
    rep, skills, _, _ = run_tidy(["a", "b", "c"], cfg=TreeConfig(look_every=0, tidy_rounds=0),
                                 scripts={"next_view": [_no_view(), _view(1.0, 0.5)]})
    assert rep.status == "SUCCESS" and (skills["next_view"].starts, skills["segment"].starts) == (1, 1)
