"""Files of a real-time run, each written atomically: the sample log, the metrics (the Table III row), the timing.

=================================  =======================================================================
file                               content
=================================  =======================================================================
``<stem>_log.parquet`` (or .csv)   one row per sample: the columns of :class:`~payloadctl.realtime.loop.RunLog`
                                   (Parquet when pyarrow is installed, else CSV with a header line)
``<stem>_metrics.json``            outcome, message, the Table III row, all metrics, drop counters, the
                                   device's description
``<stem>_timing.json``             :func:`~payloadctl.realtime.timing.timing_report` and the scheduling obtained
=================================  =======================================================================
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from .._io import write_json, write_text, write_with
from .loop import RunResult


def _json(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json(v) for v in x]
    if isinstance(x, np.generic):
        return _json(x.item())
    return x


def write_log(result: RunResult, path_stem: Path) -> Path:
    """The log as ``<path_stem>.parquet`` (pyarrow) or ``<path_stem>.csv``; returns the path written."""
    columns = result.log.columns()
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        path = path_stem.with_suffix(".csv")
        names = list(columns)
        buf = io.StringIO()
        buf.write(",".join(names) + "\n")
        data = np.column_stack([columns[n].astype(float) for n in names]) if columns["t"].size else np.empty((0, 0))
        for row in data:
            buf.write(
                ",".join(str(int(val)) if n == "flags" else repr(float(val)) for n, val in zip(names, row, strict=True))
            )
            buf.write("\n")
        write_text(path, buf.getvalue())
        return path
    path = path_stem.with_suffix(".parquet")
    table = pa.table({name: pa.array(values) for name, values in columns.items()})
    write_with(path, lambda tmp: pq.write_table(table, tmp))
    return path


def read_log(path) -> dict[str, np.ndarray]:
    """The columns of a log written by :func:`write_log` (Parquet or CSV), by name."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        return {name: table.column(name).to_numpy() for name in table.column_names}
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}


def metrics_record(result: RunResult, scenario: str, controller: str, device: str) -> dict:
    """The JSON record of the metrics: outcome, the Table III row (rad, V^2 s) and every metric."""
    m = result.metrics.as_dict()
    return _json(
        {
            "scenario": scenario,
            "controller": controller,
            "device": device,
            "outcome": result.outcome.name,
            "emergency_stop": result.outcome.emergency,
            "message": result.message,
            "samples": result.log.size,
            "sample_time": result.sample_time,
            "table_iii": {k: m[k] for k in ("max_abs_error", "iae", "steady_state_error", "control_effort")},
            "metrics": m,
            "dropped_by_host": result.dropped,
            "device_status": result.device_status,
            "stop_acknowledged": result.stop_acknowledged,
            "device_description": result.device_description,
            "initial_state": result.log.initial,
        }
    )


def write_outputs(result: RunResult, out: Path, stem: str, scenario: str, controller: str, device: str) -> list:
    """Write the log, the metrics and the timing report into the folder ``out``; returns the paths."""
    out = Path(out)
    paths = [write_log(result, out / f"{stem}_log")]
    write_json(out / f"{stem}_metrics.json", metrics_record(result, scenario, controller, device))
    paths.append(out / f"{stem}_metrics.json")
    write_json(out / f"{stem}_timing.json", _json({**result.timing, "scheduling": result.scheduling}))
    paths.append(out / f"{stem}_timing.json")
    return paths
