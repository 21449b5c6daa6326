"""Speed of ``payloadctl tune``: a whole study of Monte Carlo trials, and where its time goes.

Issue 13's target: a 200-trial study with 64 runs of scenario V-A per trial (200 x 64 x 1e5 = 1.28e9
scenario-steps) in under 60 s on 2 cores with a warm numba cache. This script runs that study ``--repeats`` times
in one process (each into a fresh folder, after a 3-trial warm-up study that loads the kernels), timing

- the whole :func:`payloadctl.tuning.tune` call (what the user waits for: drawing the scenarios, the trials, the
  store, the held-out check of the best and of the paper's gains);
- the time inside the trials' batches (:func:`payloadctl.tuning.objective.evaluate`: packing swap and kernel);
- the rest, per trial: Optuna's sampler, the in-memory study and the SQLite store;

each as wall time and as CPU time of the process (all threads), since the machine may be shared: on an idle
2-core machine the wall time of the batches is about half their CPU time.

Usage::

    python benchmarks/bench_tune.py [--controller smc] [--trials 200] [--runs 64] [--repeats 3] \\
        [--json benchmarks/tune.json]

then ``python benchmarks/report.py benchmarks/results.json BENCHMARKS.md`` (it reads ``tune.json`` beside
``results.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numba
import optuna

from payloadctl import registry
from payloadctl.tuning import TuneConfig, study, tune


def _cpu() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown"
    return next((line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")), "?")


def run_study(controller: str, trials: int, runs: int, seed: int) -> dict:
    """One timed study into a fresh folder."""
    scen = registry.scenario("paper_va")
    inside = [0.0, 0, 0.0]
    evaluate = study.evaluate

    def timed(*args, **kwargs):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return evaluate(*args, **kwargs)
        finally:
            inside[0] += time.perf_counter() - t0
            inside[1] += 1
            inside[2] += time.process_time() - c0

    study.evaluate = timed
    try:
        with tempfile.TemporaryDirectory() as folder:
            c0, t0 = time.process_time(), time.perf_counter()
            report = tune(TuneConfig(scen, controller, trials=trials, runs=runs, seed=seed), folder)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        study.evaluate = evaluate
    steps = trials * runs * round(scen.duration / scen.sample_time)
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "inside_batches_s": inside[0],
        "batches": inside[1],
        "inside_batches_cpu_s": inside[2],
        "overhead_per_trial_ms": 1e3 * (wall - inside[0]) / trials,
        "overhead_cpu_per_trial_ms": 1e3 * (cpu - inside[2]) / trials,
        "batch_steps_per_cpu_s": steps / inside[2],
        "nominal_scenario_steps": steps,
        "steps_per_s": steps / wall,
        "best_cost": report.best_cost,
        "paper_cost": report.paper_cost,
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
    run_study(args.controller, 3, args.runs, 0)  # warm-up: kernels loaded from the numba cache
    studies = []
    for _ in range(args.repeats):
        studies.append(run_study(args.controller, args.trials, args.runs, 0))
        print(json.dumps(studies[-1]), flush=True)
    median = {k: statistics.median(s[k] for s in studies) for k in studies[0]}
    out = {
        "command": (
            f"python benchmarks/bench_tune.py --controller {args.controller} --trials {args.trials} "
            f"--runs {args.runs} --repeats {args.repeats} --json benchmarks/tune.json"
        ),
        "cpu": _cpu(),
        "cores": numba.config.NUMBA_NUM_THREADS,
        "optuna": optuna.__version__,
        "controller": args.controller,
        "trials": args.trials,
        "runs": args.runs,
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
