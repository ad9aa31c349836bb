from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import py_trees
import pytest

from executive.runner import Runner, RunReport
from executive.tree import TreeConfig, create_root
from skills.fake import FakeSkill, FakeWorld, make_fake_skills


@pytest.fixture(autouse=True)
def clean_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


def run_tidy(objects: Iterable[str] = ("mug-1",), cfg: TreeConfig | None = None, max_ticks: int = 2000,
             mission: Mapping[str, Any] | None = None,
             **fake_kwargs: Any) -> tuple[RunReport, dict[str, FakeSkill], FakeWorld, Runner]:
    """The tidy tree over fake skills for ``objects``; ``mission``: :meth:`Runner.write_mission`'s request."""
    world = fake_kwargs.pop("world", FakeWorld())
    skills = make_fake_skills(tuple(objects), world=world, **fake_kwargs)
    runner = Runner(create_root(cfg), skills=skills, max_ticks=max_ticks).setup()
    runner.write_mission(**(mission or {}))
    return runner.run(), skills, world, runner


def starts(skills: Mapping[str, FakeSkill]) -> dict[str, int]:
    return {name: s.starts for name, s in skills.items()}
