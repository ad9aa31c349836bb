"""Where the arm reaches, tabulated: top-down hand poses by distance ahead of the base and height.

The navigate skill accepts a base pose for a target point when the arm has IK for top-down
palm poses a little above the point (:func:`skills.navigate.arm_reaches`). That test costs
0.2 s when it passes and about 2.3 s when it fails (every IK restart runs out; measured in
office-1, 40 failing candidates cost 90 s for one "no free base pose"). This table answers
the same question for a point straight ahead of the base, at distance ``d`` from the base
centre and height ``z`` above the floor, from the arm's kinematics alone, and asks more of it:
the palm must also rise straight from the lowest hand height to the highest (the plan's
descent and retreat), so a cell at the reach's edge where each palm has IK alone is out:

- the navigate skill skips candidate poses the table rules out before running IK;
- the strategy inference keeps only placements some free base pose reaches
  (:class:`PointReachability`), so the plan never sends the robot to a point against a wall
  that the arm cannot get to from any pose the base fits in.

The table is shipped (``data/reach_topdown.json``); :func:`load_reach_table` checks its key
(the arm mount, palm offset, joint limits, hand rotation and hand heights) and rebuilds it
under the cache when the kinematics changed.  ``polar data reach-table`` rebuilds the shipped
one.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from placer_core.geometry import FloatArray, invert_transform, rot_z
from placer_core.parallel import Executor, SerialExecutor
from skills.motion.ik import TOP_DOWN
from skills.navigation.footprint import FootprintMap
from skills.navigation.reach import ReachConfig

SHIPPED = Path(__file__).with_name("data") / "reach_topdown.json"

#: the grid: distances from the base centre and heights above the floor, m
DISTANCES: tuple[float, ...] = tuple(float(v) for v in np.round(np.arange(0.40, 1.1001, 0.05), 3))
HEIGHTS: tuple[float, ...] = tuple(float(v) for v in np.round(np.arange(0.0, 1.6001, 0.05), 3))

#: palm heights over a point that the reach test asks IK for, m: they bracket the palms of a
#: top-down grasp or place, a few cm over the object's top, and the pose 10 cm above them that
#: both approach from (the grasp's ``above``, the plan's ``preplace_distance``). Why not 20 cm, the first guess: the
#: WAM's wrist (joint 6 within 1.6 rad) points the palm down only up to about 1.1 m, so a palm
#: 20 cm over a table's 0.75 m ruled out every placement whose top stood above 0.9 m from every
#: base pose (measured in office-2 seed 0 at 5cd73a8: a held box, 12 cm tall lying, kept 5 of
#: 129 table candidates, 0 with its grasp, and was placed on the rug, where a box scores 1 of 3)
REACH_HEIGHTS: tuple[float, ...] = (0.05, 0.15)

#: the test's version, part of the table's key (2: the palm rises straight between the heights)
TEST_VERSION = 2


@dataclass(frozen=True)
class ReachTable:
    """Where the top-down test holds, on a grid of distances ahead of the base and heights.

    ``reachable[i, j]``: for a point ``distances[i]`` m ahead of the base centre (on its x
    axis) and ``heights[j]`` m above the floor.

    Attributes:
        distances: (I,) ascending, evenly spaced, m.
        heights: (J,) ascending, evenly spaced, m.
        reachable: (I, J) bool.
        hand_heights: palm heights above the point: the lowest must have IK and the palm rise
            straight from it to the highest (:func:`topdown_reaches`), m.
        key: hash of the kinematics the table was computed for (:func:`kinematics_key`).
    """

    distances: FloatArray
    heights: FloatArray
    reachable: NDArray[np.bool_]
    hand_heights: tuple[float, ...]
    key: str

    def reaches(self, d: float, z: float) -> bool:
        """The test holds at a grid cell next to ``(d, z)`` (optimistic between cells).

        Outside the grid: False (farther or higher than tabulated), except below the lowest
        height, which takes the lowest row.
        """
        D, Z = self.distances, self.heights
        if not (D[0] - 1e-9 <= d <= D[-1] + 1e-9) or z > Z[-1] + 1e-9:
            return False
        sd, sz = D[1] - D[0], Z[1] - Z[0]
        fi = (d - D[0]) / sd
        fj = max(0.0, (z - Z[0]) / sz)
        i0, j0 = math.floor(fi + 1e-9), math.floor(fj + 1e-9)
        rows = {min(i0, len(D) - 1), min(i0 + 1, len(D) - 1)} if fi - i0 > 1e-9 else {min(i0, len(D) - 1)}
        cols = {min(j0, len(Z) - 1), min(j0 + 1, len(Z) - 1)} if fj - j0 > 1e-9 else {min(j0, len(Z) - 1)}
        return any(bool(self.reachable[i, j]) for i in rows for j in cols)

    def to_json(self) -> str:
        """Serialised (lists), for :func:`load_reach_table`."""
        return json.dumps({"key": self.key, "hand_heights": list(self.hand_heights),
                           "distances": self.distances.round(4).tolist(), "heights": self.heights.round(4).tolist(),
                           "reachable": self.reachable.astype(int).tolist()})

    @classmethod
    def from_json(cls, text: str) -> ReachTable:
        """Inverse of :meth:`to_json`."""
        d = json.loads(text)
        return cls(np.array(d["distances"], dtype=np.float64), np.array(d["heights"], dtype=np.float64),
                   np.array(d["reachable"], dtype=bool), tuple(float(h) for h in d["hand_heights"]), str(d["key"]))


def kinematics_key(hand_heights: Sequence[float]) -> str:
    """Hash of everything the table depends on: mount, palm offset, joint limits, hand rotation, heights, test."""
    from worlds.robot import kinematics as kin  # noqa: PLC0415
    from worlds.robot.urdf import base2shoulder, flange2hand  # noqa: PLC0415

    parts = [base2shoulder(), flange2hand(), kin.WAM_LOWER, kin.WAM_UPPER, TOP_DOWN,
             np.asarray(hand_heights, dtype=np.float64), np.array([TEST_VERSION], dtype=np.float64)]
    h = hashlib.sha256()
    for p in parts:
        h.update(np.round(np.asarray(p, dtype=np.float64), 6).tobytes())
    return h.hexdigest()[:16]


def topdown_targets(point_base: FloatArray, hand_heights: Sequence[float]) -> list[list[FloatArray]]:
    """The palm poses of the reach test for a base-frame point: per hand yaw, one per height.

    The palm points down, ``h`` above the point for each ``h`` in ``hand_heights``; hand x
    along the base-to-point line, then across it. :func:`topdown_reaches` holds when, for one
    yaw, the lowest pose has IK and the palm rises straight from it through the others.
    """
    p = np.asarray(point_base, dtype=np.float64)
    yaw = float(np.arctan2(p[1], p[0]))
    out = []
    for dyaw in (0.0, np.pi / 2):
        poses = []
        for h in hand_heights:
            T = np.eye(4)
            T[:3, :3] = rot_z(yaw + dyaw) @ TOP_DOWN
            T[:3, 3] = p + [0.0, 0.0, h]
            poses.append(T)
        out.append(poses)
    return out


def topdown_reaches(cell: tuple[float, float, tuple[float, ...]]) -> bool:
    """The navigate skill's test for a point ``d`` m ahead of the base centre at height ``z``.

    ``cell = (d, z, hand_heights)``: palm poses pointing down at every hand height above the
    point, hand x along or across the base's x; True when, for one of the two yaws, the lowest
    palm has IK (the robot arm's own solver, :func:`worlds.robot.kinematics.ik`, its default
    restarts, seeded from mid-range with a fixed random stream) and the palm moves straight up
    from there through every higher one (:func:`skills.motion.ik.straight_line_ik`, as the
    plan's descent and retreat do). Why the line and not each height alone: each palm had IK
    at the reach's edge, but the open hand could not rise straight from the place pose there
    (measured in office-1 seed 0 at ac26d87: place palms 0.84 m ahead at 0.87 m, the retreat's
    IK lost 10 cm up, 17 plans failing "no collision-free straight retreat").
    """
    from skills.motion.ik import straight_line_ik  # noqa: PLC0415
    from worlds.robot import kinematics as kin  # noqa: PLC0415
    from worlds.robot.urdf import base2shoulder, flange2hand  # noqa: PLC0415

    d, z, hand_heights = cell
    s2b = invert_transform(base2shoulder())
    f2h = flange2hand()
    for poses in topdown_targets(np.array([d, 0.0, z]), hand_heights):
        poses = sorted(poses, key=lambda T: float(T[2, 3]))
        low = kin.ik(s2b @ poses[0], None, flange2tool=f2h, rng=np.random.default_rng(0))
        if not low.success:
            continue
        rise = float(poses[-1][2, 3] - poses[0][2, 3])
        if rise <= 0.0 or straight_line_ik(low.q, poses[0], np.array([0.0, 0.0, 1.0]), rise) is not None:
            return True
    return False


def compute_reach_table(hand_heights: Sequence[float] = REACH_HEIGHTS,
                        distances: Sequence[float] = DISTANCES, heights: Sequence[float] = HEIGHTS,
                        executor: Executor | None = None, progress: Callable[[int], None] | None = None,
                        ) -> ReachTable:
    """Run :func:`topdown_reaches` on every grid cell (through the executor seam)."""
    hh = tuple(float(h) for h in hand_heights)
    D = np.asarray(distances, dtype=np.float64)
    Z = np.asarray(heights, dtype=np.float64)
    cells = [(float(d), float(z), hh) for d in D for z in Z]
    out = (executor or SerialExecutor()).map(topdown_reaches, cells, progress)
    return ReachTable(D, Z, np.array(out, dtype=bool).reshape(len(D), len(Z)), hh, kinematics_key(hh))


def load_reach_table(hand_heights: Sequence[float] = REACH_HEIGHTS, path: Path | None = None,
                     cache_dir: Path | None = None, executor: Executor | None = None) -> ReachTable:
    """The shipped table when it matches the kinematics (and hand heights), else a rebuilt one.

    A rebuilt table (about 500 IK tests) is kept under ``cache_dir`` (default the dataset
    cache) by its key, so it is computed once per change of the arm.
    """
    key = kinematics_key(hand_heights)
    src = path or SHIPPED
    if src.exists():
        table = ReachTable.from_json(src.read_text())
        if table.key == key:
            return table
    if cache_dir is None:
        from worlds.datasets.cache import cache_root  # noqa: PLC0415

        cache_dir = cache_root() / "robot"
    cached = cache_dir / f"reach-{key}.json"
    if cached.exists():
        return ReachTable.from_json(cached.read_text())
    table = compute_reach_table(hand_heights, executor=executor)
    cached.parent.mkdir(parents=True, exist_ok=True)
    cached.write_text(table.to_json())
    return table


class PointReachability:
    """Whether some free base pose reaches a point, by the table (cached per 5 cm cell).

    A point is reachable when, on one of the navigate skill's rings (``config.distances``)
    at which the table reaches the point's height, one of ``config.n_angles`` base poses
    facing the point is free in ``fmap`` (with ``config.extra_margin``): the candidates the
    navigate skill tries first, less its heading offsets.

    Args:
        fmap: the footprint map to stand in (the registry gives the static map plus the
            perceived objects the inference at hand does not move).
        table: the reach table.
        config: the navigate skill's candidate settings.
        cell: points are answered per XY cell of this size and Z cell of this size, m.
        connected: ``(x, y, yaw) -> bool``, whether the base can drive to a pose (the
            navigation's lattice, :meth:`skills.navigation.connectivity.Reachable.place_reachable`,
            from where it stands), None for any free pose. Why: a free pose walled off by the
            objects on the floor is no better than none (measured in apt-1 seed 0 at 926cb99: 34
            navigations failed "no base pose that reaches ... stands where the base can get to",
            one held glass tried 11 places on the dining table, each free but none connected).
    """

    def __init__(self, fmap: FootprintMap, table: ReachTable, config: ReachConfig | None = None,
                 cell: float = 0.05, connected: Callable[[tuple[float, float, float]], bool] | None = None) -> None:
        self.fmap = fmap
        self.table = table
        self.config = config or ReachConfig()
        self.cell = cell
        self.connected = connected
        self._memo: dict[tuple[int, int, int], bool] = {}

    def __call__(self, points: FloatArray) -> NDArray[np.bool_]:
        """(N,) bool for (N, 3) world points."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.array([self.point(p) for p in P], dtype=bool)

    def point(self, p: FloatArray) -> bool:
        """One (3,) world point."""
        k = (round(float(p[0]) / self.cell), round(float(p[1]) / self.cell), round(float(p[2]) / self.cell))
        if k not in self._memo:
            self._memo[k] = self._compute(k[0] * self.cell, k[1] * self.cell, k[2] * self.cell)
        return self._memo[k]

    def _compute(self, x: float, y: float, z: float) -> bool:
        cfg = self.config
        angles = np.linspace(-np.pi, np.pi, cfg.n_angles, endpoint=False)
        for r in sorted(cfg.distances):
            if not self.table.reaches(r, z):
                continue
            for a in angles:
                bx, by = x + r * math.cos(a), y + r * math.sin(a)
                pose = (bx, by, math.atan2(y - by, x - bx))
                if self.fmap.is_free(pose, cfg.extra_margin) and (self.connected is None or self.connected(pose)):
                    return True
        return False


class ExcludingReachability:
    """A reachability test less the points near ones found unreachable on the spot.

    Args:
        inner: ``(N, 3) world points -> (N,) bool`` (a :class:`PointReachability`).
        unreachable: (K, 3) world points the navigation found no base pose for.
        radius: a point within this horizontal distance, m ...
        dz: ... and this height difference (m) of one of ``unreachable`` is not reachable.
    """

    def __init__(self, inner: Callable[[FloatArray], NDArray[np.bool_]], unreachable: FloatArray, radius: float,
                 dz: float = 0.05) -> None:
        U = np.asarray(unreachable, dtype=np.float64).reshape(-1, 3)
        if not np.all(np.isfinite(U)):
            raise ValueError("ExcludingReachability: unreachable points must be finite")
        if radius < 0 or dz < 0:
            raise ValueError(f"ExcludingReachability: radius and dz must be >= 0, got {radius}, {dz}")
        self.inner = inner
        self.unreachable = U
        self.radius = radius
        self.dz = dz

    def __call__(self, points: FloatArray) -> NDArray[np.bool_]:
        """(N,) bool for (N, 3) world points."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        near = (np.linalg.norm(P[:, None, :2] - self.unreachable[None, :, :2], axis=2) <= self.radius) & \
            (np.abs(P[:, None, 2] - self.unreachable[None, :, 2]) <= self.dz)
        out = np.zeros(len(P), dtype=bool)
        far = ~near.any(axis=1)
        if far.any():
            out[far] = np.asarray(self.inner(P[far]), dtype=bool)
        return out


__all__ = ["DISTANCES", "HEIGHTS", "REACH_HEIGHTS", "SHIPPED", "ExcludingReachability", "PointReachability",
           "ReachTable", "compute_reach_table",
           "kinematics_key", "load_reach_table", "topdown_reaches", "topdown_targets"]
