"""Realise a placing strategy in pybullet and score it with the labels (St, Co, preferred, Sc).

Realisation: the scene is built with its objects at their scatter poses and settled; then every
planned object is teleported, at rest, to its planned pose (bottom of every pile first), and the
whole room is simulated for ``duration_s`` (2 s, the labels' test length) with everything free.
Objects without a plan stay where they were and count as failures.

Scores, per planned object (ground truth is used here only, to score):

- **stable** (the labels' rigid-body definition, applied to the whole realised room): at the
  end it is at rest (< 1 cm/s, < 5 deg/s), within 2 cm and 15 degrees of its planned pose,
  touching its planned support (the area's body, or the body of the object it is stacked on),
  and not touching the room's floor (unless its area is the floor itself).
- **correct** (Co): ``semantically_correct(category, area type)`` directly on an area;
  ``stacked_correct(category, type of the area at the bottom of its pile, category below)`` on
  another object.
- **preferred**: the final orientation satisfies ``category_rule(category, bottom area type)``
  (any pose when no rule).
- **Sc** (0-5 per area): an automatic score, ``5 * mean over the objects placed in the area
  (piles included) of (stable + correct) / 2``, averaged over the areas that received objects.
  The paper's Sc was given by two people; this is a documented stand-in combining St and Co.

St and Co are percentages over all the scene's objects to place (unplaced objects count as
neither stable nor correct).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from placer_core.geometry import FloatArray, rotation_angle
from placer_core.multi.check import JointCheck, PlacementCheck
from worlds.bullet.bodies import body_pose, create_body, set_body_pose
from worlds.bullet.client import BulletClient
from worlds.bullet.room import build_room
from worlds.bullet.stability import StabilityTester, judge
from worlds.labels import category_rule, semantically_correct, stacked_correct
from worlds.scene import Scene

__all__ = ["Planned", "ObjectScore", "RealiseResult", "realise", "placement_checker", "joint_checker"]


@dataclass(frozen=True)
class Planned:
    """One object's planned placement.

    Attributes:
        world2obj: (4, 4) planned pose of the object's canonical frame.
        base_kind: "area" (directly on an area) or "object" (stacked).
        base_id: the area instance id or the object instance id below it.
    """

    world2obj: FloatArray
    base_kind: Literal["area", "object"]
    base_id: str


@dataclass(frozen=True)
class ObjectScore:
    """Outcome for one object (see module docstring); reason: why not stable ("stable" if it is)."""

    id: str
    planned: bool
    stable: bool
    correct: bool
    preferred: bool
    bottom_area: str | None
    reason: str
    displacement: float
    rotation_deg: float


@dataclass
class RealiseResult:
    """Scores of a realised strategy: St, Co, preferred (%), Sc (0-5), per object and per area."""

    St: float
    Co: float
    Sc: float
    preferred: float
    objects: list[ObjectScore]
    per_area: dict[str, float]
    pictures: dict[str, str] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """{"St", "Co", "Sc", "preferred"} rounded."""
        return {"St": round(self.St, 1), "Co": round(self.Co, 1), "Sc": round(self.Sc, 2),
                "preferred": round(self.preferred, 1)}


def _verdict(client: BulletClient, body: int, world2obj: FloatArray, planned: FloatArray, support: int | None,
             floor: int, floor_is_area: bool) -> tuple[str, float, float]:
    """The labels' verdict on a realised object, with its displacement (m) and rotation (deg).

    ``world2obj``: its pose now; ``planned``: where it was put; ``support``: the body it must
    touch (None: none known); touching ``floor`` fails unless ``floor_is_area``.
    """
    disp = float(np.linalg.norm(world2obj[:3, 3] - planned[:3, 3]))
    rot = float(np.degrees(rotation_angle(world2obj[:3, :3], planned[:3, :3])))
    lin, ang = client.getBaseVelocity(body)
    on_floor = not floor_is_area and bool(client.getContactPoints(body, floor))
    reason = judge(disp, rot, float(np.linalg.norm(lin)), float(np.degrees(np.linalg.norm(ang))),
                   support is not None and bool(client.getContactPoints(body, support)), on_floor)
    return reason, disp, rot


def _bottom(oid: str, plan: Mapping[str, Planned]) -> tuple[str | None, str | None]:
    """(bottom area id, id of the object directly below or None)."""
    p = plan[oid]
    below = p.base_id if p.base_kind == "object" else None
    seen = {oid}
    while p.base_kind == "object":
        if p.base_id in seen or p.base_id not in plan:
            return None, below
        seen.add(p.base_id)
        p = plan[p.base_id]
    return p.base_id, below


def realise(scene: Scene, plan: Mapping[str, Planned], order: Sequence[str] | None = None, seed: int = 0,
            duration_s: float = 2.0, pictures: Path | None = None, name: str | None = None,
            settle_s: float = 1.0) -> RealiseResult:
    """Place every planned object, simulate, score (module docstring).

    Args:
        scene: the scene (its objects start at their scatter for ``seed``).
        plan: object instance id -> planned placement.
        order: teleport order (bottom of piles first); computed from the plan if None.
        seed: scatter seed.
        duration_s: simulated seconds after placing.
        pictures: folder for ``NAME_before.png`` / ``NAME_after.png`` (none if None).
        name: picture stem (scene name if None).
        settle_s: settling of the scatter before placing.
    """
    if order is None:
        order = []
        depth = {k: 0 for k in plan}
        for k in plan:
            d, p = 0, plan[k]
            while p.base_kind == "object" and p.base_id in plan and d <= len(plan):
                d, p = d + 1, plan[p.base_id]
            depth[k] = d
        order = sorted(plan, key=lambda k: depth[k])
    visual = pictures is not None
    stem = name or scene.name
    out_pics: dict[str, str] = {}
    with BulletClient() as client:
        room = build_room(client, scene, seed, objects=True, settle_s=settle_s, visual=visual)
        if pictures is not None:
            from worlds.bullet.render import overview, save_png  # noqa: PLC0415

            path = pictures / f"{stem}_before.png"
            save_png(overview(client, tuple(scene.room.size)), path)  # type: ignore[arg-type]
            out_pics["before"] = str(path)
        for oid in order:
            set_body_pose(client, room.object_bodies[oid], room.object_coms[oid], plan[oid].world2obj)
        for _ in range(int(round(duration_s / client.timestep))):
            client.stepSimulation()
        if pictures is not None:
            path = pictures / f"{stem}_after.png"
            save_png(overview(client, tuple(scene.room.size)), path)  # type: ignore[arg-type]
            out_pics["after"] = str(path)
        scores = []
        for o in scene.objects:
            cat = str(o.model.category)
            if o.id not in plan:
                scores.append(ObjectScore(o.id, False, False, False, False, None, "unplaced", float("nan"),
                                          float("nan")))
                continue
            p = plan[o.id]
            area_id, below = _bottom(o.id, plan)
            area = scene.area(area_id) if area_id is not None else None
            body = room.object_bodies[o.id]
            T = room.object_pose(o.id)
            support = room.area_bodies.get(p.base_id) if p.base_kind == "area" else room.object_bodies.get(p.base_id)
            reason, disp, rot = _verdict(client, body, T, p.world2obj, support, room.floor,
                                         area is not None and area.model.type == "floor")
            if area is None:
                correct = False
            elif p.base_kind == "area":
                correct = semantically_correct(cat, area.model.type)
            else:
                below_cat = str(scene.object(str(below)).model.category)
                correct = stacked_correct(cat, area.model.type, below_cat)
            rule = category_rule(cat, area.model.type) if area is not None else None
            preferred = area is not None and (rule is None or rule.preferred(T[:3, :3]))
            scores.append(ObjectScore(o.id, True, reason == "stable", correct, preferred, area_id, reason, disp, rot))
    n = max(1, len(scores))
    per_area: dict[str, list[float]] = {}
    for s in scores:
        if s.bottom_area is not None:
            per_area.setdefault(s.bottom_area, []).append(0.5 * (float(s.stable) + float(s.correct)))
    sc_area = {k: 5.0 * float(np.mean(v)) for k, v in per_area.items()}
    return RealiseResult(
        St=100.0 * sum(s.stable for s in scores) / n,
        Co=100.0 * sum(s.correct for s in scores) / n,
        Sc=float(np.mean(list(sc_area.values()))) if sc_area else 0.0,
        preferred=100.0 * sum(s.preferred for s in scores) / n,
        objects=scores,
        per_area=sc_area,
        pictures=out_pics,
    )


def placement_checker(scene: Scene, object_ids: Sequence[str], area_ids: Sequence[str],
                      tester: StabilityTester) -> PlacementCheck:
    """The rigid-body check of one planned placement for :func:`placer_core.multi.refine_by_check`.

    Object ``i`` is ``object_ids[i]``'s model ("with models": the shape, mass and friction the
    object is registered as), area ``a`` is ``area_ids[a]`` at its pose; the pile below is
    simulated with it, free, as the labels' test does for stacks.  Nothing else of the room is in
    the test (neighbours are kept apart by the strategy's conflict constraints).
    """
    def check(i: int, world2obj: FloatArray, a: int, pile: Sequence[tuple[int, FloatArray]]) -> bool:
        area = scene.area(area_ids[a])
        under = [(scene.object(object_ids[r]).model, T) for r, T in pile]
        return bool(tester.test(scene.object(object_ids[i]).model, world2obj, area.model, area.world2area,
                                under=under).stable)

    return check


def joint_checker(scene: Scene, object_ids: Sequence[str], area_ids: Sequence[str],
                  duration_s: float = 2.0) -> JointCheck:
    """The rigid-body check of a whole plan for :func:`placer_core.multi.refine_by_check`'s ``joint``.

    A fresh room of the scene's static pieces and areas (none of its objects: the robot checks
    what it plans, not the room as it is), every planned object's model at its planned pose
    (bottom of every pile first), ``duration_s`` simulated with everything free; an object
    fails when the labels' verdict (:func:`worlds.bullet.stability.judge`) on it is not
    "stable" against its planned pose and support.
    """
    def check(placements: Sequence[tuple[int, FloatArray, int, int | None]]) -> set[int]:
        failing: set[int] = set()
        with BulletClient() as client:
            room = build_room(client, scene, 0, objects=False, settle_s=0.0, visual=False)
            bodies: dict[int, tuple[int, FloatArray]] = {}
            for i, T, _, _ in placements:
                m = scene.object(object_ids[i]).model
                bodies[i] = create_body(client, m.shape, m.mass, T, m.friction, visual=False)
            for _ in range(int(round(duration_s / client.timestep))):
                client.stepSimulation()
            for i, T, a, below in placements:
                body, com = bodies[i]
                support = bodies[below][0] if below is not None else room.area_bodies[area_ids[a]]
                verdict, _, _ = _verdict(client, body, body_pose(client, body, com), T, support, room.floor,
                                         scene.area(area_ids[a]).model.type == "floor")
                if verdict != "stable":
                    failing.add(i)
        return failing

    return check
