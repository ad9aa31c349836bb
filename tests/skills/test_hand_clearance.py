"""Grasp-aware placement filtering: hand clearance, turning symmetric objects."""

import numpy as np

from placer_core.geometry import rot_x, rot_z
from placer_core.shapes import Shape, box
from skills.goals import Placement
from skills.motion.hand_clearance import HandClearance, turn_for_grasp
from skills.result import FailureReason
from worlds.robot.interface import HandState

FLOOR = (Shape((box((1.0, 1.0, 0.02), at=(0.0, 0.0, -0.01)),)), np.eye(4))
CLOSED = (0.8, 0.8, 0.8)   # closed on a wide object: the fingertips ~9 cm past the palm


def _palm_down_at(z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])   # hand z (the fingers) pointing down
    T[2, 3] = z
    return T


def test_hand_clearance_blocks_fingers_in_the_surface_and_passes_above_it() -> None:
    hand2obj = np.eye(4)
    hand2obj[2, 3] = 0.08
    hc = HandClearance([FLOOR], hand2obj, CLOSED, preplace=0.1)
    # the closed fingers reach ~9 cm past the palm: a palm 5 cm up puts them into the floor
    assert not hc.clear(_palm_down_at(0.05) @ hand2obj)
    assert hc.clear(_palm_down_at(0.15) @ hand2obj)
    ps = [Placement(f"p{z}", "o", "floor", world2obj=_palm_down_at(z) @ hand2obj) for z in (0.02, 0.2, 0.06, 0.3)]
    ok, bad = hc.split(ps)
    assert [p.id for p in ok] == ["p0.2", "p0.3"] and [p.id for p in bad] == ["p0.02", "p0.06"]
    assert hc.checks > 0


def test_hand_clearance_checks_the_descent_too() -> None:
    """A placement the hand reaches only through an obstacle above it is blocked."""
    hand2obj = np.eye(4)
    hand2obj[2, 3] = 0.08
    shelf = (Shape((box((0.3, 0.3, 0.01), at=(0.0, 0.0, 0.25)),)), np.eye(4))
    W = _palm_down_at(0.2) @ hand2obj
    assert HandClearance([FLOOR], hand2obj, CLOSED, preplace=0.1).clear(W)
    assert not HandClearance([FLOOR, shelf], hand2obj, CLOSED, preplace=0.1).clear(W)


