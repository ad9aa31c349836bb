"""The verify skill (fake camera) and the paper's simulate-before-execute protocol."""

from __future__ import annotations

import numpy as np
import pytest

from placer_core.geometry import rot_x, rot_z, transform_points
from skills.fake import FakeSkill
from skills.goals import Placement, VerifyGoal
from skills.result import FailureReason, SkillResult
from skills.verify import VerifyConfig, VerifySkill, first_passing_placement
from worlds.library.objects import get_object
from worlds.robot.interface import CameraFrame, CameraIntrinsics

CLOUD = get_object("mug-01").shape.sample_surface(3000, np.random.default_rng(0))[0]


def _pose(R: np.ndarray, p: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


EYE = np.array([0.0, 0.0, 1.5])
INTR = CameraIntrinsics(160, 120, 131.25, 131.25, 79.5, 59.5)


def _world2camera(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Optical axis (z) from ``eye`` to ``target``, image x to the right (world z up)."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return _pose(np.column_stack([x, np.cross(z, x), z]), tuple(eye))  # type: ignore[arg-type]


def _render(P: np.ndarray, cam: np.ndarray) -> np.ndarray:
    """A depth image of the floor (z = 0) with the points ``P`` (world) z-buffered over it."""
    u, v = np.meshgrid(np.arange(INTR.width), np.arange(INTR.height))
    rays = np.stack([(u - INTR.cx) / INTR.fx, (v - INTR.cy) / INTR.fy, np.ones_like(u, dtype=float)], -1)
    down = rays @ cam[:3, :3].T    # world direction per unit optical depth
    depth = np.where(down[..., 2] < -1e-6, -cam[2, 3] / np.minimum(down[..., 2], -1e-6), 0.0)
    if len(P):
        T = np.linalg.inv(cam)
        c = P @ T[:3, :3].T + T[:3, 3]
        pu = np.round(INTR.fx * c[:, 0] / c[:, 2] + INTR.cx).astype(int)
        pv = np.round(INTR.fy * c[:, 1] / c[:, 2] + INTR.cy).astype(int)
        ok = (c[:, 2] > 0) & (pu >= 0) & (pu < INTR.width) & (pv >= 0) & (pv < INTR.height)
        flat = depth.ravel()
        np.minimum.at(flat, pv[ok] * INTR.width + pu[ok], c[ok, 2])
        depth = flat.reshape(depth.shape)
    return depth


def _board(x0: float, x1: float, y0: float, y1: float, z: float) -> np.ndarray:
    """Points of a thin horizontal board (the ceiling of a stemware holder, a shelf above)."""
    g = np.mgrid[x0:x1:0.004, y0:y1:0.004].reshape(2, -1).T
    return np.column_stack([g, np.full(len(g), z)])


class _Camera:
    def __init__(self, robot: FakeRobot, occluder: np.ndarray | None = None) -> None:
        self.r = robot
        self.occluder = np.zeros((0, 3)) if occluder is None else occluder

    def look_at(self, p: np.ndarray) -> None:
        pass

    def capture(self) -> CameraFrame:
        W = self.r.pose_at(self.r.t)
        P = np.zeros((0, 3)) if W is None else transform_points(W, CLOUD)
        P = np.vstack([P + np.random.default_rng(int(self.r.t * 100)).normal(0, 0.001, P.shape), self.occluder])
        cam = _world2camera(EYE, PLANNED[:3, 3])
        z = _render(P, cam)
        # the points the camera returns: the nearest surface at each pixel (what is hidden is not seen)
        T = np.linalg.inv(cam)
        c = P @ T[:3, :3].T + T[:3, 3]
        pu = np.clip(np.round(INTR.fx * c[:, 0] / c[:, 2] + INTR.cx).astype(int), 0, INTR.width - 1)
        pv = np.clip(np.round(INTR.fy * c[:, 1] / c[:, 2] + INTR.cy).astype(int), 0, INTR.height - 1)
        P = P[c[:, 2] <= z[pv, pu] + 0.005]
        return CameraFrame(z, np.zeros((*z.shape, 3), np.uint8), P, np.zeros_like(P), np.zeros(len(P), np.int64),
                           cam, np.eye(4), INTR, self.r.t, np.zeros(z.shape, np.int64),
                           np.zeros(z.shape, np.int64), cam)


class FakeRobot:
    def __init__(self, pose_at, occluder: np.ndarray | None = None) -> None:  # type: ignore[no-untyped-def]
        self.t = 0.0
        self.pose_at = pose_at
        self.camera = _Camera(self, occluder)

    def sim_step(self, n: int = 1) -> None:
        self.t += n / 240.0


PLANNED = _pose(np.eye(3), (0.8, 0.0, 0.5))


def _verify(pose_at, config: VerifyConfig | None = None) -> SkillResult:  # type: ignore[no-untyped-def]
    sk = VerifySkill(FakeRobot(pose_at), lambda o: CLOUD, config)  # type: ignore[arg-type]
    sk.start(VerifyGoal("mug-01", Placement("p", "mug-01", "table", world2obj=PLANNED)))
    for _ in range(500):
        r = sk.step()
        if r.done:
            return r
    raise AssertionError


def _steps(sk: VerifySkill) -> tuple[SkillResult, list[str]]:
    """Start verifying the planned mug and step to the end: the result and every step's message."""
    sk.start(VerifyGoal("mug-01", Placement("p", "mug-01", "table", world2obj=PLANNED)))
    msgs = []
    for _ in range(500):
        r = sk.step()
        msgs.append(r.message)
        if r.done:
            return r, msgs
    raise AssertionError


@pytest.mark.parametrize(("stow_outcome", "expect"), [("success", None),
                                                      (FailureReason.NO_IK, FailureReason.OBJECT_LOST)])
def test_verify_stows_the_arm_and_looks_again_when_it_does_not_find_the_object(stow_outcome, expect) -> None:  # type: ignore[no-untyped-def]
    # the arm hides the placed mug until it is stowed; a stow that fails is no verify failure
    # of its own: the object is judged as seen from where the arm is (here: hidden, so lost)
    stowed: list[bool] = []
    stow = FakeSkill("stow", [stow_outcome], steps=3, on_done=lambda g, r: stowed.append(r.ok))
    robot = FakeRobot(lambda t: _pose(np.eye(3), (0.8, 0.0, 0.5)) if stowed == [True] else None)
    sk = VerifySkill(robot, lambda o: CLOUD, stow=stow)  # type: ignore[arg-type]
    r, msgs = _steps(sk)
    assert stow.starts == 1 and stow.step_calls == 3
    assert any(m.startswith("not found (0.00) with the arm out") for m in msgs)
    assert r.reason is expect and (not r.ok or r.data["stowed"])


def test_verify_does_not_stow_when_it_finds_the_object_at_once() -> None:
    stow = FakeSkill("stow", steps=3)
    sk = VerifySkill(FakeRobot(lambda t: _pose(np.eye(3), (0.8, 0.0, 0.5))), lambda o: CLOUD,  # type: ignore[arg-type]
                     stow=stow)
    sk.start(VerifyGoal("mug-01", Placement("p", "mug-01", "table", world2obj=PLANNED)))
    for _ in range(500):
        r = sk.step()
        if r.done:
            break
    assert r.ok and not r.data["stowed"] and stow.starts == 0


def test_verify_cancelled_while_stowing_cancels_the_stow() -> None:
    stow = FakeSkill("stow", steps=50)
    sk = VerifySkill(FakeRobot(lambda t: None), lambda o: CLOUD, stow=stow)  # type: ignore[arg-type]
    sk.start(VerifyGoal("mug-01", Placement("p", "mug-01", "table", world2obj=PLANNED)))
    while not stow.running:
        sk.step()
    sk.step()
    sk.cancel()
    sk.cancel()  # idempotent
    assert stow.cancels == 1 and not stow.running


def test_verify_finds_an_object_resting_a_few_centimetres_off_its_plan() -> None:
    # beyond the ICP's reach from the plan, found by the search around it, and stable there
    # (7.2 cm; the one-sided view of the turned mug puts its fit 7 mm short)
    res = _verify(lambda t: _pose(rot_z(0.4), (0.86, 0.04, 0.5)))
    assert res.ok and res.data["offset_m"] == pytest.approx(0.072, abs=0.01)
    # below the planned height it has fallen off its support: lost
    assert _verify(lambda t: _pose(np.eye(3), (0.86, 0.04, 0.42))).reason is FailureReason.OBJECT_LOST


def test_verify_with_an_offset_limit_calls_an_object_that_slid_off_its_plan_unstable() -> None:
    slid = lambda t: _pose(rot_z(0.4), (0.86, 0.04, 0.5))     # noqa: E731  at rest, 7.2 cm off the plan
    res = _verify(slid, VerifyConfig(max_offset_m=0.03))
    assert res.reason is FailureReason.UNSTABLE and res.data["offset_3d_m"] == pytest.approx(0.072, abs=0.01)
    near = _verify(lambda t: _pose(rot_z(0.05), (0.815, 0.0, 0.5)), VerifyConfig(max_offset_m=0.03))
    assert near.ok and near.data["offset_3d_m"] == pytest.approx(0.015, abs=0.004)


def test_verify_success() -> None:
    res = _verify(lambda t: _pose(rot_z(0.05), (0.805, 0.0, 0.5)))
    assert res.ok and res.data["stable"] and res.data["angle_deg"] < 5.0


@pytest.mark.parametrize(("pose_at", "reason"), [
    (lambda t: _pose(np.eye(3), (0.8 + 0.015 * t, 0.0, 0.5)), FailureReason.UNSTABLE),
    (lambda t: _pose(rot_x(np.radians(25)), (0.8, 0.0, 0.5)), FailureReason.WRONG_ORIENTATION),
    (lambda t: None, FailureReason.OBJECT_LOST),
    (lambda t: _pose(np.eye(3), (0.8, 0.0, 0.5)) if t < 1.0 else None, FailureReason.OBJECT_LOST),
])
def test_verify_failures(pose_at, reason: FailureReason) -> None:  # type: ignore[no-untyped-def]
    assert _verify(pose_at).reason is reason


def test_verify_judges_a_partly_hidden_object_on_what_the_view_shows_of_it() -> None:
    # a board over the placement's near side (a shelf above) hides 70 % of what the mug shows
    board = _board(0.5, 0.70, -0.2, 0.2, 0.62)

    def run(pose_at, config: VerifyConfig | None = None) -> SkillResult:  # type: ignore[no-untyped-def]
        return _steps(VerifySkill(FakeRobot(pose_at, board), lambda o: CLOUD, config))[0]  # type: ignore[arg-type]

    there = run(lambda t: PLANNED)
    assert there.ok and there.data["observed"] and there.data["angle_deg"] < 5.0
    # where the view does reach the placement, it sees the floor through it: gone
    assert run(lambda t: None).reason is FailureReason.OBJECT_LOST
    # counting the hidden part against it (no occlusion test), the mug standing there is "lost"
    assert run(lambda t: PLANNED, VerifyConfig(occlusion_tol=None)).reason is FailureReason.OBJECT_LOST


def test_verify_reports_a_placement_hidden_from_the_head_unjudged_not_lost() -> None:
    # a glass hanging under a stemware holder's ceiling: from the head only the ceiling shows
    stow = FakeSkill("stow", steps=3)
    robot = FakeRobot(lambda t: PLANNED, _board(0.5, 1.1, -0.2, 0.2, 0.62))
    sk = VerifySkill(robot, lambda o: CLOUD, stow=stow)  # type: ignore[arg-type]
    r, msgs = _steps(sk)
    assert stow.starts == 1 and "hidden with the arm out: stowing it" in msgs   # the arm is looked past first
    assert r.ok and r.data["observed"] is False and r.data["stable"] is None and "hidden" in r.message
    assert np.array_equal(r.data["world2obj"], PLANNED)


def test_first_passing_placement_takes_the_next_until_one_passes() -> None:
    ps = [Placement(f"p{k}", "mug-01", "table", world2obj=_pose(np.eye(3), (k, 0, 0)), score=1.0 - 0.1 * k)
          for k in range(4)]
    calls: list[float] = []

    def check(model_id: str, W: np.ndarray, area: str) -> bool:
        calls.append(W[0, 3])
        return W[0, 3] >= 2

    chosen, rejected = first_passing_placement(list(reversed(ps)), "mug-01", check)
    assert chosen is not None and chosen.id == "p2" and rejected == ["p0", "p1"] and calls == [0, 1, 2]
    assert first_passing_placement(ps, None, check)[0] is ps[0]  # unmodelled: no simulation
    assert first_passing_placement(ps, "mug-01", lambda m, W, a: False)[0] is None


@pytest.mark.sim
def test_stability_tester_as_check_placement() -> None:
    from worlds.bullet.stability import StabilityTester, floor_area  # noqa: PLC0415

    tester = StabilityTester()
    try:
        mug = get_object("mug-01")
        h = mug.shape.extents()[2] / 2

        def check(model_id: str, W: np.ndarray, area: str) -> bool:
            return tester.test(get_object(model_id), W, floor_area()).stable

        upright = Placement("up", "mug-01", "floor", world2obj=_pose(np.eye(3), (0, 0, 0.02 + h + 0.001)), score=0.5)
        tilted = Placement("tilt", "mug-01", "floor", world2obj=_pose(rot_x(0.6), (0, 0, 0.02 + h + 0.03)), score=0.9)
        chosen, rejected = first_passing_placement([upright, tilted], "mug-01", check)
        assert chosen is upright and rejected == ["tilt"]
    finally:
        tester.close()


def test_first_passing_placement_keeps_a_given_order_when_asked() -> None:
    # rank_for_grasp puts the hand-blocked placements last: the check must not re-sort by score
    ps = [Placement(f"p{k}", "mug-01", "table", world2obj=_pose(np.eye(3), (k, 0, 0)), score=0.1 * k)
          for k in range(4)]
    chosen, rejected = first_passing_placement(ps, "mug-01", lambda m, W, a: W[0, 3] >= 1, keep_order=True)
    assert chosen is ps[1] and rejected == ["p0"]
    assert first_passing_placement(ps, None, None, keep_order=True)[0] is ps[0]
    assert first_passing_placement(ps, None, None)[0] is ps[3]  # by score
