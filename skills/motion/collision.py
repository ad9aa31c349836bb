"""fcl collision checking of the arm, hand and held object against the robot's knowledge of the world.

The obstacles are what the robot *knows*: the static map of furniture and the perceived
objects (boxes or hulls of their clouds) handed in by the caller, in the (believed) world
frame; never simulator ground truth. The robot's own body (base box, arm pedestal, mast and a
sphere bounding the head) and the arm's non-adjacent links are checked as self-collision.

Frames: obstacles are given as ``world2shape``; the checker works in the base frame using
``world2base`` (the odometry estimate at planning time). Joint vectors are (7,) radians.

fcl types never leave this module: callers see ``is_valid(q) -> bool`` and diagnostics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np

from placer_core.collision import fcl_geometry
from placer_core.geometry import FloatArray, invert_transform
from placer_core.shapes import Shape
from worlds.robot.arm_model import BODY_CHAIN, HAND_CHAIN, ArmModel

Obstacle = tuple[Shape, FloatArray]

#: link pairs two apart whose primitives overlap by construction (shoulder, elbow and wrist housings)
STRUCTURAL_PAIRS: frozenset[frozenset[str]] = frozenset(
    {frozenset(("link1", "link3")), frozenset(("link3", "link5")), frozenset(("link5", "link7"))})


class _Body:
    """One rigid robot part (or the held object): fcl objects (inflated and exact) and a bounding sphere.

    The pose is set cheaply; the fcl transforms follow lazily, only for bodies that reach
    the narrow phase.
    """

    def __init__(self, name: str, chain: int, shape: Shape, inflate: float) -> None:
        self.name = name
        self.chain = chain
        self._s2p = [p.shape2part for p in shape.parts]
        self._inflated = [fcl.CollisionObject(fcl_geometry(p, inflate)) for p in shape.parts]
        self._exact = [fcl.CollisionObject(fcl_geometry(p)) for p in shape.parts] if inflate > 0 else self._inflated
        V = np.concatenate([p.shape_vertices() for p in shape.parts])
        self.centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
        self.radius = float(np.max(np.linalg.norm(V - self.centre, axis=1))) + inflate + 1e-3
        self.pose = np.eye(4)
        self._stale = [True, True]

    def set_pose(self, base2shape: FloatArray) -> None:
        """Set the shape frame's pose in the base frame (fcl objects updated on demand)."""
        self.pose = base2shape
        self._stale = [True, True]

    def objects(self, exact: bool = False) -> list[fcl.CollisionObject]:
        """The fcl objects (inflated by the margin, or exact) at the current pose."""
        k = int(exact)
        objs = self._exact if exact else self._inflated
        if self._stale[k]:
            for s2p, obj in zip(self._s2p, objs, strict=True):
                T = self.pose @ s2p
                obj.setRotation(T[:3, :3])
                obj.setTranslation(T[:3, 3])
            self._stale[k] = False
            if objs is self._inflated and self._exact is self._inflated:
                self._stale = [False, False]
        return objs


@dataclass(frozen=True)
class CollisionReport:
    """What collides at one configuration.

    Attributes:
        world: names of robot parts (or "held") touching an obstacle, with the obstacle index.
        self_pairs: pairs of robot part names in self-collision.
    """

    world: tuple[tuple[str, int], ...]
    self_pairs: tuple[tuple[str, str], ...]

    @property
    def free(self) -> bool:
        """No collision at all."""
        return not self.world and not self.self_pairs


