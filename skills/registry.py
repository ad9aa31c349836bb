"""The composition of the real skills into the registry the executive drives.

:func:`build_skills` wires every skill of :data:`skills.goals.SKILL_NAMES` to one robot and
one shared :class:`~skills.knowledge.Knowledge`, and adds the adapters between them:

- what the executive's blackboard does not carry (the grasp's ``hand2obj``, the object's model
  once recognised in the hand) is kept in a :class:`TidyState` and fed to ``plan``, ``verify``
  and ``put_back``;
- each skill's result updates the knowledge: the grasp's refined pose, the in-hand
  recognition (an object recognised only in the hand is reported as "not what was expected",
  so the tree re-infers its placement with the real model), the placed and verified poses;
- ``navigate`` keeps clear of the perceived objects but the approached and the held one;
- the arm's tabulated reach (:mod:`skills.navigation.reach_table`) prunes ``navigate``'s base
  poses before IK, and keeps ``infer_strategy`` to placements some free base pose reaches;
- ``plan`` sees the static map, the floor and the other perceived objects as obstacles, the
  held object as its model (or its observed box) at the grasp's ``hand2obj``; placements are
  aimed ``place_lift`` above the candidate pose (the descent stops on contact);
- ``put_back`` (:class:`skills.put_back.PutBackSkill`) has its own plan/place instances.

Nothing here touches the simulator: the robot is used through :mod:`worlds.robot.interface`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from placer_core.geometry import FloatArray, invert_transform, transform_points
from placer_core.multi import PreferenceModel, StabilityModel
from placer_core.shapes import Shape
from skills.base import FaultInjector
from skills.close_recognition import CloseRecognitionConfig, close_view_points, recognise_close
from skills.goals import InferStrategyGoal, NavigateGoal, PlanGoal
from skills.grasp import GraspConfig, GraspSkill
from skills.infer import InferConfig, InferStrategySkill, MapAreaModel, object_geometry
from skills.knowledge import Knowledge, PerceivedObject
from skills.localise import LocaliseSkill
from skills.navigate import NavigateConfig, NavigateSkill
from skills.navigation.connectivity import Reachable
from skills.navigation.footprint import FootprintMap, clear_of_base
from skills.navigation.reach import near_no_path, se2_of
from skills.navigation.reach_table import ExcludingReachability, PointReachability, ReachTable, load_reach_table
from skills.perceive import PerceiveObjectSkill
from skills.perception.clouds import nearest_distances, upright_box_pose
from skills.perception.localisation import RoomMap
from skills.perception.registration import ModelLibrary
from skills.place import PlaceSkill
from skills.plan import MotionScene, PlanSkill
from skills.put_back import ORIGIN_AREA, PutBackSkill, clear_of_origin
from skills.rank_grasp import RankForGraspSkill
from skills.requests import is_requested
from skills.result import FailureReason, SkillResult, SkillStatus
from skills.segment import SegmentConfig, SegmentSkill
from skills.stow import StowConfig, StowSkill
from skills.survey import NextViewConfig, NextViewSkill
from skills.verify import CheckPlacement, VerifySkill
from worlds.robot.interface import CameraFrame, Robot


@dataclass
class TidyState:
    """What the skills share beyond the knowledge (held-object geometry).

    Attributes:
        hand2obj: object id -> (4, 4) its pose in the hand (grasp, then in-hand perception).
        origin: object id -> (4, 4) where it was picked.
        recognised: object id -> the model recognised in the hand.
        events: one line per knowledge update, for the report.
        cluster: object id -> (segmented cloud, its colours, box pose) before a close-range recognition.
        rejected: object id -> models a failed grasp disproved.
        first_seen: object id -> (4, 4) where segmentation first saw it (what it is, for reports).
        grasped: the object the last successful grasp took (held while the hand holds anything).
        unreachable_at: object id -> (3,) world points of its placements that the navigation
            found no base pose for while it was held (the strategy keeps every object clear of
            them: :func:`remembered_unreachable`).
        place_seed: (7,) the IK solution of the place pose the last navigation chose its base
            pose by (NavigateSkill's ``place_q``), for the plan to start from; None after any
            other navigation.
        no_path_poses: (x, y, yaw) base poses the navigation's planner found no path to since
            an object was last put down (placed or put back: the floor changed); the strategy's
            reach test does not stand the base near them (:func:`clear_of_no_path`).
        doubted: objects believed as a box (no model recognised) that a grasp closed on nothing
            at or slipped from: the next close view re-detects them (:func:`redetect_reason`).
    """

    hand2obj: dict[str, FloatArray] = field(default_factory=dict)
    origin: dict[str, FloatArray] = field(default_factory=dict)
    recognised: dict[str, str | None] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    cluster: dict[str, tuple[FloatArray, FloatArray, FloatArray]] = field(default_factory=dict)
    rejected: dict[str, set[str]] = field(default_factory=dict)
    first_seen: dict[str, FloatArray] = field(default_factory=dict)
    grasped: str | None = None
    unreachable_at: dict[str, list[FloatArray]] = field(default_factory=dict)
    place_seed: FloatArray | None = None
    no_path_poses: list[FloatArray] = field(default_factory=list)
    doubted: set[str] = field(default_factory=set)


#: failed grasps that cast doubt on a box belief: the hand went where the box was believed and
#: found nothing to hold (measured in office-1 and office-3 seed 0 at f23a575: 21 of 26 such
#: failures printed were 4-108 cm from the nearest object: a second belief of an object taken
#: already, a standing box since knocked over, the rug's edge taken for an object)
BOX_DOUBT_REASONS = frozenset({FailureReason.GRASP_FAILED, FailureReason.GRASP_SLIPPED})


def doubt_box(state: TidyState, oid: str, res: SkillResult, recognised: bool) -> bool:
    """After a grasp of ``oid``: doubt its box belief when the grasp found nothing to hold there.

    A recognised model is not doubted here: the recognition itself is dropped
    (``SkillSettings.doubt_recognition_after``). Returns whether the belief is doubted now.
    """
    if not res.ok and not recognised and res.reason in BOX_DOUBT_REASONS:
        state.doubted.add(oid)
    return oid in state.doubted


def forget_lost(knowledge: Knowledge, state: TidyState, oid: str, res: SkillResult) -> bool:
    """Forget ``oid`` when a grasp's close view saw its place empty (``place_empty``); whether it did."""
    if res.reason != FailureReason.OBJECT_LOST or not res.data.get("place_empty") or oid not in knowledge.objects:
        return False
    at = knowledge.objects.pop(oid).world2obj[:3, 3]
    state.cluster.pop(oid, None)
    state.doubted.discard(oid)
    state.events.append(f"{oid}: forgotten, its place at {at.round(2)} seen empty")
    return True


def redetect_reason(state: TidyState, oid: str, close: FloatArray, cloud: FloatArray, tol: float,
                    min_points: int = 40, doubted_min_points: int = 10) -> str | None:
    """Why the close view's object points ``close`` (N, 3, world) replace the belief of ``oid``, else None.

    ``cloud`` (M, 3, world) is the believed object's. With ``min_points`` points or more, less
    than half of them within ``tol`` of the cloud: it moved since it was seen. Its box doubted
    after a failed grasp (:func:`doubt_box`): re-detected from whatever the view shows, from
    ``doubted_min_points`` points on (fewer: it is not there, the caller's to say).
    """
    if not len(cloud):
        return None
    if len(close) >= min_points and _explained(close, cloud, tol) < 0.5:
        return "moved since seen"
    # a doubted belief is not kept for want of points: between the two thresholds it stood
    # undoubted, and the next grasp went to the same place (measured in office-2 seed 0 at
    # c19511a: a pen's box, 190 points seen from afar and 3.9 cm too high, closed on nothing
    # twice with no re-detection between, and the pen was given up)
    if oid in state.doubted and len(close) >= doubted_min_points:
        return "doubted after a failed grasp"
    return None


def remember_no_path(state: TidyState, res: SkillResult) -> None:
    """Keep the poses an ``unreachable`` navigation found no base path to (its ``no_path_poses``)."""
    if res.reason == FailureReason.UNREACHABLE:
        state.no_path_poses.extend(np.asarray(p, dtype=np.float64) for p in res.data.get("no_path_poses", ()))


def clear_of_no_path(connected: Callable[[tuple[float, float, float]], bool], state: TidyState,
                     radius: float) -> Callable[[tuple[float, float, float]], bool]:
    """``connected``, less the base poses within ``radius`` of the remembered no-path poses.

    The navigation rules those poses out once its planner found no path to one of them (its
    ``unreachable_radius``, :func:`skills.navigation.reach.near_no_path`); the strategy's reach
    test must too, or it keeps choosing the placements only they reach (measured in apt-1 seed
    0 at f7dadab: 61 navigations to a held object's placement failed so, on the far side of the
    dining table and in the kitchen cabinet, one placement after another).
    """
    if not state.no_path_poses:
        return connected
    blocked = near_no_path(state.no_path_poses, radius)
    return lambda pose: connected(pose) and not blocked(pose)


def remembered_unreachable(state: TidyState) -> FloatArray:
    """(K, 3) world points the navigation found no base pose for, while holding any object.

    Shared by every object: what rules a base pose out there is the room (the furniture around
    the point, the objects on the floor) and the arm, more than the held object (measured in
    office-1 seed 0 at 76652a5: a box and then a book were each sent to the same six points of
    the open drawer, against the wall, and both given up no_placement).
    """
    pts = [p for points in state.unreachable_at.values() for p in points]
    return np.array(pts, dtype=np.float64).reshape(-1, 3)


class ObservedSkill:
    """A skill whose final result passes through ``hook(goal, result) -> result``."""

    def __init__(self, inner: Any, hook: Callable[[Any, SkillResult], SkillResult]) -> None:
        self.inner = inner
        self.name = inner.name
        self.goal_type = getattr(inner, "goal_type", None)
        self.hook = hook
        self._goal: Any = None
        self._done: SkillResult | None = None

    @property
    def injector(self) -> FaultInjector | None:
        """The inner skill's injector."""
        return getattr(self.inner, "injector", None)

    def start(self, goal: Any) -> None:
        """Start the inner skill."""
        self._goal, self._done = goal, None
        self.inner.start(goal)

    def step(self) -> SkillResult:
        """Step the inner skill; the final result goes through the hook once."""
        if self._done is not None:
            return self._done
        res = self.inner.step()
        if res.done:
            self._done = self.hook(self._goal, res)
            return self._done
        return res

    def cancel(self) -> None:
        """Cancel the inner skill."""
        self.inner.cancel()


def _explained(points: FloatArray, cloud: FloatArray, tol: float) -> float:
    """Fraction of ``points`` (N, 3) within ``tol`` of ``cloud`` (M, 3), both world frame."""
    return float(np.mean(nearest_distances(points, cloud) <= tol)) if len(points) and len(cloud) else 0.0


def _move_object(o: PerceivedObject, world2obj: FloatArray) -> None:
    """Believe ``o`` at ``world2obj`` (4, 4) now: its pose and its world-frame cloud move together."""
    W = np.asarray(world2obj, dtype=np.float64)
    if len(o.cloud):
        o.cloud = transform_points(W @ invert_transform(o.world2obj), o.cloud)
    o.world2obj = W.copy()


def _upright(world2obj: FloatArray, observed: FloatArray, model_cloud: FloatArray, slack: float = 1.5) -> FloatArray:
    """The registered pose, or the same turned upright when that explains the view about as well.

    A partial view of a near-symmetric object (a mug seen from above: a disc and a ring)
    registers upside down as readily as upright (measured: tidy-small's mug came out with its z
    down, leaving its top grasp under the floor).  Objects found resting stand upright far more
    often, so the flip about the object's x axis is kept when its mean point-to-model distance
    is within ``slack`` times that of the registered pose.

    Args:
        world2obj: (4, 4) registered pose.
        observed: (N, 3) world points of the object.
        model_cloud: (M, 3) model surface samples (object frame).
        slack: tolerated ratio of mean distances.
    """
    if world2obj[2, 2] > -0.5:
        return world2obj
    from scipy.spatial import cKDTree  # noqa: PLC0415

    tree = cKDTree(model_cloud)
    flipped = world2obj @ np.diag([1.0, -1.0, -1.0, 1.0])

    def fit(T: FloatArray) -> float:
        return float(tree.query(transform_points(invert_transform(T), observed))[0].mean())

    return flipped if fit(flipped) <= slack * fit(world2obj) else world2obj


def _with(res: SkillResult, **data: Any) -> SkillResult:
    return SkillResult(res.status, res.reason, res.message, {**dict(res.data), **data})


@dataclass
class SkillSettings:
    """Per-skill configurations (defaults: each skill's own)."""

    segment: SegmentConfig = field(default_factory=SegmentConfig)
    next_view: NextViewConfig = field(default_factory=NextViewConfig)
    navigate: NavigateConfig = field(default_factory=NavigateConfig)
    stow: StowConfig = field(default_factory=StowConfig)
    # the locate step (one-view ICP of the model) loses floor objects seen from the mast (object_lost):
    # the segmentation pose is used as is (GraspConfig.refine=False); see report
    grasp: GraspConfig = field(default_factory=lambda: GraspConfig(refine=False))
    recognise_on_approach: bool = True
    close_recognition: CloseRecognitionConfig = field(default_factory=CloseRecognitionConfig)
    # the close view's points farther than this from the believed object cloud are not on it, m
    relocate_tol: float = 0.02
    # a box doubted after a failed grasp with fewer of the close view's points than this near
    # it is not there (the grasp fails object_lost before the arm moves)
    doubted_min_points: int = 10
    # forget a close-range recognition after a grasp that failed for one of these reasons. Only
    # "closed on nothing": it disproves the recognised geometry (tidy-small seed 0: an upright
    # small bottle taken for a lying food-05, 2.7 cm off, closed on nothing 9 times in a row);
    # after no_ik or a slip it also rejected right models, the object knocked or dropped since
    doubt_recognition_after: tuple[FailureReason, ...] = (FailureReason.GRASP_FAILED,)
    infer: InferConfig = field(default_factory=InferConfig)
    # the arm's tabulated reach (skills.navigation.reach_table): the navigation skips base
    # poses it rules out before IK, the strategy keeps only placements a free base pose reaches
    use_reach_table: bool = True
    # the strategy keeps no placement within this (m, horizontally; 5 cm in height) of one the
    # navigation found no base pose for while it held an object (remembered_unreachable; 0: off). The
    # reach table tests top-down palms on rings around a point among the objects that stay; the
    # navigation the held object's own place and pre-place palm poses: measured in office-1 at
    # a69bd35, 70 placements the strategy kept were unreachable, and a held mug was re-inferred
    # into the same spots of the desk against the wall three times and given up (no_placement)
    unreachable_memory_m: float = 0.12
    # navigate to a placement for the held object's place and pre-place palm poses
    # (NavigateSkill.hand_targets). Off at 3abf73b after tidy-mini seed 0 ended holding its mug
    # (make test at beb7fa3, before the put-back's turned floor spots of 82550b9/3abf73b); on
    # again at 3cdfbcf: without it the base stops where the place pose has no IK (tidy-mini
    # seed 0: the book's plan failed no_ik/collision 6 times and it was given up)
    place_hand_targets: bool = True
    # navigate to an object for its grasps' palm poses (NavigateSkill.grasp_targets), the
    # top-down palms where no candidate has IK for one
    grasp_reach: bool = True
    # ... and passes over base poses from which the arm's links up to the wrist, at the IK
    # solution for the place pose, touch what the robot knows is there (NavigateSkill.hand_valid;
    # the first such pose is still taken when no other has IK); the plan starts its IK from that
    # solution (MotionScene.ik_seeds). At ff7dde5, where any part touching counted and the plan
    # had no seed, one run each, seed 0: office-1 St 62.1 % (79.3 % at 47eada6), office-2 31.0 %
    # (55.2 % at ba98168), "every IK solution of the place pose collides" 9 and 17 times (6 and
    # 15). As now (542b083 with it on): office-2 St 58.6 %, 12 failed plans (25 at ba98168), 9 of
    # them collisions
    place_collision_check: bool = True
    # the navigation names the objects in the way of a goal they cut off, and the tree tidies
    # those first (NavigateSkill's obstacle_ids): off, as measured worse, one run each, seed 0:
    # office-2 St 41.4 % without (0f82c5b, 7 given up unreachable), 24.1 % with every object
    # named (47eada6; its wall-clock budget ran out beside a make test) and 31.0 % with 2
    # (ff75adc, 10 given up unreachable); office-3 55.2 % without, 48.3 % with. Off, they are
    # still named to a base walled in by them (NavigateConfig.blockers_below)
    name_blockers: bool = False
    # verify looks again with the arm stowed when it does not find the object at first
    # (VerifySkill's stow): the hand just retreated from the placement hides part of it
    verify_stow_retry: bool = True
    place_lift: float = 0.01
    wall_margin: float = 0.06
    # the arm and hand in a close view are the robot, not the object (skills.perception.self_filter)
    self_margin: float = 0.03
    model_points: int = 3000


def build_skills(robot: Robot, knowledge: Knowledge, *, areas: Mapping[str, MapAreaModel], room_map: RoomMap,
                 footprint: FootprintMap, stability: StabilityModel, preference: PreferenceModel,
                 library: ModelLibrary | None, check_placement: CheckPlacement | None = None,
                 injector: FaultInjector | None = None, settings: SkillSettings | None = None,
                 state: TidyState | None = None, reach_table: ReachTable | None = None) -> dict[str, Any]:
    """The registry name -> skill of the real skills (module docstring).

    Args:
        robot: the robot.
        knowledge: shared knowledge: the static map (areas, walls and floor) and the model
            library in; perceived objects out.
        areas: the map's areas with their catalog models (regions) for strategy inference.
        room_map: localisation map.
        footprint: navigation footprint map.
        stability: trained theta_s.
        preference: trained theta_p.
        library: recognition library ("with models"), None for "without models".
        check_placement: simulated pre-check of placements (paper protocol), optional.
        injector: shared fault script (every top-level skill).
        settings: per-skill configurations.
        state: shared held-object state (a fresh one if None).
        reach_table: the arm's tabulated reach for the navigation's hand heights (default: the
            shipped one, :func:`skills.navigation.reach_table.load_reach_table`), used unless
            ``settings.use_reach_table`` is off.
    """
    cfg = settings or SkillSettings()
    table = None
    if cfg.use_reach_table:
        table = reach_table if reach_table is not None else load_reach_table(cfg.navigate.reach_heights)

    def reachable_for(goal: InferStrategyGoal) -> PointReachability | ExcludingReachability:
        # the room as it is now: the objects this inference places will move, the others stay
        # for now and block base poses (measured in office-1 at 2fdbb6b: on the static map a
        # pose beside the bookshelf reached the drawer top, with the floor objects none did)
        assert table is not None
        stay = [(object_geometry(K, oid).shape, o.world2obj) for oid, o in K.objects.items()
                if oid not in goal.object_ids]
        nav = cfg.navigate
        world2base = robot.base.odometry()
        # the objects' own footprints (no margin): the navigation's last map before the static one
        stay, fmap = clear_of_base(footprint, stay, world2base, 0.0, nav.planner.plan_extra_margin)
        if fmap is None:
            fmap = footprint.with_obstacles(stay, 0.0) if stay else footprint
        connected: Callable[[tuple[float, float, float]], bool] | None = None
        if nav.connectivity is not None:
            # from where the base stands now, the navigation's next start (about 0.3-0.9 s a build)
            lattice = Reachable(fmap, se2_of(world2base), nav.planner.plan_extra_margin - nav.connectivity.slack,
                                nav.connectivity)
            connected = clear_of_no_path(lattice.place_reachable, st, nav.unreachable_radius)
        reach = PointReachability(fmap, table, nav.reach, connected=connected)
        known = remembered_unreachable(st)
        if not len(known) or cfg.unreachable_memory_m <= 0:
            return reach
        return ExcludingReachability(reach, known, cfg.unreachable_memory_m)

    st = state if state is not None else TidyState()
    K = knowledge
    clouds: dict[tuple[str, str | None], FloatArray] = {}

    def geometry(oid: str) -> Shape | None:
        return object_geometry(K, oid).shape if oid in K.objects else None

    def object_cloud(oid: str) -> FloatArray:
        o = K.objects[oid]
        key = (oid, o.model_id)
        if key not in clouds:
            if o.model_id is not None:
                clouds[key] = K.models[o.model_id].shape.sample_surface(cfg.model_points,
                                                                         np.random.default_rng(0))[0]
            else:
                clouds[key] = transform_points(invert_transform(o.world2obj), o.cloud)
        return clouds[key]

    def held_pose(oid: str) -> FloatArray | None:
        if oid not in st.hand2obj:
            return None
        return robot.base.odometry() @ robot.arm.fk() @ st.hand2obj[oid]

    def resolve(goal: NavigateGoal) -> FloatArray | None:
        if goal.object_id is not None and goal.object_id in K.objects:
            return K.objects[goal.object_id].world2obj[:3, 3].copy()
        if goal.area_id is not None and goal.area_id in K.areas:
            a = K.areas[goal.area_id]
            lo, hi = a.world_box()
            return np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2]])
        return None

    def nav_obstacle_ids(goal: NavigateGoal) -> list[str]:
        # every perceived object but the one approached and the one in the hand (its believed
        # pose is still where it was picked) keeps the base away (else it is pushed aside)
        holding = robot.hand.state().holding
        return [oid for oid in K.objects if oid != goal.object_id and not (holding and oid in st.hand2obj)]

    def nav_obstacles(goal: NavigateGoal) -> list[tuple[Shape, FloatArray]]:
        return [(object_geometry(K, oid).shape, K.objects[oid].world2obj) for oid in nav_obstacle_ids(goal)]

    def scene_fn(goal: PlanGoal) -> MotionScene:
        pl = goal.placement
        origin = pl.world2obj if pl.area_id == ORIGIN_AREA else None   # the put-back's pick pose
        return scene_for(goal.object_id, origin)

    def others_of(oid: str | None) -> list[str]:
        """The perceived objects but ``oid``, in the order ``scene_for`` lists them after the static map."""
        return [other for other in K.objects if other != oid]

    def scene_for(oid: str | None, origin: FloatArray | None = None) -> MotionScene:
        # oid: the object in the hand (not an obstacle), None for an empty hand
        shape = geometry(oid) if oid is not None else None
        others = [(object_geometry(K, other).shape, K.objects[other].world2obj) for other in others_of(oid)]
        if origin is not None and shape is not None:
            others = clear_of_origin(others, shape, origin)
        obstacles = [*K.static_obstacles(), *others]
        held = (shape, st.hand2obj[oid]) if shape is not None and oid is not None and oid in st.hand2obj else None
        seeds = [st.place_seed] if held is not None and st.place_seed is not None else []
        return MotionScene(obstacles, held, ik_seeds=seeds)

    def scene_ids_for(oid: str | None) -> list[str | None]:
        """For each obstacle of ``scene_for(oid)`` (no origin), the perceived object it is, None for the static map."""
        return [*([None] * len(K.static_obstacles())), *others_of(oid)]

    # -- hooks ------------------------------------------------------------------------------
    def on_grasp(goal: Any, res: SkillResult) -> SkillResult:
        oid = goal.object_id
        o_now = K.objects.get(oid)
        if o_now is not None and forget_lost(K, st, oid, res):
            # the close view saw its place empty: the belief is no obstacle and takes no room,
            # and a later sweep that sees the object elsewhere sees a new one (measured in
            # office-2 seed 0 at 0d6814e: an unseen pen pushed along by the base pushed 6
            # objects 0.5-1.2 m away; their places were seen empty and their beliefs stayed)
            clouds.pop((oid, None), None)
            return res
        if o_now is not None:
            doubt_box(st, oid, res, recognised=o_now.model_id is not None)
        if not res.ok and oid in st.cluster and oid in K.objects and res.reason in cfg.doubt_recognition_after:
            # a close-range recognition the grasp disproved (measured: the book taken for book-02,
            # the bottle for food-05): forget it; the next attempt registers against the others
            o = K.objects[oid]
            st.rejected.setdefault(oid, set()).add(str(o.model_id))
            st.events.append(f"{oid}: {o.model_id} doubted after {res.reason.value if res.reason else 'failure'}")
            o.cloud, o.colors, o.world2obj = st.cluster.pop(oid)
            o.model_id, o.fitness = None, 0.0
            clouds.pop((oid, None), None)
        if res.ok:
            oid = goal.object_id
            st.doubted.discard(oid)
            st.grasped = oid
            st.hand2obj[oid] = np.asarray(res.data["hand2obj"], dtype=np.float64)
            st.origin[oid] = np.asarray(res.data["world2obj"], dtype=np.float64)
            K.objects[oid].world2obj = st.origin[oid].copy()
        return res

    def on_perceive(goal: Any, res: SkillResult) -> SkillResult:
        return _asked_for(goal, _perceived(goal, res))

    def _asked_for(goal: Any, res: SkillResult) -> SkillResult:
        # after the in-hand views, what the object is known as answers the mission's request:
        # not one of its objects, or still not identified -> put back, not delivered
        if not res.ok or goal.requested is None:
            return res
        model_id, category = K.objects[goal.object_id].model_id, K.category(goal.object_id)
        if is_requested(goal.requested, model_id, category):
            return res
        what = f"a {model_id} ({category})" if model_id is not None else "not identified"
        return SkillResult.failure(FailureReason.NOT_REQUESTED, f"{goal.object_id}, held, is {what}: not one of "
                                   + ", ".join(goal.requested), holding=goal.object_id)

    def _perceived(goal: Any, res: SkillResult) -> SkillResult:
        if not res.ok:
            return res
        oid = goal.object_id
        obs = res.data.get("observation")
        new = res.data.get("model_id")
        o = K.objects[oid]
        st.recognised[oid] = new
        if new is None or obs is None:
            return res
        if new != o.model_id:
            hand2obj = np.asarray(obs.hand2obj, dtype=np.float64)
            # the origin in the new model's frame: same physical pick pose, new object frame
            if oid in st.hand2obj and oid in st.origin:
                old_h2o = st.hand2obj[oid]
                world2hand_at_pick = st.origin[oid] @ invert_transform(old_h2o)
                st.origin[oid] = world2hand_at_pick @ hand2obj
            st.hand2obj[oid] = hand2obj
            st.events.append(f"{oid}: recognised in the hand as {new} (was {o.model_id or 'unknown'})")
            o.model_id = new
            if oid in st.origin:
                o.world2obj = st.origin[oid].copy()
                return _with(res, matches_expected=False, world2obj_origin=st.origin[oid].copy())
            return _with(res, matches_expected=False)
        st.hand2obj[oid] = np.asarray(obs.hand2obj, dtype=np.float64)
        return res

    def on_place(goal: Any, res: SkillResult) -> SkillResult:
        if res.ok:
            st.no_path_poses.clear()   # the floor has changed: a way may have opened
        if res.ok and goal.placement.world2obj is not None:
            _move_object(K.objects[goal.object_id], goal.placement.world2obj)
            K.objects[goal.object_id].support = goal.placement.support_id or goal.placement.area_id
        return res

    def on_verify(goal: Any, res: SkillResult) -> SkillResult:
        if res.ok and res.data.get("world2obj") is not None:
            _move_object(K.objects[goal.object_id], res.data["world2obj"])
        return res

    def on_put_back(goal: Any, res: SkillResult) -> SkillResult:
        if res.ok:
            st.no_path_poses.clear()
        if res.ok and res.data.get("world2obj") is not None and goal.object_id in K.objects:
            _move_object(K.objects[goal.object_id], res.data["world2obj"])
            st.events.append(f"{goal.object_id}: put back at {res.data.get('where')}")
        return res

    def on_segment(goal: Any, res: SkillResult) -> SkillResult:
        """Drop clusters hugging the map's walls (residue of the walls themselves, unreachable anyway)."""
        if not res.ok:
            return res
        inner = K.room_bounds() + np.array([[cfg.wall_margin] * 2, [-cfg.wall_margin] * 2])
        keep = []
        for oid in res.data["objects"]:
            o = K.objects[oid]
            lo, hi = o.cloud.min(axis=0), o.cloud.max(axis=0)
            if np.any(lo[:2] < inner[0]) or np.any(hi[:2] > inner[1]):
                st.events.append(f"{oid}: ignored, a cluster against the wall at {o.world2obj[:3, 3].round(2)}")
                del K.objects[oid]
                continue
            keep.append(oid)
            if oid not in st.first_seen:   # a survey's later sweeps list it again
                st.first_seen[oid] = o.world2obj.copy()
                st.events.append(f"{oid}: seen at {o.world2obj[:3, 3].round(2)} ({len(o.cloud)} points, "
                                 f"on {o.support})")
        if not keep:
            return SkillResult.failure(FailureReason.PERCEPTION_FAILED, "only wall residue seen")
        return _with(res, objects=keep, supports={k: v for k, v in dict(res.data.get("supports") or {}).items()
                                                  if k in keep})

    # -- the skills --------------------------------------------------------------------------
    localise = LocaliseSkill(robot, room_map, injector=injector)
    nav_localiser = LocaliseSkill(robot, room_map)

    def stow_scene() -> MotionScene:
        # every known obstacle; the held object (if any) moves with the hand
        return scene_for(st.grasped if robot.hand.state().holding else None)

    planner = PlanSkill(robot, scene_fn, injector=injector)
    # one stow for navigation and verification (never both at once): the arm comes in over the
    # base before the base drives, and when verify does not find a placed object with it out
    stow = StowSkill(robot, stow_scene, cfg.stow, injector=injector)

    class _LiftedPlan(ObservedSkill):
        """The plan skill aiming ``place_lift`` above each candidate (descent stops on contact)."""

        def start(self, goal: Any) -> None:
            W = goal.placement.world2obj
            if W is not None and cfg.place_lift:
                W = np.asarray(W, dtype=np.float64).copy()
                W[2, 3] += cfg.place_lift
                goal = replace(goal, placement=replace(goal.placement, world2obj=W))
            super().start(goal)

    def place_hands(goal: NavigateGoal) -> list[FloatArray]:
        """The palm poses placing the held object at ``goal.world2obj`` needs (what plan solves IK for).

        The plan's target is the placement ``place_lift`` higher (the descent stops on contact)
        and its pre-place ``preplace_distance`` above that, the palm at each from the grasp's
        believed hand2obj; [] without a placement or a known grasp.
        """
        oid = st.grasped if robot.hand.state().holding else None
        if goal.world2obj is None or oid is None or oid not in st.hand2obj:
            return []
        W = np.asarray(goal.world2obj, dtype=np.float64).copy()
        W[2, 3] += cfg.place_lift
        place = W @ invert_transform(st.hand2obj[oid])
        pre = place.copy()
        pre[2, 3] += planner.config.preplace_distance
        return [place, pre]

    #: the parts a base pose moves with the palm pose fixed: the arm's links up to the wrist
    base_moved = {p.name for p in planner.arm_model.moving_parts if 1 <= p.chain <= 6}

    def place_valid(goal: NavigateGoal) -> Callable[[FloatArray, FloatArray], bool] | None:
        """The plan's descent check of the arm at the place (arm, hand and held object among what is known).

        Only what another base pose could change counts: the links up to the wrist touching an
        obstacle, or the arm touching the robot. The hand and the held object at the place are
        where the placement and the grasp put them from any base pose (the plan says so).
        None without a placement or a known grasp (as :func:`place_hands`).
        """
        oid = st.grasped if robot.hand.state().holding else None
        if goal.world2obj is None or oid is None or oid not in st.hand2obj:
            return None
        scene = scene_for(oid)

        def valid(world2base: FloatArray, q: FloatArray) -> bool:
            checker = planner.descent_checker(scene, world2base)
            if checker.is_valid(q):
                return True
            rep = checker.report(q)
            return not rep.self_pairs and not any(name in base_moved for name, _ in rep.world)

        return valid

    def model_of(oid: str) -> Any:
        return object_geometry(K, oid) if oid in K.objects else None

    def belief(oid: str) -> FloatArray | None:
        return K.objects[oid].world2obj if oid in K.objects else None

    @functools.cache
    def static_cloud() -> FloatArray:
        """(N, 3) world samples of the static map's furniture, 1 per ~1 cm^2 (made once)."""
        parts = [transform_points(a.world2area, a.shape.sample_surface(
            int(min(60_000, max(2000, a.shape.mesh().area * 1e4))), np.random.default_rng(0))[0])
            for a in K.areas.values()]
        return np.vstack(parts) if parts else np.zeros((0, 3))

    def recognise(oid: str, view: FloatArray, colors: FloatArray, frame: CameraFrame | None = None) -> bool | None:
        # From the grasp's close view (the far segmentation views rarely register): the object's
        # points against the model library; a match gives the model and its pose to grasp by.
        o = K.objects.get(oid)
        if o is None or library is None:
            return False
        # the view less the robot and what it knows is there besides: the furniture, the other objects
        known = np.vstack([static_cloud(), *(oo.cloud for other, oo in K.objects.items()
                                             if other != oid and len(oo.cloud))])
        pts, view, colors = close_view_points(robot, view, colors, o.world2obj[:3, 3], cfg.self_margin, known,
                                              cfg.relocate_tol)
        moved = False
        why = redetect_reason(st, oid, pts, o.cloud, cfg.relocate_tol, doubted_min_points=cfg.doubted_min_points)
        doubted = oid in st.doubted
        st.doubted.discard(oid)
        if why is None and doubted and len(pts) < cfg.doubted_min_points:
            # a box the hand found nothing at, and the close view shows nothing there either
            st.events.append(f"{oid}: doubted after a failed grasp, not seen again ({len(pts)} points)")
            return None
        if why is not None:
            # What is there now is not the object as believed: knocked over, slid off a failed
            # placement, pushed (measured in tidy-small: a bottle lying 13 cm from where it was
            # placed, a book fallen flat; every later grasp went to the old pose and closed on
            # nothing): re-detect it from this view.
            st.events.append(f"{oid}: {why}: re-detected from close range at {pts.mean(axis=0).round(2)}")
            # the colours with the points (the segment fuses them pairwise: measured in office-1 at
            # f8a61ac, a re-detected object's 129 colours against its new cloud's points crashed it)
            o.cloud, o.colors, o.world2obj = pts, _colours_of(pts, view, colors), upright_box_pose(pts)
            o.model_id, o.fitness = None, 0.0
            st.cluster.pop(oid, None)   # its old cluster is as stale as the pose
            clouds.pop((oid, None), None)
            moved = True
        if o.model_id is not None:
            return True
        # The close view alone when it has enough points (a far cluster of a small object is
        # bloated by noise); else it is often a sliver (the head looks steeply down past the arm:
        # measured 19-176 points against 200-1800 of the segmentation cluster): fused with the
        # cluster, then the cluster alone (the small bottle registers from its cluster at fitness
        # 0.96, fused with a 19-point sliver at 0.65). No fit the close frame sees through is
        # believed (skills.close_recognition).
        # only the floor's height is known for sure (a piece of furniture's top under the
        # object is not looked up yet): objects on furniture are recognised without the test
        obs, pts = recognise_close(pts, o.cloud, moved, library, st.rejected.get(oid, set()), frame,
                                   cfg.close_recognition, support_z=0.0 if o.support == "floor" else None)
        if obs is None:
            st.events.append(f"{oid}: not recognised from close range (too few points)")
            return False
        if obs.model_id is None:
            st.events.append(f"{oid}: not recognised from close range ({obs.reason}, fitness {obs.fitness:.2f})")
            return False
        world2obj = _upright(obs.hand2obj, pts, K.models[obs.model_id].shape.sample_surface(
            2000, np.random.default_rng(0))[0])
        obs = replace(obs, hand2obj=world2obj, cloud=transform_points(world2obj @ invert_transform(obs.hand2obj),
                                                                      obs.cloud))
        st.events.append(f"{oid}: recognised from close range as {obs.model_id} (fitness {obs.fitness:.2f})")
        st.cluster[oid] = (o.cloud, o.colors, o.world2obj.copy())
        o.model_id, o.world2obj, o.fitness = obs.model_id, obs.hand2obj, obs.fitness  # "hand" = world here
        o.cloud, o.colors = obs.cloud, obs.colors
        clouds.pop((oid, None), None)
        return True

    def on_navigate(goal: Any, res: SkillResult) -> SkillResult:
        q = res.data.get("place_q") if res.ok else None
        st.place_seed = np.asarray(q, dtype=np.float64) if q is not None else None
        # the navigation's verdict on a placement (the held object's own hand poses among the
        # objects) overrides the reach table's for the strategy's next inferences (every object's)
        if (res.reason == FailureReason.UNREACHABLE and goal.world2obj is not None and goal.target is not None
                and st.grasped is not None and robot.hand.state().holding):
            st.unreachable_at.setdefault(st.grasped, []).append(np.asarray(goal.target, dtype=np.float64))
        remember_no_path(st, res)
        return res

    put_back = PutBackSkill(robot, PlanSkill(robot, scene_fn), PlaceSkill(robot), geometry, held_pose,
                            injector=injector)
    rank = RankForGraspSkill(robot, scene_for, object_cloud, injector=injector)
    grasp = GraspSkill(robot, model_of, belief, cfg.grasp, injector=injector,
                       recognise=recognise if cfg.recognise_on_approach else None,
                       scene=lambda oid: scene_for(oid).obstacles, scene_ids=scene_ids_for)

    def grasp_hands(goal: NavigateGoal) -> list[tuple[FloatArray, FloatArray]]:
        """The palm poses of the grasps the grasp skill would try on the goal's object; [] holding one."""
        if goal.object_id is None or robot.hand.state().holding:
            return []
        return grasp.palm_targets(goal.object_id)

    skills: dict[str, Any] = {
        "localise": localise,
        "segment": ObservedSkill(SegmentSkill(robot, K, library, cfg.segment, injector=injector), on_segment),
        "next_view": NextViewSkill(robot, K, footprint, cfg.next_view.model_copy(update={
            "object_margin": cfg.navigate.object_margin, "extra_margin": cfg.navigate.planner.plan_extra_margin}),
            injector=injector, obstacles=lambda: nav_obstacles(NavigateGoal(world2base_target=np.eye(4)))),
        "infer_strategy": InferStrategySkill(K, areas, stability, preference, check_placement, cfg.infer,
                                             injector=injector, grasp_fit=rank.fitter,
                                             reachable=reachable_for if table is not None else None),
        "navigate": ObservedSkill(NavigateSkill(robot, footprint, nav_localiser, resolve,
                                                cfg.navigate.model_copy(update={"blockers_below": 1.0})
                                                if cfg.name_blockers else cfg.navigate,
                                                injector=injector, obstacles=nav_obstacles, stow=stow,
                                                reach_table=table,
                                                hand_targets=place_hands if cfg.place_hand_targets else None,
                                                obstacle_ids=nav_obstacle_ids,
                                                hand_valid=place_valid if cfg.place_collision_check else None,
                                                grasp_targets=grasp_hands if cfg.grasp_reach else None),
                                  on_navigate),
        "grasp": ObservedSkill(grasp, on_grasp),
        "perceive_object": ObservedSkill(PerceiveObjectSkill(robot, library, lambda o: K.objects[o].model_id
                                                             if o in K.objects else None, injector=injector,
                                                             expected_grasp=st.hand2obj.get),
                                         on_perceive),
        "rank_for_grasp": rank,
        "plan": _LiftedPlan(planner, lambda g, r: r),
        "place": ObservedSkill(PlaceSkill(robot, injector=injector), on_place),
        "verify": ObservedSkill(VerifySkill(robot, object_cloud, injector=injector,
                                            stow=stow if cfg.verify_stow_retry else None), on_verify),
        "put_back": ObservedSkill(put_back, on_put_back),
    }
    return skills


def _colours_of(points: FloatArray, view: FloatArray, colors: FloatArray) -> FloatArray:
    """(K, 3) the colours of ``points`` (K, 3), each a point of the ``view`` (N, 3) with ``colors`` (N, 3)."""
    if not len(points):
        return np.zeros((0, 3))
    if len(view) != len(colors) or not len(view):
        return np.zeros((len(points), 3))
    from scipy.spatial import cKDTree  # noqa: PLC0415

    _, idx = cKDTree(view).query(points)
    return np.asarray(colors, dtype=np.float64)[idx]


__all__ = ["ObservedSkill", "SkillSettings", "SkillStatus", "TidyState", "build_skills", "remembered_unreachable"]
