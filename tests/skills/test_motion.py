"""Motion planning pieces without the simulator: OMPL adapter, trajectory timing, arm model, fcl checker, IK."""

import numpy as np
import pytest

from placer_core.geometry import transform_from
from placer_core.shapes import Shape, box
from skills.motion.collision import ArmCollisionChecker
from skills.motion.ik import solve_ik, straight_line_ik
from skills.motion.ompl_adapter import dense_path, plan_joint_path, reseed_ompl
from skills.motion.trajectory import WAM_MAX_ACCELERATION, TrajectoryFollower, time_parameterise
from skills.result import FailureReason
from worlds.robot import kinematics as kin
from worlds.robot.arm_model import ArmModel

READY = np.array([0.0, 0.6, 0.0, 1.6, 0.0, 0.9, 0.0])


def _box_free_2d(q, m=0.0):
    return not (abs(q[0]) < 0.3 + m and q[1] < 0.8 + m)


def test_ompl_2d_path_avoids_box_densely():
    # planned against the box grown by 0.02, checked against the true box at 0.002
    out = plan_joint_path(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), lambda q: _box_free_2d(q, 0.02),
                          np.array([-2.0, -2.0]),
                          np.array([2.0, 2.0]), time_limit=1.0, seed=1)
    assert out.ok, out.status
    assert np.allclose(out.path[0], [-1, 0]) and np.allclose(out.path[-1], [1, 0])
    dense = dense_path(out.path, 0.002)
    assert all(_box_free_2d(q) for q in dense)
    assert np.max(dense[:, 1]) > 0.8          # it had to go over the box
    assert out.length < 6.0


def test_reseeding_makes_a_plan_independent_of_what_the_process_planned_before():
    # a run (a mission, a robot trial) reseeds first; its plans must not depend on how many
    # random numbers earlier runs in the same process drew
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])

    def query() -> np.ndarray:
        out = plan_joint_path(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), lambda q: _box_free_2d(q, 0.02), lo, hi,
                              time_limit=5.0, seed=1, simplify=False, max_checks=100_000)
        assert out.ok, out.status
        return out.path

    reseed_ompl(4)
    first = query()
    again = query()   # the process's history differs now, and so does the plan (the check has teeth)
    assert first.shape != again.shape or not np.allclose(first, again)
    reseed_ompl(4)
    assert np.array_equal(query(), first)


@pytest.mark.parametrize("planner", ["RRTConnect", "PRM"])
def test_ompl_7d_box_obstacle(planner):
    lo, hi = -np.pi * np.ones(7), np.pi * np.ones(7)

    def free(q, m=0.0):  # a slab across joint 0 with a window only at high joint 1
        return not (abs(q[0]) < 0.4 + m and q[1] < 1.5 + m)

    q0, q1 = np.full(7, 0.1), np.full(7, 0.1)
    q0[0], q1[0] = -1.5, 1.5
    out = plan_joint_path(q0, q1, lambda q: free(q, 0.02), lo, hi, planner=planner, time_limit=3.0, seed=2)
    assert out.ok, out.status
    dense = dense_path(out.path, 0.002)
    assert all(free(q) for q in dense) and np.max(dense[:, 1]) > 1.5


def test_ompl_failure_reasons():
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    wall = lambda q: abs(q[0]) > 0.3  # noqa: E731  (no way through)
    out = plan_joint_path(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), wall, lo, hi, time_limit=0.3)
    assert out.reason is FailureReason.PLANNING_TIMEOUT and out.path is None
    out = plan_joint_path(np.array([0.0, 0.0]), np.array([1.0, 0.0]), wall, lo, hi, time_limit=0.3)
    assert out.reason is FailureReason.COLLISION          # start invalid
    out = plan_joint_path(np.array([-1.0, 0.0]), np.array([0.1, 0.0]), wall, lo, hi, time_limit=0.3)
    assert out.reason is FailureReason.PLANNING_FAILED    # goal invalid
    with pytest.raises(ValueError, match="planner"):
        plan_joint_path(np.array([-1.0, 0.0]), np.array([-1.0, 1.0]), lambda q: q[1] < 0.5, lo, hi, planner="Nope")
    # a measured start a little past a limit (overshoot, or pushed: the wrist 0.024 rad past in
    # apt-1) is planned from the limit; one well past it is not a start
    free = lambda q: bool(np.all(np.abs(q) <= 2.0 + 1e-9))  # noqa: E731
    for past in (0.015, 0.05):
        out = plan_joint_path(np.array([-2.0 - past, 0.0]), np.array([1.0, 0.0]), free, lo, hi, time_limit=0.3)
        assert out.ok and out.path is not None and np.allclose(out.path[0], [-2.0, 0.0])
    out = plan_joint_path(np.array([-2.15, 0.0]), np.array([1.0, 0.0]), free, lo, hi, time_limit=0.3)
    assert out.reason is FailureReason.COLLISION and out.status == "invalid start"


