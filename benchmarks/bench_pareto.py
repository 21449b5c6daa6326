"""Speed of ``payloadctl tune --objectives``: a two-objective study of Monte Carlo trials, and where its time goes.

Target: a 200-trial NSGA-II study with 64 runs of scenario V-A per trial (objectives ``iae`` and
``total_variation``) in under 60 s on 2 cores with a warm numba cache, as the single-objective study
(``bench_tune.py``). This script runs that study ``--repeats`` times in one process (each into a fresh folder,
after a 3-trial warm-up study that loads the kernels), timing

- the whole :func:`payloadctl.tuning.pareto.tune_pareto` call (drawing the scenarios, the trials, the store, the
  held-out check of every point of the front and of the paper's gains);
- the time inside the trials' batches (:func:`payloadctl.tuning.pareto.scores`);
- the rest, per trial: Optuna's sampler, the in-memory study and the SQLite store;

each as wall time and as CPU time of the process (all threads), since the machine may be shared.

Usage::

    python benchmarks/bench_pareto.py [--controller smc] [--trials 200] [--runs 64] [--repeats 3] \\
        [--json benchmarks/pareto.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numba
import optuna

from payloadctl import registry
from payloadctl.tuning import pareto


def _cpu() -> str:
    with open("/proc/cpuinfo") as fh:
        return next((line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")), "?")


def run_study(controller: str, trials: int, runs: int, seed: int) -> dict:
    """One timed study into a fresh folder."""
    scen = registry.scenario("paper_va")
    inside = [0.0, 0, 0.0]
    scores = pareto.scores

    def timed(*args, **kwargs):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return scores(*args, **kwargs)
        finally:
            inside[0] += time.perf_counter() - t0
            inside[1] += 1
            inside[2] += time.process_time() - c0

    pareto.scores = timed
    try:
        with tempfile.TemporaryDirectory() as folder:
            config = pareto.ParetoConfig(scen, controller, ("iae", "total_variation"), trials=trials, runs=runs,
                                         seed=seed)  # fmt: skip
            c0, t0 = time.process_time(), time.perf_counter()
            report = pareto.tune_pareto(config, folder)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        pareto.scores = scores
    steps = trials * runs * round(scen.duration / scen.sample_time)
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "inside_batches_s": inside[0],
        "batches": inside[1],
        "inside_batches_cpu_s": inside[2],
        "overhead_per_trial_ms": 1e3 * (wall - inside[0]) / trials,
        "front_points": len(report.front),
        "nominal_scenario_steps": steps,
        "steps_per_s": steps / wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="smc")
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    run_study(args.controller, 3, args.runs, 0)  # warm-up: kernels loaded from (or compiled into) the numba cache
    studies = []
    for _ in range(args.repeats):
        studies.append(run_study(args.controller, args.trials, args.runs, 0))
        print(json.dumps(studies[-1]), flush=True)
    median = {k: statistics.median(s[k] for s in studies) for k in studies[0]}
    out = {
        "command": (
            f"python benchmarks/bench_pareto.py --controller {args.controller} --trials {args.trials} "
            f"--runs {args.runs} --repeats {args.repeats}"
        ),
        "cpu": _cpu(),
        "cores": numba.config.NUMBA_NUM_THREADS,
        "optuna": optuna.__version__,
        "load_before": load_before,
        "load_after": os.getloadavg()[0],
        "studies": studies,
        "median": median,
    }
    print(json.dumps(median, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
