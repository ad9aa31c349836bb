"""The segmentation's floor band follows the depth noise: thin objects near the sensor are found.

A synthetic room (raycast, Kinect noise) with a 1.5 cm tall case lying on the floor 1.5 m from
the sensor and a 33 x 21 x 12 cm box turned 40 degrees: with the sensor origin given the case
stands out of the floor band (8 mm there) and is an object; with the old constant 2.5 cm band
it is floor.  Floor noise must not become objects either way.
"""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import rot_z, transform_from
from placer_core.shapes import box
from skills.perception.segmentation import SegmentationConfig, floor_band, object_recall, segment_scene
from skills.perception.synthetic import _shape_mesh, look_at, synthetic_room

CASE, BOX = 30, 31


def _at(x: float, y: float, yaw: float = 0.0) -> np.ndarray:
    return transform_from(rot_z(yaw), (x, y, 0.0))


@pytest.fixture(scope="module")
def floor_view() -> tuple:
    room = synthetic_room()
    room.scene.add(_shape_mesh([box((0.16, 0.09, 0.015), at=(0, 0, 0.0075))], _at(0.0, -0.2, 0.3)), CASE,
                   (0.2, 0.2, 0.25))
    room.scene.add(_shape_mesh([box((0.33, 0.21, 0.12), at=(0, 0, 0.06))], _at(0.7, -0.6, np.radians(40))), BOX,
                   (0.6, 0.5, 0.3))
    kinds = {**room.kinds, CASE: "object", BOX: "object"}
    eye = np.array([-0.3, -0.8, 1.3])
    v = room.scene.render(look_at(eye, (0.2, -0.3, 0.0)), np.random.default_rng(3))
    return v, kinds, eye


def test_floor_band_grows_with_range() -> None:
    cfg = SegmentationConfig()
    P = np.array([[0.5, 0.0, 0.0], [2.0, 0.0, 0.0], [9.0, 0.0, 0.0]])
    band = floor_band(cfg, P, np.zeros(3))
    assert band[0] == pytest.approx(cfg.floor_min_height)
    assert band[1] == pytest.approx(2.0 * cfg.floor_band_per_m)
    assert band[2] == pytest.approx(cfg.floor_height)
    assert np.all(floor_band(cfg, P, None) == cfg.floor_height)


def test_thin_object_found_with_the_sensor_origin_and_lost_without(floor_view: tuple) -> None:
    v, kinds, eye = floor_view
    assert np.sum(v.labels == CASE) > 200   # it is in view, well sampled
    with_origin = object_recall(segment_scene(v.points_world, origin=eye), v.labels, kinds)
    constant = object_recall(segment_scene(v.points_world), v.labels, kinds)
    assert with_origin[CASE] and not constant[CASE]


def test_turned_box_is_an_object_when_the_map_is_known(floor_view: tuple) -> None:
    v, kinds, eye = floor_view
    far = (np.array([5.0, 5.0, 0.0]), np.array([5.5, 5.5, 1.0]))   # a map area elsewhere in the room
    seg = segment_scene(v.points_world, known_areas=[far], origin=eye)
    assert object_recall(seg, v.labels, kinds)[BOX]


def test_floor_noise_is_not_an_object(floor_view: tuple) -> None:
    v, kinds, eye = floor_view
    seg = segment_scene(v.points_world, origin=eye)
    floorish = [o for o in seg.objects if np.mean(v.labels[o.indices] == 0) > 0.5]
    assert floorish == [], [o.centroid.round(2) for o in floorish]
