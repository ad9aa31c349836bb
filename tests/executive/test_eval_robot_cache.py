"""`polar eval robot` reuses trained scorers only for the same data and the same training."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import executive.cli.eval_robot as er


def test_scorer_cache_key_follows_the_neno_choice(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def key_with(params: dict) -> str:
        (tmp_path / "single.json").write_text(json.dumps({"chosen": {"neno_shared": {"params": params}}}))
        return er._training_key()

    monkeypatch.setattr(er, "_RESULTS", tmp_path)
    a = key_with({"C": 0.1, "lambda_s": 0.1, "lambda_b": 0.5, "target": "y"})
    assert len(a) == 16 and int(a, 16) >= 0
    assert key_with({"C": 0.1, "lambda_s": 0.1, "lambda_b": 0.5, "target": "y"}) == a
    assert key_with({"C": 0.1, "lambda_s": 0.1, "lambda_b": 0.5, "target": "stable"}) != a
    (tmp_path / "single.json").unlink()
    assert er._training_key() not in (a,)


def test_each_models_condition_gets_scorers_trained_on_its_own_clouds(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """"without" models: the scorer comes from the partial-cloud features (raw=True), "with": the models'."""
    from dataclasses import dataclass  # noqa: PLC0415

    import executive.cli.robot_trials as rt  # noqa: PLC0415

    @dataclass
    class FakePair:
        object: str
        area: str
        raw: bool

    monkeypatch.setattr(er, "_pair_data", lambda data_dir, n_raw, seed, jobs, raw=False:
                        ([FakePair("plate", "flat", raw)], str(tmp_path / ("raw" if raw else "models"))))
    (tmp_path / "raw").mkdir()
    (tmp_path / "models").mkdir()
    monkeypatch.setattr(er, "_seso_job", lambda job: ("scorer", "raw" if job[0].raw else "models"))
    seen: list[tuple[str, object]] = []

    def fake_trial(job: rt.TrialJob) -> dict:
        seen.append((job.models, job.scorer))
        return {"object": job.object_id, "area": job.area_id, "scenario": job.scenario, "models": job.models,
                "seed": job.seed, "stable": True, "preferred": True, "R0": None, "executed_rank": 1,
                "failure": None, "stage": None, "stability_reason": "stable"}

    monkeypatch.setattr(rt, "run_trial", fake_trial)
    er.robot(json_out=tmp_path / "r.json", trials=1, quick=False, seed=0, jobs=1, data_dir=None, n_raw=10,
             scenarios="SESO", models="with,without", tasks="plate/flat", md_path=None, resume=False, candidates=0,
             grasp_candidates=-1, time_budget=0.0)
    assert sorted(seen) == [("with", ("scorer", "models")), ("without", ("scorer", "raw"))]
    # each condition's scorers are cached in its own data folder
    assert len(list((tmp_path / "raw").glob("robot_scorers_0_without_*.pkl"))) == 1
    assert len(list((tmp_path / "models").glob("robot_scorers_0_with_*.pkl"))) == 1
    assert json.loads((tmp_path / "r.json").read_text())["average"]["without/SESO"]["P_s"] == 100.0
