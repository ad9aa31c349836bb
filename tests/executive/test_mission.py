"""Mission files: the examples load, bad files give one error naming the file and the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from executive.cli.tidy import resolve_mission
from executive.mission import (
    MISSIONS_DIR,
    MissionError,
    TaskMission,
    TidyRoomMission,
    check_mission_scene,
    fault_injector,
    load_mission,
    mission_request,
)
from executive.runner import Runner, mission_runner
from executive.tree import create_root
from skills.fake import FakeWorld, make_fake_skills
from skills.requests import is_requested
from skills.result import FailureReason
from worlds.scene import load_scene

EXAMPLES = sorted(MISSIONS_DIR.glob("*.yaml"))


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "mission.yaml"
    p.write_text(text)
    return p


def test_every_example_loads_and_covers_every_kind():
    kinds = {load_mission(p).kind for p in EXAMPLES}
    assert kinds == {"tidy_room", "load_dish_rack", "load_fridge", "fill_bookshelf", "clear_table",
                     "juice_to_recycle"}


def test_tidy_room_fields_and_request():
    m = load_mission(MISSIONS_DIR / "tidy_apt1.yaml")
    assert isinstance(m, TidyRoomMission)
    assert (m.scene, m.constraints, m.time_budget_s, m.seed) == ("apt-1", {"book": "bookshelf"}, 1800.0, 0)
    req = mission_request(m)
    assert req.objects is None and req.constraints == {"book": "bookshelf"} and req.target is None
    assert m.preference == "trees"   # the boosted trees unless the mission asks for another learner


def test_a_mission_chooses_the_preference_learner(tmp_path):
    m = load_mission(_write(tmp_path, "kind: tidy_room\nscene: a\npreference: poly\n"))
    assert m.preference == "poly"


def test_dish_rack_task_and_defaults(tmp_path):
    m = load_mission("load_dish_rack")  # bare name: looked up in executive/missions
    assert isinstance(m, TaskMission) and m.count == 6 and m.target == "dish_rack"
    m2 = load_mission(_write(tmp_path, "kind: load_fridge\nscene: k\nobjects: [food]\n"))
    assert m2.target == "fridge" and m2.tree.max_object_attempts == 3
    req = mission_request(m)
    assert req.as_kwargs() == {"objects": ("dishware",), "constraints": {}, "target": "dish_rack", "source": None,
                               "count": 6}


def test_mission_faults_become_an_injector_and_drive_the_tree():
    m = load_mission("juice_to_recycle")
    inj = fault_injector(m)
    assert [(f.skill, f.reason) for f in inj.faults] == [("plan", FailureReason.PLANNING_TIMEOUT)]
    world = FakeWorld()
    skills = make_fake_skills(["juice-box"], injector=inj, world=world, areas=["recycle_bin-1"])
    runner = Runner(create_root(m.tree), skills=skills).setup()
    runner.write_mission(**mission_request(m).as_kwargs())
    rep = runner.run()
    assert rep.metrics["placed"] == 1 and rep.metrics["recoveries_by_kind"] == {"replan": 1}
    assert skills["infer_strategy"].goals[0].target_area == "recycle_bin"
    assert skills["segment"].goals[0].objects == ("small_bottle",)
    assert skills["grasp"].goals[0].requested == ("small_bottle",)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_is_possible_in_its_scene(path):
    # the scene loads, and it holds the objects and has the areas the mission names
    m = resolve_mission(str(path), None)
    scene = load_scene(m.scene)
    check_mission_scene(m, scene, str(path))
    if m.objects != "all":
        assert any(is_requested(m.objects, o.model.id, o.model.category) for o in scene.objects)


@pytest.mark.parametrize(("text", "field", "says"), [
    ("kind: juice_to_recycle\nscene: office-1\nobjects: [juice-box]\n", "objects", "no object of scene"),
    ("kind: fill_bookshelf\nscene: office-1\nobjects: [book]\ntarget: dish_rack\n", "target", "has no area"),
    ("kind: clear_table\nscene: kitchen\nobjects: [mug]\nsource: table-patio\n", "source", "has no area"),
    ("kind: tidy_room\nscene: office-1\nconstraints: {book: fridge}\n", "constraints", "has no area"),
    ("kind: fill_bookshelf\nscene: living-1\nobjects: [book]\n", "scene", "unknown scene"),
])
def test_an_impossible_mission_names_the_file_and_the_field(tmp_path, text, field, says):
    path = _write(tmp_path, text)
    with pytest.raises(MissionError) as err:
        resolve_mission(str(path), None)
    msg = str(err.value)
    assert msg.startswith(f"{path}: field '{field}'") and says in msg, msg


@pytest.mark.parametrize(("text", "field"), [
    ("kind: tidy_room\nscene: a\ncolour: red\n", "colour"),
    ("kind: tidy_room\n", "scene"),
    ("kind: tidy_room\nscene: a\nconstraints: {book: shelf}\n", "constraints"),
    ("kind: tidy_room\nscene: a\nconstraints: {novel: bookshelf}\n", "constraints"),
    ("kind: tidy_room\nscene: a\ntime_budget_s: -5\n", "time_budget_s"),
    ("kind: tidy_room\nscene: a\nobjects: []\n", "objects"),
    ("kind: tidy_room\nscene: a\ntree: {max_object_attempts: 0}\n", "tree.max_object_attempts"),
    ("kind: tidy_room\nscene: a\ntree: {retries: 2}\n", "tree.retries"),
    ("kind: tidy_room\nscene: a\nfaults: [{skill: plan, kind: meteor}]\n", "faults.0.kind"),
    ("kind: tidy_room\nscene: a\nfaults: [{skill: plan}]\n", "faults.0.reason"),
    ("kind: clear_table\nscene: k\nobjects: [mug]\n", "source"),
    ("kind: load_dish_rack\nscene: k\nobjects: [plate]\ncount: 0\n", "count"),
    ("kind: load_dish_rack\nscene: k\nobjects: [plate]\ntarget: oven\n", "target"),
    ("kind: bake_cake\nscene: k\n", "kind"),
    ("kind: tidy_room\nscene: a\npreference: forest\n", "preference"),
    ("scene: k\n", "kind"),
])
def test_bad_file_names_the_file_and_the_field(tmp_path, text, field):
    path = _write(tmp_path, text)
    with pytest.raises(MissionError) as err:
        load_mission(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: field '{field}'"), msg
    assert "\n" not in msg


def test_unreadable_and_non_yaml_files(tmp_path):
    with pytest.raises(MissionError, match="cannot read mission file"):
        load_mission(tmp_path / "missing.yaml")
    with pytest.raises(MissionError, match=r"mission.yaml: not valid YAML at line \d"):
        load_mission(_write(tmp_path, "kind: tidy_room\nscene: [a\n"))
    with pytest.raises(MissionError, match="must be a mapping"):
        load_mission(_write(tmp_path, "- a\n- b\n"))
    assert issubclass(MissionError, ValueError)


def test_mission_runner_uses_the_mission():
    m = load_mission("clear_table")
    skills = make_fake_skills(["cup-1", "plate-1"])
    runner = mission_runner(m, skills)
    assert runner.time_budget_s == m.time_budget_s
    rep = runner.run()
    assert rep.status == "SUCCESS" and rep.metrics["placed"] == 2
    goal = skills["segment"].goals[0]
    assert goal.source_area == "table-dining" and goal.objects == ("dishware", "mug", "martini_glass", "utensil")
    assert skills["infer_strategy"].goals[0].target_area == "dish_rack"


def test_a_simulated_time_budget_reads_the_robots_clock_and_needs_one(tmp_path: Path) -> None:
    m = load_mission("clear_table").model_copy(update={"sim_budget_s": 3.0})

    class Clock:
        t = 0.0

        def time(self) -> float:
            Clock.t += 1.0   # one simulated second per read
            return Clock.t

    runner = mission_runner(m, make_fake_skills(["cup-1", "plate-1"]), robot=Clock())
    rep = runner.run()
    assert rep.halted == "simulated-time budget of 3 s used up" and rep.metrics["placed"] < 2
    with pytest.raises(ValueError, match="simulated clock"):
        mission_runner(m, make_fake_skills(["cup-1"]))
    with pytest.raises(MissionError, match="sim_budget_s"):
        load_mission(_write(tmp_path, "kind: tidy_room\nscene: a\nsim_budget_s: 0\n"))


def test_the_report_matches_forgotten_objects_where_they_were_first_seen() -> None:
    """An object forgotten after its place was seen empty is still reported as perceived."""
    from types import SimpleNamespace  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    from executive.cli.tidy import match_perceived  # noqa: PLC0415
    from skills.knowledge import Knowledge, PerceivedObject  # noqa: PLC0415
    from skills.registry import TidyState  # noqa: PLC0415

    def at(x: float) -> np.ndarray:
        T = np.eye(4)
        T[0, 3] = x
        return T

    K = Knowledge(areas={}, models={})
    K.objects["obj-1"] = PerceivedObject("obj-1", np.zeros((0, 3)), np.zeros((0, 3)), at(2.0))
    st = TidyState(first_seen={"obj-1": at(1.0), "obj-2": at(3.0), "obj-9": at(9.0)})   # obj-2, obj-9 forgotten
    world = SimpleNamespace(room=SimpleNamespace(initial_poses={"mug-01": at(1.05), "book-01": at(2.9)}),
                            knowledge=K, state=st)
    truth = [{"id": "mug-01"}, {"id": "book-01"}]
    assert match_perceived(world, truth) == {"obj-1": "mug-01", "obj-2": "book-01"}   # type: ignore[arg-type]
