"""Mission files (YAML): a tidy-room mission or one of the paper's robot tasks.

Unknown keys are rejected; a bad file raises one :class:`MissionError` naming the file and the
field, before anything moves. Example files: ``executive/missions/*.yaml``.

    kind: tidy_room                     kind: load_dish_rack
    scene: apt-1                        scene: dish-rack-low
    objects: all                        objects: [dishware]
    constraints: {book: bookshelf}      count: 6
    time_budget_s: 1800                 target: dish_rack
    sim_budget_s: 900
    seed: 0

A mission is checked against its scene too (:func:`check_mission_scene`): objects it names
that the room does not hold, or areas it does not have, are refused the same way.

``time_budget_s`` is wall-clock time (a safety limit: where it halts depends on the machine);
``sim_budget_s``, optional, is simulated time: a run halted by it replays tick for tick from
the seed and the mission.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from executive.tree import TreeConfig
from skills.base import Fault, FaultInjector, FaultKind
from skills.result import FailureReason
from worlds.catalog import AREA_TYPES, CATEGORIES

MISSIONS_DIR = Path(__file__).parent / "missions"
Preference = Literal["poly", "linear", "trees"]
"""theta_p's learners (:class:`placer_core.multi.PreferenceModel`'s kernels); ``typing.get_args`` lists them."""
DEFAULT_PREFERENCE: Preference = "trees"
"""theta_p's learner when a mission names none (:class:`TidyRoomMission`)."""


class MissionError(ValueError):
    """A mission file is missing, unreadable or invalid (names the file and the field)."""


class FaultSpec(BaseModel):
    """A scripted failure (see :class:`skills.base.Fault`), to rehearse recoveries."""

    model_config = ConfigDict(extra="forbid")

    skill: str
    kind: FaultKind = FaultKind.FAIL
    attempt: int = Field(default=1, ge=1)
    at_step: int = Field(default=1, ge=1)
    reason: FailureReason | None = Field(default=None, validate_default=True)

    @field_validator("reason")
    @classmethod
    def _reason_for_fail(cls, v: FailureReason | None, info: ValidationInfo) -> FailureReason | None:
        if v is None and info.data.get("kind") is FaultKind.FAIL:
            raise ValueError("kind 'fail' needs a reason")
        return v

    def to_fault(self) -> Fault:
        """The :class:`skills.base.Fault`."""
        return Fault(self.skill, self.kind, self.attempt, self.at_step, self.reason)


class _MissionBase(BaseModel):
    model_config = ConfigDict(extra="forbid")

    name: str = ""
    scene: str = Field(min_length=1, description="scene name or path to a scene YAML")
    time_budget_s: float = Field(default=1800.0, gt=0, description="wall-clock budget of the whole mission")
    sim_budget_s: float | None = Field(
        default=None, gt=0, description="simulated-time budget of the whole mission: a run halted by it replays "
                                        "tick for tick from the seed (a wall-clock halt depends on the machine)")
    seed: int = Field(default=0, ge=0)
    tree: TreeConfig = Field(default_factory=TreeConfig)
    faults: list[FaultSpec] = Field(default_factory=list)
    # trees by default (not the paper's learner): with the scenes' objects at their true poses
    # and models, the strategy's first area was correct for 117 of the 138 objects of office-1..3
    # and apt-1 with trees, 94 with the poly SVM (apt-1: 41 against 26 of 51; 394f995)
    preference: Preference = Field(
        default=DEFAULT_PREFERENCE,
        description="theta_p's learner: gradient-boosted trees (default) or the paper's SVM (poly, linear)")


def _check_area_type(area: str | None) -> str | None:
    if area is not None and area not in AREA_TYPES and "-" not in area:
        raise ValueError(f"unknown area type {area!r} (an area id looks like 'dish_rack-1'); "
                         f"types: {', '.join(AREA_TYPES)}")
    return area


class TidyRoomMission(_MissionBase):
    """Tidy a room: every (or the listed) loose object, optionally with constraints."""

    kind: Literal["tidy_room"] = "tidy_room"
    objects: list[str] | Literal["all"] = "all"
    constraints: dict[str, str] = Field(default_factory=dict, description="{category: area_type}")

    @field_validator("constraints")
    @classmethod
    def _valid_constraints(cls, v: dict[str, str]) -> dict[str, str]:
        for cat, area in v.items():
            if cat not in CATEGORIES:
                raise ValueError(f"unknown category {cat!r}; categories: {', '.join(CATEGORIES)}")
            if area not in AREA_TYPES:
                raise ValueError(f"unknown area type {area!r} for {cat!r}; types: {', '.join(AREA_TYPES)}")
        return v

    @field_validator("objects")
    @classmethod
    def _non_empty(cls, v: list[str] | str) -> list[str] | str:
        if isinstance(v, list) and not v:
            raise ValueError("objects must list at least one object, or be 'all'")
        return v


_TASK_TARGETS = {"load_dish_rack": "dish_rack", "load_fridge": "fridge", "fill_bookshelf": "bookshelf",
                 "clear_table": None, "juice_to_recycle": "recycle_bin"}


