"""The built-in placing areas (>= 40 instances over every type of :data:`worlds.catalog.AREA_TYPES`).

Each :class:`worlds.catalog.AreaModel` is a union of convex parts in the area frame (origin at
the centre of the footprint at the bottom, +Z up, -Y the front) with :class:`worlds.catalog.Region`
s saying where objects may be placed.  ``all_areas()`` builds them once and caches them.
"""

from __future__ import annotations

from functools import lru_cache

from worlds.catalog import AreaModel
from worlds.library.areas.furniture import furniture_areas
from worlds.library.areas.holders import holder_areas


@lru_cache(maxsize=1)
def _areas() -> tuple[AreaModel, ...]:
    areas = tuple(holder_areas() + furniture_areas())
    ids = [a.id for a in areas]
    dup = {i for i in ids if ids.count(i) > 1}
    if dup:
        raise ValueError(f"area library: duplicate ids {sorted(dup)}")
    return areas


def all_areas() -> dict[str, AreaModel]:
    """All built-in areas by id (a fresh dict; the models themselves are shared and frozen)."""
    return {a.id: a for a in _areas()}


def get_area(id: str) -> AreaModel:
    """The built-in area ``id``; KeyError (with the known ids) when there is none."""
    areas = all_areas()
    if id not in areas:
        raise KeyError(f"unknown area {id!r}; known: {', '.join(sorted(areas))}")
    return areas[id]


__all__ = ["all_areas", "get_area"]
