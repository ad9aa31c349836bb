"""The raw-cloud dataset: simulated Kinect clouds are partial and noisy; a tiny dataset is deterministic."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from worlds.datasets.raw import CloudJob, PairJob, RawPair, cloud_extents, run_cloud_job, run_pair_job
from worlds.library.areas import get_area
from worlds.library.objects import get_object


def _model_points(shape, n: int = 40000) -> np.ndarray:  # type: ignore[no-untyped-def]
    return shape.sample_surface(n, np.random.default_rng(0))[0]


def test_object_cloud_is_noisy_model_frame_and_deterministic() -> None:
    a = run_cloud_job(CloudJob("object", "plate", 7))
    b = run_cloud_job(CloudJob("object", "plate", 7))
    np.testing.assert_array_equal(a.points, b.points)
    assert a.n_views == 5 and a.purity == 1.0 and len(a.points) > 500
    model = _model_points(get_object("plate").shape)
    d, _ = cKDTree(model).query(a.points)
    # in the object's frame (near the model surface) but not model samples: Kinect noise
    assert np.median(d) < 0.004
    assert np.median(d) > 0.0003
    assert not np.allclose(a.points[:10], model[:10])


def test_area_cloud_is_partial() -> None:
    c = run_cloud_job(CloudJob("area", "rack1", 3))
    assert c.n_views == 1
    model = _model_points(get_area("rack1").shape)
    d, _ = cKDTree(c.points).query(model)
    covered = float((d < 0.01).mean())
    assert 0.2 < covered < 0.9  # one view: the far side and occluded parts are missing


def test_tiny_pair_is_deterministic_and_labelled() -> None:
    oc = run_cloud_job(CloudJob("object", "stationery-01", 1)).points
    ac = run_cloud_job(CloudJob("area", "pen-holder", 2)).points
    job = PairJob(RawPair("pen-holder", "stationery-01", "pen-holder", 8), oc, ac, 5, 400)
    s1, s2 = run_pair_job(job), run_pair_job(job)
    np.testing.assert_array_equal(s1.X, s2.X)
    np.testing.assert_array_equal(s1.y, s2.y)
    assert s1.X.shape == (8, 178)
    assert s1.y.sum() == 4  # half positives
    assert np.all(s1.y == (s1.stable & s1.preferred))
    h, w = cloud_extents(oc, s1.world2obj)
    np.testing.assert_allclose(h, s1.height)
    # a pen standing in the holder is vertical (taller than wide)
    assert np.all(s1.height[s1.y] > s1.width[s1.y])
