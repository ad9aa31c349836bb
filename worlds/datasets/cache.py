"""Where generated datasets are cached (``$POLAR_CACHE`` or ``~/.cache/polar-tidy``) and under which key."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from pathlib import Path


def cache_root() -> Path:
    """The cache folder (not created here)."""
    return Path(os.environ.get("POLAR_CACHE", Path.home() / ".cache" / "polar-tidy"))


_ROOT = Path(__file__).resolve().parents[2]
_SUFFIXES = (".py", ".csv", ".yaml")


def version_key(depends: Sequence[str], params: dict[str, object]) -> str:
    """Hash of the project files a dataset depends on and of its parameters.

    Args:
        depends: paths relative to the project root; a folder stands for every .py, .csv and
            .yaml file under it.
        params: generation parameters.

    Returns:
        16 hex digits: a code, label or parameter change gives a new key (a new cache folder).
    """
    h = hashlib.sha1()
    for rel in depends:
        path = _ROOT / rel
        files = sorted(path.rglob("*")) if path.is_dir() else [path]
        for f in files:
            if f.is_file() and f.suffix in _SUFFIXES:
                h.update(str(f.relative_to(_ROOT)).encode())
                h.update(f.read_bytes())
    h.update(repr(sorted(params.items())).encode())
    return h.hexdigest()[:16]
