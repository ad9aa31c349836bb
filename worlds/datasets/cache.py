"""Where generated datasets are cached: ``$POLAR_CACHE`` or ``~/.cache/polar-tidy``."""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    """The cache folder (not created here)."""
    return Path(os.environ.get("POLAR_CACHE", Path.home() / ".cache" / "polar-tidy"))
