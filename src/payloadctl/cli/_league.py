"""What ``compare`` and the arm commands share: the laws' tuned gains (``--gains``) and ``league.csv``."""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

from . import UsageError

TUNE_ROOT = Path("results") / "tune"
"""Where ``--gains tuned`` looks: ``payloadctl tune``'s default output folders."""


def tuned_gains(folder: Path, scenario_name: str) -> dict[str, tuple[dict, Path]]:
    """Law -> (gains, file) from the ``best.toml`` files in ``folder`` and its sub-folders tuned on the scenario."""
    from ..tuning.output import BEST, read_best

    if not folder.is_dir():
        raise UsageError(f"--gains={str(folder)!r} is not a folder; allowed: paper, tuned or a folder of tune outputs")
    found: dict[str, tuple[dict, Path]] = {}
    for path in sorted([folder / BEST, *folder.glob(f"*/{BEST}")]):
        if not path.is_file():
            continue
        scen, law, gains, _ = read_best(path)
        if scen != scenario_name:
            continue
        if law in found:
            raise UsageError(f"--gains: {found[law][1]} and {path} both tune {law!r} on {scen!r}; allowed: one")
        found[law] = (gains, path)
    return found


def with_tuned_gains(gains: str, scenario_name: str, names: list[str], base) -> tuple[dict, dict[str, str]]:
    """``base(name)`` of each law with the gains of its ``best.toml`` (``--gains tuned`` or a folder), and the
    gains column's text; a law without a file, or a file that does not fit, is a one-line UsageError."""
    folder = TUNE_ROOT if gains == "tuned" else Path(gains)
    found = tuned_gains(folder, scenario_name)
    missing = [n for n in names if n not in found]
    if missing:
        raise UsageError(
            f"--gains={gains!r}: no best.toml for {', '.join(map(repr, missing))} on {scenario_name!r} in "
            f"{str(folder)!r}; allowed: run `payloadctl tune --scenario {scenario_name} --controller "
            f"{missing[0]}` first (found: {', '.join(found) or 'none'})"
        )
    objects, sources = {}, {}
    for n in names:
        values, path = found[n]
        try:
            objects[n] = dataclasses.replace(base(n), **values)
        except (TypeError, ValueError) as exc:
            raise UsageError(f"--gains file {str(path)!r} does not fit {n!r}: {exc}") from None
        sources[n] = "tuned: " + ", ".join(f"{k}={x:.4g}" for k, x in values.items())
    return objects, sources


def league_csv(rows: list[dict], extra: tuple = ()) -> str:
    """``league.csv``: the columns of :data:`payloadctl.tuning.compare.COLUMNS` and ``extra``, floats in full
    precision."""
    from ..tuning.compare import COLUMNS

    columns = (*COLUMNS, *extra)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(columns)
    for r in rows:
        w.writerow([repr(r[k]) if isinstance(r[k], float) else r[k] for k in columns])
    return buf.getvalue()
