"""The scripting API and its example."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from executive.api import Task
from skills.fake import FakeWorld, make_fake_skills
from skills.result import FailureReason

from .conftest import starts

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "juice_to_bin.py"


def test_pick_and_place_in_a_few_lines():
    world = FakeWorld()
    skills = make_fake_skills(["juice-box"], world=world, areas=["recycle_bin-1"])
    rep = Task("put juice in bin").localise().pick("juice-box").place_on("recycle_bin-1").run(skills)
    assert rep.status == "SUCCESS"
    s = starts(skills)
    assert (s["localise"], s["segment"], s["navigate"], s["grasp"], s["plan"], s["place"], s["verify"]) == \
        (1, 0, 2, 1, 1, 1, 1)
    assert skills["infer_strategy"].goals[0].target_area == "recycle_bin-1"
    assert world.placed == {"juice-box": "juice-box@recycle_bin-1#0"}
    assert rep.metrics["per_object"][0]["status"] == "placed"


def test_task_retries_next_placement_then_fails_safely():
    world = FakeWorld()
    skills = make_fake_skills(["juice-box"], world=world, per_object=2,
                              scripts={"plan": [FailureReason.NO_IK] * 4})
    rep = Task("doomed").pick("juice-box").place_on("bin-1").run(skills)
    assert rep.status == "FAILURE"
    assert starts(skills)["plan"] == 4 and starts(skills)["put_back"] == 1
    assert world.held is None and rep.metrics["holding_at_end"] is None


def test_pick_then_put_back():
    world = FakeWorld()
    skills = make_fake_skills(["mug-1"], world=world)
    rep = Task("inspect").pick("mug-1").perceive().put_back().run(skills)
    assert rep.status == "SUCCESS" and world.held is None and world.placed == {"mug-1": "put_back"}
    assert starts(skills)["perceive_object"] == 1


def test_example_runs():
    spec = importlib.util.spec_from_file_location("juice_to_bin", EXAMPLE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    metrics = mod.main()
    assert metrics["placed"] == 1 and metrics["recoveries_by_kind"] == {"regrasp": 1}
