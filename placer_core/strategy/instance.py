"""A multi-object placing-strategy instance: the paper's sampled ILP variables and their scores.

The paper samples every object's configuration ``j`` (orientation) and location ``k`` and has
binary variables ``t_ijrk`` (object i, configuration j, directly on area r at location k) and
``s_ijrtk`` (object i, configuration j, stacked on object r in configuration t at location k).
Here they are rows ``v = 0..V-1`` of flat arrays:

- ``obj[v]``: the placed object i; ``config[v]``: its configuration j;
- ``on_object[v]``: False for a ``t`` variable (base = an area), True for an ``s`` variable;
- ``base[v]``: the area r (``t``) or the base object r (``s``); ``base_config[v]``: the base
  object's configuration t (``s`` only, -1 for ``t``);
- ``location[v]``: the location index k within the base (area locations are shared by all
  objects placed in that area: ``(base, location)`` is a slot);
- ``score[v]``: the variable's weight ``log Psi(x=1) - log Psi(x=0)`` (the paper's objective up
  to a constant), e.g. ``theta_s . phi_s + theta_p . phi_p`` (:func:`combine_scores`).

``projected_area[i, j]`` (m^2) is the XY-projected area of object i in configuration j: an
``s`` variable is admissible only if the base is *larger* in the strict order
``(projected_area[r, t], r) > (projected_area[i, j], i)`` (the paper's "does not have smaller
projected area", with ties broken by object index so that equal areas cannot form a 2-cycle).
Inadmissible ``s`` variables are kept in the arrays but never selected.

``conflicts`` (P, 2) lists pairs of variables that cannot both be chosen (the objects overlap
at those poses; computed elsewhere, e.g. with python-fcl). The paper constrains ``t`` pairs;
any pair is accepted.

``pile_ok`` (n_objects, n_areas), optional (None: no restriction): ``pile_ok[i, a]`` says that
object i may be *stacked* in a pile whose bottom object stands on area a. The paper scores a
stacking by the (object, base object) pair alone, so a shoe on a book scores as well on a
table as on the floor; the labels call a stacked object correct only when its own category
belongs on the pile's area (``../shared/labels/README.md``). Objects placed directly on an
area are not restricted by it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["StrategyInstance", "Placement", "Assignment", "combine_scores", "check_assignment", "objective_of",
           "pile_bottoms"]


def combine_scores(stability: ArrayLike, semantic: ArrayLike) -> NDArray[np.float64]:
    """Per-variable weight ``theta_s . phi_s + theta_p . phi_p`` from the two scores.

    Args:
        stability: (V,) stability scores ``theta_s . phi_s`` of each variable's placement.
        semantic: (V,) semantic-preference scores ``theta_p . phi_p`` of each (object, base).

    Returns:
        (V,) weights.
    """
    a = np.asarray(stability, dtype=np.float64).ravel()
    b = np.asarray(semantic, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"strategy: stability ({a.size}) and semantic ({b.size}) scores differ in length")
    return a + b


def _int_array(name: str, x: ArrayLike, n: int | None = None) -> NDArray[np.int64]:
    a = np.asarray(x)
    if a.ndim != 1 or (n is not None and a.size != n):
        raise ValueError(f"strategy: {name} must be 1-D of length {n}, got shape {a.shape}")
    if a.size and not np.issubdtype(a.dtype, np.integer) and not np.issubdtype(a.dtype, np.bool_):
        raise ValueError(f"strategy: {name} must be integer, got {a.dtype}")
    return a.astype(np.int64)


@dataclass(frozen=True)
class StrategyInstance:
    """Sampled variables of one scene (see module docstring for every field's meaning)."""

    n_objects: int
    n_areas: int
    obj: NDArray[np.int64]
    config: NDArray[np.int64]
    on_object: NDArray[np.bool_]
    base: NDArray[np.int64]
    base_config: NDArray[np.int64]
    location: NDArray[np.int64]
    score: NDArray[np.float64]
    projected_area: NDArray[np.float64]
    conflicts: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    pile_ok: NDArray[np.bool_] | None = None

    def __post_init__(self) -> None:
        """Validate shapes and ranges; raises ValueError naming the field."""
        V = np.asarray(self.obj).size
        set_ = object.__setattr__
        for name in ("obj", "config", "base", "base_config", "location"):
            set_(self, name, _int_array(name, getattr(self, name), V))
        set_(self, "on_object", np.asarray(self.on_object, dtype=bool).ravel())
        set_(self, "score", np.asarray(self.score, dtype=np.float64).ravel())
        set_(self, "projected_area", np.atleast_2d(np.asarray(self.projected_area, dtype=np.float64)))
        c = np.asarray(self.conflicts, dtype=np.int64).reshape(-1, 2)
        set_(self, "conflicts", c)
        if self.on_object.size != V or self.score.size != V:
            raise ValueError(f"strategy: on_object and score must have length {V}")
        if not np.all(np.isfinite(self.score)):
            raise ValueError("strategy: score must be finite")
        if V and (self.obj.min() < 0 or self.obj.max() >= self.n_objects):
            raise ValueError(f"strategy: obj must be in [0, {self.n_objects})")
        if self.projected_area.shape[0] != self.n_objects:
            raise ValueError(
                f"strategy: projected_area must have {self.n_objects} rows, got {self.projected_area.shape}"
            )
        n_cfg = self.projected_area.shape[1]
        if V and (self.config.min() < 0 or self.config.max() >= n_cfg):
            raise ValueError(f"strategy: config must be in [0, {n_cfg})")
        s, t = self.on_object, ~self.on_object
        if t.any() and (self.base[t].min() < 0 or self.base[t].max() >= self.n_areas):
            raise ValueError(f"strategy: base of area variables must be in [0, {self.n_areas})")
        if s.any():
            if self.base[s].min() < 0 or self.base[s].max() >= self.n_objects:
                raise ValueError(f"strategy: base of stacking variables must be in [0, {self.n_objects})")
            if self.base_config[s].min() < 0 or self.base_config[s].max() >= n_cfg:
                raise ValueError(f"strategy: base_config of stacking variables must be in [0, {n_cfg})")
        if c.size and (c.min() < 0 or c.max() >= V):
            raise ValueError(f"strategy: conflicts must index variables in [0, {V})")
        if self.pile_ok is not None:
            ok = np.asarray(self.pile_ok, dtype=bool)
            if ok.shape != (self.n_objects, self.n_areas):
                raise ValueError(f"strategy: pile_ok must have shape ({self.n_objects}, {self.n_areas}), "
                                 f"got {ok.shape}")
            set_(self, "pile_ok", ok)

    @property
    def n_variables(self) -> int:
        """V."""
        return int(self.obj.size)

    def admissible(self) -> NDArray[np.bool_]:
        """(V,) True for area variables and for stacking variables that respect the area order."""
        ok = np.ones(self.n_variables, dtype=bool)
        s = np.flatnonzero(self.on_object)
        if s.size:
            a_top = self.projected_area[self.obj[s], self.config[s]]
            a_base = self.projected_area[self.base[s], self.base_config[s]]
            larger = (a_base > a_top) | ((a_base == a_top) & (self.base[s] > self.obj[s]))
            ok[s] = larger & (self.base[s] != self.obj[s]) & np.isfinite(a_top) & np.isfinite(a_base)
        return ok


@dataclass(frozen=True)
class Placement:
    """Where one object goes: the chosen variable and its decoded meaning."""

    object: int
    variable: int
    config: int
    on_object: bool
    base: int
    base_config: int
    location: int
    score: float


@dataclass(frozen=True)
class Assignment:
    """A solved strategy (plain data, no solver objects).

    Attributes:
        placements: one entry per object, None if the object is unplaced (infeasible repair).
        objective: sum of the chosen variables' scores.
        feasible: every constraint holds and every object is placed.
        method: e.g. ``"ilp-cbc"``, ``"ilp-highs"``, ``"lp-round-highs"``.
        status: solver status text (``"Optimal"``, ``"Infeasible"``, ``"Not Solved"``...).
        seconds: wall time of the solve (model building included).
        lp_bound: LP relaxation optimum (``lp-round`` only; an upper bound on the ILP optimum).
        gap: ``lp_bound - objective`` (``lp-round`` only), >= 0.
        n_variables, n_constraints: model size.
    """

    placements: tuple[Placement | None, ...]
    objective: float
    feasible: bool
    method: str
    status: str
    seconds: float
    n_variables: int
    n_constraints: int
    lp_bound: float | None = None
    gap: float | None = None

    @property
    def variables(self) -> list[int]:
        """Chosen variable index per object (-1 when unplaced)."""
        return [-1 if p is None else p.variable for p in self.placements]


def objective_of(inst: StrategyInstance, chosen: ArrayLike) -> float:
    """Sum of scores of the chosen variables (indices; -1 entries ignored)."""
    c = np.asarray(chosen, dtype=np.int64)
    return float(inst.score[c[c >= 0]].sum())


def pile_bottoms(inst: StrategyInstance, chosen: ArrayLike) -> dict[int, int]:
    """The area at the bottom of each chosen object's pile, ``object -> area``.

    Objects whose chain of bases does not reach an area (a base not chosen, or a cycle) are
    left out.
    """
    c = np.asarray(chosen, dtype=np.int64)
    var = {int(inst.obj[v]): int(v) for v in c[c >= 0]}
    out: dict[int, int] = {}
    for i in var:
        seen, k = set(), i
        while k in var and k not in seen and inst.on_object[var[k]]:
            seen.add(k)
            k = int(inst.base[var[k]])
        if k in var and not inst.on_object[var[k]]:
            out[i] = int(inst.base[var[k]])
    return out


def check_assignment(inst: StrategyInstance, chosen: ArrayLike) -> list[str]:
    """Every violated constraint of a set of chosen variables (empty list = feasible).

    Args:
        inst: the instance.
        chosen: indices of the chosen variables (any order; -1 entries mean "unplaced").

    Returns:
        Human-readable violations: coverage, admissibility, stacking consistency and chain,
        one object per area location, conflicts, and (with ``pile_ok``) stacked objects in a
        pile on an area they may not be on.
    """
    c = np.asarray(chosen, dtype=np.int64)
    out: list[str] = []
    if (c < -1).any() or (c >= inst.n_variables).any():
        return [f"variable index out of range [0, {inst.n_variables})"]
    c = c[c >= 0]
    counts = np.bincount(inst.obj[c], minlength=inst.n_objects)
    for i in np.flatnonzero(counts != 1):
        out.append(f"coverage: object {i} placed {counts[i]} times")
    adm = inst.admissible()
    for v in c[~adm[c]]:
        out.append(f"order: variable {v} stacks object {inst.obj[v]} on a smaller object {inst.base[v]}")
    state = {(int(inst.obj[v]), int(inst.config[v])) for v in c}
    on_top: dict[int, int] = {}
    slots: dict[tuple[int, int], int] = {}
    for v in c:
        if inst.on_object[v]:
            r, t = int(inst.base[v]), int(inst.base_config[v])
            if (r, t) not in state:
                out.append(f"stacking: variable {v} stacks on object {r} in config {t}, which is not placed so")
            on_top[r] = on_top.get(r, 0) + 1
        else:
            key = (int(inst.base[v]), int(inst.location[v]))
            slots[key] = slots.get(key, 0) + 1
    out += [f"chain: {k} objects directly on object {r}" for r, k in on_top.items() if k > 1]
    out += [f"location: {k} objects at area {a} location {loc}" for (a, loc), k in slots.items() if k > 1]
    chosen_set = np.zeros(inst.n_variables, dtype=bool)
    chosen_set[c] = True
    if inst.conflicts.size:
        both = chosen_set[inst.conflicts[:, 0]] & chosen_set[inst.conflicts[:, 1]]
        out += [f"overlap: variables {a} and {b}" for a, b in inst.conflicts[both]]
    if inst.pile_ok is not None:
        stacked = {int(inst.obj[v]) for v in c if inst.on_object[v]}
        out += [f"pile: object {i} is stacked in a pile on area {a}, where it may not be"
                for i, a in sorted(pile_bottoms(inst, c).items()) if i in stacked and not inst.pile_ok[i, a]]
    return out
