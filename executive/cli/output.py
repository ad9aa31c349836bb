"""How the CLI writes machine-readable output (other tools read this JSON)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np


def _plain(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating | float):
        v = float(x)
        return None if math.isnan(v) or math.isinf(v) else v
    return x


def dumps(data: Any) -> str:
    """JSON text of ``data`` with numpy values made plain (NaN becomes null)."""
    return json.dumps(_plain(data), indent=2, sort_keys=False)


def emit(data: Any, out: Path | None = None) -> None:
    """Print JSON to stdout, or write it to ``out`` (creating folders)."""
    text = dumps(data)
    if out is None:
        sys.stdout.write(text + "\n")
    else:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
