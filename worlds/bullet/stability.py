"""The labels' rigid-body stability test, fast enough to label tens of thousands of placements.

Definition (../shared/labels/README.md): released at rest at its placement pose, after 2 s of
rigid-body simulation the object is at rest (linear speed < 1 cm/s, angular < 5 deg/s), lies
within 2 cm and 15 degrees of its release pose, and is still supported by its placing area (or
by the object it was stacked on), not by the floor below.

Speed comes from three things: a minimal world per test (floor, the one area, the objects
under the tested one, the object), one physics client per process that keeps the area loaded
between tests, and an early exit.  The early exit is exact for the definition's outcome: the
test stops as soon as the pose tolerance is exceeded (the object cannot be within tolerance
at 2 s without ... it practically never comes back) or once the object has been at rest,
within tolerance and touching its support for ``settle_window`` seconds (a body at rest in
Bullet stays at rest: nothing else moves in the minimal world).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, rotation_angle
from placer_core.shapes import Shape
from worlds.bullet.bodies import BodyTemplate, body_pose, create_body, make_template, spawn
from worlds.bullet.client import BulletClient
from worlds.catalog import AreaModel, ObjectModel


class StabilityConfig(BaseModel):
    """Thresholds of the labels' definition and the speed-ups (defaults = the definition)."""

    model_config = ConfigDict(extra="forbid")
    duration_s: float = 2.0
    max_linear_speed: float = 0.01  # m/s
    max_angular_speed_deg: float = 5.0  # deg/s
    max_displacement: float = 0.02  # m
    max_rotation_deg: float = 15.0
    early_exit: bool = True
    settle_window_s: float = 0.1
    check_every: int = 6  # physics steps between checks
    hz: int = 240


def full_test_config() -> StabilityConfig:
    """The labels' definition simulated for the whole 2 s, without the early exit.

    The early exit (the labelling's speed-up) calls a placement stable once it has been calm
    for ``settle_window_s``; an object creeping slower than the calm limits then slides later
    (measured: a bowl in rack1 calm after 0.3 s at 4.4 mm / 2.9 deg, moved 26 mm / 11.5 deg by
    2 s; the robot placed it and it slid 24.6 mm). Rare over the data (2 of 331 stable test
    placements of six pairs) but the robot's pre-execution check picks among the few top-scored
    placements, so it runs the test in full.
    """
    return StabilityConfig(early_exit=False)


@dataclass(frozen=True)
class StabilityResult:
    """Outcome of one test.

    Attributes:
        stable: the labels' verdict.
        reason: "stable", "moved", "rotated", "moving", "unsupported" or "on_floor".
        world2obj: (4, 4) final pose of the object's canonical frame.
        displacement: m, final distance from the release position.
        rotation_deg: final rotation from the release orientation.
        steps: physics steps simulated.
    """

    stable: bool
    reason: str
    world2obj: FloatArray
    displacement: float
    rotation_deg: float
    steps: int


def judge(displacement: float, rotation_deg: float, linear_speed: float, angular_speed_deg: float,
          supported: bool, on_floor: bool, config: StabilityConfig | None = None) -> str:
    """The labels' verdict on a final state, as a reason ("stable" when it is stable).

    One definition for the stability test, the scene scoring and the tidy report.

    Args:
        displacement: m from the release pose.
        rotation_deg: rotation from the release orientation.
        linear_speed: m/s now.
        angular_speed_deg: deg/s now.
        supported: touches the area (or the object it was stacked on).
        on_floor: touches the floor although the floor is not its area.
        config: thresholds (the labels' by default).
    """
    cfg = config or StabilityConfig()
    if displacement > cfg.max_displacement:
        return "moved"
    if rotation_deg > cfg.max_rotation_deg:
        return "rotated"
    if on_floor:
        return "on_floor"
    if linear_speed > cfg.max_linear_speed or angular_speed_deg > cfg.max_angular_speed_deg:
        return "moving"
    if not supported:
        return "unsupported"
    return "stable"


