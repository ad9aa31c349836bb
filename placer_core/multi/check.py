"""Check a solved strategy's placements in a rigid-body test and re-solve without the failures.

The paper's protocol for known objects ("check the top-scored placements in the rigid-body
simulator before executing and take the next one until one passes"), applied to the joint
strategy: the chosen placement of every object is tested, bottom of every pile first, by an
injected ``check`` (placer_core knows no simulator: the caller passes one that simulates the
object's model at the planned pose on its area, with its planned pile below it); each failing
variable is banned (its weight set below the virtual "unplaced" area's, so the solver never
takes it again) and the ILP is solved again, until every chosen placement passes or
``max_rounds`` solves have been made (16: office-1's 29 objects still had 2 failing after 8).

A stacking variable is tested with the pile that the current solution puts below it; once it
fails it stays banned even if a later solution would move its base (conservative: the ILP has
other candidates, and a re-test per base pose would cost a simulation per solve).

Placements that pass alone can still fail together: the conflict constraints keep area
placements apart pairwise, but a stacked object's footprint is never tested against its
base's neighbours (measured on apt-1: 13 objects that passed alone moved when the whole room
was simulated, most on its crowded counter).  An optional ``joint`` check simulates every
chosen placement at once; each object that does not stay has its variable banned, and the ILP
is solved again (at most ``joint_rounds`` times), each new choice being tested alone first.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import numpy as np

from placer_core.geometry import FloatArray, invert_transform
from placer_core.multi.build import UNPLACED_WEIGHT, MultiPlan, assemble, solve_instance
from placer_core.multi.problem import MultiConfig

__all__ = ["PlacementCheck", "JointCheck", "BANNED_WEIGHT", "refine_by_check"]

PlacementCheck = Callable[[int, FloatArray, int, Sequence[tuple[int, FloatArray]]], bool]
"""``check(object index, world2obj (4, 4), bottom area index, pile below: [(object index,
world2obj)], bottom first) -> True`` when the placement passes the rigid-body test."""

JointCheck = Callable[[Sequence[tuple[int, FloatArray, int, int | None]]], set[int]]
"""``joint([(object index, world2obj (4, 4), bottom area index, object index directly below or
None), ...] bottom of every pile first) -> the objects that did not stay`` when all of them are
simulated together."""

BANNED_WEIGHT = 20.0 * UNPLACED_WEIGHT
"""Weight of a variable that failed its check: below leaving the object unplaced."""


def _next_variables(mp: MultiPlan, i: int, banned: set[int], n: int
                    ) -> list[tuple[int, FloatArray, int, list[int]]]:
    """Object ``i``'s best ``n`` variables not banned that can be tested in ``mp``'s solution.

    Area variables (the virtual area excluded) and stacking variables on an object that ``mp``
    places in the configuration the variable was built for (its world pose follows from its
    base's, as :func:`placer_core.multi.build.decode` computes it; measured on office-1 and
    apt-2: with area variables only, a stacked object that failed came back stacked on the same
    base every round, one variable banned per solve, until the rounds ran out).

    Returns:
        ``(variable, world2obj (4, 4), bottom area index, pile below bottom first)``, best weight
        first.
    """
    inst, geom = mp.instance, mp.geometry
    chosen_cfg = {p.object: p.config for p in mp.assignment.placements if p is not None}
    vs = np.flatnonzero((inst.obj == i) & (inst.on_object | (inst.base != geom.unplaced_area)))
    vs = vs[np.argsort(-inst.score[vs], kind="stable")]
    out: list[tuple[int, FloatArray, int, list[int]]] = []
    for v in (int(v) for v in vs):
        if len(out) >= n:
            break
        if v in banned:
            continue
        if not inst.on_object[v]:
            out.append((v, geom.pose[v], int(inst.base[v]), []))
            continue
        j, t = int(inst.base[v]), int(inst.base_config[v])
        if j == i or j not in mp.world2obj or chosen_cfg.get(j) != t:
            continue
        pile, area = _pile_below(mp, j)
        if i in pile:
            continue  # the variable would put i under itself
        if inst.pile_ok is not None and not inst.pile_ok[i, area]:
            continue  # the pile rule forbids it: testing it would waste a simulation
        world2obj = mp.world2obj[j] @ invert_transform(geom.base_local[(j, t)]) @ geom.pose[v]
        out.append((v, world2obj, area, [*pile, j]))
    return out


def refine_by_check(mp: MultiPlan, check: PlacementCheck, config: MultiConfig | None = None,
                    max_rounds: int = 16, probe: int = 4, joint: JointCheck | None = None,
                    joint_rounds: int = 6) -> MultiPlan:
    """Test the plan's placements with ``check`` and re-solve without the failures (module docstring).

    Args:
        mp: a solved plan (:func:`placer_core.multi.plan`).
        check: the rigid-body test of one placement.
        config: solver settings (``solver``, ``time_limit``).
        max_rounds: at most this many solves after the first.
        probe: when an object's chosen placement fails, up to this many of its other
            placements (on areas, or on objects placed as their variables assume) are tested at
            once, best weight first, until one passes ("take the next one until one passes"), so
            one solve can ban several failures of the same object.
        joint: the rigid-body test of all the chosen placements together (None: none), run
            once every chosen placement passes alone.
        joint_rounds: at most this many solves after a joint failure.

    Returns:
        A new plan on the same variables; ``stats["check"]`` holds ``rounds`` (re-solves made),
        ``tested`` (placements simulated), ``banned`` (variables that failed), ``failing``
        (objects whose final placement failed its test, when the rounds ran out), with a
        ``joint`` check ``joint_rounds`` (re-solves after a joint failure), ``joint_tests`` and
        ``joint_failing`` (objects that did not stay in the last joint test); and the solver's
        figures of the last solve.
    """
    cfg = config or MultiConfig()
    inst, geom = mp.instance, mp.geometry
    score = inst.score.copy()
    tested: dict[tuple[int, ...], bool] = {}
    banned: set[int] = set()
    cur = mp
    rounds = jrounds = jtests = 0
    jfailing: list[int] = []

    def resolve() -> MultiPlan:
        nonlocal inst
        inst = dataclasses.replace(inst, score=score.copy())
        assignment, solve_stats = solve_instance(inst, cfg)
        return assemble(inst, geom, assignment, mp.stats | solve_stats)

    while True:
        chosen = {p.object: p.variable for p in cur.assignment.placements if p is not None}
        failing = []
        for i in cur.order:
            pile, b = _pile_below(cur, i)
            key = (chosen[i], *[chosen[r] for r in pile])
            if key not in tested:
                tested[key] = bool(check(i, cur.world2obj[i], b, [(r, cur.world2obj[r]) for r in pile]))
            if not tested[key]:
                failing.append(i)
        if not failing and joint is not None:
            # the last plan is tested too (its failures reported) when no re-solve is left
            jtests += 1
            jfailing = sorted(joint(_joint_placements(cur)))
            if jfailing and jrounds < joint_rounds:
                for i in jfailing:
                    banned.add(chosen[i])
                    score[chosen[i]] = BANNED_WEIGHT
                jrounds += 1
                cur = resolve()
                continue
        if not failing or rounds >= max_rounds:
            break
        for i in failing:
            banned.add(chosen[i])
            score[chosen[i]] = BANNED_WEIGHT
            for v, world2obj, area, pile in _next_variables(cur, i, banned, probe):
                key = (v, *[chosen[r] for r in pile])
                if key not in tested:
                    tested[key] = bool(check(i, world2obj, area, [(r, cur.world2obj[r]) for r in pile]))
                if tested[key]:
                    break
                banned.add(v)
                score[v] = BANNED_WEIGHT
        rounds += 1
        cur = resolve()
    check_stats = {"rounds": rounds, "tested": len(tested), "banned": len(banned), "failing": failing,
                   "passed": int(sum(tested.values()))}
    if joint is not None:
        check_stats |= {"joint_rounds": jrounds, "joint_tests": jtests, "joint_failing": jfailing}
    return dataclasses.replace(cur, stats=cur.stats | {"check": check_stats})


def _pile_below(mp: MultiPlan, i: int) -> tuple[list[int], int]:
    """The objects under object ``i`` in ``mp``, bottom first, and the area index at the bottom."""
    pile: list[int] = []
    kind, b = mp.base[i]
    while kind == "object":
        pile.append(b)
        kind, b = mp.base[b]
    pile.reverse()
    return pile, b


def _joint_placements(mp: MultiPlan) -> list[tuple[int, FloatArray, int, int | None]]:
    """Every placed object of ``mp`` as the joint check takes it, bottom of every pile first."""
    out = []
    for i in mp.order:
        pile, area = _pile_below(mp, i)
        out.append((i, mp.world2obj[i], area, pile[-1] if pile else None))
    return out
