"""Render trees: .dot always (pydot), .png when graphviz's ``dot`` is installed, text for terminals.

For ``polar bt show [MISSION] --out tree.png|tree.dot``: call :func:`show_tree`.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import py_trees

from executive.tree import TreeConfig, create_root

Behaviour = py_trees.behaviour.Behaviour


class RenderError(RuntimeError):
    """The tree cannot be rendered in the requested format (says what to install or use)."""


def tree_to_dot(root: Behaviour) -> str:
    """The tree as graphviz dot text."""
    return str(py_trees.display.dot_tree(root, with_blackboard_variables=False).to_string())


def write_tree(root: Behaviour, out: str | Path) -> Path:
    """Write the tree to ``out``: ``.dot`` (text), ``.png``/``.svg`` (needs graphviz), ``.txt`` (unicode).

    Raises:
        RenderError: unknown suffix, or graphviz's ``dot`` missing for an image.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".dot":
        out.write_text(tree_to_dot(root))
    elif suffix == ".txt":
        out.write_text(text_tree(root) + "\n")
    elif suffix in (".png", ".svg"):
        if shutil.which("dot") is None:
            raise RenderError(f"cannot write {out}: graphviz's 'dot' program is not installed "
                              f"(apt-get install graphviz), or ask for {out.with_suffix('.dot')} instead")
        graph = py_trees.display.dot_tree(root, with_blackboard_variables=False)
        graph.write(str(out), format=suffix[1:])
    else:
        raise RenderError(f"cannot write {out}: use a .dot, .png, .svg or .txt file")
    return out


def text_tree(root: Behaviour, unicode: bool = True, show_status: bool = False) -> str:
    """The tree as text (unicode or ascii), optionally with statuses."""
    if unicode:
        return str(py_trees.display.unicode_tree(root, show_status=show_status))
    return str(py_trees.display.ascii_tree(root, show_status=show_status))


def live_view(tree: py_trees.trees.BehaviourTree, snapshot: py_trees.visitors.SnapshotVisitor | None = None) -> str:
    """The terminal live view after a tick: statuses, the visited path highlighted if ``snapshot``."""
    if snapshot is None:
        return str(py_trees.display.unicode_tree(tree.root, show_status=True))
    return str(py_trees.display.unicode_tree(tree.root, show_status=True, visited=snapshot.visited,
                                             previously_visited=snapshot.previously_visited))


def show_tree(mission: str | Path | None, out: str | Path) -> Path:
    """``polar bt show``: render the tree a mission runs (its ``tree`` config) to ``out``.

    Raises:
        executive.mission.MissionError: bad mission file.
        RenderError: see :func:`write_tree`.
    """
    cfg = TreeConfig()
    if mission is not None:
        from executive.mission import load_mission  # noqa: PLC0415 - keep render importable alone

        cfg = load_mission(mission).tree
    return write_tree(create_root(cfg), out)
