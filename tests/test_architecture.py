"""The design card's dependency direction: executive -> skills -> {worlds' robot interface, placer_core}.

placer_core knows no robot and no simulator; skills see the robot through worlds' interface and
never import pybullet; only the composition root (executive/cli) builds the pybullet world.
Checked on what the modules import, directly (their source) and transitively (a fresh
interpreter that imports them all).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(package: str) -> dict[str, set[str]]:
    """Module path -> the top-level-qualified names it imports (absolute imports only)."""
    out: dict[str, set[str]] = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
        out[str(path.relative_to(ROOT))] = names
    return out


def _offending(imports: dict[str, set[str]], banned: tuple[str, ...]) -> list[str]:
    return [f"{mod}: {name}" for mod, names in imports.items() for name in sorted(names)
            if any(name == b or name.startswith(b + ".") for b in banned)]


def test_placer_core_imports_no_robot_simulator_or_executive() -> None:
    assert _offending(_imports("placer_core"), ("pybullet", "skills", "worlds", "executive")) == []


def test_skills_import_no_simulator_and_no_executive() -> None:
    assert _offending(_imports("skills"), ("pybullet", "pybullet_data", "worlds.bullet", "executive")) == []


def test_only_the_cli_builds_the_pybullet_world() -> None:
    outside_cli = {m: n for m, n in _imports("executive").items() if not m.startswith("executive/cli/")}
    assert outside_cli  # the tree, behaviours and runner are there to check
    assert _offending(outside_cli, ("pybullet", "pybullet_data", "worlds.bullet")) == []


def test_importing_every_skill_and_placer_module_loads_no_simulator() -> None:
    # transitive: a skill importing a worlds module that imports pybullet would pass the
    # source check above
    code = (
        "import importlib, pkgutil, sys\n"
        "import placer_core, skills\n"
        "for pkg in (placer_core, skills):\n"
        "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "        importlib.import_module(m.name)\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('pybullet', 'pybullet_data', 'executive')\n"
        "             or k.startswith('worlds.bullet'))\n"
        "print(len([k for k in sys.modules if k.startswith('skills.')]), bad)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300,
                         check=True)
    n, bad = res.stdout.strip().splitlines()[-1].split(" ", 1)
    assert int(n) > 30 and bad == "[]"


def test_worlds_import_no_skills_and_no_executive() -> None:
    # the world and the robot interface are below the skills: an experiment that composes
    # skills with the pybullet world is a composition root (executive/cli/robot_trials.py)
    assert _offending(_imports("worlds"), ("skills", "executive")) == []
