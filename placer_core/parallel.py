"""The one seam for bulk work (labelling, evaluation sweeps): an executor that maps a function.

Callers write ``executor.map(fn, items)`` and never know whether the work runs in a local
process pool (the default, joblib's loky backend) or on a Ray cluster, so scaling out changes
no caller.  ``fn`` must be a picklable module-level function; per-process resources (a physics
client, a loaded model) are created lazily inside the worker and reused across items.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")


class Executor(Protocol):
    """Maps a function over items, in order, possibly in parallel."""

    def map(self, fn: Callable[[T], R], items: Sequence[T],
            progress: Callable[[int], None] | None = None) -> list[R]:
        """Apply ``fn`` to every item; ``progress(k)`` is called as k more items finish."""
        ...


class SerialExecutor:
    """Runs everything in this process (debugging, tiny jobs, tests)."""

    def map(self, fn: Callable[[T], R], items: Sequence[T],
            progress: Callable[[int], None] | None = None) -> list[R]:
        """Apply ``fn`` to every item in order."""
        out = []
        for it in items:
            out.append(fn(it))
            if progress:
                progress(1)
        return out


class LocalExecutor:
    """A local process pool (joblib/loky) with one worker per core by default.

    Args:
        n_jobs: worker processes; None = all cores.
        batch_size: items sent to a worker at once (amortises pickling for small items).
    """

    def __init__(self, n_jobs: int | None = None, batch_size: int = 8) -> None:
        self.n_jobs = n_jobs or os.cpu_count() or 1
        self.batch_size = batch_size

    def map(self, fn: Callable[[T], R], items: Sequence[T],
            progress: Callable[[int], None] | None = None) -> list[R]:
        """Apply ``fn`` to every item in worker processes, results in item order."""
        if self.n_jobs == 1 or len(items) <= 1:
            return SerialExecutor().map(fn, items, progress)
        from joblib import Parallel, delayed  # noqa: PLC0415

        par = Parallel(n_jobs=self.n_jobs, batch_size=self.batch_size, return_as="generator")
        out: list[R] = []
        for r in par(delayed(fn)(it) for it in items):
            out.append(r)
            if progress:
                progress(1)
        return out


class RayExecutor:
    """The same seam on a Ray cluster (``ray`` is imported only when this is used).

    Args:
        address: the cluster address passed to ``ray.init`` ("auto" joins a running cluster).
    """

    def __init__(self, address: str = "auto") -> None:
        self.address = address

    def map(self, fn: Callable[[T], R], items: Sequence[T],
            progress: Callable[[int], None] | None = None) -> list[R]:
        """Apply ``fn`` to every item as Ray tasks, results in item order."""
        try:
            import ray  # type: ignore[import-not-found]  # noqa: PLC0415
        except ImportError as e:  # pragma: no cover - depends on the cluster image
            raise RuntimeError("RayExecutor needs the 'ray' package: pip install 'ray[default]'") from e
        if not ray.is_initialized():
            ray.init(address=self.address)
        remote = ray.remote(fn)
        refs = [remote.remote(it) for it in items]
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=min(len(pending), 16))
            if progress:
                progress(len(done))
        return list(ray.get(refs))


def get_executor(kind: str = "local", **kwargs: Any) -> Executor:
    """Factory from config: "local" (default), "serial" or "ray"."""
    if kind == "local":
        return LocalExecutor(**kwargs)
    if kind == "serial":
        return SerialExecutor()
    if kind == "ray":
        return RayExecutor(**kwargs)
    raise ValueError(f"executor: unknown kind {kind!r}; expected 'local', 'serial' or 'ray'")


def chunks(items: Sequence[T], size: int) -> Iterator[Sequence[T]]:
    """Consecutive slices of ``items`` of at most ``size`` (for batching work units)."""
    for i in range(0, len(items), size):
        yield items[i:i + size]


def flatten(parts: Iterable[Iterable[T]]) -> list[T]:
    """Concatenate per-chunk results."""
    return [x for part in parts for x in part]