def test_turn_for_grasp_moves_the_grip_of_a_standing_plate_to_its_top() -> None:
    # a plate (axis z_obj) held at its rim, 12 cm out along x_obj; standing on its edge
    obj2hand = np.eye(4)
    obj2hand[:3, :3] = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    obj2hand[:3, 3] = (0.12, 0.0, 0.02)
    W = np.eye(4)
    W[:3, :3] = rot_x(np.pi / 2) @ rot_z(np.radians(-120))   # the grip below the centre
    W[:3, 3] = (0.5, 0.0, 0.62)
    before = (W @ obj2hand)[2, 3]
    T = turn_for_grasp(W, obj2hand, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    after = (T @ obj2hand)[2, 3]
    assert before < 0.6 and after > 0.62 + 0.115     # from below the centre to the top rim
    np.testing.assert_allclose(T[:3, 2], W[:3, 2], atol=1e-9)      # same axis: same plate pose
    np.testing.assert_allclose(T[:3, 3], W[:3, 3], atol=1e-9)


def test_rank_for_grasp_skill_puts_blocked_placements_last() -> None:
    from types import SimpleNamespace  # noqa: PLC0415

    from skills.goals import RankForGraspGoal  # noqa: PLC0415
    from skills.plan import MotionScene  # noqa: PLC0415
    from skills.rank_grasp import RankForGraspSkill  # noqa: PLC0415

    hand2obj = np.eye(4)
    hand2obj[2, 3] = 0.08
    robot = SimpleNamespace(hand=SimpleNamespace(state=lambda: HandState(True, CLOSED, (True,) * 3, True)),
                            base=SimpleNamespace(odometry=lambda: np.eye(4)))
    box_cloud = Shape((box((0.05, 0.05, 0.1)),)).sample_surface(500, np.random.default_rng(0))[0]
    sk = RankForGraspSkill(robot, lambda o: MotionScene([FLOOR], (Shape((box((0.05, 0.05, 0.1)),)), hand2obj)),
                           lambda o: box_cloud)  # type: ignore[arg-type]
    ps = tuple(Placement(f"p{z}", "o", "floor", world2obj=_palm_down_at(z) @ hand2obj) for z in (0.03, 0.2))
    sk.start(RankForGraspGoal("o", ps))
    res = sk.step()
    assert res.ok and [p.id for p in res.data["placements"]["o"]] == ["p0.2", "p0.03"] and res.data["blocked"] == 1
    sk2 = RankForGraspSkill(robot, lambda o: MotionScene([FLOOR], None), lambda o: box_cloud)  # type: ignore[arg-type]
    sk2.start(RankForGraspGoal("o", ps))
    assert sk2.step().reason is not None   # nothing held: a failure, not an exception


def test_rank_for_grasp_fails_when_no_placement_is_clear_and_its_fitter_searches_one_at_a_time() -> None:
    from types import SimpleNamespace  # noqa: PLC0415

    from skills.goals import RankForGraspGoal  # noqa: PLC0415
    from skills.plan import MotionScene  # noqa: PLC0415
    from skills.rank_grasp import RankForGraspSkill  # noqa: PLC0415

    hand2obj = np.eye(4)
    hand2obj[2, 3] = 0.08
    robot = SimpleNamespace(hand=SimpleNamespace(state=lambda: HandState(True, CLOSED, (True,) * 3, True)),
                            base=SimpleNamespace(odometry=lambda: np.eye(4)))
    shape = Shape((box((0.05, 0.05, 0.1)),))
    cloud = shape.sample_surface(500, np.random.default_rng(0))[0]
    held = {"o": MotionScene([FLOOR], (shape, hand2obj)), "free": MotionScene([FLOOR], None)}
    sk = RankForGraspSkill(robot, held.__getitem__, lambda o: cloud)  # type: ignore[arg-type]
    low = Placement("low", "o", "floor", world2obj=_palm_down_at(0.03) @ hand2obj)  # fingers in the floor
    sk.start(RankForGraspGoal("o", (low,)))
    res = sk.step()
    assert res.reason is FailureReason.NO_PLACEMENT and res.data["blocked"] == 1
    fit = sk.fitter("o")
    assert fit is not None and sk.fitter("free") is None  # only a held object has a fitter
    assert fit(_palm_down_at(0.03) @ hand2obj) is None
    W = fit(_palm_down_at(0.2) @ hand2obj)
    assert W is not None and np.allclose(W[:3, 3], (_palm_down_at(0.2) @ hand2obj)[:3, 3], atol=1e-6)


def _tunnel_scene() -> tuple[list, np.ndarray, np.ndarray, Shape]:
    """A can held from the side (palm 6 cm from its axis) standing in a tunnel open along world y
    (walls 12 cm either side of it in x, a ceiling 10 cm up), at (0.5, 0.5): a stemware holder's
    slot in small. Returns (obstacles, hand2obj, world2obj with the palm facing +x, the can)."""
    can = Shape((box((0.06, 0.06, 0.10)),))
    obj2hand = np.eye(4)
    obj2hand[:3, :3] = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])  # palm along +x_obj
    obj2hand[:3, 3] = (-0.06, 0.0, 0.0)
    c = (0.5, 0.5)
    obstacles = [(Shape((box((0.6, 0.6, 0.02), at=(c[0], c[1], -0.06)),)), np.eye(4)),       # floor
                 (Shape((box((0.02, 0.6, 0.3), at=(c[0] - 0.13, c[1], 0.05)),)), np.eye(4)),  # walls
                 (Shape((box((0.02, 0.6, 0.3), at=(c[0] + 0.13, c[1], 0.05)),)), np.eye(4)),
                 (Shape((box((0.28, 0.6, 0.01), at=(c[0], c[1], 0.105)),)), np.eye(4))]       # ceiling
    W = np.eye(4)
    W[:2, 3] = c
    return obstacles, np.linalg.inv(obj2hand), W, can


