"""SkillAction lifecycle, halting, the blackboard contract, the event log and rendering."""

from __future__ import annotations

import itertools
import json
import shutil

import py_trees
import pytest
from py_trees.common import Status

from executive import keys
from executive.behaviours import SkillAction, TravelPoints, feasible_order
from executive.render import RenderError, show_tree, text_tree, write_tree
from executive.runner import Runner
from executive.tree import create_root, create_safe_stop
from skills.base import Fault, FaultInjector, FaultKind, Skill
from skills.fake import FakeSkill, FakeWorld, make_fake_skills
from skills.goals import GraspGoal, LocaliseGoal
from skills.result import FailureReason, SkillResult, SkillStatus

from .conftest import starts


def _action(skill: FakeSkill, **kw) -> SkillAction:
    a = SkillAction("Grasp", "grasp", lambda v: GraspGoal("mug-1"), **kw)
    a.setup(skills={"grasp": skill})
    return a


def test_skill_action_maps_running_success_failure():
    skill = FakeSkill("grasp", ["success", FailureReason.GRASP_SLIPPED], steps=2)
    a = _action(skill, hand=True)
    a.tick_once()
    assert a.status == Status.RUNNING and a.feedback_message == "grasp 1/2"
    a.tick_once()
    assert a.status == Status.SUCCESS
    a.tick_once()
    a.tick_once()
    assert a.status == Status.FAILURE and a.feedback_message.startswith("grasp_slipped")
    bb = py_trees.blackboard.Client(name="t")
    bb.register_key(keys.LAST_FAILURE, access=py_trees.common.Access.READ)
    bb.register_key(keys.HOLDING, access=py_trees.common.Access.READ)
    assert bb.get(keys.LAST_FAILURE).reason is FailureReason.GRASP_SLIPPED
    assert bb.get(keys.HOLDING) is None
    assert (skill.starts, skill.step_calls, skill.cancel_calls) == (2, 4, 0)


def test_halting_mid_skill_cancels_exactly_once():
    skill = FakeSkill("grasp", steps=10)
    a = _action(skill)
    root = py_trees.composites.Sequence("Root", memory=True, children=[a])
    root.tick_once()
    root.tick_once()
    assert skill.running
    root.stop(Status.INVALID)
    root.stop(Status.INVALID)
    assert (skill.cancel_calls, skill.cancels) == (1, 1) and not skill.running
    assert skill.last is not None and skill.last.reason is FailureReason.CANCELLED


def test_finished_skill_is_not_cancelled_on_stop():
    skill = FakeSkill("grasp")
    a = _action(skill)
    a.tick_once()
    a.stop(Status.INVALID)
    assert a.status == Status.INVALID and skill.cancel_calls == 0


def test_missing_goal_input_is_an_invalid_goal_failure():
    skill = FakeSkill("grasp")
    a = SkillAction("Grasp", "grasp", lambda v: GraspGoal(v[keys.CURRENT_OBJECT]), reads=(keys.CURRENT_OBJECT,))
    a.setup(skills={"grasp": skill})
    a.tick_once()
    assert a.status == Status.FAILURE and skill.starts == 0
    assert "invalid_goal" in a.feedback_message


def test_setup_without_the_skill_is_a_clear_error():
    a = SkillAction("Grasp", "grasp", lambda v: GraspGoal("x"))
    with pytest.raises(KeyError, match="must provide skill 'grasp'"):
        a.setup(skills={})


def test_undeclared_write_and_unknown_key_are_rejected():
    with pytest.raises(KeyError, match="not in executive.keys"):
        SkillAction("X", "grasp", lambda v: None, reads=("/tidy/made_up",))
    a = _action(FakeSkill("grasp"), on_result=lambda r, v: {keys.QUEUE: []})
    with pytest.raises(KeyError, match="undeclared key"):
        a.tick_once()


def test_blackboard_contract_every_key_registered_from_keys_module():
    root = create_root()
    written: set[str] = set()
    read: set[str] = set()
    for node in list(root.iterate()) + list(create_safe_stop().iterate()):
        for client in node.blackboards:
            used = client.read | client.write | client.exclusive
            assert used <= keys.ALL_KEYS, (node.name, used - keys.ALL_KEYS)
            assert not client.exclusive
            written |= client.write
            read |= client.read | client.write
    runner = Runner(create_root(), skills=make_fake_skills())
    written |= runner.bb.write
    read |= runner.bb.read
    assert written == keys.ALL_KEYS
    assert read == keys.ALL_KEYS


