"""Which objects a mission asks for: its ``objects`` list against what the robot knows of one.

A task mission names the objects to move by library model id ("plate") or category
("dishware"); the robot knows an object's model only once it has recognised it (from the
survey's cluster, or from the grasp's close view). So a request is answered in three ways:
the object is one of them (True), it is known to be something else (False), or it is not
identified (None). The survey keeps the last two kinds in doubt and drops the second; the
grasp, which looks from close range, grasps only the first (``not_requested`` otherwise): a
robot asked to put the books away does not move what it cannot tell is a book.
"""

from __future__ import annotations

from collections.abc import Iterable


def is_requested(request: Iterable[str] | None, model_id: str | None, category: str | None) -> bool | None:
    """Whether an object of library model ``model_id`` (category ``category``) is asked for.

    Args:
        request: model ids or categories asked for; None: every object.
        model_id: the library model the object was recognised as, None when unidentified (an
            observed box is no library model: pass None).
        category: that model's category.

    Returns:
        True (asked for, or no request), False (identified as something not asked for), None
        (not identified, and there is a request).
    """
    if request is None:
        return True
    if model_id is None:
        return None
    names = set(request)
    return model_id in names or (category is not None and category in names)


__all__ = ["is_requested"]