class TaskMission(_MissionBase):
    """One of the paper's robot tasks: move these objects (from ``source``) into ``target``."""

    kind: Literal["load_dish_rack", "load_fridge", "fill_bookshelf", "clear_table", "juice_to_recycle"]
    objects: list[str] = Field(min_length=1, description="object ids, model names or categories")
    count: int | None = Field(default=None, ge=1, description="how many are expected (e.g. 16 plates)")
    target: str | None = Field(default=None, description="area type or id; defaults to the task's")
    source: str | None = Field(default=None, validate_default=True,
                               description="area the objects come from (clear_table: required)")

    @field_validator("target")
    @classmethod
    def _area(cls, v: str | None) -> str | None:
        return _check_area_type(v)

    @field_validator("source")
    @classmethod
    def _source(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None and info.data.get("kind") == "clear_table":
            raise ValueError("clear_table needs a source (the table to clear)")
        return _check_area_type(v)

    @model_validator(mode="after")
    def _task_defaults(self) -> TaskMission:
        if self.target is None:
            self.target = _TASK_TARGETS[self.kind] or "dish_rack"
        return self


Mission = Annotated[TidyRoomMission | TaskMission, Field(discriminator="kind")]
_ADAPTER: TypeAdapter[TidyRoomMission | TaskMission] = TypeAdapter(Mission)


@dataclass(frozen=True)
class MissionRequest:
    """What the mission asks of the tree (written on the blackboard by the runner)."""

    objects: tuple[str, ...] | None
    constraints: dict[str, str]
    target: str | None
    source: str | None
    count: int | None

    def as_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :meth:`executive.runner.Runner.write_mission`."""
        return {"objects": self.objects, "constraints": self.constraints, "target": self.target,
                "source": self.source, "count": self.count}


def mission_request(m: TidyRoomMission | TaskMission) -> MissionRequest:
    """The blackboard request of a mission."""
    if isinstance(m, TidyRoomMission):
        objs = None if m.objects == "all" else tuple(m.objects)
        return MissionRequest(objs, dict(m.constraints), None, None, None)
    return MissionRequest(tuple(m.objects), {}, m.target, m.source, m.count)


def check_mission_scene(m: TidyRoomMission | TaskMission, scene: Any, source: str = "<mission>") -> None:
    """Refuse a mission its scene cannot satisfy, before anything moves.

    ``scene`` is the :class:`worlds.scene.Scene` the mission names (its areas are the robot's
    map; its objects say what the room holds, as the mission's author knows it): every
    ``objects`` entry must name the model or the category of one of its objects, the target,
    source and constraint areas must be the id or type of one of its areas.

    Raises:
        MissionError: naming ``source`` and the field.
    """
    area_names = {a.id for a in scene.areas} | {a.model.type for a in scene.areas} | {"floor"}
    held = {o.model.id for o in scene.objects} | {str(o.model.category) for o in scene.objects}

    def fail(field: str, msg: str) -> MissionError:
        return MissionError(f"{source}: field '{field}': {msg}")
    if m.objects != "all":
        for name in m.objects:
            if name not in held:
                cats = sorted({str(o.model.category) for o in scene.objects})
                raise fail("objects", f"no object of scene {scene.name!r} is a {name!r} (model or category); "
                                      f"its categories: {', '.join(cats)}")
    wanted = {"constraints": list(m.constraints.values())} if isinstance(m, TidyRoomMission) else {
        "target": [m.target] if m.target else [], "source": [m.source] if m.source else []}
    for field, names in wanted.items():
        for name in names:
            if name not in area_names:
                raise fail(field, f"scene {scene.name!r} has no area {name!r}; its areas: "
                                  + ", ".join(sorted(f"{a.id} ({a.model.type})" for a in scene.areas)))


def fault_injector(m: TidyRoomMission | TaskMission) -> FaultInjector:
    """The mission's scripted faults as an injector to give every skill."""
    return FaultInjector(f.to_fault() for f in m.faults)


def parse_mission(data: Any, source: str = "<mission>") -> TidyRoomMission | TaskMission:
    """Validate a mission dict.

    Raises:
        MissionError: naming ``source`` and the first bad field.
    """
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a mission must be a mapping with a 'kind' field, got {type(data).__name__}")
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as err:
        first = err.errors()[0]
        loc = [str(p) for p in first["loc"]]
        if loc and loc[0] in ("tidy_room", *_TASK_TARGETS):  # drop the union tag pydantic prefixes
            loc = loc[1:]
        field = ".".join(loc) or ("kind" if first["type"].startswith("union_tag") else "(top level)")
        more = f" (and {err.error_count() - 1} more)" if err.error_count() > 1 else ""
        msg = first["msg"].removeprefix("Value error, ")
        raise MissionError(f"{source}: field '{field}': {msg}{more}") from None


def load_mission(path: str | Path) -> TidyRoomMission | TaskMission:
    """Read and validate a mission YAML file (a bare name looks in ``executive/missions``).

    Raises:
        MissionError: if the file is missing, not YAML, or invalid (one message naming the
            file and the field).
    """
    p = Path(path)
    if not p.exists() and not p.suffix and (MISSIONS_DIR / f"{p.name}.yaml").exists():
        p = MISSIONS_DIR / f"{p.name}.yaml"
    try:
        text = p.read_text()
    except OSError as err:
        raise MissionError(f"{p}: cannot read mission file ({err.strerror or err})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise MissionError(f"{p}: not valid YAML{where}") from None
    return parse_mission(data, str(p))
