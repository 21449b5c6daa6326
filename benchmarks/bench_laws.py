"""Batch throughput of every control law of a paper scenario against the sliding-mode batch.

Each law runs the same ``run_montecarlo`` batch of random V-A (or V-B) scenarios (random payload schedules,
set-points and model errors, ``RandomSpec()`` defaults, seed 1), end to end (variations, packing, the kernel),
after a warm-up batch that compiles its loop. Reported: the median wall time of ``--repeats`` batches, the
scenario-steps per second (diverged runs count the steps they ran) and the ratio to the ``smc`` batch; the target
is a ratio of at least 0.8 (within 20 %).

Usage::

    python benchmarks/bench_laws.py [--scenario paper_va] [--runs 1000] [--repeats 5] [--laws smc,pid,...]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from _common import cpu_model, scenario_steps

from payloadctl import registry
from payloadctl.montecarlo import RandomSpec, run_montecarlo


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper_va")
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--laws", default="", help="comma-separated controller names (default: all of the scenario)")
    args = p.parse_args(argv)
    sc = registry.scenario(args.scenario)
    names = [n.strip() for n in args.laws.split(",") if n.strip()] or list(sc.controller_names)
    if "smc" not in names:
        names.insert(0, "smc")
    N = int(round(sc.duration / sc.sample_time))
    print(f"CPU: {cpu_model()}; scenario {sc.name}; {args.runs} runs x {N} steps; median of {args.repeats}")
    rates = {}
    for name in names:
        run_montecarlo(sc, name, 4, 1, RandomSpec())  # compile and warm
        times, out = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            out = run_montecarlo(sc, name, args.runs, 1, RandomSpec())
            times.append(time.perf_counter() - t0)
        seconds = statistics.median(times)
        rates[name] = scenario_steps(out, N, sc.sample_time) / seconds
        diverged = int(np.sum(~out.ok))
        print(f"  {name:>12}: {seconds:8.3f} s  {rates[name]:.3g} scenario-steps/s  diverged {diverged}", flush=True)
    print("ratio to smc (target >= 0.8):")
    for name in names:
        print(f"  {name:>12}: {rates[name] / rates['smc']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
