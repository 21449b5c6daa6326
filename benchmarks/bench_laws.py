"""Batch throughput of every control law of a paper scenario against the sliding-mode batch.

Each law runs the same ``run_montecarlo`` batch of random V-A (or V-B) scenarios (random payload schedules,
set-points and model errors, ``RandomSpec()`` defaults, seed 1), end to end (variations, packing, the kernel),
after a warm-up batch that compiles its loop. Reported: the median wall time of ``--repeats`` batches, the
scenario-steps per second (diverged runs count the steps they ran) and the ratio to the ``smc`` batch; the target
is a ratio of at least 0.8 (within 20 %).

``--interleave`` runs the laws in turn instead (every law's warm-up first, then round ``r`` runs each law's batch
once), so that a change of the machine's load during the run falls on every law alike; it also reports each law's
ratio to the SMC batch *of the same round*, median and range over the rounds.

Usage::

    python benchmarks/bench_laws.py [--scenario paper_va] [--runs 1000] [--repeats 5] [--laws smc,pid,...]
                                    [--interleave]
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
    p.add_argument("--interleave", action="store_true", help="run the laws in turn, one batch each per round")
    args = p.parse_args(argv)
    sc = registry.scenario(args.scenario)
    names = [n.strip() for n in args.laws.split(",") if n.strip()] or list(sc.controller_names)
    if "smc" not in names:
        names.insert(0, "smc")
    N = int(round(sc.duration / sc.sample_time))
    print(f"CPU: {cpu_model()}; scenario {sc.name}; {args.runs} runs x {N} steps; median of {args.repeats}")
    times: dict[str, list[float]] = {name: [] for name in names}
    outs = {}

    def batch(name: str) -> None:
        t0 = time.perf_counter()
        outs[name] = run_montecarlo(sc, name, args.runs, 1, RandomSpec())
        times[name].append(time.perf_counter() - t0)

    if args.interleave:
        for name in names:
            run_montecarlo(sc, name, 4, 1, RandomSpec())  # compile and warm every law first
        for _ in range(args.repeats):
            for name in names:
                batch(name)
    else:
        for name in names:
            run_montecarlo(sc, name, 4, 1, RandomSpec())  # compile and warm
            for _ in range(args.repeats):
                batch(name)
    rates = {}
    for name in names:
        seconds = statistics.median(times[name])
        rates[name] = scenario_steps(outs[name], N, sc.sample_time) / seconds
        diverged = int(np.sum(~outs[name].ok))
        print(f"  {name:>12}: {seconds:8.3f} s  {rates[name]:.3g} scenario-steps/s  diverged {diverged}", flush=True)
    paired_note = "  [ratio to the same round's smc batch: median, min-max]" if args.interleave else ""
    print(f"ratio to smc (target >= 0.8):{paired_note}")
    for name in names:
        line = f"  {name:>12}: {rates[name] / rates['smc']:.2f}"
        if args.interleave:  # same steps per batch for one law: the time ratio is the rate ratio
            steps = scenario_steps(outs[name], N, sc.sample_time) / scenario_steps(outs["smc"], N, sc.sample_time)
            paired = [steps * s / t for s, t in zip(times["smc"], times[name], strict=True)]
            line += f"  [{statistics.median(paired):.2f}, {min(paired):.2f}-{max(paired):.2f}]"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
