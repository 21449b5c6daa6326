"""Files of a multi-objective study: ``pareto.csv`` (the front), ``pareto.toml`` (the study), and their readers.

``pareto.csv`` has one row per non-dominated trial, by the first objective: ``trial``, the gains (one column per
field, SI units; the paper's gains when they are on the front), the training objectives (their metric's
cost, metric units), ``failed`` and ``feasible`` (runs), then the same objectives and counts on the held-out
scenarios, prefixed ``heldout_``. ``pareto.toml`` holds a ``[pareto]`` table (scenario, controller, objectives,
constraints, runs, seeds, sampler, trials, batch) that ``payloadctl compare --budget`` reads to find the fronts,
and a ``[paper]`` table with the paper's gains' row.
"""

from __future__ import annotations

import csv
import io
import math
import tomllib
from pathlib import Path

from .._io import write_text
from .output import _toml_value

FRONT = "pareto.csv"
META = "pareto.toml"


def front_csv(rows: list[dict]) -> str:
    """The text of ``pareto.csv``: the columns of the first row, floats in full precision."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    columns = list(rows[0]) if rows else ["trial"]
    w.writerow(columns)
    for r in rows:
        w.writerow([repr(float(r[k])) if isinstance(r[k], float) else r[k] for k in columns])
    return buf.getvalue()


def meta_toml(report) -> str:
    """The text of ``pareto.toml`` for a :class:`~payloadctl.tuning.pareto.ParetoReport`."""
    c = report.config
    meta = {
        "scenario": c.scenario.name,
        "controller": c.controller,
        "objectives": list(c.objectives),
        "trials": len(report.trials),
        "runs": c.runs,
        "seed": c.seed,
        "heldout_seed": c.seed + 1,
        "penalty": c.penalty,
        "sampler": c.sampler,
        "population": c.population,
        "batch": report.batch,
        "front": FRONT,
        "points": len(report.front),
    }
    lines = [
        f"# payloadctl tune --objectives {','.join(c.objectives)}: the Pareto front of {c.controller!r} on "
        f"{c.scenario.name!r}, {len(report.trials)} trials of {c.runs} runs ({FRONT})",
        f"# asked in batches of {report.batch} after the first trial, told in trial order: the study is "
        "reproducible from its seed and batch",
        "[pareto]",
    ]
    for k, x in meta.items():
        lines.append(
            f"{k} = [{', '.join(_toml_value(o) for o in x)}]" if isinstance(x, list) else f"{k} = {_toml_value(x)}"
        )
    lines += ["", "[pareto.constraints]", *(f"{k} = {_toml_value(x)}" for k, x in c.bounds().items()), "", "[paper]"]
    lines += [f"{k} = {_toml_value(x)}" for k, x in report.paper.items()]
    return "\n".join(lines) + "\n"


def write_front(folder, report) -> list[Path]:
    """Write ``pareto.csv`` and ``pareto.toml`` atomically; their paths."""
    folder = Path(folder)
    write_text(folder / FRONT, front_csv(report.front))
    write_text(folder / META, meta_toml(report))
    return [folder / FRONT, folder / META]


def read_front(meta_path) -> tuple[dict, list[dict]]:
    """``([pareto] table, rows of pareto.csv)`` of a study's ``pareto.toml``; ValueError naming the file."""
    path = Path(meta_path)
    try:
        doc = tomllib.loads(path.read_text())
        meta = doc["pareto"]
        with open(path.parent / str(meta.get("front", FRONT)), newline="") as fh:
            rows = [{k: _number(x) for k, x in r.items()} for r in csv.DictReader(fh)]
    except (OSError, KeyError, TypeError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"front {str(path)!r} cannot be read: {exc}; allowed: a pareto.toml of tune") from None
    for key in ("scenario", "controller", "objectives"):
        if key not in meta:
            raise ValueError(f"front {str(path)!r} has no {key!r} in [pareto]; allowed: a pareto.toml of tune")
    return meta, rows


def _number(x: str):
    try:
        return int(x)
    except ValueError:
        try:
            return float(x)
        except ValueError:
            return x


def find_fronts(folder, scenario: str) -> dict[str, list[tuple[dict, list[dict], Path]]]:
    """Law -> the fronts tuned on ``scenario`` in ``folder`` and its sub-folders: ``(meta, rows, pareto.toml)``."""
    folder = Path(folder)
    found: dict[str, list] = {}
    for path in sorted([folder / META, *folder.glob(f"*/{META}")]):
        if path.is_file():
            meta, rows = read_front(path)
            if meta["scenario"] == scenario:
                found.setdefault(str(meta["controller"]), []).append((meta, rows, path))
    return found


def within_budget(rows: list[dict], objective: str, budgets: dict[str, float]) -> dict | None:
    """The point of a front with the least training ``objective`` among those whose training value of every
    budget metric is at most its budget (metric units); None when no point is within the budgets."""
    inside = [r for r in rows if all(_le(r.get(m), b) for m, b in budgets.items()) and _finite(r.get(objective))]
    return min(inside, key=lambda r: (r[objective], r["trial"])) if inside else None


def _le(x, bound: float) -> bool:
    return _finite(x) and float(x) <= bound


def _finite(x) -> bool:
    return isinstance(x, int | float) and math.isfinite(x)
