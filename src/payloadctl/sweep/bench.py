"""Time the packaged example sweeps locally, and one of them on 1 and 2 local Dask workers.

``python -m payloadctl.sweep.bench [--repeats 3] [--out results/sweeps/bench]`` prints and writes ``bench.json``:
the wall time of every run (s), medians, and the 1-to-2 worker speed-up. Runs of the different set-ups are
interleaved, so that a machine shared with other work loads each of them alike. Each Dask cluster is started and
warmed up (payloadctl imported, numba kernels loaded) before the clock starts.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from dataclasses import replace
from importlib import resources
from pathlib import Path

from .._io import write_json
from ._config import load_sweep_text
from ._execute import run_sweep
from ._store import SweepStore

EXAMPLES = ("smc_boundary_layer_vs_gain", "afc_learning_rates")


def _example(name: str):
    text = (resources.files("payloadctl") / "examples" / f"{name}.toml").read_text()
    return load_sweep_text(text, default_name=name, source=f"{name}.toml")


def _warm() -> int:
    from ..montecarlo import run_montecarlo
    from ..scenarios import paper_va

    for c in ("smc", "afc"):
        run_montecarlo(replace(paper_va(), duration=1.0), c, 1, 0, threads=1)
    return os.getpid()


def _timed(sweep, scheduler=None) -> tuple[float, float]:
    """Wall time of a fresh run of ``sweep`` and the sum of its chunks' own times (busy time), s."""
    folder = Path(tempfile.mkdtemp(prefix="payloadctl-bench-"))
    try:
        t0 = time.perf_counter()
        report = run_sweep(sweep, folder, scheduler=scheduler)
        seconds = time.perf_counter() - t0
        if not report.complete:
            raise RuntimeError(f"benchmark sweep {sweep.name} did not complete: {report.failed}")
        with SweepStore(folder) as store:
            busy = float(store.chunk_times().sum())
        return seconds, busy
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _dask(sweep, workers: int) -> tuple[float, float]:
    from distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster, Client(cluster, set_as_default=False) as client:  # fmt: skip
        client.run(_warm)
        return _timed(sweep, client)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m payloadctl.sweep.bench", description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", type=Path, default=Path("results") / "sweeps" / "bench")
    p.add_argument("--scaling", default=EXAMPLES[0], choices=EXAMPLES, help="example timed on 1 and 2 workers")
    args = p.parse_args(argv)
    sweeps = {name: _example(name) for name in EXAMPLES}
    # on Dask, one point per chunk, so that the work divides evenly between the workers
    scaled = replace(sweeps[args.scaling], chunk_size=1)
    _warm()
    setups = [f"local:{n}" for n in EXAMPLES] + [f"dask{w}:{args.scaling}" for w in (1, 2)]
    times: dict[str, list[float]] = {k: [] for k in setups}
    busy: dict[str, list[float]] = {k: [] for k in setups}
    for r in range(args.repeats):
        runs = [(f"local:{n}", lambda n=n: _timed(sweeps[n])) for n in EXAMPLES]
        runs += [(f"dask{w}:{args.scaling}", lambda w=w: _dask(scaled, w)) for w in ((1, 2) if r % 2 == 0 else (2, 1))]
        for key, run in runs:
            wall, work = run()
            times[key].append(wall)
            busy[key].append(work)
        print(json.dumps({k: [round(x, 2) for x in v] for k, v in times.items()}), flush=True)
    medians = {k: statistics.median(v) for k, v in times.items()}
    one, two = times[f"dask1:{args.scaling}"], times[f"dask2:{args.scaling}"]
    result = {
        "cores": os.cpu_count(),
        "load_average_after": os.getloadavg(),
        "repeats": args.repeats,
        "points_x_runs": {n: [s.points, s.runs] for n, s in sweeps.items()},
        "seconds": times,
        "busy_seconds": busy,
        "median_seconds": medians,
        "parallelism": {k: statistics.median(b / t for b, t in zip(busy[k], times[k], strict=True)) for k in setups},
        "speedup_1_to_2_workers": medians[f"dask1:{args.scaling}"] / medians[f"dask2:{args.scaling}"],
        "speedup_per_repeat": [a / b for a, b in zip(one, two, strict=True)],
    }
    write_json(args.out / "bench.json", result)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
