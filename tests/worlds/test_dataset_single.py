"""A tiny single-object dataset generation: deterministic for a seed, cached under a version key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from worlds.datasets import single as ds

pytestmark = pytest.mark.sim

PAIRS = [ds.Pair("mug", "flat", "flat"), ds.Pair("spoon", "pen-holder", "pen_holder")]


def test_pairs_are_the_27_labelled_ones() -> None:
    pairs = ds.single_pairs()
    assert len(pairs) == 27
    assert {p.area_id for p in pairs if p.area_kind == "rack"} == {"rack1", "rack2", "rack3"}
    assert all(p in pairs for p in PAIRS)


def test_generation_is_deterministic_and_cached(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("POLAR_CACHE", str(tmp_path))
    done: list[int] = []
    a, root = ds.generate(PAIRS, n_raw=60, seed=3, progress=done.append)
    assert sum(done) == 4 and root.is_dir() and len(list(root.glob("*.npz"))) == 4
    b, _ = ds.generate(PAIRS, n_raw=60, seed=3, cache=False)
    for key, s in a.items():
        t = b[key]
        assert 0 < len(s.y) <= 60
        assert s.X.shape == (len(s.y), 145)
        np.testing.assert_array_equal(s.X, t.X)
        np.testing.assert_array_equal(s.y, t.y)
        np.testing.assert_array_equal(s.world2obj, t.world2obj)
        np.testing.assert_array_equal(s.y, s.stable & s.preferred)
        assert np.all((s.flatness >= 0) & (s.flatness <= 1))
        assert np.all((s.up_angle >= 0) & (s.up_angle <= np.pi))
    # the flat board is flat under most placements, the pen cup's inside is not
    assert np.median(a[("mug", "flat", "train")].flatness) > 0.8
    assert np.median(a[("spoon", "pen-holder", "train")].flatness) < 0.5
    # the train and test splits are different draws
    assert not np.array_equal(a[("mug", "flat", "train")].world2obj[:5], a[("mug", "flat", "test")].world2obj[:5])
    # a second call is served from the cache (reported at once)
    done.clear()
    c, root2 = ds.generate(PAIRS, n_raw=60, seed=3, progress=done.append)
    assert root2 == root and done == [4]
    np.testing.assert_array_equal(c[("mug", "flat", "test")].X, a[("mug", "flat", "test")].X)


def test_cache_key_changes_with_parameters() -> None:
    k = ds.version_key({"n_raw": 60, "seed": 3})
    assert k == ds.version_key({"seed": 3, "n_raw": 60})
    assert k != ds.version_key({"n_raw": 61, "seed": 3})
    assert k != ds.version_key({"n_raw": 60, "seed": 4})
    assert ds.dataset_root(60, 3) != ds.dataset_root(60, 4)
