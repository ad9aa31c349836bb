"""The ``grasp`` skill: perceive the object, pick a predefined grasp with IK, approach, close, lift.

Phases (each :meth:`step` advances the simulation at most ``max_steps_per_tick`` steps):

1. **locate**: look at the believed object pose (``belief(object_id)``, from the executive's
   world model, never simulator truth), capture one frame and refine the pose with
   :func:`skills.perceive.estimate_object_pose` (model cloud ICP; for an object lower than
   ``planar_below`` its x, y and yaw only); no belief or nothing there -> ``object_lost``;
2. **choose**: an object identified (the close view's recognition) as one the goal's
   ``requested`` does not name -> ``not_requested``, nothing moved; else the object's
   predefined grasps for the way it lies now
   (:func:`skills.grasps.grasps_for_pose`: top-down ones of its box when it has fallen over;
   yaw variants for symmetric ones) are tried in order; the first whose pre-grasp, grasp and
   lift hand poses all have IK (seeded along the chain) wins; grasps that slipped or closed on
   nothing on this object before go after the others; none: ``unreachable`` when the grasp
   point is beyond the arm's reach, else ``no_ik``;
3. **approach**: open the hand, move above the pre-grasp pose (with a ``scene``: along a
   collision-free joint path among the known obstacles, the direct one when it is free; no
   path -> the next grasp, none left -> ``planning_timeout``), then straight down the
   approach axis in small IK steps (simple Cartesian moves);
   A grasp that slipped or missed ``max_grasp_failures`` times on the object is not tried
   again; none left -> ``no_grasp``;
4. **close**: close the fingers and wait until they stop; not ``holding`` by finger sensing
   -> ``grasp_failed`` (the hand opens and backs off). A flat grasp (``Grasp.sweep``) lowers
   the palm as the fingers close, so the fingertips stay along the support (:meth:`_sweep`);
5. **lift** straight up and hold still for ``hold_s``; the fingers lose the object
   (``hand.state().holding`` false) -> ``grasp_slipped``; optionally the object is still
   observed at its pick position (``confirm_view``) -> ``grasp_slipped``.

SUCCESS data (:mod:`skills.goals`): ``holding``, ``world2obj`` (where it was), ``hand2obj``
(the believed object pose in the hand), ``grasp`` (name). An ``object_lost`` from the close
view (the place seen empty, or the object not there) carries ``place_empty=True``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform, transform_points
from placer_core.shapes import Shape
from skills.base import Fault, FaultInjector, SkillBase
from skills.goals import GraspGoal
from skills.grasps import FLAT, Grasp, fingertip_rise, grasps_for_pose
from skills.motion.collision import ArmCollisionChecker
from skills.motion.ompl_adapter import plan_joint_path
from skills.perceive import estimate_object_pose
from skills.perception.free_space import free_space
from skills.perception.temporal import average_frames
from skills.requests import is_requested
from skills.result import FailureReason, SkillResult
from skills.stow import escape_valid
from worlds.catalog import ObjectModel
from worlds.robot.arm_model import ArmModel
from worlds.robot.interface import CameraFrame, Robot

ARM_REACH = 1.0  # m from the shoulder to the palm, fully stretched (0.55 + 0.3 + 0.06 + palm)


class GraspConfig(BaseModel):
    """Grasp execution parameters.

    Attributes:
        max_steps_per_tick: physics steps per step().
        physics_hz: physics steps per second.
        cartesian_step: spacing of the IK waypoints of straight moves, m.
        above: height of the first (joint-space) pose above the pre-grasp, m.
        move_timeout_s: a waypoint not reached in this time is skipped over (last: failure).
        close_s: time allowed for the fingers to close.
        hold_s: wait after lifting before judging the grasp (slips show up).
        head_wait_s: time for the head to turn before the locate capture.
        locate_frames: depth frames averaged for the locate view, one per ``1 / frame_hz``
            (:func:`skills.perception.temporal.average_frames`: a thin object on the floor is
            inside one frame's noise).
        frame_hz: the camera's frame rate.
        model_points: model cloud samples used for pose refinement.
        refine: refine the believed pose by perception (False: trust the belief).
        n_yaw: yaw variants of yaw-free grasps.
        transit_margin: with a ``scene``, clearance of the arm and the open hand from the known
            obstacles on the way to the first pose above the object, m.
        transit_max_checks: the transit planner's budget of validity checks (work-bounded).
        transit_step: the planned transit is followed through waypoints this far apart, rad.
        max_grasp_failures: a grasp (by name) that slipped or closed on nothing this often on an
            object is not tried on it again; with none left the skill fails ``no_grasp`` before
            moving (measured in office-1 at 6740faa: a keyboard and a phone slipped from their
            grasps 21 times over 6 attempts, 60% of the mission's time, and were given up anyway).
        hidden_radius, hidden_above, hidden_min_points: too few points of the close view to
            locate the object, and fewer than ``hidden_min_points`` within ``hidden_radius`` in
            plan of its believed centre (up to ``hidden_above`` over it): the place is hidden
            from the head, and the object is grasped at its believed pose; more: it is not
            there (``object_lost``).
        planar_below: an object lower than this (m) as believed is refined by the close view in
            its x, y and yaw only (it rests on its support, :func:`skills.perceive.estimate_object_pose`
            ``planar_below``): its flat grasp is set from its bottom. polar bench grasp on the 19
            stationery, utensils and computer accessories: lifted 14 / 13 / 9 with the model /
            box / recognition (12 / 9 / 10 with the free 6-DoF fit); planar for every object, the
            91 models: 70 / 62 (68 / 66), taller boxes (plates, a glass, toys) lost their tops.
        sweep_substeps, sweep_max_angle: a sweeping close (flat objects, :meth:`GraspSkill._sweep`)
            re-aims the palm this many times per tick, until the least closed finger is at this
            proximal angle (rad; the open fingertips meet under the palm's centre at about 0.45).
        centroid_min_points: a close view with this many (and fewer than the 40 the model fit
            needs) points of the object moves its believed position to their centre.
        empty_fraction, empty_tol, empty_min_pixels: the close view sees through at least
            ``empty_fraction`` of the believed object (its model's surface at the belief, at least
            ``empty_min_pixels`` pixels with a return, ``empty_tol`` beyond it:
            :func:`skills.perception.free_space.free_space`) -> ``object_lost`` before the arm
            moves: the place is seen empty (knocked away since it was seen; measured in
            office-3 seed 0 at e6041ec: 7 of 22 failed grasps closed on nothing 13-36 cm from
            any object, at beliefs of objects knocked or carried off before). None: no test.
            0.85, not 0.6: in office-2 seed 0 at 25fa02e (0.6) 3 of 5 places seen empty held
            their objects, unmoved (68-79 % seen through: the box believed from afar is larger
            than the object), the 2 right ones were 92 and 100 % (office-1's 92 %).
        empty_inside_points: ... and fewer than this many of the close view's points lie inside
            the believed object's box (its model's extent at the belief, ``empty_tol`` wider,
            less what lies within ``empty_floor`` above its lowest point: the support under
            it). Why: a place is empty only if nothing stands there; a box believed from afar
            larger than its object is seen through around the object, whose own points lie
            inside the box.
        empty_floor: see ``empty_inside_points``, m.
    """

    model_config = ConfigDict(extra="forbid")
    max_steps_per_tick: int = 24
    physics_hz: float = 240.0
    cartesian_step: float = 0.03
    above: float = 0.1
    move_timeout_s: float = 4.0
    close_s: float = 1.5
    hold_s: float = 1.0
    head_wait_s: float = 1.0
    locate_frames: int = 4
    frame_hz: float = 30.0
    model_points: int = 3000
    refine: bool = True
    n_yaw: int = 8
    transit_margin: float = 0.01
    transit_max_checks: int = 6000
    transit_step: float = 0.05
    max_grasp_failures: int = 2
    hidden_radius: float = 0.03
    hidden_above: float = 0.1
    hidden_min_points: int = 10
    centroid_min_points: int = 15
    planar_below: float = FLAT
    sweep_substeps: int = 4
    sweep_max_angle: float = 0.6
    empty_fraction: float | None = 0.85
    empty_tol: float = 0.03
    empty_min_pixels: int = 30
    empty_inside_points: int = 30
    empty_floor: float = 0.015


class GraspSkill(SkillBase):
    """Grasp and lift an object with one of its predefined grasps (see the module docstring).

    Args:
        robot: the robot.
        model_of: ``object_id -> ObjectModel`` (or None when unknown).
        belief: ``object_id -> (4, 4) believed world2obj`` (or None when unknown).
        config: parameters.
        injector: shared fault script.
    """

    name = "grasp"
    goal_type = GraspGoal

    def __init__(self, robot: Robot, model_of: Callable[[str], ObjectModel | None],
                 belief: Callable[[str], FloatArray | None], config: GraspConfig | None = None,
                 injector: FaultInjector | None = None,
                 recognise: Callable[[str, FloatArray, FloatArray, CameraFrame | None], bool | None] | None = None,
                 scene: Callable[[str], Sequence[tuple[Shape, FloatArray]]] | None = None,
                 scene_ids: Callable[[str], Sequence[str | None]] | None = None) -> None:
        super().__init__(injector)
        # scene(object_id) -> the known obstacles but that object ((Shape, world2shape), world):
        # the move to the first pose above the object is planned among them (OMPL, the direct
        # joint path first), not a bare joint move (measured in tidy-small seed 0 at f23b135:
        # the swing from the stowed pose to above the small bottle flung the placed mug off the
        # table); None: a bare joint move
        self.scene = scene
        # scene_ids(object_id) -> for each of scene(object_id)'s obstacles, the perceived
        # object it is (None: the static map): an approach pose that collides names them
        self.scene_ids = scene_ids
        self.arm_model = ArmModel()
        self.robot = robot
        self.model_of = model_of
        self.belief = belief
        # recognise(object_id, view_points_world, view_colors, frame) -> whether it identified the object (True), or
        # not (False), updating the robot's knowledge (model_of/belief may change: identified, or
        # found moved), or None: the view shows the object is not where believed (object_lost);
        # called once from close range
        self.recognise = recognise
        self.config = config or GraspConfig()
        self._clouds: dict[str, FloatArray] = {}
        self.info: dict[str, Any] = {}
        #: object id -> {grasp name: times it slipped or closed on nothing}; grasps that failed
        #: on an object are tried after the others (measured in office-1 at 2fdbb6b: a 2 cm thick
        #: phone slipped from the top grasp 9 times over 3 attempts, 2600 ticks, then its edge
        #: grasp, never tried before, held it at once)
        self.failures: dict[str, dict[str, int]] = {}

    # --- skill ---------------------------------------------------------------------------
    def _start(self, goal: GraspGoal) -> None:
        self._phase = "look"
        self._t = 0.0
        self._queue: list[tuple[FloatArray, float]] = []
        self._grasp: Grasp | None = None
        self._world2obj = np.eye(4)
        self._was_holding = False
        self._hand2obj = np.eye(4)
        self._sweeping = False
        self._sweep_q = np.zeros(7)
        self.info = {}

    def _step(self) -> SkillResult:
        r, cfg = self.robot, self.config
        oid = self.goal.object_id
        if self._phase == "look":
            model, prior = self.model_of(oid), self.belief(oid)
            if model is None or prior is None:
                return SkillResult.failure(FailureReason.OBJECT_LOST, f"no belief about {oid}")
            self._model, self._world2obj = model, np.asarray(prior, dtype=np.float64)
            if not cfg.refine and self.recognise is None:
                self._phase = "choose"
                return SkillResult.running("using the believed pose")
            r.camera.look_at(self._world2obj[:3, 3])
            self._t, self._phase = 0.0, "locate"
            return SkillResult.running("looking at the object")
        if self._phase == "locate":
            if self._tick() < cfg.head_wait_s:
                return SkillResult.running("turning the head")
            frame = self._still_view()
            view, colors = frame.points, frame.colors
            found = self.recognise(oid, view, colors, frame) if self.recognise is not None else False
            if found is None and not self._hidden(view):   # the close view shows it is not where it was believed
                return SkillResult.failure(FailureReason.OBJECT_LOST, f"{oid} is not where it was believed",
                                           place_empty=True)
            if self.recognise is not None:   # the knowledge may have changed (identified, or found moved)
                model, prior = self.model_of(oid), self.belief(oid)
                if model is not None and prior is not None:
                    self._model, self._world2obj = model, np.asarray(prior, dtype=np.float64)
            empty = self._seen_empty(frame)
            if empty is not None:
                return SkillResult.failure(FailureReason.OBJECT_LOST, f"{oid}'s place is seen empty ({empty:.0%} of it "
                                           "seen through)", seen_through=empty, place_empty=True)
            if found is None:   # out of sight from here: what was believed stands
                found = False
            if found:
                # identified from close range: grasp the library model at its registered pose
                self.info["recognised"] = self._model.id
                self._phase = "choose"
                return SkillResult.running(f"recognised {oid} as {self._model.id}")
            if not cfg.refine:
                self._phase = "choose"
                return SkillResult.running("using the believed pose")
            est = estimate_object_pose(view, self._world2obj, self._cloud(self._model), colors=colors,
                                       planar_below=cfg.planar_below)
            self.info["locate_fitness"] = est.fitness
            if est.n_points < 40:
                if self._hidden(view):
                    # the spot is out of sight (a pen on the floor just ahead of the base, under
                    # the head's line over the base's front: measured in office-1, no point within
                    # 2 cm of it), not seen empty: grasp it where it was seen from afar
                    self.info["locate"] = "hidden"
                    self._phase = "choose"
                    return SkillResult.running(f"{oid} hidden from here: grasping at the believed pose")
                if est.n_points >= cfg.centroid_min_points and est.centroid is not None:
                    # a few points of a small object (a pen 1.7 m away: 27): too few to fit the
                    # model to, enough to say where it lies; its believed pose moves there
                    self._world2obj = self._world2obj.copy()
                    self._world2obj[:2, 3] = est.centroid[:2]
                    self.info["locate"] = "centroid"
                    self._phase = "choose"
                    return SkillResult.running(f"located {oid} by its {est.n_points} points' centre")
                return SkillResult.failure(FailureReason.OBJECT_LOST, f"{oid} not seen where believed",
                                           points=est.n_points)
            if est.ok:
                self._world2obj = est.world2obj
            self._phase = "choose"
            return SkillResult.running(f"located {oid} (fitness {est.fitness:.2f})")
        if self._phase == "choose":
            if self.goal.requested is not None and self._model.category is not None and not is_requested(
                    self.goal.requested, self._model.id, self._model.category):
                # identified from close range as something not asked for; an unidentified one is
                # grasped, and the in-hand views tell (the registry's perceive_object)
                return SkillResult.failure(FailureReason.NOT_REQUESTED, f"{oid} is a {self._model.id} ("
                                           f"{self._model.category}), not one of " + ", ".join(self.goal.requested),
                                           holding=None)
            failed = self.failures.get(oid, {})
            names = {g.name for g in grasps_for_pose(self._model, self._world2obj, n_yaw=1)}
            if names and all(failed.get(n, 0) >= cfg.max_grasp_failures for n in names):
                return SkillResult.failure(FailureReason.NO_GRASP, "every grasp slipped or missed on it: " + ", ".join(
                    f"{n} {failed[n]}x" for n in sorted(names)), holding=None)
            return self._choose()
        if self._phase == "move":
            return self._move()
        if self._phase == "close":
            if self._sweeping:
                self._sweep()
                return SkillResult.running("closing along the support")
            if self._tick() < cfg.close_s:
                return SkillResult.running("closing")
            st = r.hand.state()
            if not st.holding:
                self._back_off()
                self._record_failure()
                return SkillResult.failure(FailureReason.GRASP_FAILED, "the fingers closed on nothing",
                                           holding=None, contacts=st.contacts)
            self._was_holding = True
            self._hand2obj = invert_transform(r.base.odometry() @ r.arm.fk()) @ self._world2obj
            self._queue = self._lift_queue()
            self._phase, self._next = "move", "hold"
            return SkillResult.running("closed on the object")
        if self._phase == "hold":
            if self._tick() < cfg.hold_s:
                if not r.hand.state().holding:
                    return self._slipped()
                return SkillResult.running("holding still")
            if not r.hand.state().holding:
                return self._slipped()
            return SkillResult.success(f"grasped {oid} ({self._grasp.name if self._grasp else '?'})", holding=oid,
                                       world2obj=self._world2obj.copy(),
                                       hand2obj=self._hand2obj.copy(),
                                       grasp=self._grasp.name if self._grasp else None, **self.info)
        raise RuntimeError(f"grasp: unknown phase {self._phase}")

    def _cancel(self) -> None:
        self.robot.arm.set_joint_targets(self.robot.arm.joint_positions())  # halt where it is, keep the grip

    def _on_fault(self, fault: Fault) -> None:
        if fault.reason in (FailureReason.GRASP_SLIPPED, FailureReason.DROPPED):
            self.robot.hand.open()

    # --- helpers -------------------------------------------------------------------------
    def _hidden(self, view: FloatArray) -> bool:
        """Whether the view (N, 3, world) shows nothing at the believed object's place.

        Nothing of the floor, of the object or of anything over it within ``hidden_radius`` in
        plan (up to ``hidden_above`` over its believed centre): the place is out of sight, not
        seen empty (an object gone from a place in sight leaves the floor or its support there).
        """
        cfg = self.config
        c = self._world2obj[:3, 3]
        if not len(view):
            return True
        near = ((np.hypot(view[:, 0] - c[0], view[:, 1] - c[1]) <= cfg.hidden_radius)
                & (view[:, 2] <= c[2] + cfg.hidden_above))
        return int(near.sum()) < cfg.hidden_min_points

    def _seen_empty(self, frame: CameraFrame) -> float | None:
        """The seen-through fraction of the believed object when the view shows its place empty, else None."""
        cfg = self.config
        if cfg.empty_fraction is None:
            return None
        cloud = self._cloud(self._model)
        surface = transform_points(self._world2obj, cloud)
        fs = free_space(frame.depth, frame.intrinsics, frame.world2camera, surface, cfg.empty_tol)
        if fs.pixels < cfg.empty_min_pixels or fs.fraction < cfg.empty_fraction:
            return None
        lo, hi = cloud.min(axis=0) - cfg.empty_tol, cloud.max(axis=0) + cfg.empty_tol
        local = transform_points(invert_transform(self._world2obj), frame.points)
        above = frame.points[:, 2] >= surface[:, 2].min() + cfg.empty_floor   # the support under it is not it
        inside = int(np.count_nonzero(np.all((local >= lo) & (local <= hi), axis=1) & above))
        self.info["empty_inside_points"] = inside
        return fs.fraction if inside < cfg.empty_inside_points else None

    def _still_view(self) -> CameraFrame:
        """The still head's view: ``locate_frames`` frames averaged (``temporal.average_frames``)."""
        cfg = self.config
        if cfg.locate_frames <= 1:
            return self.robot.camera.capture()
        frames = [self.robot.camera.capture()]
        for _ in range(cfg.locate_frames - 1):
            self.robot.sim_step(max(1, int(round(cfg.physics_hz / cfg.frame_hz))))
            frames.append(self.robot.camera.capture())
        try:
            f = average_frames(frames)
        except ValueError:   # the head still moving: the latest frame alone
            self.info["locate_frames"] = 1
            f = frames[-1]
        return f

    def _tick(self) -> float:
        self.robot.sim_step(self.config.max_steps_per_tick)
        self._t += self.config.max_steps_per_tick / self.config.physics_hz
        return self._t

    def _cloud(self, model: ObjectModel) -> FloatArray:
        if model.id not in self._clouds:
            self._clouds[model.id] = model.shape.sample_surface(self.config.model_points, np.random.default_rng(0))[0]
        return self._clouds[model.id]

    def _line(self, A: FloatArray, B: FloatArray, q0: FloatArray) -> list[tuple[FloatArray, float]] | None:
        """IK waypoints (q, tol) along the straight hand line A -> B (base frame), or None."""
        n = max(1, int(np.ceil(np.linalg.norm(B[:3, 3] - A[:3, 3]) / self.config.cartesian_step)))
        out, q = [], q0
        for t in np.linspace(0, 1, n + 1)[1:]:
            T = B.copy()
            T[:3, 3] = A[:3, 3] + t * (B[:3, 3] - A[:3, 3])
            res = self.robot.arm.ik(T, q)
            if not res.success:
                return None
            q = res.q
            out.append((q, 0.05 if t < 1 else 0.01))
        return out

    def _choose(self) -> SkillResult:
        r, cfg = self.robot, self.config
        base2obj = invert_transform(r.base.odometry()) @ self._world2obj
        q_now = r.arm.joint_positions()
        tried = unplanned = colliding = 0
        blockers: list[str] = []
        far = True
        for g0 in self._ranked():
            for g in g0.variants(cfg.n_yaw):
                tried += 1
                grasp = base2obj @ g.obj2hand
                pre = grasp.copy()
                pre[:3, 3] -= g.approach * grasp[:3, 2]
                above = pre.copy()
                above[2, 3] += cfg.above
                lift = grasp.copy()
                lift[2, 3] += g.lift
                if np.linalg.norm(grasp[:3, 3] - r.arm.base2shoulder[:3, 3]) <= ARM_REACH:
                    far = False
                first = r.arm.ik(above, q_now)
                if not first.success:
                    continue
                down = self._line(above, grasp, first.q)
                if down is None:
                    continue
                up = self._line(grasp, lift, down[-1][0])
                if up is None:
                    continue
                transit, met = self._transit(q_now, first.q, g.splay)
                if transit is None:
                    unplanned += 1
                    if met is not None:   # the pose above the object itself collides
                        colliding += 1
                        blockers.extend(b for b in met if b not in blockers)
                    continue
                self._grasp, self._base2grasp, self._lift = g, grasp, up
                self._queue = transit + [(first.q, 0.02)] + down
                splay = getattr(self.robot.hand, "set_splay", None)  # hands without a pre-shape: straight
                if splay is not None:
                    splay(g.splay)
                self.robot.hand.open()
                spread = getattr(self.robot.hand, "set_spread", None)  # hands without a spread: fixed
                if spread is not None:
                    spread(g.spread)
                self._phase, self._next, self._t = "move", "close", 0.0
                return SkillResult.running(f"grasp {g.name} chosen ({tried} tried)")
        if far:
            return SkillResult.failure(FailureReason.UNREACHABLE, "the object is beyond the arm's reach", tried=tried)
        if unplanned and colliding == unplanned:
            # every grasp with IK has the arm or the open hand in something above the object:
            # re-approaching from elsewhere rarely changes that; the perceived objects in the
            # way are named, for the executive to tidy them first (office-2 seed 0 at c179a4c:
            # a toy's fingers met an upright object 9 cm beside it 9 times, each reported a
            # planning timeout, and a box believed around a mug in a cabinet blocked it 6 times)
            what = f"objects {', '.join(blockers)}" if blockers else "the furniture"
            others = " (the others had no IK)" if colliding < tried else ""
            return SkillResult.failure(FailureReason.COLLISION,
                                       f"the approach of {colliding} of {tried} grasps meets {what}{others}",
                                       tried=tried, blockers=tuple(blockers))
        if unplanned:
            return SkillResult.failure(FailureReason.PLANNING_TIMEOUT,
                                       f"no collision-free arm path to {unplanned} of {tried} grasps (the others "
                                       "had no IK)", tried=tried)
        return SkillResult.failure(FailureReason.NO_IK, f"no IK for any of {tried} grasps", tried=tried)

    def _transit(self, q0: FloatArray, q1: FloatArray, splay: float = 0.0
                 ) -> tuple[list[tuple[FloatArray, float]] | None, list[str] | None]:
        """A collision-free joint path to ``q1`` (hand open at ``splay``), and what ``q1`` meets.

        The path: waypoints, [] without a scene, None when none was found. What ``q1`` meets:
        when ``q1`` itself collides, the perceived objects it touches (maybe none: the static
        map), else None.
        """
        if self.scene is None:
            return [], None
        cfg, arm = self.config, self.robot.arm
        obstacles = list(self.scene(self.goal.object_id))
        checker = ArmCollisionChecker(self.arm_model, obstacles, None, cfg.transit_margin, 0.0,
                                      np.asarray(self.robot.base.odometry(), dtype=np.float64), (-splay,) * 3,
                                      distal_angles=(0.0, 0.0, 0.0))
        lower, upper = np.asarray(arm.lower), np.asarray(arm.upper)
        out = plan_joint_path(np.clip(q0, lower, upper), q1, escape_valid(checker, np.clip(q0, lower, upper), 0.35),
                              lower, upper, "RRTConnect", 20.0, 0.05, 0.01, 0, max_checks=cfg.transit_max_checks)
        self.info["transit"] = out.status
        if not out.ok or out.path is None:
            if out.status != "invalid goal":
                return None, None
            hit = sorted({k for _, k in checker.report(q1).world})
            ids = list(self.scene_ids(self.goal.object_id)) if self.scene_ids is not None else []
            return None, [str(ids[k]) for k in hit if k < len(ids) and ids[k] is not None]
        pts: list[FloatArray] = []
        for a, b in zip(out.path[:-1], out.path[1:], strict=True):
            k = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / cfg.transit_step)))
            pts.extend(a + (b - a) * (j / k) for j in range(1, k + 1))
        return [(q, cfg.transit_step) for q in pts[:-1]], None   # passed within a step: corners cut little

    def _sweep(self) -> None:
        """One tick of a sweeping close (:attr:`skills.grasps.Grasp.sweep`): the palm follows the fingers down.

        In ``sweep_substeps`` slices of the tick, the palm's target goes down the approach axis
        by :func:`skills.grasps.fingertip_rise` of the least closed finger (so no fingertip is
        driven into the support), by IK from the last target. It ends once that finger passes
        ``sweep_max_angle`` or every finger touches something; the close then goes on as any
        other (``close_s`` from the start of the sweep).
        """
        r, cfg = self.robot, self.config
        n = max(1, cfg.max_steps_per_tick // cfg.sweep_substeps)
        for _ in range(cfg.sweep_substeps):
            st = r.hand.state()
            theta = min(st.finger_angles)
            if theta >= cfg.sweep_max_angle or all(st.contacts):
                self._sweeping = False
                break
            T = self._base2grasp.copy()
            T[:3, 3] += max(0.0, fingertip_rise(theta)) * T[:3, 2]   # hand z: the approach, into the support
            res = r.arm.ik(T, self._sweep_q)
            if res.success:
                self._sweep_q = res.q
                r.arm.set_joint_targets(res.q)
            r.sim_step(n)
            self._t += n / cfg.physics_hz
        if self._t >= cfg.close_s:
            self._sweeping = False

    def _lift_queue(self) -> list[tuple[FloatArray, float]]:
        return list(self._lift)

    def _move(self) -> SkillResult:
        r = self.robot
        if not self._queue:
            self._phase, self._t = self._next, 0.0
            if self._next == "close":
                r.hand.close()
                self._sweeping = self._grasp is not None and self._grasp.sweep
                self._sweep_q = r.arm.joint_positions()
            return SkillResult.running(f"-> {self._next}")
        q, tol = self._queue[0]
        r.arm.set_joint_targets(q)
        t = self._tick()
        if self._was_holding and not r.hand.state().holding:
            return self._slipped()
        if r.arm.at_target(tol) if tol < 0.03 else bool(np.all(np.abs(r.arm.joint_positions() - q) < tol)):
            self._queue.pop(0)
            self._t = 0.0
        elif t > self.config.move_timeout_s:
            if len(self._queue) > 1:
                self._queue.pop(0)
                self._t = 0.0
            else:
                self._queue.pop(0)  # settled as close as it gets (contact): carry on
        return SkillResult.running("moving the arm")

    def _record_failure(self) -> None:
        if self._grasp is not None:
            seen = self.failures.setdefault(self.goal.object_id, {})
            seen[self._grasp.name] = seen.get(self._grasp.name, 0) + 1

    def _ranked(self) -> list[Grasp]:
        """The grasps for the way the object lies that may still be tried, least failed first (stable)."""
        return self._ranked_for(self.goal.object_id, self._model, self._world2obj)

    def _ranked_for(self, object_id: str, model: ObjectModel, world2obj: FloatArray) -> list[Grasp]:
        failed = self.failures.get(object_id, {})
        grasps = grasps_for_pose(model, world2obj, n_yaw=self.config.n_yaw)
        fresh = [g for g in grasps if failed.get(g.name, 0) < self.config.max_grasp_failures]
        return sorted(fresh, key=lambda g: failed.get(g.name, 0))

    def palm_targets(self, object_id: str, limit: int = 8) -> list[tuple[FloatArray, FloatArray]]:
        """The world palm poses (above, at the grasp) of the grasps :meth:`_choose` would try now.

        From the object's believed model and pose, in the skill's order (least failed first,
        each yaw variant), at most ``limit``: the pose above the pre-grasp (the arm's first,
        planned move) and the grasp itself (the end of the line down). [] without a belief.
        From a base pose without IK for both poses of a pair, that grasp fails ``no_ik`` there.
        """
        model, prior = self.model_of(object_id), self.belief(object_id)
        if model is None or prior is None:
            return []
        W = np.asarray(prior, dtype=np.float64)
        out: list[tuple[FloatArray, FloatArray]] = []
        for g0 in self._ranked_for(object_id, model, W):
            for g in g0.variants(self.config.n_yaw):
                grasp = W @ g.obj2hand
                above = grasp.copy()
                above[:3, 3] -= g.approach * grasp[:3, 2]
                above[2, 3] += self.config.above
                out.append((above, grasp))
                if len(out) >= limit:
                    return out
        return out

    def _slipped(self) -> SkillResult:
        self._record_failure()
        self.robot.arm.set_joint_targets(self.robot.arm.joint_positions())
        self.robot.hand.open()
        return SkillResult.failure(FailureReason.GRASP_SLIPPED, "the object slipped out of the hand", holding=None)

    def _back_off(self) -> None:
        r = self.robot
        r.hand.open()
        q = r.arm.joint_positions()
        T = r.arm.fk(q)
        T[2, 3] += 0.1
        res = r.arm.ik(T, q)
        r.arm.set_joint_targets(res.q if res.success else q)


__all__ = ["ARM_REACH", "GraspConfig", "GraspSkill"]
