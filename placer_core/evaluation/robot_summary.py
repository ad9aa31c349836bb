"""The robotic experiment's figures from its trial outcomes, beside the paper's (pure).

See :mod:`placer_core.evaluation.robot` for what each figure means; kept apart from the scorers'
training so that a change here does not retrain them (their cache key hashes that module).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

#: The paper's Table "online_results": (models, scenario) -> metric -> 10 task values then the average.
PAPER: dict[tuple[str, str], dict[str, list[float | None]]] = {
    ("with", "SESO"): {"R0": [1.0] * 11, "P_s": [100, 100, 100, 100, 100, 100, 80, 100, 100, 100, 98],
                       "P_p": [100, 100, 100, 100, 100, 100, 80, 100, 100, 100, 98]},
    ("with", "NENO"): {"R0": [1.8, 2.2, 1.0, 2.4, 1.4, 1.0, 1.2, 3.4, 3.0, 1.8, 1.9],
                       "P_s": [100, 100, 100, 80, 100, 80, 100, 100, 100, 100, 96],
                       "P_p": [100, 100, 100, 60, 100, 80, 100, 80, 100, 100, 92]},
    ("without", "SESO"): {"R0": [None] * 11, "P_s": [100, 80, 100, 80, 100, 100, 80, 100, 100, 100, 94],
                          "P_p": [100, 80, 100, 80, 80, 100, 80, 100, 100, 100, 92]},
    ("without", "NENO"): {"R0": [None] * 11, "P_s": [80, 60, 100, 80, 80, 100, 70, 70, 100, 80, 82],
                          "P_p": [80, 60, 100, 60, 70, 80, 60, 50, 80, 80, 72]},
}


def summarise_trials(trials: Sequence[dict[str, Any]], tasks: Sequence[tuple[str, str]]) -> dict[str, Any]:
    """The robot.json contract from trial outcomes (module docstring).

    Returns:
        {"tasks": [{"object", "area", "scenario", "models", "trials", "R0", "P_s", "P_p",
        "P_p_settled", "failures", "executed_rank"}], "average": {"<models>/<scenario>": {"R0", "P_s",
        "P_p", "P_p_settled", "trials", "failures"}}}; percentages in 0..100.
    """
    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for t in trials:
        groups.setdefault((t["object"], t["area"], t["scenario"], t["models"]), []).append(t)
    conds = sorted({(k[3], k[2]) for k in groups}, key=lambda c: (c[0] != "with", c[1] != "SESO"))
    rows: list[dict[str, Any]] = []
    for models, scen in conds:
        for obj, area in tasks:
            ts = groups.get((obj, area, scen, models), [])
            if not ts:
                continue
            r0 = [t["R0"] for t in ts if t.get("R0") is not None]
            ex = [t["executed_rank"] for t in ts if t.get("executed_rank") is not None]
            fails: dict[str, int] = {}
            for t in ts:
                if t.get("failure"):
                    key = f"{t['stage']}:{t['failure']}"
                    fails[key] = fails.get(key, 0) + 1
                elif not t["stable"]:
                    fails[f"ground_truth:{t.get('stability_reason')}"] = fails.get(
                        f"ground_truth:{t.get('stability_reason')}", 0) + 1
                elif not t["preferred"]:
                    fails["ground_truth:not_preferred"] = fails.get("ground_truth:not_preferred", 0) + 1
            rows.append({"object": obj, "area": area, "scenario": scen, "models": models, "trials": len(ts),
                         "R0": float(np.mean(r0)) if (r0 and models == "with") else None,
                         "P_s": 100.0 * float(np.mean([t["stable"] for t in ts])),
                         "P_p": 100.0 * float(np.mean([t["preferred"] for t in ts])),
                         "P_p_settled": 100.0 * float(np.mean([t.get("preferred_settled", t["preferred"])
                                                               for t in ts])),
                         "executed_rank": float(np.mean(ex)) if ex else None,
                         "failures": dict(sorted(fails.items()))})
    average: dict[str, Any] = {}
    for models, scen in conds:
        sel = [r for r in rows if r["models"] == models and r["scenario"] == scen]
        r0 = [r["R0"] for r in sel if r["R0"] is not None]
        fails = {}
        for r in sel:
            for k, v in r["failures"].items():
                fails[k] = fails.get(k, 0) + v
        average[f"{models}/{scen}"] = {"models": models, "scenario": scen, "tasks": len(sel),
                                       "trials": int(sum(r["trials"] for r in sel)),
                                       "R0": float(np.mean(r0)) if r0 else None,
                                       "P_s": float(np.mean([r["P_s"] for r in sel])),
                                       "P_p": float(np.mean([r["P_p"] for r in sel])),
                                       "P_p_settled": float(np.mean([r["P_p_settled"] for r in sel])),
                                       "failures": dict(sorted(fails.items()))}
    return {"tasks": rows, "average": average}


__all__ = ["PAPER", "summarise_trials"]
