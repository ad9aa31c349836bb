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
