"""The ``localise`` skill: correct the base's odometry by registering depth scans to the room map.

Procedure (each :meth:`step` advances the simulation at most ``max_steps_per_tick`` physics
steps):

1. look around: the head pans through ``pans`` at ``tilt``; after each head move settles,
   one Kinect frame is captured; frames without depth (sensor dropout) are skipped;
2. the scans are merged in the BASE frame with each frame's exact ``base2camera`` (joint
   encoders), so one registration sees walls and furniture all around;
3. the merged cloud is registered against the :class:`~skills.perception.localisation.RoomMap`
   (open3d point-to-plane ICP with a Tukey kernel, coarse to fine, SE(2)) from several initial
   yaw guesses around the odometry heading; the best-fitting solution wins;
4. the known weakness of single-scan ICP (it can converge to a wrong local minimum and still
   look fine) is guarded against by rejecting the result unless (a) its fitness and rmse pass,
   (b) every individual scan, evaluated at the merged solution, also fits the map, and (c) the
   hypotheses that converged well agree with each other (no two good, distinct minima);
5. on success the corrected pose is written with ``base.reset_odometry`` and returned as
   ``data["world2base"]`` with fitness, rmse and the correction applied.

The map can come from scans at known poses (``RoomMap.from_scans``) or from the static room
geometry (:func:`room_map_from_geometry`, surface samples of floor, walls and furniture).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import open3d as o3d
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import FloatArray, invert_transform, rot_z, transform_points
from placer_core.shapes import Shape
from skills.base import FaultInjector, SkillBase
from skills.goals import LocaliseGoal
from skills.perception.clouds import o3d_threads, to_o3d
from skills.perception.localisation import LocalisationConfig, MapLocaliser, RoomMap, pose_error
from skills.result import FailureReason, SkillResult
from worlds.robot.interface import Robot

_reg = o3d.pipelines.registration


class LocaliseConfig(BaseModel):
    """Parameters of the look-around localisation.

    Attributes:
        pans: head pan angles of the scans, rad (one scan each; at least ``min_scans`` must work).
        tilt: head tilt, rad (> 0 looks down).
        min_scans: fewer valid scans than this is a failure.
        head_speed: head pan/tilt speed, rad/s (the wait after a head command follows from it).
        head_settle_s: extra wait after each head move, s.
        physics_hz: physics steps per simulated second.
        max_steps_per_tick: physics steps per :meth:`step` at most.
        yaw_hypotheses_deg: initial yaw offsets tried around the odometry heading.
        min_fitness: merged-cloud fitness (fraction within ``fitness_distance``) required.
        max_rmse: merged-cloud inlier rmse required, m.
        min_scan_fitness: each scan's fitness at the solution required.
        agree_m: converged hypotheses must agree within this (m) ...
        agree_deg: ... and this (deg); a well-fitting hypothesis farther away is an ambiguity.
        ambiguity_fitness: hypotheses within this fitness of the best count as "well fitting".
        max_correction_m: a larger correction than this is rejected.
        max_correction_deg: likewise for the heading, deg.
        scan_voxel: voxel of the merged cloud, m.
        restore_head: put the head back to ``(0, home_tilt)`` at the end.
        home_tilt: head tilt restored at the end.
    """

    model_config = ConfigDict(extra="forbid")
    pans: tuple[float, ...] = (-1.1, 0.0, 1.1)
    tilt: float = 0.35
    min_scans: int = 2
    head_speed: float = 2.0
    head_settle_s: float = 0.15
    physics_hz: float = 240.0
    max_steps_per_tick: int = 24
    yaw_hypotheses_deg: tuple[float, ...] = (0.0, 6.0, -6.0)
    min_fitness: float = 0.55
    max_rmse: float = 0.02
    min_scan_fitness: float = 0.4
    agree_m: float = 0.03
    agree_deg: float = 1.5
    ambiguity_fitness: float = 0.03
    max_correction_m: float = 0.5
    max_correction_deg: float = 20.0
    scan_voxel: float = 0.05
    restore_head: bool = True
    home_tilt: float = 0.5


def room_map_from_geometry(pieces: Iterable[tuple[Shape, FloatArray]], bounds: FloatArray | None = None,
                           spacing: float = 0.02, seed: int = 0,
                           config: LocalisationConfig | None = None) -> RoomMap:
    """A room map from surface samples of the static geometry.

    Args:
        pieces: (shape, world2shape (4, 4)) of the floor, walls and furniture.
        bounds: (2, 2) [[xmin, ymin], [xmax, ymax]] room interior; samples farther than 5 cm
            outside it, and below the floor, are dropped (faces no scan can see).
        spacing: mean distance between samples, m (count = area / spacing^2).
        seed: sampling seed.
        config: localisation parameters of the map.
    """
    rng = np.random.default_rng(seed)
    pts = []
    for shape, T in pieces:
        area = float(sum(p.mesh().area for p in shape.parts))
        n = max(50, int(area / spacing**2))
        P, _ = shape.sample_surface(n, rng)
        pts.append(transform_points(np.asarray(T, dtype=np.float64), P))
    P = np.concatenate(pts)
    keep = P[:, 2] >= -0.01
    if bounds is not None:
        b = np.asarray(bounds, dtype=np.float64)
        keep &= np.all((P[:, :2] >= b[0] - 0.05) & (P[:, :2] <= b[1] + 0.05), axis=1)
    return RoomMap(P[keep], config)


@dataclass(frozen=True)
class _Scan:
    points_base: FloatArray  # (N, 3) base frame
    n: int


class LocaliseSkill(SkillBase):
    """Look around, register to the map, reset odometry (see the module docstring).

    Args:
        robot: the robot (base, camera, clock).
        room_map: the room map (world frame).
        config: parameters.
        injector: shared fault script.
    """

    name = "localise"
    goal_type = LocaliseGoal

    def __init__(self, robot: Robot, room_map: RoomMap, config: LocaliseConfig | None = None,
                 injector: FaultInjector | None = None) -> None:
        super().__init__(injector)
        self.robot = robot
        self.map = room_map
        self.config = config or LocaliseConfig()
        lc = room_map.config.model_copy(update={"min_range": 0.0, "max_range": 1e3,
                                                "scan_voxel": self.config.scan_voxel,
                                                "max_correction_m": self.config.max_correction_m,
                                                "max_correction_deg": self.config.max_correction_deg,
                                                "min_fitness": 0.0})
        self._localiser = MapLocaliser(room_map, np.eye(4), lc)
        self._scans: list[_Scan] = []
        self._view = 0
        self._wait = 0
        self._phase = "idle"
        self.last_report: dict[str, Any] = {}

    # --- skill ---------------------------------------------------------------------------
    def _start(self, goal: LocaliseGoal) -> None:
        self.robot.base.stop()
        self._scans, self._view, self._phase = [], 0, "aim"
        self._head = (0.0, self.config.home_tilt)  # assumed head pose at start
        self._guess = self.robot.base.odometry()
        self.last_report = {}

    def _pans(self) -> Sequence[float]:
        n = max(self.config.min_scans, int(getattr(self.goal, "views", 1)))
        return self.config.pans[: max(n, len(self.config.pans))]

    def _step(self) -> SkillResult:
        cfg, r = self.config, self.robot
        pans = self._pans()
        if self._phase == "aim":
            pan = pans[self._view]
            r.camera.set_pan_tilt(pan, cfg.tilt)
            move = max(abs(pan - self._head[0]), abs(cfg.tilt - self._head[1])) if self._view else 1.2
            self._head = (pan, cfg.tilt)
            self._wait = int(np.ceil((move / cfg.head_speed + cfg.head_settle_s) * cfg.physics_hz))
            self._phase = "settle"
            return SkillResult.running(f"look {self._view + 1}/{len(pans)}")
        if self._phase == "settle":
            n = min(self._wait, cfg.max_steps_per_tick)
            r.sim_step(n)
            self._wait -= n
            if self._wait > 0:
                return SkillResult.running("head moving")
            frame = r.camera.capture()
            if len(frame.points) >= 200:
                P = transform_points(frame.base2camera, frame.points_camera())
                self._scans.append(_Scan(P, len(P)))
            self._view += 1
            self._phase = "aim" if self._view < len(pans) else "solve"
            return SkillResult.running(f"scanned {self._view}/{len(pans)}")
        # solve (compute only, no simulation)
        if cfg.restore_head:
            r.camera.set_pan_tilt(0.0, cfg.home_tilt)
        if len(self._scans) < cfg.min_scans:
            return SkillResult.failure(FailureReason.LOCALISATION_FAILED,
                                       f"only {len(self._scans)} usable scans (sensor dropout?)",
                                       scans=len(self._scans))
        return self._solve()

    def _cancel(self) -> None:
        self.robot.base.stop()
        if self.config.restore_head:
            self.robot.camera.set_pan_tilt(0.0, self.config.home_tilt)

    # --- registration --------------------------------------------------------------------
    def _solve(self) -> SkillResult:
        cfg = self.config
        guess = self._guess
        merged = np.concatenate([s.points_base for s in self._scans])
        guesses = []
        for dy in cfg.yaw_hypotheses_deg:
            g = guess.copy()
            g[:3, :3] = rot_z(np.radians(dy)) @ guess[:3, :3]
            guesses.append(g)
        # guesses that land together after the coarse stage are refined once (they agree)
        hyps = [loc for loc in self._localiser.localise_many(merged, guesses, cfg.agree_m, cfg.agree_deg)
                if loc.reason is None or loc.reason != "too_few_points"]
        if not hyps:
            return SkillResult.failure(FailureReason.LOCALISATION_FAILED, "too few scan points")
        hyps.sort(key=lambda h: (h.fitness, -h.rmse), reverse=True)
        best = hyps[0]
        dt, dr = pose_error(guess, best.world2base)
        report: dict[str, Any] = {"fitness": best.fitness, "rmse": best.rmse, "correction_m": dt, "correction_deg": dr,
                                  "scans": len(self._scans), "hypotheses": len(hyps)}
        # (b) every scan must fit at the solution
        scan_fit = [self._fitness(s.points_base, best.world2base) for s in self._scans]
        report["scan_fitness"] = scan_fit
        # (c) well-fitting hypotheses must agree
        ambiguous = False
        for h in hyps[1:]:
            if h.fitness >= best.fitness - cfg.ambiguity_fitness:
                t, a = pose_error(best.world2base, h.world2base)
                if t > cfg.agree_m or a > cfg.agree_deg:
                    ambiguous = True
        report["ambiguous"] = ambiguous
        self.last_report = report
        why = None
        if not best.ok:
            why = f"registration failed ({best.reason})"
        elif best.fitness < cfg.min_fitness or best.rmse > cfg.max_rmse:
            why = f"poor fit (fitness {best.fitness:.2f}, rmse {best.rmse * 1000:.1f} mm)"
        elif min(scan_fit) < cfg.min_scan_fitness:
            why = f"a scan does not fit the solution (fitness {min(scan_fit):.2f})"
        elif ambiguous:
            why = "ambiguous: distinct solutions fit equally well"
        elif dt > cfg.max_correction_m or dr > cfg.max_correction_deg:
            why = f"implausible correction ({dt:.2f} m, {dr:.1f} deg)"
        if why is not None:
            return SkillResult.failure(FailureReason.LOCALISATION_FAILED, why, **report)
        self.robot.base.reset_odometry(best.world2base)
        return SkillResult.success(f"localised: corrected {dt * 100:.1f} cm, {dr:.1f} deg",
                                   world2base=best.world2base.copy(), **report)

    def _fitness(self, points_base: FloatArray, world2base: FloatArray) -> float:
        with o3d_threads(self._localiser.config.threads):
            src = to_o3d(points_base).voxel_down_sample(self.config.scan_voxel)
            ev = _reg.evaluate_registration(src, self.map.cloud, self._localiser.config.fitness_distance,
                                            world2base)
        return float(ev.fitness)


def odometry_error(robot_odometry: FloatArray, true_world2base: FloatArray) -> tuple[float, float]:
    """(m, deg) between a believed and a true base pose (for scoring only)."""
    return pose_error(true_world2base, robot_odometry)


__all__ = ["LocaliseConfig", "LocaliseSkill", "odometry_error", "room_map_from_geometry", "invert_transform"]
