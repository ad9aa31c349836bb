"""The ground-truth tables that play the human labeller (a byte-identical copy of ../shared/labels).

Used to label training data and to score results, never as input to inference.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from placer_core.geometry import FloatArray, axis_angle_to_up

LABELS_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class OrientationRule:
    """A preferred-orientation rule: the angle of ``axis`` to world +Z lies in [min_deg, max_deg]."""

    axis: str
    symmetric: bool
    min_deg: float
    max_deg: float

    def angle(self, world2obj_R: FloatArray) -> float:
        """The rule's angle (degrees) for an object rotation (3, 3), folded when symmetric."""
        a = axis_angle_to_up(world2obj_R, self.axis)
        return min(a, 180.0 - a) if self.symmetric else a

    def preferred(self, world2obj_R: FloatArray) -> bool:
        """Whether the rotation (3, 3) is preferred."""
        return self.min_deg <= self.angle(world2obj_R) <= self.max_deg


def _rows(name: str) -> list[dict[str, str]]:
    with open(LABELS_DIR / name, newline="") as f:
        return list(csv.DictReader(f))


def _rule(r: dict[str, str]) -> OrientationRule:
    return OrientationRule(r["axis"], r["symmetric"] == "yes", float(r["min_deg"]), float(r["max_deg"]))


@lru_cache(maxsize=1)
def orientation_preferences() -> dict[tuple[str, str], OrientationRule]:
    """(single-experiment object, area kind) -> rule, from orientation_preferences.csv."""
    return {(r["object"], r["area"]): _rule(r) for r in _rows("orientation_preferences.csv")}


@lru_cache(maxsize=1)
def category_orientation() -> dict[tuple[str, str], OrientationRule]:
    """(category, area type or "*") -> rule, from category_orientation.csv."""
    return {(r["category"], r["area_type"]): _rule(r) for r in _rows("category_orientation.csv")}


@lru_cache(maxsize=1)
def semantic_preferences() -> dict[tuple[str, str], int]:
    """(category, area type) -> score 0-3, from semantic_preferences.csv."""
    out = {}
    for r in _rows("semantic_preferences.csv"):
        cat = r.pop("category")
        out.update({(cat, a): int(v) for a, v in r.items()})
    return out


def category_rule(category: str, area_type: str) -> OrientationRule | None:
    """The orientation rule of a category on an area type (specific beats "*"), None if any pose is fine."""
    rules = category_orientation()
    return rules.get((category, area_type)) or rules.get((category, "*"))


def semantically_correct(category: str, area_type: str) -> bool:
    """The labels' Co for a placement directly on an area: score >= 2."""
    return semantic_preferences().get((category, area_type), 0) >= 2


def stacked_correct(category: str, bottom_area_type: str, below_category: str) -> bool:
    """The labels' Co for a stacked object (README: same category below, or a book or box)."""
    return semantically_correct(category, bottom_area_type) and (
        below_category == category or below_category in ("book", "box"))


def preferred_mask(rule: OrientationRule, world2obj: FloatArray) -> np.ndarray:
    """Preferred flags (K,) for poses (K, 4, 4)."""
    return np.array([rule.preferred(T[:3, :3]) for T in world2obj], dtype=bool)
