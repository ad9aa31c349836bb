"""The single-object dataset's features recomputed from partial in-hand clouds ("without models").

The labels and the placements of :mod:`worlds.datasets.single` stay (the rigid-body test of the
true object); only the object's cloud changes: instead of the model's complete surface, a
partial cloud as the robot's in-hand capture sees it (:func:`worlds.datasets.partial.partial_cloud`),
``N_CLOUDS`` different ones per (pair, split), each featurising an equal share of the placements
(so a scorer learns from many views of an object, not from one). These are what the robot
without object models is scored with: it featurises the cloud it fused in its hand.

Cached beside the base data (``<base folder>/raw-<key>/``, one npz of ``X`` per pair and split),
under a key hashed from this module, the view model and the featuriser, so the simulated labels
are never regenerated for a change here.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from placer_core.features.stability import StabilityFeaturizer
from placer_core.geometry import FloatArray
from placer_core.parallel import Executor, SerialExecutor
from worlds.datasets.cache import version_key
from worlds.datasets.partial import PartialConfig, partial_cloud
from worlds.datasets.single import OBJECT_POINTS, SingleSet, model_clouds

#: partial clouds per (pair, split)
N_CLOUDS = 8
_DEPENDS = ["worlds/datasets/single_raw.py", "worlds/datasets/partial.py", "placer_core/features"]


def raw_root(base: Path, seed: int = 0) -> Path:
    """The folder of the raw features of the base dataset in ``base``."""
    return Path(base) / f"raw-{version_key(_DEPENDS, {'seed': seed, 'n_clouds': N_CLOUDS})}"


def _seed(seed: int, object_id: str, area_id: str, split: str) -> int:
    return int.from_bytes(hashlib.sha1(f"raw/{seed}/{object_id}/{area_id}/{split}".encode()).digest()[:4], "little")


def raw_features(object_id: str, area_id: str, split: str, world2obj: FloatArray, seed: int = 0,
                 config: PartialConfig | None = None) -> FloatArray:
    """(K, 145) features of the placements ``world2obj`` (K, 4, 4; area frame) from partial clouds.

    Placement k is featurised with cloud ``k % N_CLOUDS`` of this (pair, split); the area's cloud
    is its model's, as in the base dataset.
    """
    from worlds.library.areas import get_area  # noqa: PLC0415
    from worlds.library.objects import get_object  # noqa: PLC0415

    obj, area = get_object(object_id), get_area(area_id)
    _, a_local = model_clouds(obj, area)
    feat = StabilityFeaturizer(a_local)
    W = np.asarray(world2obj, dtype=np.float64)
    X = np.zeros((len(W), feat.n_features))
    rng = np.random.default_rng(_seed(seed, object_id, area_id, split))
    groups = np.arange(len(W)) % N_CLOUDS
    for g in range(N_CLOUDS):
        cloud = partial_cloud(obj.shape, OBJECT_POINTS, rng, config)
        m = groups == g
        if m.any():
            X[m] = feat.batch(cloud, W[m])
    return X


def _job(job: tuple[str, str, str, FloatArray, int, Path]) -> None:
    o, a, split, W, seed, path = job
    X = raw_features(o, a, split, W, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, X=X)
    tmp.replace(path)


def raw_sets(data: dict[tuple[str, str, str], SingleSet], base: Path, seed: int = 0,
             executor: Executor | None = None) -> dict[tuple[str, str, str], SingleSet]:
    """The base sets with ``X`` replaced by the partial-cloud features (computed or cached).

    Args:
        data: {(object, area, split): SingleSet} of :func:`worlds.datasets.single.generate`.
        base: its cache folder (the raw features are cached under it).
        seed: the partial clouds' seed.
        executor: where the (pair, split) jobs run (serial if None).
    """
    root = raw_root(base, seed)
    todo = [(o, a, s, d.world2obj, seed, root / f"{o}__{a}__{s}.npz") for (o, a, s), d in data.items()
            if not (root / f"{o}__{a}__{s}.npz").exists()]
    if todo:
        (executor or SerialExecutor()).map(_job, todo)
    out = {}
    for (o, a, s), d in data.items():
        X = np.load(root / f"{o}__{a}__{s}.npz")["X"]
        if len(X) != len(d.y):
            raise ValueError(f"{root / f'{o}__{a}__{s}.npz'}: X: {len(X)} rows for {len(d.y)} placements")
        out[(o, a, s)] = SingleSet(X, d.y, d.stable, d.preferred, d.world2obj, d.up_angle, d.lowest, d.n_raw,
                                   d.flatness, d.kind)
    return out


__all__ = ["N_CLOUDS", "raw_features", "raw_root", "raw_sets"]