def test_a_placement_the_hand_makes_only_by_sliding_along_a_tunnel_is_clear_with_the_slides() -> None:
    obstacles, hand2obj, W, can = _tunnel_scene()
    along_y = W.copy()
    along_y[:3, :3] = rot_z(np.pi / 2)              # the palm faces +y: along the tunnel
    down_only = HandClearance(obstacles, hand2obj, CLOSED)
    slides = HandClearance(obstacles, hand2obj, CLOSED, slide_tilt_deg=10.0, held=can)
    assert not down_only.clear(along_y)             # straight down: the hand comes through the ceiling
    assert slides.clear(along_y)
    dirs = slides.clear_approaches(along_y)
    assert dirs and all(abs(d[0]) < 1e-9 and abs(d[1]) > 0.9 for d in dirs)   # only along the tunnel
    assert not slides.clear(W)                      # the palm facing +x puts the wrist into the wall
    # the held object is checked along the slides: one reaching 9 cm up (1 cm under the ceiling)
    # rises into it on the way in, though the hand would not
    tall = Shape((box((0.06, 0.06, 0.10)), box((0.01, 0.01, 0.14), at=(0.0, 0.0, 0.02))))
    assert HandClearance(obstacles, hand2obj, CLOSED, slide_tilt_deg=10.0).clear(along_y)
    assert not HandClearance(obstacles, hand2obj, CLOSED, slide_tilt_deg=10.0, held=tall).clear(along_y)


def test_a_symmetric_object_is_turned_to_slide_in_with_the_palm_pushing_away_from_the_robot() -> None:
    from types import SimpleNamespace  # noqa: PLC0415

    from skills.goals import RankForGraspGoal  # noqa: PLC0415
    from skills.plan import MotionScene  # noqa: PLC0415
    from skills.rank_grasp import RankForGraspSkill  # noqa: PLC0415

    obstacles, hand2obj, W, can = _tunnel_scene()
    robot = SimpleNamespace(hand=SimpleNamespace(state=lambda: HandState(True, CLOSED, (True,) * 3, True)),
                            base=SimpleNamespace(odometry=lambda: np.eye(4)))     # the robot at the origin
    # the box is symmetric about z by quarter turns only: a cylinder's cloud stands in for the can
    theta = np.random.default_rng(1).uniform(0, 2 * np.pi, 3000)
    zs = np.random.default_rng(2).uniform(-0.05, 0.05, 3000)
    cyl = np.column_stack([0.03 * np.cos(theta), 0.03 * np.sin(theta), zs])
    results = {}
    for tilt in (None, 10.0):
        sk = RankForGraspSkill(robot, lambda o: MotionScene(obstacles, (can, hand2obj)), lambda o: cyl,
                               slide_tilt_deg=tilt)  # type: ignore[arg-type]
        sk.start(RankForGraspGoal("o", (Placement("p", "o", "tunnel", world2obj=W),)))
        results[tilt] = sk.step()
    assert results[None].reason is FailureReason.NO_PLACEMENT        # no turn gets the hand in from above
    res = results[10.0]
    assert res.ok and res.data["blocked"] == 0
    T = res.data["placements"]["o"][0].world2obj
    palm = (T @ np.linalg.inv(hand2obj))[:3, 2]
    assert palm[1] > 0.99                            # along the tunnel, away from the robot (+y, not -y)
    np.testing.assert_allclose(T[:3, 3], W[:3, 3], atol=1e-9)
