"""The CLI JSON that other tools read (shape of `polar world list` and `polar bench stability`)."""

import json

import pytest
from typer.testing import CliRunner

from executive.cli.main import _register, app

_register()
runner = CliRunner()


def test_world_list_json_contract():
    r = runner.invoke(app, ["world", "list", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert set(d) >= {"objects", "areas", "scenes"}
    assert len(d["objects"]) >= 106 and all({"id", "category"} <= set(o) for o in d["objects"])
    assert len(d["areas"]) >= 40 and all({"id", "type"} <= set(a) for a in d["areas"])
    scenes = {s["id"]: (s["n_areas"], s["n_objects"]) for s in d["scenes"]}
    assert scenes["office-1"] == (7, 29) and scenes["office-2"] == (4, 29) and scenes["office-3"] == (5, 29)
    assert scenes["apt-1"] == (13, 51) and scenes["apt-2"] == (8, 50)
    cats = {o["category"] for o in d["objects"] if o["category"]}
    assert len(cats) == 16


@pytest.mark.sim
def test_bench_stability_json_contract():
    r = runner.invoke(app, ["bench", "stability", "--n", "40", "--jobs", "1", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout[r.stdout.index("{"):])
    assert d["tests"] == 40 and d["seconds"] > 0 and d["tests_per_s"] > 0
    assert 0.0 < d["stable_fraction"] < 1.0


@pytest.mark.sim
def test_bench_grasp_json_contract_and_a_mug_is_lifted(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "grasp.json"
    r = runner.invoke(app, ["bench", "grasp", "--objects", "mug-01", "--modes", "model,box", "--jobs", "1",
                            "--json", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert {"summary", "trials", "approach", "wall_seconds"} <= set(d)
    assert set(d["summary"]) == {"model", "box"}
    for mode, s in d["summary"].items():
        assert {"trials", "lifted", "lifted_rate", "per_category", "reasons", "median_sim_s"} <= set(s), mode
        assert s["trials"] == 1 and s["per_category"]["mug"]["trials"] == 1
    row = next(t for t in d["trials"] if t["mode"] == "model")
    assert row["navigate"] == "ok" and 0.4 < row["object_distance_m"] < 0.9
    assert row["lifted"] and row["reason"] == "ok", row   # the known mug, from the chosen base pose
