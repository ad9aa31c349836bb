"""Where the base can drive to from where it stands: connected free space on an SE(2) lattice.

A cheap, global answer to "is there a path at all?", before a sampling planner spends its whole
work budget finding out that there is none (RRTConnect answers "no path" only by timing out:
measured in apt-1 seed 0 at 142c1ed, 8 survey views across the cluttered floor, each a
20,000-check timeout).  The free poses of a :class:`~skills.navigation.footprint.FootprintMap`
are sampled on a lattice of positions (``step``) and headings (``yaw_bins``); two lattice poses
are neighbours when they differ by one step in x or y, or by one heading bin (a holonomic
base can translate and turn in place); the component of the start pose is what it can reach.

The lattice is an approximation in both directions (a passage narrower than the lattice's
step may be missed, a motion between two free lattice poses is not checked in between), so
it ranks and filters goals; the planner stays the authority on every path actually driven.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field
from scipy.ndimage import label

from placer_core.geometry import FloatArray
from skills.navigation.footprint import FootprintMap

#: an (x, y, yaw) pose, world frame
Pose = Sequence[float] | FloatArray
#: lattice indices (i, j, k), each (M,)
_Index = tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]


class ConnectivityConfig(BaseModel):
    """Lattice of the reachability test.

    Attributes:
        step: spacing of the lattice positions (m).
        yaw_bins: headings per position (the footprint is symmetric under a half turn, so
            these span half a turn).
        snap: a query pose is reachable when a free lattice pose of the start's component lies
            within this many lattice steps of it (in x and y) at its nearest heading bin or
            one beside it (a free query pose between lattice poses).
        slack: how much less clearance than its caller's the lattice asks of a pose (m; the
            caller subtracts it from its own ``extra``): a looser lattice errs towards
            "connected", so that "not connected" means no path.
    """

    model_config = ConfigDict(extra="forbid")
    step: float = Field(default=0.05, gt=0)
    yaw_bins: int = Field(default=8, ge=1)
    snap: int = Field(default=1, ge=0)
    slack: float = Field(default=0.0, ge=0)


class Reachable:
    """The lattice poses connected to a start pose through free lattice poses.

    Args:
        fmap: the footprint map (static map with the perceived objects, if any).
        start: (3,) the base pose (x, y, yaw) now, world frame.
        extra: clearance on top of the map's margin, as the planner's ``plan_extra_margin``.
        config: lattice parameters.

    Attributes:
        free: (NX, NY, NYAW) bool, the lattice poses whose footprint is free.
        component: (NX, NY, NYAW) bool, the free lattice poses connected to the start's.
        start_found: False when no free lattice pose lies near the start (then nothing is
            known to be reachable, and :meth:`contains` answers True for every free pose:
            the filter must not strand a base the planner may still move).
    """

    def __init__(self, fmap: FootprintMap, start: Pose, extra: float = 0.0,
                 config: ConnectivityConfig | None = None) -> None:
        self.config = c = config or ConnectivityConfig()
        lo, hi = np.asarray(fmap.bounds[0], dtype=np.float64), np.asarray(fmap.bounds[1], dtype=np.float64)
        self.origin = lo + c.step / 2
        self.xs = np.arange(self.origin[0], hi[0], c.step)
        self.ys = np.arange(self.origin[1], hi[1], c.step)
        self.yaws = np.arange(c.yaw_bins) * np.pi / c.yaw_bins
        self.free = _free_lattice(fmap, self.xs, self.ys, self.yaws, extra)
        self.component = np.zeros_like(self.free)
        self.start_found = False
        labels = _labels_wrapped(self.free)
        near = self._near(start)
        ids = np.unique(labels[near][labels[near] > 0]) if near is not None else np.zeros(0, dtype=np.int64)
        if len(ids):
            self.start_found = True
            self.component = np.isin(labels, ids)

    def _cell(self, pose: Pose) -> tuple[int, int]:
        """The lattice's (i, j) position index nearest to ``pose``'s x, y (may lie outside the lattice)."""
        step = self.config.step
        return (int(math.floor((float(pose[0]) - self.origin[0]) / step + 0.5)),
                int(math.floor((float(pose[1]) - self.origin[1]) / step + 0.5)))

    def _near(self, pose: Pose) -> _Index | None:
        """Indices of the lattice poses within ``snap`` steps and one heading bin of ``pose``."""
        c = self.config
        i0, j0 = self._cell(pose)
        k0 = int(round((float(pose[2]) % np.pi) / (np.pi / c.yaw_bins))) % c.yaw_bins
        ii, jj, kk = [], [], []
        for i in range(i0 - c.snap, i0 + c.snap + 1):
            for j in range(j0 - c.snap, j0 + c.snap + 1):
                if not (0 <= i < len(self.xs) and 0 <= j < len(self.ys)):
                    continue
                for dk in (-1, 0, 1):
                    ii.append(i)
                    jj.append(j)
                    kk.append((k0 + dk) % c.yaw_bins)
        if not ii:
            return None
        return np.array(ii), np.array(jj), np.array(kk)

    def contains(self, pose: Pose) -> bool:
        """True when ``pose`` (x, y, yaw) is near a lattice pose the start connects to."""
        if not self.start_found:
            return True
        near = self._near(pose)
        return bool(near is not None and self.component[near].any())

    def place_reachable(self, pose: Pose, steps: int | None = None) -> bool:
        """True when the start connects to a lattice pose of any heading within ``steps`` of ``pose``.

        ``steps`` defaults to ``snap + 1``. Looser than :meth:`contains`: the place, not the
        pose. Next to furniture a pose the planner reaches can fall between the lattice's
        headings (measured in office-1 seed 0 at 5e5139e: every base pose reaching the drawer
        desk's top "not connected" while 88 % of the floor was, poses the planner had driven
        to at aef71dc); a place no heading of the start's component comes near is walled off.
        """
        if not self.start_found:
            return True
        n = self.config.snap + 1 if steps is None else steps
        i0, j0 = self._cell(pose)
        i_lo, j_lo = max(i0 - n, 0), max(j0 - n, 0)
        return bool(self.component[i_lo:max(i0 + n + 1, 0), j_lo:max(j0 + n + 1, 0), :].any())

    def fraction(self) -> float:
        """Share of the free lattice poses that are reachable (1.0 when the start was not found)."""
        n = int(self.free.sum())
        return 1.0 if not self.start_found or n == 0 else float(self.component.sum()) / n


def _free_lattice(fmap: FootprintMap, xs: FloatArray, ys: FloatArray, yaws: FloatArray,
                  extra: float) -> NDArray[np.bool_]:
    """(NX, NY, NYAW) free footprints of the lattice poses."""
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel()])
    out = np.zeros((len(xs), len(ys), len(yaws)), dtype=bool)
    for k, yaw in enumerate(yaws):
        out[:, :, k] = fmap.free_at_heading(P, float(yaw), extra).reshape(len(xs), len(ys))
    return out


def _labels_wrapped(free: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Connected-component labels of the lattice, headings wrapping around (bin 0 after the last)."""
    structure = np.zeros((3, 3, 3), dtype=bool)
    structure[1, 1, :] = structure[1, :, 1] = structure[:, 1, 1] = True   # face neighbours only
    labels, n = label(free, structure=structure)
    labels = np.asarray(labels, dtype=np.int64)
    if free.shape[2] < 2 or n == 0:
        return labels
    # union the labels that meet across the heading wrap (a half turn maps the footprint onto itself)
    parent = np.arange(n + 1)

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = int(parent[a])
        return a

    first, last = labels[:, :, 0], labels[:, :, -1]
    pairs = np.unique(np.column_stack([first[(first > 0) & (last > 0)], last[(first > 0) & (last > 0)]]), axis=0)
    for a, b in pairs:
        ra, rb = root(int(a)), root(int(b))
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([root(i) for i in range(n + 1)])
    return np.asarray(roots[labels], dtype=np.int64)


__all__ = ["ConnectivityConfig", "Reachable"]
