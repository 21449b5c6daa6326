"""Time ``montecarlo.summarize`` (medians, percentiles and bootstrap intervals of every metric) of a V-A batch.

The batch is ``run_montecarlo`` of ``--runs`` random V-A scenarios (1 s each, so that the batch itself is quick;
the summary's cost depends only on the number of runs), SMC, seed 1. Reported: the median wall time of
``--repeats`` calls after one warm-up call, and the IAE interval (to compare two trees: the same numbers).

Usage::

    python benchmarks/bench_summary.py [--runs 2000,10000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from _common import cpu_model

from payloadctl.montecarlo import RandomSpec, run_montecarlo, summarize
from payloadctl.scenarios import paper_va


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", default="2000,10000", help="comma-separated batch sizes")
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args()
    scenario = dataclasses.replace(paper_va(), duration=1.0)
    print(f"CPU: {cpu_model()}; median of {args.repeats}")
    for runs in (int(r) for r in args.runs.split(",")):
        batch = run_montecarlo(scenario, "smc", runs, 1, RandomSpec())
        summarize(batch)  # compiles the bootstrap kernel on a cold cache
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            out = summarize(batch)
            times.append(time.perf_counter() - t)
        ci = (out["iae_median_ci_low"], out["iae_median_ci_high"])
        print(f"{runs:>6} runs: summarize {statistics.median(times) * 1e3:.1f} ms; IAE interval {ci} rad")


if __name__ == "__main__":
    main()