def test_the_check_budget_ends_an_arm_query_that_has_no_path():
    # a wall with no way through: the planner stops at its budget of checks (over both of its
    # resolutions), long before its wall-clock backstop
    lo, hi = np.array([-2.0, -2.0]), np.array([2.0, 2.0])
    calls = [0]

    def wall(q):  # type: ignore[no-untyped-def]
        calls[0] += 1
        return abs(q[0]) > 0.3

    out = plan_joint_path(np.array([-1.0, 0.0]), np.array([1.0, 0.0]), wall, lo, hi, time_limit=60.0,
                          max_checks=2000)
    assert out.reason is FailureReason.PLANNING_TIMEOUT and out.plan_s < 30.0
    assert 2000 <= out.checks < 2000 + 200 and calls[0] >= out.checks


_ARM_SCRIPT = """
import sys, time, numpy as np
sys.path.insert(0, {root!r})
from skills.motion.ompl_adapter import plan_joint_path
slow = float(sys.argv[1])

def free(q):
    if slow:
        time.sleep(slow)   # a loaded machine: every check takes longer
    return not (abs(q[0]) < 0.4 and q[1] < 1.5)

q0, q1 = np.full(7, 0.1), np.full(7, 0.1)
q0[0], q1[0] = -1.5, 1.5
out = plan_joint_path(q0, q1, free, np.full(7, -2.0), np.full(7, 2.0), planner="RRTstar", time_limit=60.0, seed=3,
                      max_checks=3000)
print(out.ok, out.checks, repr(np.round(out.path, 12).tolist()))
"""


def test_a_work_bounded_arm_plan_is_the_same_on_a_slow_machine(tmp_path):  # type: ignore[no-untyped-def]
    # RRT* improves its path for as long as it may: under a time limit a slower machine gets
    # a worse path, under a budget of checks the same one. OMPL is seeded once per process,
    # so each plan runs in a fresh one, one of them with every check slowed down
    import subprocess  # noqa: PLC0415
    import sys  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    script = tmp_path / "plan.py"
    script.write_text(_ARM_SCRIPT.format(root=str(Path(__file__).resolve().parents[2])))
    outs = [subprocess.run([sys.executable, str(script), slow], capture_output=True, text=True, check=True,
                           timeout=300).stdout.strip().splitlines()[-1] for slow in ("0", "0.0002")]
    assert outs[0].startswith("True ") and outs[0] == outs[1]


def test_time_parameterisation_respects_limits():
    P = np.array([np.zeros(7), [1.0, 0.5, 0, 0, 0, 0, 0], [1.2, 0.6, 0.1, 0, 0, 0, 0], np.zeros(7)])
    T = time_parameterise(P, kin.WAM_MAX_VELOCITY)
    dt = 1 / 240
    Q = np.array([T.sample(t) for t in np.arange(0, T.duration + dt, dt)])
    V = np.diff(Q, axis=0) / dt
    A = np.diff(V, axis=0) / dt
    assert np.all(np.abs(V).max(axis=0) <= kin.WAM_MAX_VELOCITY * 1.01)
    assert np.all(np.abs(A).max(axis=0) <= WAM_MAX_ACCELERATION * 1.05)
    assert np.allclose(Q[-1], P[-1]) and np.allclose(Q[0], P[0])
    for k, t in enumerate(T.times):
        assert np.allclose(T.sample(t), T.waypoints[k], atol=1e-6)
    sent = []
    f = TrajectoryFollower(T, sent.append, lambda n: None, dt)
    while not f.done:
        assert f.step(24) <= 24
    assert np.allclose(sent[-1], P[-1])


def test_arm_model_hand_frame_matches_kinematics():
    m = ArmModel()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(kin.WAM_LOWER, kin.WAM_UPPER)
        P = m.moving_poses(q)
        assert np.allclose(P[7] @ m.flange2hand, m.base2hand(q))
        assert np.allclose(P[7], m.base2shoulder @ kin.fk_frames(q)[-1])


