"""Learning scenarios (Section "Learning Scenarios"): which tasks a test task may train on.

A *task* is an object-area pair. Every sample (candidate placement) carries its object id and
area id, and optionally whether it belongs to the pair's held-out test set (the data has one
training and one test set per pair). For every test pair ``(o, a)``, the test fold is the
pair's test samples and the training fold is drawn from the *training* samples of:

- ``SESO`` (same environment, same object): the pair ``(o, a)`` itself only;
- ``NENO`` (new environment, new object): all pairs with object != o **and** area != a, i.e.
  "all other objects and environments except the one for test" (leave one object and one
  area out);
- ``SENO`` (same environment, new object): pairs with area == a and object != o;
- ``NESO`` (new environment, same object): pairs with object == o and area != a.

When no test mask is given, each pair's samples are split at random (seeded) into a training
and a test half. Pairs whose training fold would be empty are skipped (``skipped`` lists them).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SCENARIOS", "Fold", "scenario_folds", "ScenarioSplit"]

Scenario = Literal["SESO", "NENO", "SENO", "NESO"]
SCENARIOS: tuple[Scenario, ...] = ("SESO", "NENO", "SENO", "NESO")


@dataclass(frozen=True)
class Fold:
    """One test pair's fold: sample indices into the arrays given to :func:`scenario_folds`."""

    scenario: str
    object: Hashable
    area: Hashable
    train: NDArray[np.intp]
    test: NDArray[np.intp]


def _test_mask(
    pair: NDArray[np.intp], test_mask: ArrayLike | None, test_fraction: float, random_state: int | None
) -> NDArray[np.bool_]:
    if test_mask is not None:
        m = np.asarray(test_mask, dtype=bool).ravel()
        if m.size != pair.size:
            raise ValueError(f"scenarios: test_mask has {m.size} entries, expected {pair.size}")
        return m
    if not 0.0 < test_fraction < 1.0:
        raise ValueError(f"scenarios: test_fraction must be in (0, 1), got {test_fraction}")
    rng = np.random.default_rng(random_state)
    m = np.zeros(pair.size, dtype=bool)
    for p in np.unique(pair):
        idx = np.flatnonzero(pair == p)
        n_test = int(round(test_fraction * idx.size))
        m[rng.permutation(idx)[:n_test]] = True
    return m


def scenario_folds(
    scenario: str,
    objects: ArrayLike,
    areas: ArrayLike,
    test_mask: ArrayLike | None = None,
    test_fraction: float = 0.5,
    random_state: int | None = 0,
    skipped: list[tuple[Hashable, Hashable]] | None = None,
) -> Iterator[Fold]:
    """Yield one :class:`Fold` per object-area pair that has test samples.

    Args:
        scenario: one of ``SESO``, ``NENO``, ``SENO``, ``NESO``.
        objects: (n,) object id of each sample.
        areas: (n,) area id of each sample.
        test_mask: (n,) bool, True for samples of the pairs' test sets; None = random split.
        test_fraction: share of each pair's samples held out when ``test_mask`` is None.
        random_state: seed of that random split.
        skipped: if given, pairs with an empty training fold are appended to it.

    Yields:
        Folds in sorted (object, area) order.
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"scenarios: scenario must be one of {SCENARIOS}, got {scenario!r}")
    obj = np.asarray(objects).ravel()
    area = np.asarray(areas).ravel()
    if obj.size != area.size:
        raise ValueError(f"scenarios: objects ({obj.size}) and areas ({area.size}) differ in length")
    obj_u, obj_i = np.unique(obj, return_inverse=True)
    area_u, area_i = np.unique(area, return_inverse=True)
    pair = obj_i * area_u.size + area_i
    is_test = _test_mask(pair, test_mask, test_fraction, random_state)
    for p in np.unique(pair[is_test]):
        o, a = divmod(int(p), area_u.size)
        if scenario == "SESO":
            src = (obj_i == o) & (area_i == a)
        elif scenario == "NENO":
            src = (obj_i != o) & (area_i != a)
        elif scenario == "SENO":
            src = (obj_i != o) & (area_i == a)
        else:
            src = (obj_i == o) & (area_i != a)
        train = np.flatnonzero(src & ~is_test)
        if train.size == 0:
            if skipped is not None:
                skipped.append((obj_u[o].item(), area_u[a].item()))
            continue
        test = np.flatnonzero((pair == p) & is_test)
        yield Fold(scenario, obj_u[o].item(), area_u[a].item(), train, test)


class ScenarioSplit:
    """scikit-learn style splitter over ``groups`` = (n, 2) array of (object, area) ids.

    ``split(X, y, groups)`` yields ``(train_idx, test_idx)`` as :func:`scenario_folds` does, so it
    can be passed as ``cv`` to ``cross_val_score`` (mind that estimators then cannot see tasks).
    """

    def __init__(self, scenario: str = "NENO", test_fraction: float = 0.5, random_state: int | None = 0) -> None:
        self.scenario = scenario
        self.test_fraction = test_fraction
        self.random_state = random_state

    def split(
        self, X: ArrayLike, y: ArrayLike | None = None, groups: ArrayLike | None = None
    ) -> Iterator[tuple[NDArray[np.intp], NDArray[np.intp]]]:
        """Yield ``(train_idx, test_idx)`` per test pair."""
        if groups is None:
            raise ValueError("scenarios: ScenarioSplit.split needs groups = (n, 2) (object, area) ids")
        g = np.asarray(groups)
        if g.ndim != 2 or g.shape[1] != 2 or g.shape[0] != len(X):  # type: ignore[arg-type]
            raise ValueError(f"scenarios: groups must have shape (n_samples, 2), got {g.shape}")
        for fold in scenario_folds(self.scenario, g[:, 0], g[:, 1], None, self.test_fraction, self.random_state):
            yield fold.train, fold.test

    def get_n_splits(
        self, X: ArrayLike | None = None, y: ArrayLike | None = None, groups: ArrayLike | None = None
    ) -> int:
        """Number of folds ``split`` yields for these groups."""
        if groups is None:
            raise ValueError("scenarios: get_n_splits needs groups")
        return sum(1 for _ in self.split(np.zeros(len(groups)), None, groups))  # type: ignore[arg-type, misc]
