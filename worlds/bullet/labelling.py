"""Bulk stability labelling through the executor seam (one physics client per worker process)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from placer_core.geometry import FloatArray
from placer_core.parallel import Executor, SerialExecutor
from worlds.bullet.stability import StabilityConfig, StabilityResult, StabilityTester

_TESTER: StabilityTester | None = None


def _tester() -> StabilityTester:
    # One client per process, created lazily in the worker and reused for every chunk.
    global _TESTER
    if _TESTER is None:
        _TESTER = StabilityTester(StabilityConfig())
    return _TESTER


@dataclass(frozen=True)
class LabelJob:
    """Placements of one object in one area to test.

    Attributes:
        object_id: library object id (or an external model registered in the worker).
        area_id: library area id.
        world2area: (4, 4) area pose.
        poses: (K, 4, 4) release poses of the object.
    """

    object_id: str
    area_id: str
    world2area: FloatArray
    poses: FloatArray


@dataclass(frozen=True)
class LabelResult:
    """Per-placement verdicts of a job: stable (K,), reasons, test seconds in the worker."""

    stable: np.ndarray
    reasons: tuple[str, ...]
    seconds: float


def run_job(job: LabelJob) -> LabelResult:
    """Test every placement of ``job`` (runs in a worker process)."""
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415

    obj, area = get_object(job.object_id), get_area(job.area_id)
    t0 = time.perf_counter()
    out: list[StabilityResult] = [_tester().test(obj, T, area, job.world2area) for T in job.poses]
    return LabelResult(np.array([r.stable for r in out], dtype=bool), tuple(r.reason for r in out),
                       time.perf_counter() - t0)


def label(jobs: Sequence[LabelJob], executor: Executor | None = None,
          progress: object = None) -> list[LabelResult]:
    """Label many jobs through the executor (serial when none is given)."""
    ex = executor or SerialExecutor()
    return ex.map(run_job, list(jobs), progress)  # type: ignore[arg-type]