def test_fake_skills_satisfy_the_protocol_and_check_goal_types():
    skills = make_fake_skills()
    assert all(isinstance(s, Skill) for s in skills.values())
    with pytest.raises(TypeError, match="takes GraspGoal"):
        skills["grasp"].start(LocaliseGoal())
    with pytest.raises(RuntimeError, match="before start"):
        FakeSkill("x").step()


def test_fault_injector_by_skill_and_attempt():
    inj = FaultInjector([Fault("plan", FaultKind.PLANNER_TIMEOUT, attempt=2, at_step=3)])
    plan = FakeSkill("plan", steps=4, goal_type=object, injector=inj)
    results = []
    for _ in range(2):
        plan.start(object())
        while not (r := plan.step()).done:
            pass
        results.append((r.status, r.reason, plan.steps))
    assert results == [(SkillStatus.SUCCESS, None, 4), (SkillStatus.FAILURE, FailureReason.PLANNING_TIMEOUT, 3)]
    assert [f.attempt for f in inj.fired] == [2]
    with pytest.raises(ValueError, match="same"):
        FaultInjector([Fault("plan", FaultKind.DROP), Fault("plan", FaultKind.NO_IK)])
    with pytest.raises(ValueError, match="explicit reason"):
        Fault("plan")


def test_skill_result_invariants():
    with pytest.raises(ValueError):
        SkillResult(SkillStatus.FAILURE)
    with pytest.raises(ValueError):
        SkillResult(SkillStatus.SUCCESS, FailureReason.DROPPED)
    r = SkillResult.failure("dropped", "fell", holding=None)
    assert r.reason is FailureReason.DROPPED and r.done and not r.ok
    with pytest.raises(TypeError):
        r.data["x"] = 1  # type: ignore[index]


def test_runner_halt_while_holding_cancels_and_puts_back():
    world = FakeWorld()
    skills = make_fake_skills(["mug-1", "cup-1"], world=world, scripts={"plan": [("success", 50)]})
    runner = Runner(create_root(), skills=skills).setup()
    runner.write_mission()
    while not skills["plan"].running:
        runner.tick()
    assert world.held == "mug-1"
    runner.halt("user pressed ctrl-c")
    assert (skills["plan"].cancel_calls, skills["plan"].cancels) == (1, 1)
    assert starts(skills)["put_back"] == 1 and world.held is None
    m = runner.metrics()
    assert m["halted"] == "user pressed ctrl-c" and m["holding_at_end"] is None
    assert [o["status"] for o in m["per_object"]] == ["halted", "not_attempted"]
    assert any(e["behaviour"] == "SafeStopSkill" and e["to"] == "SUCCESS" for e in runner.log.events)


def test_tick_budget_halts_the_run():
    skills = make_fake_skills(["mug-1"], steps=5)
    rep = Runner(create_root(), skills=skills, max_ticks=12).setup().run()
    assert rep.ticks == 12 and rep.halted == "tick budget of 12 used up"
    assert all(not s.running for s in skills.values())


def test_event_log_records_status_changes_and_is_json():
    skills = make_fake_skills(["mug-1"], steps=2)
    runner = Runner(create_root(), skills=skills).setup()
    rep = runner.run()
    json.loads(rep.to_json())
    assert all(set(e) == {"tick", "behaviour", "type", "from", "to", "feedback"} for e in rep.events)
    grasp = [(e["from"], e["to"]) for e in rep.events if e["behaviour"] == "Grasp"]
    # the per-object subtree is reset (INVALID) when the loop moves on
    assert grasp == [("INVALID", "RUNNING"), ("RUNNING", "SUCCESS"), ("SUCCESS", "INVALID")]
    assert rep.events[-1]["behaviour"] in ("Tidy", "TidyObjects", "AllHandled", "HandEmpty?")
    assert max(e["tick"] for e in rep.events) == rep.ticks


