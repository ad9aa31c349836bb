"""The procedurally generated object library (no downloads, deterministic).

The paper's 16 categories with 102 instances (ids ``"{category}-{NN}"``, NN from 01) plus the
8 single-object experiment objects (ids ``"plate"``, ``"mug"``, ``"martini_glass"``,
``"bowl"``, ``"spoon"``, ``"candy_cane"``, ``"disc"``, ``"tuning_fork"``).  Every model is in
the canonical object frame of ``../shared/labels/README.md``: origin at the centre of its
axis-aligned bounding box, +Z up as a person calls it upright, +X the longest remaining
extent.  Per-instance sizes, masses and colours are drawn from generators seeded by the id.

Modules: ``tableware`` (dishware, mug, martini_glass), ``kitchen`` (utensil, big_bottle,
small_bottle, food), ``household`` (book, box, computer_accessory, misc_household,
stationery, toy), ``wearables`` (clothes, hat_glove, shoe); ``parts`` holds the shared
builders and the canonical-frame recentring.
"""

from __future__ import annotations

import difflib
from functools import lru_cache

import numpy as np

from placer_core.geometry import FloatArray
from worlds.catalog import ObjectModel
from worlds.library.objects import household, kitchen, tableware, wearables
from worlds.library.objects.parts import Entry, canonicalise, recentre, shape_bounds

__all__ = ["Entry", "all_objects", "canonicalise", "get_object", "hang_point", "recentre", "rest_rotation",
           "shape_bounds"]


@lru_cache(maxsize=1)
def _entries() -> dict[str, Entry]:
    groups = [tableware.dishware(), tableware.mugs(), tableware.martini_glasses(), tableware.singles(),
              kitchen.utensils(), kitchen.big_bottles(), kitchen.small_bottles(), kitchen.foods(), kitchen.singles(),
              household.books(), household.boxes(), household.computer_accessories(), household.misc_household(),
              household.stationery(), household.toys(), household.singles(),
              wearables.clothes(), wearables.hats_gloves(), wearables.shoes()]
    out: dict[str, Entry] = {}
    for group in groups:
        for e in group:
            if e.model.id in out:
                raise ValueError(f"object library: duplicate id {e.model.id!r}")
            out[e.model.id] = e
    return dict(sorted(out.items()))


@lru_cache(maxsize=1)
def _models() -> dict[str, ObjectModel]:
    return {k: e.model for k, e in _entries().items()}


def all_objects() -> dict[str, ObjectModel]:
    """Every library object by id (built once, then cached; a fresh dict each call)."""
    return dict(_models())


def _entry(object_id: str) -> Entry:
    entries = _entries()
    if object_id not in entries:
        close = difflib.get_close_matches(object_id, list(entries), n=5, cutoff=0.5)
        hint = f"; close ids: {', '.join(close)}" if close else f"; ids look like {', '.join(list(entries)[:3])}"
        raise KeyError(f"object library: unknown object id {object_id!r}{hint}")
    return entries[object_id]


def get_object(object_id: str) -> ObjectModel:
    """The object with this id.

    Raises:
        KeyError: unknown id; the message lists the closest ids.
    """
    return _entry(object_id).model


def rest_rotation(object_id: str) -> FloatArray:
    """Rotation (3, 3) world2obj of the object lying at rest on a flat table.

    The identity (the canonical upright pose) for everything that stands upright; for sticks
    (spoons, forks, pens, tuning forks, candy canes...) and clothes on hangers, which cannot
    stand on end, the pose lying on their side: canonical +Z along world +X and the object's
    designated ``down`` face on the table.
    """
    e = _entry(object_id)
    if e.rest == "upright":
        return np.eye(3)
    z = np.array([0.0, 0.0, 1.0])
    d = e.down
    V = np.column_stack([z, d, np.cross(z, d)])
    E = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return E @ V.T


def hang_point(object_id: str) -> FloatArray | None:
    """Where a rod, hook or peg touches when the object hangs, (3,) canonical frame, or None.

    Clothes on hangers: the inside top of the hook (hang the rod here, rod along the
    canonical Y axis).  Mugs and cups: the inside of the handle's upper half.  Discs: the top
    of the centre hole.  Objects that do not hang return None.
    """
    hp = _entry(object_id).hang_point
    return None if hp is None else hp.copy()
