"""The directions a held object may be brought into its placement along (plan and hand clearance).

The default is straight down. When that is blocked, a placement with no approach of its own
may be slid in along one of the world's four horizontal axes, tilted a little down, so that it
meets its support at the end (a glass hung upside down by its foot between the rails of a
stemware holder, under the holder's ceiling, can only go in that way). The plan skill and the
grasp-aware filtering use the same list, so a placement the hand can make only by sliding is
not filtered out before the planner sees it.

Frames: every vector is in the frame of the ``vertical`` given (the plan skill and the grasp
filter both build the slides in the world, where areas are laid out).
"""

from __future__ import annotations

import numpy as np

from placer_core.geometry import FloatArray

#: The slide's angle below the horizontal, deg (over a 10 cm pre-place it rises 1.7 cm: under
#: a stemware holder's 30 mm of head room above the rails, with the 4 mm foot).
SLIDE_TILT_DEG = 10.0


def slide_approaches(vertical: FloatArray, away: FloatArray, tilt_deg: float) -> list[FloatArray]:
    """(3,) unit slides along the four horizontal axes, tilted ``tilt_deg`` down.

    Args:
        vertical: (3,) the world's downward direction.
        away: (3,) from the robot towards the target; its horizontal part orders the slides
            (the one most along it first: the hand pushes the object away from the robot).
        tilt_deg: the slide's angle below the horizontal, deg.

    Returns:
        Four (3,) unit vectors, in the frame of ``vertical``.
    """
    down = np.asarray(vertical, dtype=np.float64)
    down = down / np.linalg.norm(down)
    ref = np.array([1.0, 0.0, 0.0]) if abs(down[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - down * float(ref @ down)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(down, e1)
    a = np.asarray(away, dtype=np.float64)
    a = a - down * float(a @ down)
    t = np.radians(tilt_deg)
    out = [np.cos(t) * h + np.sin(t) * down for h in (e1, -e1, e2, -e2)]
    return sorted(out, key=lambda d: -float(d @ a))


__all__ = ["SLIDE_TILT_DEG", "slide_approaches"]