def test_event_log_records_a_behaviour_that_finished_again_with_another_outcome():
    from executive.runner import EventLog

    log = EventLog()
    leaf = py_trees.behaviours.Success(name="SelectPlacement")
    for status, said in [(Status.SUCCESS, "obj-1@table"), (Status.SUCCESS, "obj-1@table"),   # unchanged: once
                         (Status.SUCCESS, "obj-1@rug"),                                       # the next one: logged
                         (Status.RUNNING, "working"), (Status.RUNNING, "still working"),      # RUNNING: by status
                         (Status.SUCCESS, "obj-1@rug")]:
        log.initialise()
        leaf.status, leaf.feedback_message = status, said
        log.run(leaf)
    assert [(e["tick"], e["to"], e["feedback"]) for e in log.events] == [
        (1, "SUCCESS", "obj-1@table"), (3, "SUCCESS", "obj-1@rug"), (4, "RUNNING", "working"),
        (6, "SUCCESS", "obj-1@rug")]


def test_feasible_order_breaks_cycles_in_input_order():
    assert feasible_order(["a", "b", "c"], {}, {}) == ["a", "b", "c"]
    assert feasible_order(["a", "b", "c"], {"a": "c"}, {}) == ["b", "c", "a"]
    assert feasible_order(["a", "b"], {"a": "b"}, {"a": "b"}) == ["a", "b"]  # cycle: keep order
    assert feasible_order(["a", "b"], {"a": "zzz"}, {}) == ["a", "b"]


def test_feasible_order_travels_to_the_nearest_object_from_where_the_robot_will_be():
    at = {"a": (5.0, 0.0), "b": (1.0, 0.0), "c": (2.0, 0.0)}
    # from the start, nearest first; without travel points, the input order
    assert feasible_order(["a", "b", "c"], {}, {}, TravelPoints((0.0, 0.0), at, {})) == ["b", "c", "a"]
    assert feasible_order(["a", "b", "c"], {}, {}, None) == ["a", "b", "c"]
    # b's destination is beside a: a next, then c
    assert feasible_order(["a", "b", "c"], {}, {}, TravelPoints((0.0, 0.0), at, {"b": (5.2, 0.0)})) == ["b", "a", "c"]
    # piles still first: c rests on b now, so c is picked before b, however near b is
    assert feasible_order(["a", "b", "c"], {}, {"c": "b"}, TravelPoints((0.0, 0.0), at, {})) == ["c", "b", "a"]
    # an object without a position goes last; no start keeps the input order for the first
    assert feasible_order(["x", "a", "b"], {}, {}, TravelPoints((0.0, 0.0), at, {})) == ["b", "a", "x"]
    assert feasible_order(["a", "b", "c"], {}, {}, TravelPoints(None, at, {}))[0] == "a"


def test_render_dot_text_and_png_message(tmp_path):
    root = create_root()
    dot = write_tree(root, tmp_path / "tree.dot").read_text()
    assert dot.startswith("digraph") and "Replan" in dot and "SafePutBack" in dot
    assert "ObjectAttempts" in text_tree(root, unicode=False)
    if shutil.which("dot") is None:
        with pytest.raises(RenderError, match="graphviz"):
            write_tree(root, tmp_path / "tree.png")
    else:
        assert write_tree(root, tmp_path / "tree.png").stat().st_size > 0
    with pytest.raises(RenderError, match="use a .dot"):
        write_tree(root, tmp_path / "tree.jpeg")
    assert show_tree("load_dish_rack", tmp_path / "m.dot").exists()


def test_time_budget_halts_the_run_with_an_injected_clock():
    t = iter(range(10**6))
    skills = make_fake_skills(["mug-1"], steps=50)
    rep = Runner(create_root(), skills=skills, time_budget_s=5.0, clock=lambda: float(next(t))).setup().run()
    assert rep.halted == "time budget of 5 s used up (wall clock: not replayable past tick 5)" and rep.ticks == 5


