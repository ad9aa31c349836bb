"""The paper's single-object figures (Tables "offline_results" and "features"), as data.

Copied from the LaTeX of "Learning to Place New Objects in a Scene" (Jiang et al.), for
printing beside ours. Keys follow our ids: objects as in orientation_preferences.csv, areas
as library ids; methods as in :mod:`placer_core.evaluation.single`. Each value is
``(R0, P@5, AUC)``.
"""

from __future__ import annotations

Triple = tuple[float, float, float]

METHODS: tuple[str, ...] = ("chance", "flat_up", "lowest", "seso", "neno_joint", "neno_indep", "neno_shared")

_OBJECTS = ("plate", "mug", "martini_glass", "bowl", "candy_cane", "disc", "spoon", "tuning_fork")
_AREAS = ("rack1", "rack2", "rack3", "flat", "pen-holder", "hook", "stemware-holder")

# Rows of the object-wise table: per method, 8 objects then the average (R0, P@5, AUC each).
_OBJ_ROWS: dict[str, list[float]] = {
    "chance": [4.0, .20, .49, 5.3, .10, .49, 6.8, .12, .49, 6.5, .15, .50, 102.7, .00, .46, 32.7, .00, .46,
               101.0, .20, .52, 44.0, .00, .53, 29.4, .10, .49],
    "flat_up": [4.3, .45, .38, 11.8, .50, .78, 16.0, .32, .69, 6.0, .40, .79, 44.0, .33, .51, 20.0, .40, .81,
                35.0, .50, .30, 35.5, .40, .66, 18.6, .41, .63],
    "lowest": [27.5, .25, .73, 3.8, .35, .80, 39.0, .32, .83, 7.0, .30, .76, 51.7, .33, .83, 122.7, .00, .86,
               2.5, .50, .83, 5.0, .50, .76, 32.8, .30, .80],
    "seso": [1.3, .90, .90, 1.0, .85, .92, 1.0, 1.00, .95, 1.0, 1.00, .92, 1.0, .93, 1.00, 1.0, .93, .97,
             1.0, 1.00, 1.00, 1.0, 1.00, 1.00, 1.0, .95, .95],
    "neno_joint": [8.3, .50, .78, 2.5, .65, .88, 5.2, .48, .81, 2.8, .55, .87, 16.7, .33, .76, 20.0, .33, .81,
                   23.0, .20, .66, 2.0, .50, .85, 8.9, .47, .81],
    "neno_indep": [2.0, .70, .86, 1.3, .80, .89, 1.2, .86, .91, 3.0, .55, .82, 9.3, .60, .87, 11.7, .53, .88,
                   23.5, .40, .82, 2.5, .40, .71, 5.4, .64, .86],
    "neno_shared": [1.8, .70, .84, 1.8, .80, .85, 1.6, .76, .90, 2.0, .75, .91, 2.7, .67, .88, 1.3, .73, .97,
                    7.0, .40, .92, 1.0, .40, .84, 2.1, .69, .89],
}

# Rows of the area-wise table: per method, 7 areas then the average.
_AREA_ROWS: dict[str, list[float]] = {
    "chance": [3.8, .15, .53, 5.0, .25, .49, 4.8, .15, .48, 6.6, .08, .48, 128.0, .00, .50, 78.0, .00, .46,
               18.0, .00, .42, 29.4, .10, .49],
    "flat_up": [2.8, .50, .67, 18.3, .05, .47, 4.8, .20, .60, 1.0, .98, .91, 61.3, .05, .45, 42.0, .00, .45,
                65.0, .00, .58, 18.6, .41, .63],
    "lowest": [1.3, .75, .87, 22.0, .10, .70, 22.0, .15, .80, 4.3, .23, .90, 60.3, .60, .85, 136.5, .00, .71,
               157.0, .00, .56, 32.8, .30, .80],
    "seso": [1.0, 1.00, .91, 1.3, .75, .83, 1.0, 1.00, .93, 1.0, .95, 1.00, 1.0, 1.00, .98, 1.0, 1.00, 1.00,
             1.0, 1.00, 1.00, 1.0, .95, .95],
    "neno_joint": [1.8, .60, .92, 2.5, .70, .84, 8.8, .35, .70, 2.4, .63, .86, 20.5, .25, .76, 34.5, .00, .69,
                   18.0, .00, .75, 8.9, .47, .81],
    "neno_indep": [1.3, .70, .85, 2.0, .55, .88, 2.5, .70, .86, 1.9, .75, .89, 12.3, .60, .79, 29.0, .00, .79,
                   1.0, 1.00, .94, 5.4, .64, .86],
    "neno_shared": [1.8, .75, .88, 2.0, .70, .86, 2.3, .70, .84, 1.3, .75, .92, 4.0, .60, .88, 3.5, .40, .92,
                    1.0, .80, .95, 2.1, .69, .89],
}


def _split(row: list[float], names: tuple[str, ...]) -> dict[str, Triple]:
    keys = (*names, "average")
    return {k: (row[3 * i], row[3 * i + 1], row[3 * i + 2]) for i, k in enumerate(keys)}


#: {object: {method: (R0, P@5, AUC)}}, objects averaged over their areas.
PER_OBJECT: dict[str, dict[str, Triple]] = {
    o: {m: _split(r, _OBJECTS)[o] for m, r in _OBJ_ROWS.items()} for o in _OBJECTS
}
#: {area: {method: (R0, P@5, AUC)}}, areas averaged over their objects.
PER_AREA: dict[str, dict[str, Triple]] = {
    a: {m: _split(r, _AREAS)[a] for m, r in _AREA_ROWS.items()} for a in _AREAS
}
#: {method: (R0, P@5, AUC)}, the tables' "Average" column.
AVERAGE: dict[str, Triple] = {m: _split(r, _OBJECTS)["average"] for m, r in _OBJ_ROWS.items()}
#: Table "features" (SESO with one feature family): {family: (R0, P@5, AUC)}.
FEATURES: dict[str, Triple] = {
    "chance": (29.4, 0.10, 0.54), "contact": (1.4, 0.87, 0.89), "caging": (1.9, 0.77, 0.83),
    "histogram": (1.3, 0.86, 0.86), "all": (1.0, 0.95, 0.95),
}


def as_dict(t: Triple) -> dict[str, float]:
    """``{"R0", "P@5", "AUC"}`` of a triple."""
    return {"R0": t[0], "P@5": t[1], "AUC": t[2]}
