"""Helpers shared by the commands of this package (output folder checks, JSON-safe metrics)."""

from __future__ import annotations

import math
from pathlib import Path

from . import UsageError


def output_dir(path: str) -> Path:
    """``path`` as a folder to write into; raises UsageError if it exists and is not a folder."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out={path!r} is not allowed; allowed: a folder (it exists and is a file)")
    return out


def json_number(x: float) -> float | None:
    """``x``, or None for NaN and infinities (JSON has no NaN)."""
    return float(x) if math.isfinite(x) else None
