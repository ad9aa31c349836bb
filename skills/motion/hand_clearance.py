"""Grasp-aware placement filtering: whether the hand that holds the object can make a placement.

The placer ranks placements of the object alone. Held at a fixed grasp, many of them are
impossible for the hand: a plate held at its rim and put down on the side it was gripped
puts the fingers into the surface; a glass held at its stem cannot be hung upside down from a
stemware holder from above. The paper's robot had predefined grasps too, so before planning
the candidates are checked here: the hand's own geometry (wrist link 7, palm, the fingers at
their measured angles) posed at the grasp, at the placement and back along the approach up to
pre-place, against the robot's knowledge of the obstacles (the area and what is on it).

This is cheap (a few fcl queries per candidate, no IK), so a ranked list of hundreds of
candidates is filtered before the planner sees the first; IK and OMPL then decide about the
arm itself.

Frames: placements are ``world2obj`` in the believed world frame; ``hand2obj`` is the held
object's pose in the palm frame; ``approach_world`` is the descent direction (world).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import fcl
import numpy as np

from placer_core.collision import fcl_geometry
from placer_core.geometry import FloatArray, check_transform, invert_transform
from placer_core.shapes import Shape
from skills.goals import Placement
from skills.motion.approaches import slide_approaches
from skills.motion.collision import Obstacle
from worlds.robot.arm_model import ArmModel


class HandClearance:
    """Checks that the hand holding an object at ``hand2obj`` clears the obstacles at a placement.

    Args:
        obstacles: (shape, world2shape) the robot knows of around the placement.
        hand2obj: (4, 4) the held object's pose in the hand (from in-hand perception).
        finger_angles: proximal angles of F1, F2, F3 (rad) of the closed hand.
        arm_model: the hand's geometry (default :class:`ArmModel`).
        approach_world: (3,) descent direction; pre-place is ``preplace`` back along it.
        preplace: descent length checked, m.
        steps: poses checked along the descent (placement and pre-place included).
        margin: clearance required, m (fcl objects of the hand grown by it).
        distal_angles: the distal joints' angles the hand reports (None: coupled to the proximal ones).
        slide_tilt_deg: also accept a placement the hand makes only along one of the plan skill's
            slides (:mod:`skills.motion.approaches`: the world's horizontal axes, tilted this far
            down); None: the approach only.
        held: the held object's shape, checked along the slides too (the approach's descent is
            the sampler's: it lowered the object to its placement); None: the hand only.
    """

    def __init__(self, obstacles: Sequence[Obstacle], hand2obj: FloatArray,
                 finger_angles: tuple[float, float, float], arm_model: ArmModel | None = None,
                 approach_world: Sequence[float] = (0.0, 0.0, -1.0), preplace: float = 0.10, steps: int = 4,
                 margin: float = 0.0, distal_angles: tuple[float, float, float] | None = None,
                 slide_tilt_deg: float | None = None, held: Shape | None = None) -> None:
        model = arm_model if arm_model is not None else ArmModel()
        self.obj2hand = invert_transform(check_transform(hand2obj, "hand2obj"))
        self.hand2obj = np.asarray(hand2obj, dtype=np.float64)
        a = np.asarray(approach_world, dtype=np.float64)
        self.approach = a / np.linalg.norm(a)
        self.approaches = [self.approach]
        if slide_tilt_deg is not None:
            self.approaches += slide_approaches(np.array([0.0, 0.0, -1.0]), np.zeros(3), slide_tilt_deg)
        self.offsets = np.linspace(0.0, preplace, max(1, steps))
        # the hand's parts (link 7, palm, fingers) in the hand frame: independent of the arm's q
        self._hand: list[tuple[FloatArray, fcl.CollisionObject]] = []
        for shape, hand2shape in model.parts_in_hand(np.zeros(7), finger_angles, first_link=7,
                                                      distal_angles=distal_angles):
            for p in shape.parts:
                self._hand.append((hand2shape @ p.shape2part, fcl.CollisionObject(fcl_geometry(p, margin))))
        self._held = [(p.shape2part, fcl.CollisionObject(fcl_geometry(p))) for p in held.parts] if held else []
        objs = []
        for shape, w2s in obstacles:
            for p in shape.parts:
                T = np.asarray(w2s, dtype=np.float64) @ p.shape2part
                objs.append(fcl.CollisionObject(fcl_geometry(p), fcl.Transform(T[:3, :3], T[:3, 3])))
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        if objs:
            self._manager.registerObjects(objs)
            self._manager.setup()
        self._empty = not objs
        self.checks = 0

    def clear(self, world2obj: FloatArray) -> bool:
        """True when the hand clears every obstacle at the placement and along one of its approaches."""
        if self._empty:
            return True
        return self.free_at(world2obj) and any(self.clear_path(world2obj, k) for k in range(len(self.approaches)))

    def clear_approaches(self, world2obj: FloatArray) -> list[FloatArray]:
        """(3,) the approaches (world) along which the hand (and on a slide the object) is clear."""
        if self._empty:
            return list(self.approaches)
        if not self.free_at(world2obj):
            return []
        return [a for k, a in enumerate(self.approaches) if self.clear_path(world2obj, k)]

    def free_at(self, world2obj: FloatArray) -> bool:
        """True when the hand touches nothing at the placement itself."""
        return self._empty or self._free(np.asarray(world2obj, dtype=np.float64) @ self.obj2hand)

    def clear_path(self, world2obj: FloatArray, k: int) -> bool:
        """True when the hand (on a slide, the object too) clears ``self.approaches[k]`` to pre-place.

        The placement itself is not tested here (:meth:`free_at`).
        """
        if self._empty:
            return True
        world2hand = np.asarray(world2obj, dtype=np.float64) @ self.obj2hand
        parts = self._hand if k == 0 else self._hand + [(self.hand2obj @ T, o) for T, o in self._held]
        return all(self._free(world2hand, d * self.approaches[k], parts) for d in self.offsets[1:])

    def _free(self, world2hand: FloatArray, back: FloatArray | None = None,
              parts: Sequence[tuple[FloatArray, fcl.CollisionObject]] | None = None) -> bool:
        """The hand's ``parts`` (default: the hand) at ``world2hand`` moved by ``-back`` (world) touch nothing."""
        T_hand = world2hand.copy()
        if back is not None:
            T_hand[:3, 3] -= back
        for hand2part, obj in (self._hand if parts is None else parts):
            T = T_hand @ hand2part
            obj.setRotation(T[:3, :3])
            obj.setTranslation(T[:3, 3])
            data = fcl.CollisionData(request=fcl.CollisionRequest())
            self._manager.collide(obj, data, fcl.defaultCollisionCallback)
            self.checks += 1
            if data.result.is_collision:
                return False
        return True

    def split(self, placements: Sequence[Placement]) -> tuple[list[Placement], list[Placement]]:
        """(clear, blocked) placements, each in the given order (placements without a pose are blocked)."""
        ok: list[Placement] = []
        bad: list[Placement] = []
        for p in placements:
            (ok if p.world2obj is not None and self.clear(p.world2obj) else bad).append(p)
        return ok, bad




