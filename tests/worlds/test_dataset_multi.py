"""Multi-object stability data: generated through the executor seam, the same in a pool as serially."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from placer_core.parallel import LocalExecutor, SerialExecutor
from worlds.datasets.multi import stability_data

IDS = ["book-01", "mug-01"]


def test_stability_data_is_the_same_from_a_process_pool_and_is_cached(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("POLAR_CACHE", str(tmp_path / "serial"))
    done: list[str] = []
    a = stability_data(IDS, n_raw=12, seed=1, executor=SerialExecutor(), progress=done.append)
    assert done == IDS
    monkeypatch.setenv("POLAR_CACHE", str(tmp_path / "pool"))
    done.clear()
    b = stability_data(IDS, n_raw=12, seed=1, executor=LocalExecutor(n_jobs=2, batch_size=1), progress=done.append)
    assert done == IDS
    for oid in IDS:
        assert a[oid].X.shape[1] == 178 and len(a[oid].y) > 0 and a[oid].stacked.any()
        np.testing.assert_array_equal(a[oid].y, b[oid].y)
        np.testing.assert_allclose(a[oid].X, b[oid].X)
    # served from the cache: nothing generated, the same arrays
    done.clear()
    c = stability_data(IDS, n_raw=12, seed=1, progress=done.append)
    assert done == [] and all(np.array_equal(c[k].X, b[k].X) for k in IDS)
