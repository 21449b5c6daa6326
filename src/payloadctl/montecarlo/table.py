"""Per-run tables of a Monte Carlo (columns of equal length) and their files: Parquet, or CSV without pyarrow."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import numpy as np

from .._io import write_with
from ..metrics import NAMES
from ..simulation import BatchResult
from ..simulation.setup import Status

COLUMNS = (
    "controller", "run", "seed", "largest_payload", "load_ratio", "feasible", "status", "failed", "diverged_at", *NAMES,
)  # fmt: skip
"""Columns of a run table: run index, noise seed, largest payload (kg), load ratio (the input the run's true plant
needs to hold its payloads over the actuator limit: above 1 no input can, dimensionless), feasible (load ratio <= 1
on every piece), status name, failed (diverged although feasible: the law's failure, not physics'), divergence
time (s), metrics."""


def runs_table(
    controller: str,
    result: BatchResult,
    runs: list[dict],
    largest: list[float],
    start: int,
    load: list[float] | None = None,
    feasible: list[bool] | None = None,
) -> dict:
    """Columns (name -> 1-D array) for the runs ``start .. start+len(result)-1`` of one controller.

    ``load`` and ``feasible`` (per run, from ``payloadctl.feasibility``) default to NaN and True.
    """
    n = len(result)
    feas = np.ones(n, dtype=bool) if feasible is None else np.asarray(feasible, dtype=bool)
    table: dict = {
        "controller": np.array([controller] * n, dtype=object),
        "run": np.arange(start, start + n, dtype=np.int64),
        "seed": np.array([int(r.get("seed", 0)) for r in runs], dtype=np.int64),
        "largest_payload": np.asarray(largest, dtype=float),
        "load_ratio": np.full(n, np.nan) if load is None else np.asarray(load, dtype=float),
        "feasible": feas,
        "status": np.array([Status(int(s)).name for s in result.status], dtype=object),
        "failed": (np.asarray(result.status) != Status.OK) & feas,
        "diverged_at": np.asarray(result.diverged_at, dtype=float),
    }
    for name in NAMES:
        table[name] = result.column(name).astype(float)
    return table


def concatenate_tables(tables) -> dict:
    """Row-wise concatenation of tables with the same columns."""
    tables = list(tables)
    return {k: np.concatenate([t[k] for t in tables]) for k in tables[0]}


def has_parquet() -> bool:
    """True when pyarrow is installed (tables are then written as Parquet)."""
    return importlib.util.find_spec("pyarrow") is not None


def write_table(path_stem, table: dict, fmt: str | None = None) -> Path:
    """Write ``table`` atomically as ``<path_stem>.parquet`` (pyarrow) or ``<path_stem>.csv``.

    Parameters
    ----------
    path_stem : str or path
        The file's path without its suffix.
    table : dict
        Column name -> 1-D array, all of one length.
    fmt : {"parquet", "csv"} or None
        The format; by default Parquet when pyarrow is installed.

    Returns
    -------
    Path
        The file written.
    """
    fmt = fmt or ("parquet" if has_parquet() else "csv")
    if fmt not in ("parquet", "csv"):
        raise ValueError(f"fmt={fmt!r} is not allowed; allowed: 'parquet' or 'csv'")
    path = Path(f"{path_stem}.{fmt}")
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        arrays = {k: (v.tolist() if v.dtype == object else v) for k, v in table.items()}
        write_with(path, lambda tmp: pq.write_table(pa.table(arrays), tmp))
    else:

        def _csv(tmp: Path) -> None:
            with open(tmp, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(list(table))
                for row in zip(*table.values(), strict=True):
                    w.writerow([_cell(x) for x in row])

        write_with(path, _csv)
    return path


def _cell(x) -> str:
    """A CSV cell: floats by ``repr`` (round trip), booleans as 1 / 0."""
    if isinstance(x, bool | np.bool_):
        return "1" if x else "0"
    if isinstance(x, float | np.floating):
        return repr(float(x))
    return str(x)


_BOOLEAN = ("feasible", "failed")


def read_table(path) -> dict:
    """Read a table written by :func:`write_table`.

    Parameters
    ----------
    path : str or path
        A ``.parquet`` or ``.csv`` file.

    Returns
    -------
    dict
        Column name -> 1-D array (booleans, integers, floats, or objects for names).
    """
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        t = pq.read_table(path)
        return {
            name: np.asarray(t.column(name).to_pylist(), dtype=object if name in ("controller", "status") else None)
            for name in t.column_names
        }
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    out = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        if name in ("controller", "status"):
            out[name] = np.array(col, dtype=object)
        elif name in ("run", "seed"):
            out[name] = np.array([int(c) for c in col], dtype=np.int64)
        elif name in _BOOLEAN:
            out[name] = np.array([c == "1" for c in col], dtype=bool)
        else:
            out[name] = np.array([float(c) for c in col], dtype=float)
    return out
