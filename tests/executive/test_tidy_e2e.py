"""End-to-end `polar tidy` in pybullet: real skills, the real tree, ground-truth scoring.

The default run uses ``tidy-mini`` (tidy-small's room with two of its objects, a few minutes on
two cores); the three-object ``tidy-small`` of ``make tidy`` is marked slow.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from executive.cli.tidy import METRIC_KEYS, run_tidy


@pytest.fixture(scope="module")
def models():  # type: ignore[no-untyped-def]
    from executive.cli.tidy import strategy_models  # noqa: PLC0415
    from worlds.scene import load_scene  # noqa: PLC0415

    # trained without any of tidy-small's objects (a superset of tidy-mini's): one cached pair
    scene = load_scene("tidy-small")
    return strategy_models({o.model.id for o in scene.objects}, 0)


def _events_key(events: list[dict]) -> list[tuple]:
    return [(e["tick"], e["behaviour"], e["from"], e["to"]) for e in events]


def _check_outputs(out: Path, m: dict, res: dict) -> None:
    assert tuple(m) == METRIC_KEYS
    # never ends holding an object, on the robot or in the executive's belief
    assert not res["extra"]["held_at_end"]["hand"] and res["extra"]["held_at_end"]["blackboard"] is None
    assert 0.0 <= m["St"] <= 100.0 and m["sim_seconds"] > 0
    for name in ("report.md", "before.png", "after.png", "events.json", "profile.json"):
        assert (out / name).stat().st_size > 0
    report = (out / "report.md").read_text()
    prof = json.loads((out / "profile.json").read_text())["skills"]
    assert prof["navigate"]["starts"] >= 1 and prof["navigate"]["sim_s"] > 0  # driving takes simulated time
    assert sum(p["wall_s"] for p in prof.values()) <= m["wall_seconds"]
    for o in m["per_object"]:
        assert o["id"] in report  # every object, and what happened to it, is in the report
        if not o["placed"]:
            assert o["executive"]  # the executive's account of it: gave_up (with a reason), not_seen, ...
        assert o["final_xyz"][2] >= -0.01  # nothing fell through the floor
    assert sum(m["failures"].values()) >= m["objects"] - m["placed"]  # every unplaced object has a reason


@pytest.mark.sim
def test_tidy_mini_runs_end_to_end_and_ends_safe(tmp_path: Path, models) -> None:  # type: ignore[no-untyped-def]
    res = run_tidy("tidy-mini", seed=0, out=tmp_path, quiet=True, models=models)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["objects"] == 2
    _check_outputs(tmp_path, m, res)
    events = json.loads((tmp_path / "events.json").read_text())
    for skill in ("Localise", "Segment", "InferStrategy", "NavigateToObject", "Grasp"):
        assert any(e["behaviour"] == skill for e in events), skill  # the whole loop was driven
    # the run is repeatable on one machine (same seed, same log), not across machines: numpy's
    # BLAS kernels and the CPU change the floats and the run goes elsewhere (on this machine
    # 2/2 placed; with OPENBLAS_CORETYPE=Nehalem 1/2, the mug given up; on a CI machine 1 placed
    # and no verify passed). So the floor is what holds on any machine, with the account shown
    why = {"skill_failures": res["extra"]["skill_failures"], "executive": [(o["id"], o["executive"], o["placed"])
                                                                           for o in m["per_object"]]}
    assert m["placed"] >= 1 and m["stable"] >= 1, why
    assert any(e["behaviour"] == "Place" for e in events), why  # the loop reached placing
    # an object is recorded placed only after verify passes on it (a place that fails after the
    # release, the retreat blocked, leaves the object on the area unverified)
    verified = sum(e["behaviour"] == "Verify" and e["to"] == "SUCCESS" for e in events)
    assert verified >= sum(o["executive"] == "placed" for o in m["per_object"]), why


@pytest.mark.sim
def test_a_mission_moves_only_its_objects(tmp_path: Path, models) -> None:  # type: ignore[no-untyped-def]
    # tidy-mini's book and mug, and a mission for the book: it is scored on the book alone, the
    # mug is left on the floor (left alone when identified from close range, else grasped, seen
    # in the hand and put back) and recorded skipped, not as a failure
    mission = tmp_path / "book.yaml"
    mission.write_text("kind: tidy_room\nscene: tidy-mini\nobjects: [book]\nseed: 0\n")
    res = run_tidy(str(mission), seed=0, out=tmp_path, quiet=True, models=models)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert m["objects"] == 1 and [o["id"] for o in m["per_object"]] == ["book-01"]
    _check_outputs(tmp_path, m, res)
    (mug,) = res["extra"]["outside_mission"]
    assert mug["id"] == "mug-01" and mug["area"] is None, mug   # on no area: on the floor
    assert mug["moved_m"] < 0.1, mug                           # where it was (put back, if picked up)
    assert "not_requested" not in m["failures"]
    # the executive never delivered the mug: every placed outcome is the book's
    placed = [o["object"] for o in res["report"].metrics["per_object"] if o["status"] == "placed"]
    assert len(placed) <= 1, placed


@pytest.mark.sim
@pytest.mark.slow
def test_tidy_small_scene_end_to_end(tmp_path: Path, models) -> None:  # type: ignore[no-untyped-def]
    res = run_tidy("tidy-small", seed=0, out=tmp_path, quiet=True, models=models)
    m = json.loads((tmp_path / "metrics.json").read_text())
    assert tuple(m) == METRIC_KEYS
    assert m["objects"] == 3
    # measured at d28f7d8: all 3 placed, stable and correct (at 91b6aaa 2: the small bottle slipped);
    # on an AMD EPYC machine (sessions 16 and 21, at 586592e, 41b9717 and dd313c6) 2: the small
    # bottle is recognised as another model and given up no_grasp. A seed repeats on one machine
    # only (numpy's BLAS kernels move the floats), so the floor is what held on both machines
    assert m["placed"] >= 2 and m["stable"] >= 2 and m["correct"] >= 2, res["extra"]
    assert not res["extra"]["held_at_end"]["hand"] and res["extra"]["held_at_end"]["blackboard"] is None
    assert 0.0 <= m["St"] <= 100.0 and m["sim_seconds"] > 0
    for name in ("report.md", "before.png", "after.png", "events.json"):
        assert (tmp_path / name).stat().st_size > 0
    events = json.loads((tmp_path / "events.json").read_text())
    assert any(e["behaviour"] == "Grasp" and e["to"] == "SUCCESS" for e in events)


@pytest.mark.sim
def test_tidy_is_deterministic(models) -> None:  # type: ignore[no-untyped-def]
    a = run_tidy("tidy-mini", seed=1, out=None, quiet=True, models=models, max_ticks=150)
    b = run_tidy("tidy-mini", seed=1, out=None, quiet=True, models=models, max_ticks=150)
    assert a["extra"]["ticks"] == 150  # the cap was reached: the comparison covers 150 ticks of skills
    assert _events_key(a["events"]) == _events_key(b["events"])
    assert [t["final_xyz"] for t in a["metrics"]["per_object"]] == [t["final_xyz"] for t in b["metrics"]["per_object"]]


@pytest.mark.sim
@pytest.mark.slow
def test_tidy_paper_scene_office_1(tmp_path: Path) -> None:
    res = run_tidy("office-1", seed=0, out=tmp_path, quiet=True)
    m = res["metrics"]
    assert m["objects"] == 29 and m["placed"] >= 1
    assert not res["extra"]["held_at_end"]["hand"]
