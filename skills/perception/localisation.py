"""Localisation: correct the base's odometry pose by registering depth scans.

Two registrations, each where it fits best:

* **Against the room map** (:class:`MapLocaliser`, the absolute correction used after every
  navigation): the map is built once from scans at known poses and kept both as an open3d
  cloud with normals and as a KISS-ICP voxel hash map.  The default backend is open3d
  point-to-plane ICP with a Tukey kernel, coarse to fine: rooms are made of planes (walls,
  floor, furniture), where point-to-plane converges from a 10 cm / 5 deg error in a few
  iterations and is the more accurate one, and its information matrix gives a covariance.
  ``backend="kiss"`` instead aligns with KISS-ICP's own point-to-point registration against
  its voxel map (``Registration.align_points_to_map``), about as accurate on noisy scans.
* **Frame to frame** (:class:`ScanOdometry`, while moving between looks): KISS-ICP, a
  constant-velocity LiDAR odometry with an adaptive threshold, fed one scan per step; its
  relative motion replaces the wheel odometry's.  Its prior can be seeded with the wheel
  odometry's delta.

Frames: scans are (N, 3) points in the SENSOR frame (whatever frame ``base2sensor`` names,
e.g. the Kinect's optical frame); ``world2base`` is the base pose, and
``world2sensor = world2base @ base2sensor``.  With ``planar=True`` the corrected pose keeps the
guess's height, roll and pitch (the base moves in SE(2)) and takes x, y, yaw from the scan.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import open3d as o3d
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP
from kiss_icp.mapping import VoxelHashMap
from kiss_icp.registration import Registration
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict

from placer_core.geometry import (
    FloatArray,
    check_points,
    check_transform,
    invert_transform,
    rot_z,
    transform_points,
    yaw_of,
)
from skills.perception.clouds import o3d_threads, points_of, to_o3d, with_normals
from skills.perception.results import Localisation, Reason

_reg = o3d.pipelines.registration


class LocalisationConfig(BaseModel):
    """Parameters of scan-based localisation (metres, degrees)."""

    model_config = ConfigDict(extra="forbid")

    backend: Literal["open3d", "kiss"] = "open3d"
    map_voxel: float = 0.03
    scan_voxel: float = 0.04
    # the voxel of the scan the first (coarsest) ICP stage of localise_many sees, None: scan_voxel
    # (measured on 8 apt-1 poses 10 cm / 5 deg off: the same errors to 0.1 mm, solves 1.5 -> 1.0 s)
    coarse_scan_voxel: float | None = 0.1
    min_range: float = 0.4
    max_range: float = 4.0
    decimate: int = 1
    icp_distances: tuple[float, ...] = (0.3, 0.12, 0.05)
    icp_iterations: int = 20
    fitness_distance: float = 0.03
    min_fitness: float = 0.5
    max_correction_m: float = 0.5
    max_correction_deg: float = 30.0
    planar: bool = True
    min_points: int = 200
    kiss_voxel: float = 0.04
    kiss_max_points_per_voxel: int = 20
    # KISS-ICP's and open3d's parallel sums vary run to run: one thread each, reproducible
    kiss_threads: int = 1
    threads: int | None = 1


def _prepare_scan(scan_sensor: FloatArray, cfg: LocalisationConfig) -> FloatArray:
    r = np.linalg.norm(scan_sensor, axis=1)
    P = scan_sensor[(r >= cfg.min_range) & (r <= cfg.max_range)][:: max(1, cfg.decimate)]
    return points_of(to_o3d(P).voxel_down_sample(cfg.scan_voxel)) if len(P) else P


def planar_correction(world2base_guess: FloatArray, world2base_est: FloatArray) -> FloatArray:
    """``world2base_est`` reduced to SE(2): x, y, yaw from the estimate; z, roll, pitch from the guess."""
    out = world2base_guess.copy()
    dyaw = yaw_of(world2base_est[:3, :3]) - yaw_of(world2base_guess[:3, :3])
    out[:3, :3] = rot_z(dyaw) @ world2base_guess[:3, :3]
    out[:2, 3] = world2base_est[:2, 3]
    return out


def pose_error(A: ArrayLike, B: ArrayLike) -> tuple[float, float]:
    """(translation m, rotation deg) between two (4, 4) poses in the same parent frame."""
    A, B = np.asarray(A), np.asarray(B)
    D = invert_transform(A) @ B
    ang = np.degrees(np.arccos(np.clip((np.trace(D[:3, :3]) - 1) / 2, -1, 1)))
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])), float(ang)


class RoomMap:
    """World-frame map of a room built from scans at known sensor poses.

    Args:
        points_world: (M, 3) map points, world frame (already fused).
        config: voxel sizes.
    """

    def __init__(self, points_world: ArrayLike, config: LocalisationConfig | None = None) -> None:
        self.config = config or LocalisationConfig()
        P = check_points(points_world, "RoomMap points_world")
        if len(P) < self.config.min_points:
            raise ValueError(f"localisation.RoomMap: points_world has only {len(P)} points")
        self.cloud = with_normals(to_o3d(P).voxel_down_sample(self.config.map_voxel), 2.5 * self.config.map_voxel)
        self.voxel_map = VoxelHashMap(self.config.kiss_voxel, 1e6, self.config.kiss_max_points_per_voxel)
        self.voxel_map.add_points(points_of(self.cloud))

    @classmethod
    def from_scans(cls, scans: Sequence[tuple[ArrayLike, ArrayLike]], config: LocalisationConfig | None = None,
                   ) -> RoomMap:
        """Build from (scan (N, 3) sensor frame, world2sensor (4, 4)) pairs at known poses."""
        cfg = config or LocalisationConfig()
        pts = []
        for i, (scan, T) in enumerate(scans):
            S = check_points(scan, f"RoomMap scan {i}")
            r = np.linalg.norm(S, axis=1)
            S = S[(r >= cfg.min_range) & (r <= cfg.max_range)]
            pts.append(transform_points(check_transform(T, f"RoomMap scan {i} world2sensor"), S))
        return cls(np.concatenate(pts) if pts else np.zeros((0, 3)), cfg)

    @property
    def points(self) -> FloatArray:
        """(M, 3) downsampled map points, world frame."""
        return points_of(self.cloud)


class MapLocaliser:
    """Corrects an odometry pose guess by registering one scan against a :class:`RoomMap`.

    Args:
        room_map: the map.
        base2sensor: (4, 4) sensor pose on the base (mast + pan/tilt at capture time).
        config: parameters (default: the map's).
    """

    def __init__(self, room_map: RoomMap, base2sensor: ArrayLike, config: LocalisationConfig | None = None) -> None:
        self.map = room_map
        self.base2sensor = check_transform(base2sensor, "base2sensor")
        self.config = config or room_map.config
        self._kiss = Registration(500, 1e-4, self.config.kiss_threads)

    def localise(self, scan_sensor: ArrayLike, world2base_guess: ArrayLike,
                 base2sensor: ArrayLike | None = None) -> Localisation:
        """Corrected base pose from a scan and the odometry guess (open3d on ``config.threads``).

        One thread by default, so that a mission replays from its seed (see
        :func:`skills.perception.clouds.o3d_threads`; measured: two runs of one mission parted
        at a localisation that fitted in one and failed in the other).
        """
        with o3d_threads(self.config.threads):
            return self._localise(scan_sensor, world2base_guess, base2sensor)

    def _localise(self, scan_sensor: ArrayLike, world2base_guess: ArrayLike,
                  base2sensor: ArrayLike | None = None) -> Localisation:
        """Corrected base pose from a scan and the odometry guess.

        Args:
            scan_sensor: (N, 3) depth points, sensor frame.
            world2base_guess: (4, 4) odometry pose of the base.
            base2sensor: (4, 4) override of the sensor mounting for this scan.

        Returns:
            a :class:`Localisation` (the guess with a reason when it failed).
        """
        cfg = self.config
        guess = check_transform(world2base_guess, "world2base_guess")
        b2s = self.base2sensor if base2sensor is None else check_transform(base2sensor, "base2sensor")
        S = _prepare_scan(check_points(scan_sensor, "scan_sensor"), cfg)
        if len(S) < cfg.min_points:
            return Localisation(guess, 0.0, float("inf"), None, Reason.TOO_FEW_POINTS)
        src = to_o3d(S)
        return self._result(src, guess, self._align(S, src, guess @ b2s, cfg.icp_distances), b2s)

    def localise_many(self, scan_sensor: ArrayLike, guesses: Sequence[ArrayLike], agree_m: float,
                      agree_deg: float, base2sensor: ArrayLike | None = None) -> list[Localisation]:
        """:meth:`localise` from several guesses (4, 4) of one scan, each distinct outcome once.

        The scan is prepared once; each guess is registered at the first (coarsest) ICP
        distance, and a guess that lands within ``agree_m`` and ``agree_deg`` of an earlier
        guess's landing is dropped before the finer stages (it would refine to the same
        minimum). Why: the look-around's three yaw guesses nearly always land together, and
        refining and scoring each again was most of a localisation (apt-1 seed 0: 2.3 s a
        solve, 57 solves in 600 s, 117 s in registration).

        Returns:
            one :class:`Localisation` per kept guess, in the guesses' order (for too few
            points, one per guess, each the guess with ``too_few_points``).
        """
        with o3d_threads(self.config.threads):
            cfg = self.config
            gs = [check_transform(g, f"guesses[{i}]") for i, g in enumerate(guesses)]
            b2s = self.base2sensor if base2sensor is None else check_transform(base2sensor, "base2sensor")
            S = _prepare_scan(check_points(scan_sensor, "scan_sensor"), cfg)
            if len(S) < cfg.min_points:
                return [Localisation(g, 0.0, float("inf"), None, Reason.TOO_FEW_POINTS) for g in gs]
            src = to_o3d(S)
            # the first stage's correspondences reach far (30 cm): a sparser scan serves it
            coarse = src if cfg.coarse_scan_voxel is None else src.voxel_down_sample(cfg.coarse_scan_voxel)
            Sc = points_of(coarse)
            kept: list[tuple[FloatArray, FloatArray]] = []   # (guess, world2sensor after the first stage)
            for g in gs:
                T = self._align(Sc, coarse, g @ b2s, cfg.icp_distances[:1])
                if not any(_within(pose_error(T, K), agree_m, agree_deg) for _, K in kept):
                    kept.append((g, T))
            return [self._result(src, g, self._align(S, src, T, cfg.icp_distances[1:]), b2s) for g, T in kept]

    def _align(self, S: FloatArray, src: o3d.geometry.PointCloud, T: FloatArray,
               distances: Sequence[float]) -> FloatArray:
        """world2sensor (4, 4) registered from ``T`` through ``distances`` (coarse to fine)."""
        cfg = self.config
        if cfg.backend == "kiss":
            for d in distances:
                T = np.asarray(self._kiss.align_points_to_map(S, self.map.voxel_map, T, d, d / 3), dtype=np.float64)
            return T
        for d in distances:
            est = _reg.TransformationEstimationPointToPlane(_reg.TukeyLoss(k=d))
            res = _reg.registration_icp(src, self.map.cloud, d, T, est,
                                        _reg.ICPConvergenceCriteria(max_iteration=cfg.icp_iterations))
            T = np.asarray(res.transformation, dtype=np.float64)
        return T

    def _result(self, src: o3d.geometry.PointCloud, guess: FloatArray, T: FloatArray, b2s: FloatArray
                ) -> Localisation:
        """The :class:`Localisation` of a registered world2sensor ``T``: scored, checked, its covariance."""
        cfg = self.config
        est_pose = T @ invert_transform(b2s)
        if cfg.planar:
            est_pose = planar_correction(guess, est_pose)
            T = est_pose @ b2s
        ev = _reg.evaluate_registration(src, self.map.cloud, cfg.fitness_distance, T)
        fit, rmse = float(ev.fitness), float(ev.inlier_rmse) if ev.fitness > 0 else float("inf")
        dt, dr = pose_error(guess, est_pose)
        if fit < cfg.min_fitness or dt > cfg.max_correction_m or dr > cfg.max_correction_deg:
            return Localisation(guess, fit, rmse, None, Reason.DIVERGED)
        info = np.asarray(_reg.get_information_matrix_from_point_clouds(src, self.map.cloud, cfg.fitness_distance, T))
        cov: FloatArray | None = None
        if np.linalg.matrix_rank(info) == 6:
            cov = np.asarray(np.linalg.inv(info) * max(rmse, 1e-4) ** 2, dtype=np.float64)
        return Localisation(est_pose, fit, rmse, cov, None)


def _within(err: tuple[float, float], m: float, deg: float) -> bool:
    return err[0] <= m and err[1] <= deg


class ScanOdometry:
    """Frame-to-frame scan odometry with KISS-ICP, expressed as base poses in the world.

    Args:
        world2base0: (4, 4) base pose at the first scan (e.g. a map localisation).
        base2sensor: (4, 4) sensor pose on the base (fixed while tracking).
        config: parameters (``kiss_voxel`` becomes ``mapping.voxel_size``, which must be set).
    """

    def __init__(self, world2base0: ArrayLike, base2sensor: ArrayLike,
                 config: LocalisationConfig | None = None) -> None:
        self.config = config or LocalisationConfig()
        self.base2sensor = check_transform(base2sensor, "base2sensor")
        self.world2sensor0 = check_transform(world2base0, "world2base0") @ self.base2sensor
        kc = KISSConfig()
        kc.data.max_range = self.config.max_range
        kc.data.min_range = self.config.min_range
        kc.data.deskew = False
        kc.mapping.voxel_size = self.config.kiss_voxel  # must be set: the default None crashes
        kc.mapping.max_points_per_voxel = self.config.kiss_max_points_per_voxel
        kc.registration.max_num_threads = self.config.kiss_threads
        self._kiss = KissICP(kc)
        self._last_odom: FloatArray | None = None
        self.n_frames = 0

    def update(self, scan_sensor: ArrayLike, world2base_odom: ArrayLike | None = None) -> Localisation:
        """Register the next scan; returns the tracked base pose.

        Args:
            scan_sensor: (N, 3) points, sensor frame.
            world2base_odom: (4, 4) wheel-odometry pose at this scan, or None.  When given,
                the odometry's motion since the previous scan replaces KISS-ICP's
                constant-velocity prediction.
        """
        S = check_points(scan_sensor, "scan_sensor")[:: max(1, self.config.decimate)]
        if world2base_odom is not None:
            odom = check_transform(world2base_odom, "world2base_odom") @ self.base2sensor
            if self._last_odom is not None:
                self._kiss.last_delta = invert_transform(self._last_odom) @ odom
            self._last_odom = odom
        if len(S) < self.config.min_points:
            pose = self.world2sensor0 @ self._kiss.last_pose @ invert_transform(self.base2sensor)
            return Localisation(pose, 0.0, float("inf"), None, Reason.TOO_FEW_POINTS)
        self._kiss.register_frame(S, np.zeros(0))
        self.n_frames += 1
        pose = self.world2sensor0 @ np.asarray(self._kiss.last_pose) @ invert_transform(self.base2sensor)
        return Localisation(pose, 1.0, 0.0, None, None)
