"""The put-back's geometry: where it may put the held object down (pure geometry, no simulator)."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from placer_core.collision import shapes_collide
from placer_core.shapes import Shape, box
from skills.put_back import clear_of_origin, resting_on_floor

BOX = Shape((box((0.12, 0.08, 0.06)),))
BOOK = Shape((box((0.20, 0.15, 0.02)),))


def _at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _robot(world2base: np.ndarray, base2hand: np.ndarray, hand: Any = None) -> Any:
    """A robot that holds something: odometry ``world2base``, forward kinematics ``base2hand``, ``hand.state()``."""
    return SimpleNamespace(arm=SimpleNamespace(fk=lambda: base2hand, joint_positions=lambda: np.zeros(7)),
                           base=SimpleNamespace(odometry=lambda: world2base),
                           hand=SimpleNamespace(grasped=lambda: True, state=lambda: hand))


def test_the_pick_pose_ignores_what_the_object_rested_on_but_keeps_its_neighbours() -> None:
    origin = _at(1.2, -0.3, 0.02 + 0.03)           # the box on a book on the floor
    under = (BOOK, _at(1.22, -0.28, 0.015))         # the book it rested on, believed 5 mm too high
    beside = (BOX, _at(1.2, -0.16, 0.03))          # a neighbour 6 cm away
    far = (BOX, _at(0.5, 0.5, 0.03))
    kept = clear_of_origin([under, beside, far], BOX, origin)
    assert [T[:3, 3].tolist() for _, T in kept] == [beside[1][:3, 3].tolist(), far[1][:3, 3].tolist()]
    assert shapes_collide(BOX, origin, *under) and not shapes_collide(BOX, origin, *beside)


def test_resting_on_floor_keeps_the_rotation_and_touches_z0() -> None:
    R = np.eye(4)
    R[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    T = resting_on_floor(BOX, R, (0.4, -0.2), gap=0.004)
    np.testing.assert_allclose(T[:3, :3], R[:3, :3])
    np.testing.assert_allclose(T[:3, 3], [0.4, -0.2, 0.034], atol=1e-9)


def test_floor_spots_turn_the_object_so_a_top_down_hand_meets_it_along_then_across_the_line_from_the_base(
) -> None:
    from skills.goals import PutBackGoal  # noqa: PLC0415
    from skills.put_back import FLOOR_SPOTS, PutBackSkill  # noqa: PLC0415

    # a bottle held lying, gripped from above: hand z down, hand x 40 deg off the object's x
    a = np.radians(40.0)
    obj2hand = np.eye(4)
    obj2hand[:3, :3] = np.array([[np.cos(a), np.sin(a), 0.0], [np.sin(a), -np.cos(a), 0.0], [0.0, 0.0, -1.0]])
    obj2hand[:3, 3] = (0.0, 0.0, 0.12)
    world2base = np.eye(4)
    world2base[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]   # the base faces world +y
    world2base[:2, 3] = (1.0, 2.0)
    origin = _at(3.0, 0.0, 0.03)   # picked far away, lying along the world's x

    # the hand above the base, holding the object as gripped
    base2hand = np.linalg.inv(world2base) @ _at(1.0, 2.3, 1.0) @ np.diag([1.0, -1.0, -1.0, 1.0])
    world2hand = world2base @ base2hand
    held = world2hand @ np.linalg.inv(obj2hand)   # the believed object pose in the hand now
    sk = PutBackSkill(_robot(world2base, base2hand), None, None, lambda o: BOX, lambda o: held)  # type: ignore[arg-type]
    sk.start(PutBackGoal("b", world2obj_origin=origin))
    targets = sk._targets
    n = len(FLOOR_SPOTS)
    assert [w for w, _ in targets] == ["origin"] + ["floor"] * (3 * n)
    for _, pl in targets[1:n + 1]:   # first the picked yaw, as before
        np.testing.assert_allclose(pl.world2obj[:3, :3], origin[:3, :3], atol=1e-12)
    for k, (_, pl) in enumerate(targets[n + 1:]):
        W = pl.world2obj
        hand = W @ obj2hand
        assert hand[:3, 2] @ [0.0, 0.0, -1.0] > 0.999            # still a top-down hand
        assert W[:3, 2] @ origin[:3, 2] > 0.999                   # resting the same way up
        line = W[:2, 3] - world2base[:2, 3]
        line /= np.linalg.norm(line)
        along = abs(float(hand[:2, 0] @ line))
        assert along > 0.999 if k < len(FLOOR_SPOTS) else along < 1e-6, (pl.id, along)


def test_a_target_is_raised_so_the_hand_opening_there_stays_above_the_objects_bottom() -> None:
    # a box held from above, its top 2 cm into the palm's reach: put back where it was picked
    # (on the floor) the hand, closed and as it opens, would reach below the box's bottom and
    # into the floor; the target is raised until the hand's lowest point is 5 mm above the
    # bottom. Held by its top only (the hand 10 cm higher) nothing is raised
    from placer_core.geometry import transform_points  # noqa: PLC0415
    from skills.goals import PutBackGoal  # noqa: PLC0415
    from skills.place import PlaceConfig  # noqa: PLC0415
    from skills.put_back import PutBackSkill  # noqa: PLC0415
    from worlds.robot.arm_model import ArmModel  # noqa: PLC0415
    from worlds.robot.interface import HandState  # noqa: PLC0415

    model = ArmModel()
    origin = _at(0.7, 0.0, 0.03)
    world2base = np.eye(4)
    fingers = (1.2, 1.2, 1.2)

    def open_and_closed_low(world2hand: np.ndarray) -> float:
        return min(float(transform_points(world2hand @ h2s, np.asarray(sh.mesh().vertices))[:, 2].min())
                   for f in (fingers, (0.0, 0.0, 0.0)) for sh, h2s in model.parts_in_hand(np.zeros(7), f, first_link=7))

    for palm_above_bottom, raised in ((0.10, True), (0.30, False)):
        hand_at_origin = _at(0.7, 0.0, palm_above_bottom) @ np.diag([1.0, -1.0, -1.0, 1.0])   # palm down
        obj2hand = np.linalg.inv(origin) @ hand_at_origin

        lifted = _at(0.0, 0.0, 0.3) @ hand_at_origin   # lifted 30 cm, still held as gripped
        robot = _robot(world2base, lifted, HandState(True, fingers, (True, True, True), True))
        held = world2base @ lifted @ np.linalg.inv(obj2hand)
        placer = SimpleNamespace(arm_model=model, config=PlaceConfig())
        sk = PutBackSkill(robot, None, placer, lambda o: BOX, lambda o, held=held: held,  # type: ignore[arg-type,misc]
                          spots=())
        sk.start(PutBackGoal("b", world2obj_origin=origin))
        (where, pl), = sk._targets
        lift = float(pl.world2obj[2, 3] - origin[2, 3])
        assert where == "origin" and (lift > 0.0) is raised, lift
        if raised:
            low = open_and_closed_low(pl.world2obj @ obj2hand)
            assert low == pytest.approx(0.0 + 0.005, abs=1e-6)   # the box's bottom is at z 0
            assert pl.extra["lifted_m"] == round(lift, 4)
