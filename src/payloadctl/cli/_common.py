"""Helpers shared by the commands of this package (output folder checks, JSON-safe metrics)."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

from . import UsageError


def output_dir(path, option: str = "--out") -> Path:
    """``path`` as a folder to write into, checked before any work starts: created if missing, and a probe file
    written and removed in it. Raises UsageError (one line) if it is below a file, is a file, or cannot be
    created or written."""
    out = Path(path)
    for parent in [out, *out.parents]:
        if parent.exists() and not parent.is_dir():
            where = "it exists and is a file" if parent == out else f"{str(parent)!r} is a file"
            raise UsageError(f"{option}={str(path)!r} is not allowed; allowed: a folder ({where})")
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".payloadctl-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"{option}={str(path)!r} cannot be written: {exc.strerror or exc}") from None
    return out


def json_number(x: float) -> float | None:
    """``x``, or None for NaN and infinities (JSON has no NaN)."""
    return float(x) if math.isfinite(x) else None


def run_study(study, config, out: Path, args, client, bars: list, progress):
    """``study(config, out, ...)`` (a single- or multi-objective tuning) with the command's ``--resume``,
    ``--threads`` and ``--no-progress``; an unwritable ``--out`` becomes a one-line error; the progress ``bars``
    and the Dask ``client`` (or None) are closed whatever happens. Returns the study's report."""
    try:
        return study(
            config,
            out,
            resume=args.resume,
            scheduler=client,
            threads=args.threads,
            progress=None if args.no_progress else progress,
        )
    except OSError as exc:
        raise UsageError(f"--out={str(out)!r} cannot be written: {exc.strerror or exc}") from None
    finally:
        for bar in bars:
            bar.close()
        if client is not None:
            client.close()