class ArmCollisionChecker:
    """Validity of arm configurations: arm + hand + held object vs obstacles, and self-collision.

    Args:
        arm_model: the robot's link geometry and FK.
        obstacles: (shape, world2shape) pairs the robot knows (static map, perceived objects).
        held: (shape, hand2obj) of the object in the hand, or None.
        margin: clearance (m) required between the arm/hand and the obstacles.
        held_margin: clearance required between the held object and the obstacles.
        world2base: (4, 4) believed base pose the obstacles are relative to.
        finger_angles: proximal angles of F1, F2, F3 (rad) the hand holds during the motion.
        spread: the F1/F2 spread angle, rad.
        distal_angles: the distal joints' angles the hand reports (None: coupled to the proximal
            ones); after the breakaway the fingertips curl further in than the coupling says.
        self_collision: also check non-adjacent robot parts against each other.
        check_body: check the arm against the base, pedestal, mast and head.
    """

    def __init__(self, arm_model: ArmModel, obstacles: Sequence[Obstacle] = (), held: Obstacle | None = None,
                 margin: float = 0.01, held_margin: float = 0.0, world2base: FloatArray | None = None,
                 finger_angles: tuple[float, float, float] = (0.0, 0.0, 0.0), spread: float = 0.0,
                 self_collision: bool = True, check_body: bool = True,
                 distal_angles: tuple[float, float, float] | None = None) -> None:
        self.arm_model = arm_model
        self.margin = float(margin)
        self.held_margin = float(held_margin)
        self.world2base = np.eye(4) if world2base is None else np.asarray(world2base, dtype=np.float64)
        f1, f2, f3 = (float(a) for a in finger_angles)
        self.finger_angles = (f1, f2, f3)
        self.spread = float(spread)
        self.distal_angles = distal_angles
        self.self_collision = self_collision
        self.check_body = check_body
        self.checks = 0
        base2world = invert_transform(self.world2base)
        # obstacles in the base frame, in one broad-phase manager
        self._obstacle_objs: list[fcl.CollisionObject] = []
        self._obstacle_index: list[int] = []
        for k, (shape, w2s) in enumerate(obstacles):
            for p in shape.parts:
                T = base2world @ np.asarray(w2s, dtype=np.float64) @ p.shape2part
                self._obstacle_objs.append(fcl.CollisionObject(fcl_geometry(p), fcl.Transform(T[:3, :3], T[:3, 3])))
                self._obstacle_index.append(k)
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if self._obstacle_objs:
            self._manager.registerObjects(self._obstacle_objs)
            self._manager.setup()
        self._aabb = self._obstacle_aabbs(obstacles, base2world)
        # moving bodies: 7 links, palm, 8 finger links, then the held object; then the fixed body parts
        self._moving = [_Body(p.name, p.chain, p.shape, self.margin) for p in arm_model.moving_parts]
        self._held: _Body | None = None
        self._hand2obj = np.eye(4)
        if held is not None:
            self._held = _Body("held", HAND_CHAIN, held[0], self.held_margin)
            self._hand2obj = np.asarray(held[1], dtype=np.float64)
        self._body = [_Body(p.name, p.chain, p.shape, 0.0) for p in arm_model.body_parts]
        self._all = [*self._moving, *([self._held] if self._held is not None else []), *self._body]
        self._n_moving = len(self._all) - len(self._body)
        self._centres = np.array([b.centre for b in self._all])
        self._radii = np.array([b.radius for b in self._all])
        self._pairs = self._self_pairs()
        self._pi = np.array([i for i, _ in self._pairs], dtype=np.int64)
        self._pj = np.array([j for _, j in self._pairs], dtype=np.int64)
        self._r2 = (self._radii[self._pi] + self._radii[self._pj]) ** 2
        self._poses = np.tile(np.eye(4), (len(self._all), 1, 1))

    # Public interface ------------------------------------------------------------------------

    def is_valid(self, q: FloatArray, ignore: frozenset[frozenset[str]] = frozenset(),
                 ignore_world: frozenset[str] = frozenset(), exact_world: frozenset[str] = frozenset()) -> bool:
        """True when nothing collides at ``q`` (7,) (joint limits are the planner's business).

        Args:
            q: (7,) joint angles.
            ignore: self-collision pairs (frozensets of two part names) to skip.
            ignore_world: parts (e.g. ``"held"``) whose contacts with the obstacles are skipped.
            exact_world: parts checked against the obstacles without the margin.
        """
        self.checks += 1
        self._place(q)
        for k in self._near_world():
            if self._all[k].name in ignore_world:
                continue
            if self._hits_world(self._all[k], exact=self._all[k].name in exact_world):
                return False
        return not self._self_hits(first_only=True, ignore=ignore)

    def report(self, q: FloatArray, exact: bool = False) -> CollisionReport:
        """Every colliding part at ``q`` (slower than :meth:`is_valid`; for diagnostics and tests).

        ``exact``: against the obstacles without the margin.
        """
        self._place(q)
        world: list[tuple[str, int]] = []
        req = fcl.CollisionRequest()
        for b in self._all[: self._n_moving]:
            for obj in b.objects(exact=exact):
                for k, o in zip(self._obstacle_index, self._obstacle_objs, strict=True):
                    if (b.name, k) not in world and fcl.collide(obj, o, req, fcl.CollisionResult()):
                        world.append((b.name, k))
        pairs = self._self_hits(first_only=False)
        return CollisionReport(tuple(world), tuple((a.name, b.name) for a, b in pairs))

    def base2held(self, q: FloatArray) -> FloatArray:
        """(4, 4) pose of the held object in the base frame at ``q``."""
        return self.arm_model.base2hand(q) @ self._hand2obj

    # Private interface -----------------------------------------------------------------------

    @staticmethod
    def _obstacle_aabbs(obstacles: Sequence[Obstacle], base2world: FloatArray) -> FloatArray:
        """(M, 2, 3) axis-aligned boxes [min, max] of the obstacle parts in the base frame."""
        out = []
        for shape, w2s in obstacles:
            T = base2world @ np.asarray(w2s, dtype=np.float64)
            for p in shape.parts:
                V = p.shape_vertices() @ T[:3, :3].T + T[:3, 3]
                out.append([V.min(axis=0), V.max(axis=0)])
        return np.asarray(out, dtype=np.float64).reshape(-1, 2, 3)

    def _self_pairs(self) -> list[tuple[int, int]]:
        """Index pairs into ``self._all`` checked for self-collision."""
        pairs: list[tuple[int, int]] = []
        for i in range(len(self._all)):
            for j in range(i + 1, len(self._all)):
                a, b = self._all[i], self._all[j]
                if a.chain == BODY_CHAIN and b.chain == BODY_CHAIN:
                    continue
                is_body = a.chain == BODY_CHAIN or b.chain == BODY_CHAIN
                if (is_body and not self.check_body) or (not is_body and not self.self_collision):
                    continue
                if abs(a.chain - b.chain) < 2 or frozenset((a.name, b.name)) in STRUCTURAL_PAIRS:
                    continue
                if (a.name == "held" or b.name == "held") and min(a.chain, b.chain) >= 6:
                    continue  # the object in the hand may touch the wrist
                pairs.append((i, j))
        return pairs

    def _place(self, q: FloatArray) -> None:
        """Pose every moving body at ``q`` (the fcl transforms follow lazily)."""
        P = self.arm_model.moving_poses(np.asarray(q, dtype=np.float64), self.finger_angles, self.spread,
                                        self.distal_angles)
        n = len(P)
        self._poses[:n] = P
        if self._held is not None:
            # P[7] is base2flange; the hand frame is at flange2hand
            self._poses[n] = P[7] @ self.arm_model.flange2hand @ self._hand2obj
        for k in range(self._n_moving):
            self._all[k].set_pose(self._poses[k])
        self._world_centres = np.einsum("kij,kj->ki", self._poses[:, :3, :3], self._centres) + self._poses[:, :3, 3]

    def _near_world(self) -> list[int]:
        """Moving bodies whose bounding sphere reaches an obstacle part's box."""
        if not len(self._aabb):
            return []
        c = self._world_centres[: self._n_moving, None, :]
        d = np.maximum(np.maximum(self._aabb[None, :, 0] - c, c - self._aabb[None, :, 1]), 0.0)
        near = np.any(np.sum(d * d, axis=2) <= self._radii[: self._n_moving, None] ** 2, axis=1)
        return [int(k) for k in np.flatnonzero(near)]

    def _hits_world(self, body: _Body, exact: bool = False) -> bool:
        for obj in body.objects(exact=exact):
            data = fcl.CollisionData(request=fcl.CollisionRequest())
            self._manager.collide(obj, data, fcl.defaultCollisionCallback)
            if data.result.is_collision:
                return True
        return False

    def _self_hits(self, first_only: bool, ignore: frozenset[frozenset[str]] = frozenset()
                   ) -> list[tuple[_Body, _Body]]:
        if not len(self._pi):
            return []
        C = self._world_centres
        d2 = np.sum((C[self._pi] - C[self._pj]) ** 2, axis=1)
        hits: list[tuple[_Body, _Body]] = []
        req = fcl.CollisionRequest()
        for k in np.flatnonzero(d2 <= self._r2):
            a, b = self._all[self._pi[k]], self._all[self._pj[k]]
            if ignore and frozenset((a.name, b.name)) in ignore:
                continue
            if any(fcl.collide(oa, ob_, req, fcl.CollisionResult())
                   for oa in a.objects(exact=True) for ob_ in b.objects(exact=True)):
                hits.append((a, b))
                if first_only:
                    return hits
        return hits


__all__ = ["ArmCollisionChecker", "CollisionReport", "Obstacle", "STRUCTURAL_PAIRS"]