def turn_for_grasp(world2obj: FloatArray, obj2hand: FloatArray, axis_obj: Sequence[float] | FloatArray,
                   centre_obj: Sequence[float] | FloatArray, up_world: Sequence[float] = (0.0, 0.0, 1.0), n: int = 36,
                   palm_weight: float = 0.05, pick: Callable[[list[FloatArray]], FloatArray | None] | None = None,
                   tie: float = 1e-4) -> FloatArray:
    """The placement turned about the object's own symmetry axis to suit the grasp.

    An object symmetric about an axis (plates, bowls, glasses) occupies the same space, rests
    the same way and has the same cloud, hence the same features and score, at any turn about
    that axis; only where the hand ends up differs. Of ``n`` turns this takes the one that puts
    the palm highest (a plate standing in a rack is then held at its top rim, not at the
    bottom one inside the rack), with a small preference, ``palm_weight`` m per unit, for the
    palm facing down along the descent. Turns within ``tie`` of the best are equally good (all
    of them when the axis is vertical: a glass hanging in a stemware holder, held at its stem
    from the side); ``pick`` chooses among those (None from it: the hand can make none; the
    first is taken).

    Args:
        world2obj: (4, 4) the placement.
        obj2hand: (4, 4) the palm's pose in the object frame (the grasp).
        axis_obj: (3,) symmetry axis direction, object frame.
        centre_obj: (3,) a point on the axis, object frame.
        up_world: (3,) world up.
        n: turns tried (the first is no turn).
        palm_weight: weight of the palm's downward facing against its height, m.
        pick: ``tied turns (the first of the best first) -> one of them, or None`` (None: the
            first of the best).
        tie: how far below the best a turn still ties, m (about 2 deg of a plate's 12 cm rim:
            a plate in a rack keeps its top grip; all turns tie when the axis is vertical).

    Returns:
        (4, 4) the turned ``world2obj`` (the same array values when no turn is better).
    """
    W = np.asarray(world2obj, dtype=np.float64)
    a = np.asarray(axis_obj, dtype=np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    up = np.asarray(up_world, dtype=np.float64)
    c = np.asarray(centre_obj, dtype=np.float64)
    turned: list[FloatArray] = []
    vals: list[float] = []
    for k in range(n):
        T = np.eye(4)
        t = 2 * np.pi * k / n
        T[:3, :3] = np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K   # Rodrigues
        T[:3, 3] = c - T[:3, :3] @ c
        Wk = W @ T
        H = Wk @ obj2hand
        turned.append(Wk)
        vals.append(float(H[:3, 3] @ up) - palm_weight * float(H[:3, 2] @ up))
    best = int(np.argmax(vals))            # the first of equal ones
    if pick is not None:
        ties = [best] + [k for k in range(n) if k != best and vals[k] >= vals[best] - tie]
        if len(ties) > 1:
            chosen = pick([turned[k] for k in ties])
            if chosen is not None:
                return chosen
    return W if best == 0 else turned[best]


__all__ = ["HandClearance", "turn_for_grasp"]
