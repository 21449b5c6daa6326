"""Small batches by lane count, and single runs: the run-time side of the cold-start changes (BENCHMARKS.md).

For batches of ``--sizes`` random V-A runs (``RandomSpec.for_scenario`` without parameter spread, seed 1), the
kernel's wall time (``run_cases`` on all threads, median of ``--repeats``) with the lane count forced to 1, 8
and 32 (``batch.lane_count`` replaced); then the wall time of one ``simulate`` of ``paper_va`` and ``paper_vb``
per law (median of ``--repeats``, after three warm-up runs). Compilation is excluded (one call first).

Usage::

    python benchmarks/bench_small_batches.py [--laws smc,afc] [--sizes 4,10,20,48] [--repeats 7] [--single-only]

``--single-only`` times the single runs alone (it also runs on versions without ``batch.lane_count``).
"""

from __future__ import annotations

import argparse
import statistics
import time

from _common import cpu_model

from payloadctl import scenarios
from payloadctl.montecarlo import RandomSpec, variations
from payloadctl.simulation import batch, run_cases, simulate
from payloadctl.simulation.setup import prepare


def _median(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--laws", default="smc,afc")
    p.add_argument("--sizes", default="4,10,20,48")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--single-only", action="store_true", help="only the single runs")
    args = p.parse_args(argv)
    print(f"CPU: {cpu_model()}; median of {args.repeats}\n")
    if not args.single_only:
        _small_batches(args)
    _single_runs(args)
    return 0


def _small_batches(args) -> None:
    print("| law | runs | 1 lane | 8 lanes | 32 lanes |\n|---|---:|---:|---:|---:|")
    va = scenarios.paper_va()
    common = va.simulation_kwargs()
    chosen = batch.lane_count
    try:
        for law in args.laws.split(","):
            ctrl = va.controller(law)
            for size in (int(s) for s in args.sizes.split(",")):
                cases = []
                for x in variations(va, size, 1, RandomSpec.for_scenario(va, 0.0)):
                    kw = {**common, **x}
                    cases.append(prepare(kw.pop("plant", va.plant), ctrl, **kw))
                row = []
                for lanes in (1, 8, 32):
                    batch.lane_count = lambda runs, noisy, lanes=lanes: lanes
                    run_cases(cases[:2])  # compile or load
                    row.append(f"{_median(lambda cases=cases: run_cases(cases), args.repeats) * 1e3:.1f} ms")
                print(f"| {law} | {size} | " + " | ".join(row) + " |")
    finally:
        batch.lane_count = chosen


def _single_runs(args) -> None:
    print("\n| scenario | law | single run |\n|---|---|---:|")
    for name in ("paper_va", "paper_vb"):
        sc = getattr(scenarios, name)()
        for law in args.laws.split(","):
            ctrl, kw = sc.controller(law), sc.simulation_kwargs()
            for _ in range(3):
                simulate(sc.plant, ctrl, **kw)
            t = _median(lambda sc=sc, ctrl=ctrl, kw=kw: simulate(sc.plant, ctrl, **kw), args.repeats)
            print(f"| {name} | {law} | {t * 1e3:.2f} ms |")


if __name__ == "__main__":
    raise SystemExit(main())