def test_simulated_time_budget_halts_at_the_same_tick_whatever_the_wall_clock():
    def run(wall_step: float):  # type: ignore[no-untyped-def]
        wall = itertools.count(0.0, wall_step)
        skills = make_fake_skills(["mug-1"], steps=50)
        ticks = {"n": 0}

        def sim() -> float:   # 0.5 simulated seconds per tick
            return 0.5 * ticks["n"]

        runner = Runner(create_root(), skills=skills, time_budget_s=1e9, clock=lambda: float(next(wall)),
                        sim_budget_s=4.0, sim_clock=sim, post_tick=lambda r: ticks.__setitem__("n", r.ticks)).setup()
        return runner.run(), list(runner.log.events)

    fast, log_fast = run(0.001)
    slow, log_slow = run(7.0)
    assert fast.halted == slow.halted == "simulated-time budget of 4 s used up"
    assert fast.ticks == slow.ticks == 8 and log_fast == log_slow
    with pytest.raises(ValueError, match="sim_clock"):
        Runner(create_root(), skills=make_fake_skills(["mug-1"]), sim_budget_s=4.0)


def test_a_rebuilt_queue_keeps_the_deferred_and_what_waits_for_them_last():
    from executive.behaviours import BuildQueue, _tail_of  # noqa: PLC0415

    # d was deferred; c rests on d now (c must be picked first, so it is not held back) and
    # e's placement is on d (it waits for d); b rests on nothing deferred
    assert _tail_of({"d"}, {"c": "d"}, {"e": "d"}) == {"d", "e"}
    assert _tail_of({"c"}, {"c": "d"}, {}) == {"c", "d"}
    bb = py_trees.blackboard.Client(name="t")
    for k in (keys.SCENE_OBJECTS, keys.OUTCOMES, keys.DEFERRED, keys.SCENE_SUPPORTS, keys.PLACEMENTS,
              keys.SCENE_POSITIONS, keys.SCENE_BASE_XY, keys.QUEUE):
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    bb.set(keys.SCENE_OBJECTS, ["a", "b", "c", "d", "e", "f"])
    bb.set(keys.OUTCOMES, {"a": {"status": "placed"}})
    bb.set(keys.DEFERRED, {"b": 1, "a": 2})
    bb.set(keys.SCENE_SUPPORTS, {})
    bb.set(keys.PLACEMENTS, {})
    bb.set(keys.SCENE_POSITIONS, {o: (float(i), 0.0) for i, o in enumerate("abcdef")})
    bb.set(keys.SCENE_BASE_XY, (0.0, 0.0))
    bb.set(keys.QUEUE, ["c", "d", "b"])
    q = BuildQueue("RebuildQueue", unhandled=True)
    q.tick_once()
    # nearest first from the base, b (deferred, the nearest) after the others, a (placed) gone
    assert bb.get(keys.QUEUE) == ["c", "d", "e", "f", "b"]
    # a first queue knows no deferral: nearest first
    BuildQueue("BuildQueue").tick_once()
    assert bb.get(keys.QUEUE) == ["a", "b", "c", "d", "e", "f"]


def test_the_unhandled_and_seen_since_conditions_say_how_many_and_other_conditions_say_yes_or_no():
    from executive.behaviours import NotHolding, SeenSinceQueue, UnhandledObjects  # noqa: PLC0415

    bb = py_trees.blackboard.Client(name="t")
    for k in (keys.SCENE_OBJECTS, keys.OUTCOMES, keys.QUEUE, keys.HOLDING):
        bb.register_key(k, access=py_trees.common.Access.WRITE)
    bb.set(keys.SCENE_OBJECTS, ["a", "b", "c"])
    bb.set(keys.OUTCOMES, {"a": {"status": "placed"}})
    bb.set(keys.QUEUE, ["b"])
    bb.set(keys.HOLDING, None)
    unhandled, seen, empty = UnhandledObjects("New?"), SeenSinceQueue("Seen?"), NotHolding("Empty?")
    for b in (unhandled, seen, empty):
        b.tick_once()
    assert (unhandled.status, unhandled.feedback_message) == (py_trees.common.Status.SUCCESS,
                                                              "2 objects not handled yet")
    assert (seen.status, seen.feedback_message) == (py_trees.common.Status.SUCCESS,
                                                    "1 objects seen since the queue was built")
    assert (empty.status, empty.feedback_message) == (py_trees.common.Status.SUCCESS, "yes")
    bb.set(keys.QUEUE, ["b", "c"])
    bb.set(keys.HOLDING, "b")
    seen.tick_once()
    empty.tick_once()
    assert (seen.status, seen.feedback_message) == (py_trees.common.Status.FAILURE,
                                                    "0 objects seen since the queue was built")
    assert (empty.status, empty.feedback_message) == (py_trees.common.Status.FAILURE, "no")
