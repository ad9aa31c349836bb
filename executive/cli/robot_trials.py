"""One trial of the paper's robotic single-object experiment, executed by the POLAR robot in pybullet.

The world is minimal: a floor, the robot at the origin facing +x, a pick table on its right
with the object on it (seeded position and yaw jitter), and a counter on its left with the
placing area on top (at a height the arm reaches).  The robot then does what the paper's robot
did, through the skills only (no simulator truth is read by them):

1. ``grasp`` the object with its predefined grasp (the executive's belief of where the object
   is is the table's nominal spot; the skill refines it by perception);
2. ``perceive_object`` in the hand from 5 views; *with models* the fused cloud is registered to
   the model library (the object's model and pose in the hand), *without models* the raw fused
   cloud is kept (its convex hull is its shape);
3. candidate placements on the area (:func:`worlds.sampling.sampler_for`, the perceived shape),
   featurised (the 145 single-object features of the perceived/model cloud against the area's
   model cloud) and scored by the trained model (SESO or NENO, :mod:`placer_core.evaluation.robot`);
4. the top candidates are checked in the rigid-body simulator (a separate physics client,
   :class:`worlds.bullet.stability.StabilityTester`) and the first passing one is taken
   (:func:`skills.verify.first_passing_placement`): *with models* on the object's model (the
   paper's protocol), *without models* on the shape the robot perceived (the fused cloud's
   convex hull, ``TrialConfig.check_unmodelled``; the paper executed its top placement
   unchecked); a placement the arm cannot reach (no IK / no path) is skipped for the next;
5. ``plan`` (IK + OMPL), ``place`` (descend, release, retreat) and ``verify`` (re-perceive).

Scoring uses ground truth, only after the fact: the object's pose when the hand opened and
after verification (>= 2 s later); *stable* is the labels' definition (at rest, within 2 cm and
15 degrees of the release pose, touching the area and not the counter or floor); *preferred*
is the labels' orientation rule of the (object, area type) pair on the placement, the pose the
hand released (their README: a positive is a stable placement whose placement pose is
preferred); ``preferred_settled`` applies it to the pose after the 2 s instead (a martini glass
hung at 172 degrees that settles 8 degrees is preferred, not preferred_settled).

The physics client is created inside :func:`run_trial` (one trial per executor job).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform, rot_x, rot_z, rotation_angle, transform_points
from placer_core.shapes import Shape, box, convex

#: The paper's 10 object-area tasks (Table "online_results"), in its column order.
TASKS: tuple[tuple[str, str], ...] = (
    ("plate", "rack1"), ("plate", "rack3"), ("plate", "flat"),
    ("martini_glass", "rack1"), ("martini_glass", "rack3"), ("martini_glass", "flat"),
    ("martini_glass", "stemware-holder"),
    ("bowl", "rack1"), ("bowl", "rack3"), ("bowl", "flat"),
)

#: Objects in the "with models" registration library (the single-object study's 8).
LIBRARY_OBJECTS: tuple[str, ...] = ("plate", "mug", "martini_glass", "bowl", "spoon", "candy_cane", "disc",
                                    "tuning_fork")


class TrialConfig(BaseModel):
    """Parameters of a trial (metres, seconds).

    Attributes:
        pick_xy: nominal object position on the pick table (world), m.
        pick_jitter: uniform +- jitter of the true object position, m.
        table_height: pick table height, m.
        counter_xy: placing area position on the counter (world), m.
        counter_height: counter height, m.
        n_candidates: raw candidates drawn on the area.
        object_points: points of the object cloud featurised (the training data's 600).
        max_checks: rigid-body pre-checks at most (with models).
        max_plans: placements handed to the planner at most (the next after an infeasible one).
            Measured: at 15, martini glasses in rack1 (with models, SESO, at 182b121) ran out of
            them in 4 of 10 trials (3 no IK, 1 collision); at 40 those four were placed, stable.
        plan_time_s: OMPL time limit per placement.
        settle_s: verification wait (the labels' 2 s window).
        kinect_scale: Kinect resolution scale.
        max_ticks: ticks per skill before it is cut off (timeout).
        grasp: "skill": the ``grasp`` skill picks the object from the table; "handover": the
            object is put in the hand at its predefined grasp (jittered by ``grasp_jitter`` m /
            ``grasp_jitter_deg``) and the fingers close on it, the robot believing the nominal
            grasp (the skill currently fails on the plate, bowl and martini glass).
        grasp_jitter: uniform +- offset of the true grasp from the predefined one, m.
        grasp_jitter_deg: uniform +- rotation of the true grasp about the approach axis, deg.
        grasp_candidates: further raw candidates drawn once the grasp is known, of which only
            those the hand clears are featurised, scored and ranked with the clear ones of the
            first ``n_candidates`` (R0 stays the figure of those first ones); 0 for none.
        verify_max_offset: verify calls an object found farther than this from the plan
            unstable (the labels' 2 cm from the release, and 1 cm for the in-hand estimate and the
            view), m.
        check_unmodelled: without a registered model, check the top candidates in the
            simulator on the perceived shape (the fused cloud's convex hull, ``unmodelled_mass``)
            as with a model; False executes the top reachable one unchecked (the paper's raw case).
        unmodelled_mass: mass assumed for the perceived shape in that check, kg.
    """

    model_config = ConfigDict(extra="forbid")
    pick_xy: tuple[float, float] = (0.62, -0.36)
    pick_jitter: float = 0.02
    table_height: float = 0.45
    counter_xy: tuple[float, float] = (0.66, 0.26)
    counter_height: float = 0.45
    n_candidates: int = 300
    object_points: int = 600
    max_checks: int = 25
    max_plans: int = 40
    plan_time_s: float = 3.0
    settle_s: float = 2.0
    kinect_scale: float = 0.5
    max_ticks: int = 3000
    grasp: str = "handover"
    grasp_jitter: float = 0.01
    grasp_jitter_deg: float = 5.0
    grasp_candidates: int = 1500
    verify_max_offset: float = 0.03
    check_unmodelled: bool = True
    unmodelled_mass: float = 0.3


@dataclass(frozen=True)
class TrialJob:
    """One trial: task, condition, seed and the trained scorer.

    Attributes:
        object_id: library object ("plate", ...).
        area_id: library area ("rack1", ...).
        scenario: "SESO" or "NENO" (what ``scorer`` was trained on).
        models: "with" or "without" object models.
        seed: trial seed (object jitter, sensor noise, sampling).
        scorer: fitted estimator with ``decision_function(X (K, 145)) -> (K,)``.
        config: trial parameters.
    """

    object_id: str
    area_id: str
    scenario: str
    models: str
    seed: int
    scorer: Any
    config: TrialConfig = field(default_factory=TrialConfig)


def _run(skill: Any, goal: Any, max_ticks: int, on_tick: Any = None) -> Any:
    from skills.result import FailureReason, SkillResult  # noqa: PLC0415

    skill.start(goal)
    for _ in range(max_ticks):
        res = skill.step()
        if on_tick is not None:
            on_tick()
        if res.done:
            return res
    skill.cancel()
    return SkillResult.failure(FailureReason.TIMEOUT, f"{skill.name} did not finish in {max_ticks} ticks")


def _library() -> Any:
    from skills.perception.registration import (
        ModelLibrary,  # noqa: PLC0415
        RegistrationConfig,  # noqa: PLC0415
    )
    from worlds.library.objects import get_object  # noqa: PLC0415

    # acceptance relaxed from the defaults (0.85 / 3 mm): the fused in-hand clouds of these three
    # objects register at fitness 0.4-0.9 (finger occlusion), most would otherwise stay unmodelled
    cfg = RegistrationConfig(min_fitness=0.6, max_rmse=0.005)
    return ModelLibrary.from_shapes({o: get_object(o).shape for o in LIBRARY_OBJECTS}, n_points=8000, config=cfg)


_LIB: Any = None


def _gap(a: FloatArray, b: FloatArray) -> tuple[float, float]:
    """Distance (m) and rotation angle (deg) between two (4, 4) world2obj poses."""
    return (float(np.linalg.norm(a[:3, 3] - b[:3, 3])),
            float(np.degrees(rotation_angle(a[:3, :3], b[:3, :3]))))


def _true_pose_ok(client: Any, body: int, com: FloatArray, release: FloatArray, area_body: int,
                  below: tuple[int, ...]) -> tuple[bool, str, FloatArray]:
    """The labels' stability verdict on the executed placement (GROUND TRUTH, scoring only)."""
    from worlds.bullet.bodies import body_pose  # noqa: PLC0415

    W = body_pose(client, body, com)
    lin, ang = client.getBaseVelocity(body)
    d, r = _gap(W, release)
    if float(np.linalg.norm(lin)) > 0.01 or float(np.degrees(np.linalg.norm(ang))) > 5.0:
        return False, "moving", W
    if d > 0.02:
        return False, "moved", W
    if r > 15.0:
        return False, "rotated", W
    if any(client.getContactPoints(body, b) for b in below):
        return False, "on_floor", W
    if not client.getContactPoints(body, area_body):
        return False, "unsupported", W
    return True, "stable", W


def _pose_gap(a: FloatArray, b: FloatArray) -> dict[str, float]:
    """Distance (mm) and rotation angle (deg) between two (4, 4) world2obj poses, rounded."""
    d, r = _gap(a, b)
    return {"mm": round(1000.0 * d, 1), "deg": round(r, 1)}


def _cloud_offset_mm(believed: FloatArray, true: FloatArray) -> float:
    """Median distance (mm) of the believed object points (N, 3) from the true ones (M, 3), both world.

    Frame-free: without a model the robot's object frame is its cloud's, and a symmetric
    object's placement may be turned about its axis for the grasp.
    """
    from scipy.spatial import cKDTree  # noqa: PLC0415

    return round(1000.0 * float(np.median(cKDTree(true).query(believed)[0])), 1)


def run_trial(job: TrialJob) -> dict[str, Any]:
    """Run one trial in a fresh physics client; returns the outcome (see the module docstring).

    Returns:
        {"object", "area", "scenario", "models", "seed", "ok" (placed and verified),
        "stable", "preferred" (ground truth), "R0" (rank of the first candidate passing the
        simulated check, with models; None without), "executed_rank", "failure" (reason or
        None), "stage", "message", "model_id", "checks", "plans", "plan_failures" ({reason: n} of
        the placements the planner could not reach), "seconds", "stability_reason", and once placed
        "release_offset_mm" (median distance of the object cloud the robot believed it placed
        from the true object at the hand's release) and "settle" (the object's pose when scored
        against the release, {"mm", "deg"}) (ground truth, scoring only)}.
    """
    global _LIB  # noqa: PLW0603
    from skills.goals import GraspGoal, PerceiveObjectGoal, PlaceGoal, Placement, PlanGoal, RankForGraspGoal, VerifyGoal  # noqa: PLC0415
    from skills.grasp import GraspSkill  # noqa: PLC0415
    from skills.motion.ompl_adapter import reseed_ompl  # noqa: PLC0415
    from skills.perceive import PerceiveObjectSkill  # noqa: PLC0415
    from skills.place import PlaceConfig, PlaceSkill  # noqa: PLC0415
    from skills.plan import MotionScene, PlanConfig, PlanSkill  # noqa: PLC0415
    from skills.rank_grasp import RankForGraspSkill  # noqa: PLC0415
    from skills.verify import VerifyConfig, VerifySkill, first_passing_placement  # noqa: PLC0415
    from worlds.bullet.bodies import body_pose, create_body  # noqa: PLC0415
    from worlds.bullet.client import BulletClient  # noqa: PLC0415
    from worlds.bullet.kinect import KinectConfig  # noqa: PLC0415
    from worlds.bullet.polar import PolarConfig, PolarRobot  # noqa: PLC0415
    from worlds.bullet.stability import StabilityTester, full_test_config  # noqa: PLC0415
    from worlds.catalog import ObjectModel  # noqa: PLC0415
    from worlds.datasets.single import model_clouds  # noqa: PLC0415
    from worlds.labels import orientation_preferences, preferred_mask  # noqa: PLC0415
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415

    t_start = time.perf_counter()
    cfg = job.config
    rng = np.random.default_rng(job.seed)
    reseed_ompl(job.seed)   # a trial repeats whatever trials its worker process ran before
    obj, area = get_object(job.object_id), get_area(job.area_id)
    if area.single is None:  # checked before anything runs: the scoring needs the labels' area type
        raise ValueError(f"robot_trials: area {job.area_id!r} has no single-object type (labels' area column)")
    rule = orientation_preferences()[(job.object_id, area.single)]
    with_models = job.models == "with"
    out: dict[str, Any] = {"object": job.object_id, "area": job.area_id, "scenario": job.scenario,
                           "models": job.models, "seed": job.seed, "ok": False, "stable": False, "preferred": False,
                           "R0": None, "executed_rank": None, "failure": None, "stage": None, "message": "",
                           "model_id": None, "checks": 0, "plans": 0, "plan_failures": {}, "stability_reason": None}

    def fail(stage: str, reason: str, msg: str = "") -> dict[str, Any]:
        out.update(failure=str(reason), stage=stage, message=msg, seconds=round(time.perf_counter() - t_start, 1))
        return out

    client = BulletClient()
    tester: StabilityTester | None = None
    try:
        # --- the world ---------------------------------------------------------------------
        floor, _ = create_body(client, Shape((box((4.0, 4.0, 0.02)),)), 0.0, _at(0.0, 0.0, -0.01), visual=False)
        th, ch = cfg.table_height, cfg.counter_height
        table, _ = create_body(client, Shape((box((0.45, 0.40, th)),)), 0.0, _at(*cfg.pick_xy, th / 2), visual=False)
        counter, _ = create_body(client, Shape((box((0.60, 0.60, ch)),)), 0.0, _at(*cfg.counter_xy, ch / 2),
                                 visual=False)
        lo_a = area.shape.mesh().bounds[0]
        world2area = _at(cfg.counter_xy[0], cfg.counter_xy[1], ch - float(lo_a[2]) + 1e-4)
        area_body, _ = create_body(client, area.shape, 0.0, world2area, friction=0.8, visual=False)
        lo_o = obj.shape.mesh().bounds[0]
        nominal = _at(cfg.pick_xy[0], cfg.pick_xy[1], th - float(lo_o[2]) + 0.002)
        true0 = nominal.copy()
        true0[:3, :3] = rot_z(float(rng.uniform(-np.pi, np.pi)))
        true0[:2, 3] += rng.uniform(-cfg.pick_jitter, cfg.pick_jitter, 2)
        body, com = create_body(client, obj.shape, obj.mass, true0, obj.friction, visual=False)
        robot = PolarRobot(client, np.eye(4), PolarConfig(seed=job.seed, kinect=KinectConfig(
            resolution_scale=cfg.kinect_scale)))
        robot.sim_step(120)
        static = [(Shape((box((4.0, 4.0, 0.02)),)), _at(0.0, 0.0, -0.01)),
                  (Shape((box((0.45, 0.40, th)),)), _at(*cfg.pick_xy, th / 2)),
                  (Shape((box((0.60, 0.60, ch)),)), _at(*cfg.counter_xy, ch / 2)),
                  (area.shape, world2area)]

        # --- grasp ---------------------------------------------------------------------------
        # the grasp the robot believes it made: the perception prior on the object's pose in the hand
        believed: FloatArray | None
        if cfg.grasp == "skill":
            res = _run(GraspSkill(robot, lambda o: obj, lambda o: nominal), GraspGoal(job.object_id), cfg.max_ticks)
            if not res.ok:
                return fail("grasp", res.reason, res.message)
            believed = np.asarray(res.data["hand2obj"], dtype=np.float64)
        else:
            believed = _handover(robot, client, body, com, obj, cfg, rng)
            if believed is None:
                return fail("grasp", "grasp_failed", "the fingers did not close on the handed-over object")

        # --- perceive in the hand ------------------------------------------------------------
        if with_models and _LIB is None:
            _LIB = _library()
        res = _run(PerceiveObjectSkill(robot, _LIB if with_models else None),
                   PerceiveObjectGoal(job.object_id, prior_model=job.object_id, prior_hand2obj=believed), cfg.max_ticks)
        if not res.ok:
            return fail("perceive", res.reason, res.message)
        obs = res.data["observation"]
        _carry(robot)
        hand2obj = np.asarray(obs.hand2obj, dtype=np.float64)
        out["model_id"] = obs.model_id
        sub = np.random.default_rng(job.seed + 1)
        pts = transform_points(invert_transform(hand2obj), obs.cloud)
        if obs.model_id is not None:
            model = get_object(obs.model_id)
            o_local, a_local = model_clouds(model, area)
        else:   # the raw fused cloud: its convex hull is the shape the robot believes in
            model = ObjectModel("perceived", None, Shape((convex(pts),)), cfg.unmodelled_mass)
            _, a_local = model_clouds(obj, area)    # only the area's cloud is used from here
            o_local = pts[sub.choice(len(pts), min(cfg.object_points, len(pts)), replace=False)]

        # --- candidates, features, scores ------------------------------------------------------
        from placer_core.features.stability import StabilityFeaturizer  # noqa: PLC0415

        cand = sampler_for(model, area, world2area, seed=job.seed).sample(cfg.n_candidates, sub)
        if len(cand) == 0:
            return fail("infer", "no_placement", "no collision-free candidate on the area")
        feat = StabilityFeaturizer(transform_points(world2area, a_local))
        X = feat.batch(o_local, cand.world2obj)
        scores = np.asarray(job.scorer.decision_function(X), dtype=np.float64)
        order = np.argsort(-scores, kind="stable")
        placements = [Placement(f"{job.object_id}@{job.area_id}#{int(i)}", job.object_id, job.area_id,
                                world2obj=cand.world2obj[i], score=float(scores[i]),
                                extra={"rank": int(r + 1)}) for r, i in enumerate(order)]
        # the grasp decides which placements the hand can make at all (fingers into the area,
        # palm below the object...): the executive's rank_for_grasp skill turns a symmetric
        # object to suit the grasp and puts the blocked ones last, ranks kept (R0 stays the
        # placer's figure); its symmetry test wants a dense cloud (the model's, or the fused one)
        dense = model.shape.sample_surface(4000, np.random.default_rng(0))[0] if obs.model_id is not None else pts
        held_scene = MotionScene(static[2:], (model.shape, hand2obj))
        ranker = RankForGraspSkill(robot, lambda o: held_scene, lambda o: dense)
        rank = _run(ranker, RankForGraspGoal(job.object_id, tuple(placements)), 10)
        if rank.data.get("placements"):   # success, or none clear (no_placement): turned all the same
            placements = list(rank.data["placements"][job.object_id])
            out["hand_blocked"] = int(rank.data["blocked"])
        if cfg.grasp_candidates > 0:
            # the grasp rules out most of the preferred placements (a bowl held at its rim can lie
            # upside down in a rack only with the hand inside it): measured at 300 draws, 3 of
            # bowl/rack1's 12 stable and preferred placements were clear for the hand (0 of
            # bowl/rack3's 5), so more are
            # drawn, only those the hand clears are featurised, and they join the ranked list by
            # score (their rank: where their score would sit among the placer's)
            fit = ranker.fitter(job.object_id)
            W_clear: list[FloatArray] = []
            if fit is not None:
                more = sampler_for(model, area, world2area, seed=job.seed + 7).sample(
                    cfg.grasp_candidates, np.random.default_rng(job.seed + 7))
                W_clear = [W for W in (fit(T) for T in more.world2obj) if W is not None]
            out["grasp_candidates_clear"] = len(W_clear)
            if W_clear:
                s_more = np.asarray(job.scorer.decision_function(feat.batch(o_local, np.stack(W_clear))),
                                    dtype=np.float64)
                placements = merge_clear(placements, int(out.get("hand_blocked", 0)), np.stack(W_clear), s_more,
                                         scores)

        # --- the paper's protocol: simulate the top ones (with models), then plan ------------
        check = None
        if obs.model_id is not None or cfg.check_unmodelled:
            # without a model the hull stands in for the object: its own candidates were sampled
            # against it, and the partial cloud's slides (a plate in a rack slot, a bowl tipped
            # on a tine) are what the learned scorer misses most (without models 71 of 200 trials
            # ended unstable at 182b121, 13 with models)
            tester = StabilityTester(full_test_config())   # the labels' 2 s in full: see there
            test_obj = model

            tested: dict[bytes, bool] = {}

            def simulate(W: FloatArray) -> bool:
                key = np.asarray(W, dtype=np.float64).tobytes()
                if key not in tested:
                    tested[key] = bool(tester.test(test_obj, W, area, world2area).stable)  # type: ignore[union-attr]
                return tested[key]

            def check(model_id: str, W: FloatArray, area_id: str) -> bool:
                out["checks"] += 1
                return simulate(W)

            # R0 is the placer's figure: the score rank of the first placement passing the
            # simulated check, whatever the grasp allows (the paper's definition); without a model
            # the paper has none (a check on the hull is not the object's)
            first = [p for p in placements if not p.extra.get("dense")] if obs.model_id is not None else []
            for p in sorted(first, key=lambda p: p.score, reverse=True)[: cfg.max_checks]:
                if p.world2obj is not None and simulate(p.world2obj):
                    out["R0"] = int(p.extra["rank"])
                    break

        scene = MotionScene(static, (model.shape, hand2obj))
        plan_cfg = PlanConfig(seed=job.seed)
        chosen = None
        plan_res = None
        last_fail = ("plan", "no_placement", "no candidate passed")
        unreachable: set[str] = set()

        def choose(remaining: list[Any], check_fn: Any) -> None:
            nonlocal chosen, plan_res, last_fail
            while (remaining and out["plans"] < cfg.max_plans
                   and (check_fn is None or out["checks"] < cfg.max_checks * 2)):
                budget = max(1, cfg.max_checks * 2 - out["checks"])
                # in rank_for_grasp's order (the hand-blocked last), not re-sorted by score
                pick, rejected = first_passing_placement(remaining, obs.model_id or model.id, check_fn,
                                                         max_checks=min(cfg.max_checks, budget), keep_order=True)
                drop = set(rejected) | ({pick.id} if pick is not None else set())
                remaining = [p for p in remaining if p.id not in drop]
                if pick is None:
                    last_fail = ("check", "no_placement",
                                 f"none of the top {len(rejected)} passed the simulated check")
                    continue
                out["plans"] += 1
                plan_res = _run(PlanSkill(robot, lambda g: scene, plan_cfg),
                                PlanGoal(job.object_id, pick, time_limit_s=cfg.plan_time_s), 10)
                if plan_res.ok:
                    chosen = pick
                    return
                unreachable.add(pick.id)
                last_fail = ("plan", str(plan_res.reason), plan_res.message)
                out["plan_failures"][str(plan_res.reason)] = out["plan_failures"].get(str(plan_res.reason), 0) + 1

        choose(list(placements), check)
        if chosen is None and obs.model_id is None and check is not None:
            # the hull is only the robot's guess of the shape (a partial cloud's hull can tip where
            # the object would not: a bowl's rim with the fingers' sector missing): when it passes
            # none, the scorer's order stands unchecked, as without the check
            out["unchecked_fallback"] = True
            choose([p for p in placements if p.id not in unreachable], None)
        if chosen is None or plan_res is None:
            return fail(*last_fail)
        out["executed_rank"] = int(chosen.extra["rank"])
        out["slide"] = bool(plan_res.data.get("slide", False))    # slid in sideways (PlanConfig.slide_tilt_deg)

        # --- place (ground truth pose at release recorded for scoring) ---------------------------
        release: list[FloatArray] = []

        def watch() -> None:
            if not release and not robot.hand.is_closed():
                release.append(body_pose(client, body, com))

        # finger sensing loses contact while the grasp constraint still holds the object (polar.py),
        # so the place skill's drop watch is off; a real drop shows in the ground-truth scoring
        res = _run(PlaceSkill(robot, PlaceConfig(check_grasp=False)),
                   PlaceGoal(job.object_id, chosen, plan_res.data["trajectory"]), cfg.max_ticks, watch)
        if not release:
            release.append(body_pose(client, body, com))
        place_fail = None if res.ok else ("place", str(res.reason), res.message)
        verify_fail = None
        if res.ok:
            cloud = o_local if obs.model_id is None else model.shape.sample_surface(3000, np.random.default_rng(0))[0]
            vres = _run(VerifySkill(robot, lambda o: cloud, VerifyConfig(max_offset_m=cfg.verify_max_offset)),
                        VerifyGoal(job.object_id, chosen, settle_s=cfg.settle_s),
                        cfg.max_ticks)
            # "hidden": the head sees nothing of where it was put (a glass under the stemware
            # holder's ceiling), so verify took the placement as planned, unjudged
            out["verify"] = ("ok" if vres.data.get("observed", True) else "hidden") if vres.ok else str(vres.reason)
            if not vres.ok:
                verify_fail = ("verify", str(vres.reason), vres.message)
        else:
            robot.sim_step(int(cfg.settle_s * 240))
        stable, why, W = _true_pose_ok(client, body, com, release[0], area_body, (floor, counter, table))
        out["stable"] = bool(stable and res.ok)
        out["preferred"] = bool(out["stable"] and preferred_mask(rule, release[0][None])[0])
        out["preferred_settled"] = bool(out["stable"] and preferred_mask(rule, W[None])[0])
        out["stability_reason"] = why
        # how far the object was at the release from where the robot believed it put it, and how
        # far it went after it
        if chosen.world2obj is not None:
            out["release_offset_mm"] = _cloud_offset_mm(transform_points(chosen.world2obj, o_local),
                                                        transform_points(release[0], obj.shape.sample_surface(
                                                            5000, np.random.default_rng(0))[0]))
        out["settle"] = _pose_gap(W, release[0])
        out["ok"] = bool(res.ok and verify_fail is None)
        if place_fail is not None:
            return fail(*place_fail)
        if verify_fail is not None:
            return fail(*verify_fail)
        out["seconds"] = round(time.perf_counter() - t_start, 1)
        return out
    finally:
        if tester is not None:
            tester.close()
        client.close()


def merge_clear(placements: list[Any], n_blocked: int, world2obj: FloatArray, scores: FloatArray,
                first_scores: FloatArray) -> list[Any]:
    """The ranked placements with more hand-clear ones merged in by score.

    Args:
        placements: rank_for_grasp's order: the clear ones, then the last ``n_blocked`` blocked.
        n_blocked: how many at the end are blocked for the hand.
        world2obj: (K, 4, 4) further placements, all clear for the hand (world frame).
        scores: (K,) their scores.
        first_scores: the scores of the placer's own candidates (a further placement's rank is
            where its score would sit among them).

    Returns:
        the clear placements (both sets) by decreasing score, then the blocked ones as given;
        further ones are ``Placement`` s with ids ``OBJECT@AREA#gK`` and ``extra`` rank and
        ``dense=True``.
    """
    from skills.goals import Placement  # noqa: PLC0415

    if not placements:
        raise ValueError("robot_trials.merge_clear: placements: expected the ranked placements, got none")
    if len(world2obj) != len(scores):
        raise ValueError(f"robot_trials.merge_clear: {len(world2obj)} poses but {len(scores)} scores")
    o, a = placements[0].object_id, placements[0].area_id
    ranked = np.sort(np.asarray(first_scores, dtype=np.float64))[::-1]
    more = [Placement(f"{o}@{a}#g{k}", o, a, world2obj=W, score=float(sc),
                      extra={"rank": int(np.sum(ranked > sc)) + 1, "dense": True})
            for k, (W, sc) in enumerate(zip(world2obj, scores, strict=True))]
    n_clear = len(placements) - n_blocked
    return sorted(placements[:n_clear] + more, key=lambda p: -p.score) + placements[n_clear:]


#: A hand pose (base frame) to take the handed-over object in: palm down, in front of the base.
_READY = (0.62, 0.0, 1.0)


def _handover(robot: Any, client: Any, body: int, com: FloatArray, obj: Any, cfg: TrialConfig,
              rng: np.random.Generator) -> FloatArray | None:
    """Put the object in the open hand at its (jittered) predefined grasp and close the fingers.

    The simulator moves the object (setup, like a person handing it over); the robot knows only
    that it holds it (finger sensing) and which grasp it was offered, and perceives it in the
    hand afterwards.

    Returns:
        the nominal grasp's ``hand2obj`` (4, 4) the robot believes in, or None when the fingers
        did not close on the object.
    """
    from skills.grasps import grasps_for  # noqa: PLC0415
    from worlds.bullet.bodies import set_body_pose  # noqa: PLC0415

    g = next((g for g in grasps_for(obj) if g.name == "side"), grasps_for(obj)[0])
    T = np.eye(4)
    T[:3, :3] = rot_x(np.pi) @ rot_z(np.pi / 2)
    T[:3, 3] = _READY
    res = robot.arm.ik(T, np.array([0.0, 0.6, 0.0, 1.6, 0.0, 0.9, 0.0]))
    if not res.success:
        return None
    robot.arm.reset(res.q)
    robot.hand.open()
    robot.sim_step(60)
    jit = np.eye(4)
    jit[:3, :3] = rot_z(np.radians(float(rng.uniform(-cfg.grasp_jitter_deg, cfg.grasp_jitter_deg))))
    jit[:3, 3] = rng.uniform(-cfg.grasp_jitter, cfg.grasp_jitter, 3) * (0.0, 1.0, 0.5)  # not across the pinch
    w2o = robot.true_world2hand() @ jit @ g.hand2obj
    robot.hand.close()
    for _ in range(360):
        set_body_pose(client, body, com, w2o)
        client.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])
        robot.sim_step(1)
        if robot.hand.held_body == body:
            break
    robot.sim_step(120)
    return g.hand2obj if robot.hand.held_body == body and robot.hand.grasped() else None


def _carry(robot: Any) -> None:
    """Bring the arm back to the ready pose (palm down in front of the base) after perceiving."""
    T = np.eye(4)
    T[:3, :3] = rot_x(np.pi) @ rot_z(np.pi / 2)
    T[:3, 3] = _READY
    res = robot.arm.ik(T, robot.arm.joint_positions())
    if res.success:
        robot.arm.set_joint_targets(res.q)
        robot.wait(4.0)


def _at(x: float, y: float, z: float) -> FloatArray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


__all__ = ["LIBRARY_OBJECTS", "TASKS", "TrialConfig", "TrialJob", "merge_clear", "run_trial"]
