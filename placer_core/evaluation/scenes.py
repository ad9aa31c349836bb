"""Baselines of the paper's "Placing in Various Scenes" experiment (Table "scenes").

The paper: "baselines where objects were placed vertically, horizontally or according to
configuration priors (e.g., flat surface prefers horizontal placing while dish-racks and holders
prefer vertical placing). As no semantic cues were used in the baselines, placing areas were
chosen randomly."  Here, per object in random order:

1. its area is drawn uniformly at random among the scene's areas (the next random area if the
   first holds no collision-free candidate);
2. among that area's candidates (the same sampler as our method, axis-aligned and random
   orientations alike) that do not overlap (python-fcl) the objects placed so far, one is
   drawn at random among those whose orientation passes the rule: **vert**: the object's
   vertical extent exceeds its largest horizontal extent (from its cloud at the candidate
   pose); **hori**: the opposite; **prior**: horizontal on a flat area, vertical on racks,
   holders and rods (``AreaInput.flat``); if none passes, any non-overlapping candidate.

No stacking (piles would need semantic cues).  Candidates are shared between the three
baselines through ``cache`` (same draws, only the rule differs).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from placer_core.candidates import Candidates
from placer_core.collision import CollisionScene, CollisionShape
from placer_core.geometry import FloatArray
from placer_core.multi.problem import MultiProblem

__all__ = ["BASELINES", "baseline_plan", "is_vertical"]

Baseline = Literal["vert", "hori", "prior"]
BASELINES: tuple[Baseline, ...] = ("vert", "hori", "prior")


def is_vertical(cloud: FloatArray, world2obj: FloatArray) -> bool:
    """The object's vertical extent exceeds its largest horizontal one at this pose."""
    p = cloud @ world2obj[:3, :3].T
    e = np.ptp(p, axis=0)
    return bool(e[2] > max(e[0], e[1]))


def baseline_plan(problem: MultiProblem, kind: Baseline, seed: int = 0, n_raw: int = 120,
                  cache: dict[tuple[int, int], Candidates] | None = None
                  ) -> tuple[dict[int, FloatArray], dict[int, tuple[str, int]]]:
    """A baseline strategy (module docstring).

    Returns:
        (object index -> world2obj, object index -> ("area", area index)); objects with no
        candidate anywhere are absent.
    """
    if kind not in BASELINES:
        raise ValueError(f"placer_core/evaluation/scenes.py: kind must be one of {BASELINES}, got {kind!r}")
    cache = {} if cache is None else cache
    rng = np.random.default_rng(seed)
    n, m = len(problem.objects), len(problem.areas)
    placed = CollisionScene()
    world: dict[int, FloatArray] = {}
    base: dict[int, tuple[str, int]] = {}
    area_rng = np.random.default_rng(seed + 1)  # same random areas for every baseline
    area_order = {i: area_rng.permutation(m) for i in range(n)}
    for i in rng.permutation(n):
        i = int(i)
        obj = problem.objects[i]
        moving = CollisionShape(obj.shape)
        cloud = np.asarray(obj.cloud)
        for a in area_order[i]:
            a = int(a)
            if (i, a) not in cache:
                cache[(i, a)] = problem.sampler(i, a).sample(n_raw, np.random.default_rng(seed + 1000 * i + a))
            cand = cache[(i, a)]
            free = []
            for k in range(len(cand)):
                moving.set_pose(cand.world2obj[k])
                if not placed.collides(moving):
                    free.append(k)
            if not free:
                continue
            want_vertical = kind == "vert" or (kind == "prior" and not problem.areas[a].flat)
            ok = [k for k in free if is_vertical(cloud, cand.world2obj[k]) == want_vertical]
            k = int(rng.choice(ok if ok else free))
            world[i] = cand.world2obj[k]
            base[i] = ("area", a)
            placed.add(obj.shape, world[i])
            break
    return world, base
