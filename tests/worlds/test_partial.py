"""Partial in-hand clouds from a model, and the single-object features recomputed from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from worlds.datasets.partial import PartialConfig, partial_cloud
from worlds.library.objects import get_object


def _coverage(obj_id: str, cloud: np.ndarray) -> tuple[float, float]:
    """(share of the model's surface within 1 cm of the cloud, median distance of the cloud to the surface)."""
    surf = get_object(obj_id).shape.sample_surface(8000, np.random.default_rng(1))[0]
    return float(np.mean(cKDTree(cloud).query(surf)[0] < 0.01)), float(np.median(cKDTree(surf).query(cloud)[0]))


def test_a_partial_cloud_shows_part_of_the_object_near_its_surface_and_repeats_from_its_seed() -> None:
    bowl = get_object("bowl")
    a = partial_cloud(bowl.shape, 600, np.random.default_rng(3))
    assert a.shape == (600, 3)
    cov, med = _coverage("bowl", a)
    # part of it (0.82-0.86 of the bowl within 1 cm, seeds 0-5; the robot's fused in-hand cloud
    # covered 0.67, robot trial seed 0)
    assert 0.6 < cov < 0.92, cov
    assert med < 0.004, med                      # noise (1.5 mm) and a few mixed pixels, not a blob
    full = bowl.shape.sample_surface(600, np.random.default_rng(3))[0]
    assert _coverage("bowl", full)[0] > cov + 0.05   # the complete model's cloud covers more
    assert np.array_equal(a, partial_cloud(bowl.shape, 600, np.random.default_rng(3)))
    assert not np.array_equal(a, partial_cloud(bowl.shape, 600, np.random.default_rng(4)))


def test_without_the_view_model_the_cloud_is_the_whole_noiseless_surface() -> None:
    cfg = PartialConfig(n_views=1, spread_deg=0.0, hidden_side=0.0, noise=0.0, mixed_fraction=0.0)
    plate = get_object("plate").shape
    seen = partial_cloud(plate, 3000, np.random.default_rng(0), cfg)
    dense = plate.sample_surface(PartialConfig().dense_points, np.random.default_rng(0))[0]
    assert float(cKDTree(dense).query(seen)[0].max()) < 1e-9   # the surface sample's own points
    bowl = get_object("bowl").shape
    one = partial_cloud(bowl, 3000, np.random.default_rng(0), cfg)
    assert len(one) < PartialConfig().dense_points * 0.8       # one view still hides the far side
    with pytest.raises(ValueError, match="n_points"):
        partial_cloud(get_object("plate").shape, 0, np.random.default_rng(0))


def test_raw_features_replace_only_x_and_are_cached(tmp_path: Path) -> None:
    from placer_core.features.stability import StabilityFeaturizer  # noqa: PLC0415
    from worlds.datasets.single import SingleSet, model_clouds  # noqa: PLC0415
    from worlds.datasets.single_raw import raw_root, raw_sets  # noqa: PLC0415
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.sampling import sampler_for  # noqa: PLC0415

    obj, area = get_object("bowl"), get_area("flat")
    W = sampler_for(obj, area, np.eye(4), seed=0).sample(20, np.random.default_rng(0)).world2obj
    o, a = model_clouds(obj, area)
    X = StabilityFeaturizer(a).batch(o, W)
    k = len(W)
    base = SingleSet(X, np.ones(k, bool), np.ones(k, bool), np.ones(k, bool), W, np.zeros(k), np.zeros(k), 20,
                     np.zeros(k), np.zeros(k, np.int8))
    out = raw_sets({("bowl", "flat", "train"): base}, tmp_path)
    got = out[("bowl", "flat", "train")]
    assert got.X.shape == X.shape and np.all(np.isfinite(got.X))
    assert not np.allclose(got.X, X)             # another cloud, other features
    assert np.array_equal(got.world2obj, W) and np.array_equal(got.y, base.y)
    assert (raw_root(tmp_path) / "bowl__flat__train.npz").exists()
    again = raw_sets({("bowl", "flat", "train"): base}, tmp_path)[("bowl", "flat", "train")]
    assert np.array_equal(again.X, got.X)
    short = SingleSet(X[:5], base.y[:5], base.stable[:5], base.preferred[:5], W[:5], np.zeros(5), np.zeros(5), 20,
                      np.zeros(5), np.zeros(5, np.int8))
    with pytest.raises(ValueError, match="rows for 5 placements"):
        raw_sets({("bowl", "flat", "train"): short}, tmp_path)
