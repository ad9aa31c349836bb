"""Reachability on an SE(2) lattice: which base poses connect to the robot's through free space."""

from __future__ import annotations

import numpy as np

from placer_core.shapes import Shape, box
from skills.navigation import FootprintMap, plan_se2
from skills.navigation.connectivity import Reachable, _labels_wrapped
from skills.navigation.planner import PlannerConfig

BOUNDS = np.array([[-2.5, -2.0], [2.5, 2.0]])


def _split_room(gap: float) -> FootprintMap:
    """A wall across x = 0 from wall to wall, but for a gap of ``gap`` m at y in [0.6, 0.6 + gap]."""
    lo, hi = BOUNDS[0, 1], BOUNDS[1, 1]
    g0, g1 = 0.6, 0.6 + gap
    wall = Shape((box((0.1, g0 - lo, 1.0), at=(0.0, (lo + g0) / 2, 0.5)),
                  box((0.1, hi - g1, 1.0), at=(0.0, (g1 + hi) / 2, 0.5))))
    return FootprintMap.from_geometry([(wall, np.eye(4))], BOUNDS)


def test_free_at_heading_is_is_free_for_many_positions() -> None:
    fm = _split_room(0.5)
    rng = np.random.default_rng(3)
    P = rng.uniform(BOUNDS[0] - 0.1, BOUNDS[1] + 0.1, size=(600, 2))
    for yaw, extra in ((0.0, 0.0), (0.9, 0.015), (-2.3, 0.05)):
        got = fm.free_at_heading(P, yaw, extra)
        want = np.array([fm.is_free((x, y, yaw), extra) for x, y in P])
        assert np.array_equal(got, want)
        assert 0 < got.sum() < len(P)


def test_a_gap_narrower_than_the_base_cuts_the_room_in_two() -> None:
    start = (-1.5, -1.0, 0.0)
    far, near = (1.5, -1.0, 0.0), (-1.0, 1.2, 1.0)
    narrow = Reachable(_split_room(0.5), start)     # the base is 0.55 m wide, with 5 cm margins
    assert narrow.start_found
    assert narrow.contains(near) and not narrow.contains(far)
    assert 0.3 < narrow.fraction() < 0.7
    # the planner agrees: no path through the narrow gap, one through a wide one
    budget = PlannerConfig(max_checks=3000)
    assert not plan_se2(_split_room(0.5), np.array(start), np.array(far), budget).ok
    wide = Reachable(_split_room(1.0), start)
    assert wide.contains(far) and wide.fraction() > 0.99
    # OMPL's random stream is process-wide, so the draw depends on the tests run before this one
    # in the worker: with 3000 checks 14 of 20 draws found the path through the wide gap, with
    # 10000 and 30000 all 20
    assert plan_se2(_split_room(1.0), np.array(start), np.array(far), PlannerConfig(max_checks=30000)).ok


def test_a_corridor_admits_the_base_lengthwise_only() -> None:
    # a corridor 0.8 m wide along +x from an open half-room, walled off from the rest: the base
    # (0.55 m wide, 0.65 m long, 5 cm margins) enters it lengthwise after turning from where it
    # stands; a half turn is the same footprint (headings span half a turn)
    t = 0.1
    walls = Shape((box((2.5, t, 1.0), at=(1.25, 0.45, 0.5)), box((2.5, t, 1.0), at=(1.25, -0.45, 0.5)),
                   box((t, 1.5, 1.0), at=(0.0, 1.25, 0.5)), box((t, 1.5, 1.0), at=(0.0, -1.25, 0.5))))
    fm = FootprintMap.from_geometry([(walls, np.eye(4))], BOUNDS)
    r = Reachable(fm, (-1.5, 0.0, np.pi / 2))
    assert r.start_found
    assert r.contains((1.8, 0.0, 0.0)) and r.contains((1.8, 0.0, np.pi)) and r.contains((1.8, 0.0, -np.pi))
    assert not r.contains((1.8, 0.0, np.pi / 2))     # crosswise it does not fit
    assert not r.contains((1.5, 1.3, 0.0)) and not r.contains((1.5, -1.3, 0.0))   # walled off
    # the place, any heading: the corridor crosswise is a reachable place, the walled-off rooms not
    assert r.place_reachable((1.8, 0.0, np.pi / 2))
    assert not r.place_reachable((1.5, 1.3, 0.0)) and not r.place_reachable((1.5, -1.3, 0.0))


def test_labels_join_across_the_heading_wrap() -> None:
    free = np.zeros((3, 3, 4), dtype=bool)
    free[0, 0, 0] = free[0, 0, 3] = True     # the same cell, the first and the last heading
    free[2, 2, 1] = True
    labels = _labels_wrapped(free)
    assert labels[0, 0, 0] == labels[0, 0, 3] > 0
    assert labels[2, 2, 1] > 0 and labels[2, 2, 1] != labels[0, 0, 0]


def test_a_start_off_the_free_lattice_filters_nothing() -> None:
    fm = _split_room(0.5)
    r = Reachable(fm, (0.0, -1.0, 0.0))            # standing in the wall
    assert not r.start_found
    assert r.contains((1.5, -1.0, 0.0)) and r.contains((-1.5, -1.0, 0.0)) and r.fraction() == 1.0
