"""Thin objects lying on the floor are found by their colour where the floor band hides their shape.

Hand-built clouds with known answers for :mod:`skills.perception.floor_colour`, then a
synthetic room (raycast, Kinect noise) with a 1 cm pen 1.9 m from the sensor: inside the floor
band there, so the segmentation finds it only with the points' colours, and a pen of the
floor's own colour stays floor. The foot of a wall, of another colour than the floor, is not
an object either.
"""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import rot_z, transform_from
from placer_core.shapes import box
from skills.perception.floor_colour import FloorColourConfig, floor_colour_clusters, floor_colour_outliers
from skills.perception.segmentation import object_recall, segment_scene
from skills.perception.synthetic import _shape_mesh, look_at, synthetic_room

PEN, HIDDEN_PEN = 40, 41
FLOOR_RGB = np.array([0.6, 0.6, 0.55])


def _floor(n: int, rng: np.random.Generator, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
    P = np.column_stack([rng.uniform(lo, hi, n), rng.uniform(lo, hi, n), rng.normal(0.0, 0.002, n)])
    return P


def test_outliers_are_the_odd_coloured_points_of_the_band() -> None:
    rng = np.random.default_rng(0)
    P = _floor(4000, rng)
    C = np.tile(FLOOR_RGB, (len(P), 1))
    odd = np.hypot(P[:, 0] - 0.3, P[:, 1] + 0.2) < 0.05          # a 10 cm patch of red
    C[odd] = (0.8, 0.1, 0.1)
    high = rng.random(len(P)) < 0.1                                 # out of the band: never floor
    C[high] = (0.1, 0.1, 0.9)
    out = floor_colour_outliers(P, C, ~high)
    assert np.array_equal(out, odd & ~high)


def test_the_reference_is_each_cells_own_floor_colour() -> None:
    rng = np.random.default_rng(1)
    P = _floor(8000, rng, 0.0, 2.0)
    C = np.tile(FLOOR_RGB, (len(P), 1))
    C[P[:, 0] > 1.0] = (0.4, 0.4, 0.35)     # the floor darker on one side (lighting): not an object
    assert not floor_colour_outliers(P, C, np.ones(len(P), bool), FloorColourConfig(cell=0.5)).any()
    # one colour for the whole floor would call half of it odd
    whole = floor_colour_outliers(P, C, np.ones(len(P), bool), FloorColourConfig(cell=10.0))
    assert 0.3 < whole.mean() < 0.7


def test_clusters_split_apart_objects_and_drop_specks() -> None:
    rng = np.random.default_rng(2)
    P = _floor(200000, rng)
    C = np.tile(FLOOR_RGB, (len(P), 1))
    a = np.hypot(P[:, 0] + 0.5, P[:, 1]) < 0.04
    b = (np.abs(P[:, 0] - 0.4) < 0.07) & (np.abs(P[:, 1] - 0.3) < 0.006)   # a pen, 14 x 1.2 cm
    speck = np.flatnonzero(~a & ~b)[:5]
    C[a], C[b], C[speck] = (0.9, 0.1, 0.1), (0.1, 0.1, 0.8), (0.0, 0.0, 0.0)
    found = floor_colour_clusters(P, C, np.ones(len(P), bool))
    assert sorted(len(c) for c in found) == sorted([int(a.sum()), int(b.sum())])
    assert {frozenset(c.tolist()) for c in found} == {frozenset(np.flatnonzero(a).tolist()),
                                                        frozenset(np.flatnonzero(b).tolist())}


def test_tol_zero_turns_it_off_and_bad_colours_are_refused() -> None:
    rng = np.random.default_rng(3)
    P = _floor(500, rng)
    C = rng.random((len(P), 3))
    assert not floor_colour_outliers(P, C, np.ones(len(P), bool), FloorColourConfig(tol=0.0)).any()
    with pytest.raises(ValueError, match=r"\(500, 3\)"):
        floor_colour_outliers(P, C[:10], np.ones(len(P), bool))
    with pytest.raises(ValueError, match="RGB in"):
        floor_colour_outliers(P, C * 255, np.ones(len(P), bool))
    with pytest.raises(ValueError, match="in_band"):
        floor_colour_outliers(P, C, np.ones(3, bool))


@pytest.fixture(scope="module")
def pen_view() -> tuple:
    room = synthetic_room()
    pen = [box((0.14, 0.01, 0.01), at=(0, 0, 0.005))]
    room.scene.add(_shape_mesh(pen, transform_from(rot_z(0.4), (0.4, -0.2, 0.0))), PEN, (0.15, 0.15, 0.7))
    room.scene.add(_shape_mesh(pen, transform_from(rot_z(-0.3), (0.1, 0.3, 0.0))), HIDDEN_PEN,
                   tuple(FLOOR_RGB))
    kinds = {**room.kinds, PEN: "object", HIDDEN_PEN: "object"}
    eye = np.array([-0.9, -1.3, 1.3])
    v = room.scene.render(look_at(eye, (0.2, 0.0, 0.0)), np.random.default_rng(5))
    return v, kinds, eye


def test_a_thin_pen_is_found_by_colour_and_not_by_shape(pen_view: tuple) -> None:
    v, kinds, eye = pen_view
    assert np.sum(v.labels == PEN) > 50 and np.linalg.norm(eye - (0.4, -0.2, 0.0)) > 1.8
    shape = segment_scene(v.points_world, origin=eye)
    seg = segment_scene(v.points_world, origin=eye, colors=v.colors)
    shape_only, with_colour = object_recall(shape, v.labels, kinds), object_recall(seg, v.labels, kinds)
    assert not shape_only[PEN] and with_colour[PEN]
    assert not with_colour[HIDDEN_PEN]     # the floor's own colour: only its shape could tell
    # the colours added the pen and nothing else (the objects found by shape are all still there)
    old = [o.centroid for o in shape.objects]
    new = [o for o in seg.objects if min(np.linalg.norm(o.centroid - c) for c in old) > 0.02]
    assert len(seg.objects) == len(shape.objects) + 1 and len(new) == 1
    assert np.mean(v.labels[new[0].indices] == PEN) > 0.9