class StabilityTester:
    """Runs stability tests in its own DIRECT physics client (one per process).

    Args:
        config: thresholds; defaults to the labels' definition.
        client: an existing client to use (it is reset), else a new DIRECT one.
    """

    def __init__(self, config: StabilityConfig | None = None, client: BulletClient | None = None) -> None:
        self.config = config or StabilityConfig()
        self.client = client or BulletClient(timestep=1.0 / self.config.hz)
        self.client.setPhysicsEngineParameter(deterministicOverlappingPairs=1)
        self._floor = self.client.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=self.client.createCollisionShape(p.GEOM_PLANE))
        self._area_key: tuple[str, bytes] | None = None
        self._area_body = -1
        self._templates: dict[tuple[object, ...], BodyTemplate] = {}

    def close(self) -> None:
        """Disconnect the physics client."""
        self.client.close()

    # Public interface ------------------------------------------------------------------------

    def test(self, obj: ObjectModel, world2obj: FloatArray, area: AreaModel | None = None,
             world2area: FloatArray | None = None,
             under: Sequence[tuple[ObjectModel, FloatArray]] = ()) -> StabilityResult:
        """Test one placement.

        Args:
            obj: the placed object.
            world2obj: (4, 4) its release pose (canonical frame in the world).
            area: the placing area, fixed; None tests on the floor alone (then the floor is the
                support).
            world2area: (4, 4) pose of the area frame; identity if None.
            under: the pile below the object, bottom first, each (model, world2obj), dynamic.
                The object must end supported by the last of them.
        """
        self._set_area(area, np.eye(4) if world2area is None else world2area)
        pile = [spawn(self.client, self._template(m), T) for m, T in under]
        tpl = self._template(obj)
        body = spawn(self.client, tpl, world2obj)
        try:
            support = pile[-1] if pile else (self._area_body if area is not None else self._floor)
            return self._simulate(body, tpl.com, world2obj, support)
        finally:
            self.client.removeBody(body)
            for b in pile:
                self.client.removeBody(b)

    # Private interface -----------------------------------------------------------------------

    def _template(self, obj: ObjectModel) -> BodyTemplate:
        # keyed by id and a geometry fingerprint, so a different model under a reused id is rebuilt
        key = (obj.id, obj.mass, obj.friction,
               tuple((pt.kind, pt.size, pt.shape2part.tobytes()) for pt in obj.shape.parts))
        if key not in self._templates:
            self._templates[key] = make_template(self.client, obj.shape, obj.mass, obj.friction, visual=False)
        return self._templates[key]

    def _set_area(self, area: AreaModel | None, world2area: FloatArray) -> None:
        key = None if area is None else (area.id, np.asarray(world2area, dtype=np.float64).tobytes())
        if key == self._area_key:
            return
        if self._area_body >= 0:
            self.client.removeBody(self._area_body)
            self._area_body = -1
        if area is not None:
            self._area_body, _ = create_body(self.client, area.shape, 0.0, world2area, 0.8, visual=False)
        self._area_key = key

    def _simulate(self, body: int, com: FloatArray, world2obj: FloatArray, support: int) -> StabilityResult:
        cfg = self.config
        n_steps = int(round(cfg.duration_s * cfg.hz))
        window = max(1, int(round(cfg.settle_window_s * cfg.hz / cfg.check_every)))
        calm = 0
        step = 0
        while step < n_steps:
            for _ in range(cfg.check_every):
                self.client.stepSimulation()
            step += cfg.check_every
            if not cfg.early_exit:
                continue
            verdict = self._verdict(body, com, world2obj, support, step)
            if verdict.reason in ("moved", "rotated", "on_floor"):
                return verdict
            calm = calm + 1 if verdict.stable else 0
            if calm >= window:
                return verdict
        return self._verdict(body, com, world2obj, support, step)

    def _verdict(self, body: int, com: FloatArray, world2obj: FloatArray, support: int, step: int) -> StabilityResult:
        cfg = self.config
        T = body_pose(self.client, body, com)
        disp = float(np.linalg.norm(T[:3, 3] - world2obj[:3, 3]))
        rot = float(np.degrees(rotation_angle(T[:3, :3], world2obj[:3, :3])))
        lin, ang = self.client.getBaseVelocity(body)
        on_floor = support != self._floor and bool(self.client.getContactPoints(body, self._floor))
        reason = judge(disp, rot, float(np.linalg.norm(lin)), float(np.degrees(np.linalg.norm(ang))),
                       bool(self.client.getContactPoints(body, support)), on_floor, cfg)
        return StabilityResult(reason == "stable", reason, T, disp, rot, step)


def floor_area() -> AreaModel:
    """A plain floor as an area (type "floor"), for tests of objects lying on the ground."""
    from placer_core.shapes import box  # noqa: PLC0415

    return AreaModel("floor-patch", "floor", Shape((box((4.0, 4.0, 0.02), at=(0, 0, 0.01)),)), ())