def test_checker_world_self_and_held():
    m = ArmModel()
    free = ArmCollisionChecker(m, [], margin=0.0)
    assert free.is_valid(READY)
    T = m.base2hand(READY)
    wall = (Shape((box((0.05, 1.0, 1.0)),)), transform_from(np.eye(3), T[:3, 3] + [0.0, 0, 0]))
    chk = ArmCollisionChecker(m, [wall], margin=0.0)
    assert not chk.is_valid(READY)
    assert any(name in ("palm", "f1_distal", "f3_proximal", "link7") for name, _ in chk.report(READY).world)
    # a held box below the palm hits a slab placed under it; the bare hand does not
    slab = (Shape((box((0.4, 0.4, 0.02)),)), transform_from(np.eye(3), T[:3, 3] + [0, 0, -0.18]))
    held = (Shape((box((0.06, 0.06, 0.10)),)), transform_from(np.eye(3), (0, 0, 0.14)))
    assert ArmCollisionChecker(m, [slab], margin=0.0).is_valid(READY)
    assert not ArmCollisionChecker(m, [slab], held=held, margin=0.0).is_valid(READY)
    # margin: 1 cm clearance fails at 5 mm
    near = (Shape((box((0.4, 0.4, 0.02)),)), transform_from(np.eye(3), T[:3, 3] + [0, 0, -0.13 - 0.01 - 0.005]))
    assert ArmCollisionChecker(m, [near], margin=0.0).is_valid(READY)
    assert not ArmCollisionChecker(m, [near], margin=0.01).is_valid(READY)
    # self-collision: the stowed pose folds the upper arm through the mast, the fingers into the shoulder
    bad = np.array([0.0, -1.9, 0.0, 2.9, 0.0, 0.6, 0.0])
    rep = free.report(bad)
    assert not free.is_valid(bad) and ("link3", "mast") in rep.self_pairs
    assert free.is_valid(bad, ignore=frozenset(frozenset(p) for p in rep.self_pairs))


def test_ik_closest_collision_free_and_straight_line():
    m = ArmModel()
    T = m.base2hand(READY)
    T[:3, 3] += [0.05, 0.05, -0.05]
    r = solve_ik(T, READY, restarts=4)
    assert r.q is not None and np.allclose(m.base2hand(r.q)[:3, 3], T[:3, 3], atol=3e-3)
    assert np.max(np.abs(r.q - READY)) < 0.5   # the seed's branch, not a far one
    far = T.copy()
    far[:3, 3] = [3.0, 0.0, 1.0]
    assert not solve_ik(far, READY, restarts=2).reachable
    line = straight_line_ik(r.q, T, np.array([0.0, 0.0, -1.0]), 0.08)
    assert line is not None and len(line) == 9
    assert np.allclose(m.base2hand(line[-1])[:3, 3], T[:3, 3] + [0, 0, -0.08], atol=2e-3)
    assert np.max(np.abs(np.diff(line, axis=0))) < 0.25


def test_start_tolerant_forgives_only_a_margin_the_arm_is_already_inside():
    from skills.plan import start_tolerant  # noqa: PLC0415

    m = ArmModel()
    T = m.base2hand(READY)
    # a slab 5 mm below the fingertips: inside the 1 cm margin, clear of the exact geometry
    near = (Shape((box((0.4, 0.4, 0.02)),)), transform_from(np.eye(3), T[:3, 3] + [0, 0, -0.13 - 0.01 - 0.005]))
    chk = ArmCollisionChecker(m, [near], margin=0.01)
    assert not chk.is_valid(READY)
    ok = start_tolerant(chk, READY, 0.35)
    assert ok(READY)                                    # it may leave ...
    lower = READY + [0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0]   # ... but not push into the slab
    assert not ArmCollisionChecker(m, [near], margin=0.0).is_valid(lower) and not ok(lower)
    # far from the start the margin holds again (the same pose 0.4 rad away in joint 7 still grazes)
    away = READY + [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4]
    assert not chk.is_valid(away) and not ok(away)
    # really touching at the start: nothing forgiven
    touch = (Shape((box((0.4, 0.4, 0.02)),)), transform_from(np.eye(3), T[:3, 3] + [0, 0, -0.12]))
    chk2 = ArmCollisionChecker(m, [touch], margin=0.01)
    assert not start_tolerant(chk2, READY, 0.35)(READY)


def test_the_collision_model_holds_the_fingers_as_the_hand_reports_them():
    """Curled distal links (after the breakaway) reach where the coupled model has none."""
    m = ArmModel()
    q = np.array([0.0, 0.6, 0.0, 1.6, 0.0, 0.9, 0.0])
    prox = (0.3, 0.3, 0.3)
    curled = (1.3, 1.3, 1.3)
    tip = m.moving_poses(q, prox, 0.0, curled)[-1] @ np.array([0.0, 0.0, 0.045, 1.0])     # F3's distal tip
    tip_coupled = m.moving_poses(q, prox)[-1] @ np.array([0.0, 0.0, 0.045, 1.0])
    assert np.linalg.norm(tip[:3] - tip_coupled[:3]) > 0.03
    obstacle = [(Shape((box((0.012, 0.012, 0.012)),)), transform_from(np.eye(3), tip[:3]))]
    kw = {"margin": 0.0, "self_collision": False, "check_body": False, "finger_angles": prox}
    assert ArmCollisionChecker(m, obstacle, **kw).is_valid(q)                        # the coupled hand misses it
    assert not ArmCollisionChecker(m, obstacle, distal_angles=curled, **kw).is_valid(q)
