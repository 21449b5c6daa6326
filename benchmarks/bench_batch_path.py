"""Where the time of a Monte Carlo batch goes: generation, preparation, kernel, summary, writing.

One batch of ``--runs`` random variations of a paper scenario (``RandomSpec.for_scenario``, seed 1), split into
the phases ``payloadctl montecarlo`` runs, each timed on its own (wall time, median of ``--repeats``):

- generation: ``variations`` (the random payload schedules, set-points and plant parameters of every run);
- feasibility: the largest payload, load ratio and feasibility of every run (``payloadctl.feasibility``), as
  ``monte_carlo`` computes them;
- preparation: the checks and packing of every run into kernel arrays, as ``monte_carlo`` does it
  (``prepare_variations``; ``setup.prepare`` of each run in a tree from before it);
- kernel: ``run_cases`` (packing the lanes and the numba loop on all threads);
- summary: the run table and ``summarize`` (bootstrap of the median);
- writing: the run table written as Parquet (or CSV without pyarrow), atomically.

Printed: a Markdown table per controller with each phase's median time and share, and the scenario-steps per
second of the kernel alone against the batch end to end (the phases' sum, and a separately timed
``run_montecarlo``, which is generation + preparation + kernel).

With ``--kernel-only`` only the kernel is timed (``run_cases`` on the prepared runs, on ``--threads`` threads), and
the figures are the batch's wall and CPU time (medians), the share of runs that diverged and the scenario-steps
simulated per second (a diverged run counts up to its divergence): the figure a change to the lanes moves. The
CLI's spec, ``RandomSpec.for_scenario`` with ``--parameter-spread 0.2``, diverges about 20 % of the V-A runs;
with 0 none diverge.

Usage::

    python benchmarks/bench_batch_path.py [--scenario paper_va] [--runs 2000] [--repeats 3] [--laws smc,afc]
    python benchmarks/bench_batch_path.py --kernel-only [--parameter-spread 0.2] [--threads 2] [--runs 2000]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from _common import cpu_model, scenario_steps, timed

from payloadctl import registry
from payloadctl.feasibility import variation_feasible, variation_load_ratio
from payloadctl.montecarlo import RandomSpec, run_montecarlo, summarize
from payloadctl.montecarlo.generate import largest_payload, variations
from payloadctl.montecarlo.table import runs_table, write_table
from payloadctl.simulation.batch import run_cases
from payloadctl.simulation.setup import prepare

try:
    from payloadctl.simulation.setup import PackMemo
except ImportError:  # a tree from before PackMemo, for before/after figures
    PackMemo = None
try:
    from payloadctl.simulation.batch import prepare_batch
except ImportError:  # a tree from before prepare_batch
    prepare_batch = None
try:
    from payloadctl.feasibility import variation_load_and_feasibility
except ImportError:  # a tree from before it
    variation_load_and_feasibility = None


def _load_and_feasibility(scenario, var: list[dict]) -> tuple[list, list]:
    """Every run's load ratio and feasibility, in one pass where the tree has it (as ``monte_carlo``)."""
    if variation_load_and_feasibility is None:
        return [variation_load_ratio(scenario, x) for x in var], [variation_feasible(scenario, x) for x in var]
    pairs = [variation_load_and_feasibility(scenario, x) for x in var]
    return [r for r, _ in pairs], [f for _, f in pairs]


def _median_time(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _prepare_all(scenario, controller, var: list[dict]) -> list:
    """The cases of every variation ``var`` of ``scenario`` under ``controller``, packed as ``monte_carlo`` packs
    them (``prepare_batch``), or by ``setup.prepare`` of each in a tree from before it."""
    common = scenario.simulation_kwargs()
    if prepare_batch is not None:
        return prepare_batch(scenario.plant, controller, var, **common)
    memo = {} if PackMemo is None else {"memo": PackMemo()}
    cases = []
    for x in var:
        kw = {**common, **x}
        cases.append(prepare(kw.pop("plant", scenario.plant), controller, **memo, **kw))
    return cases


def measure(scenario, law: str, runs: int, repeats: int, seed: int = 1) -> dict:
    """Median seconds of each phase of one batch, the kernel's and the end-to-end throughput."""
    spec = RandomSpec.for_scenario(scenario)
    controller = scenario.controller(law)
    run_montecarlo(scenario, law, 4, seed, spec)  # compile or load the loop; warm the caches

    t = {}
    t["generation"], var = _median_time(lambda: variations(scenario, runs, seed, spec), repeats)
    t["feasibility"], (largest, load, feasible) = _median_time(
        lambda: ([largest_payload(x, scenario) for x in var], *_load_and_feasibility(scenario, var)),
        repeats,
    )
    t["preparation"], cases = _median_time(lambda: _prepare_all(scenario, controller, var), repeats)
    t["kernel"], result = _median_time(lambda: run_cases(cases), repeats)
    t["summary"], table = _median_time(
        lambda: (
            summarize(result, feasible=np.asarray(feasible)),
            runs_table(law, result, var, largest, 0, load, feasible),
        )[1],
        repeats,
    )
    with tempfile.TemporaryDirectory() as tmp:
        t["writing"], _ = _median_time(lambda: write_table(Path(tmp) / "runs", table), repeats)
    t_mc, result_mc = _median_time(lambda: run_montecarlo(scenario, law, runs, seed, spec), repeats)
    assert np.array_equal(result_mc.metrics, result.metrics, equal_nan=True)  # the phases are the same batch
    N = int(round(scenario.duration / scenario.sample_time))
    steps = scenario_steps(result, N, scenario.sample_time)
    return {"phases": t, "run_montecarlo": t_mc, "steps": steps, "diverged": float(np.mean(~result.ok))}


def measure_kernel(scenario, law: str, runs: int, repeats: int, threads: int | None, spread: float) -> dict:
    """Median wall and CPU time of ``run_cases`` on one prepared batch (``RandomSpec.for_scenario`` with this
    parameter spread, seed 1), the runs' scenario-steps and divergence rate."""
    var = variations(scenario, runs, 1, RandomSpec.for_scenario(scenario, spread))
    cases = _prepare_all(scenario, scenario.controller(law), var)
    run_cases(cases[:4], threads)  # compile or load the loop
    out = {}

    def batch():
        out["result"] = run_cases(cases, threads)

    wall, cpu = timed(batch, repeats)
    result = out["result"]
    N = int(round(scenario.duration / scenario.sample_time))
    steps = scenario_steps(result, N, scenario.sample_time)
    return {"seconds": wall, "cpu_seconds": cpu, "steps": steps, "diverged": float(np.mean(~result.ok))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper_va")
    p.add_argument("--runs", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--laws", default="smc,afc", help="comma-separated controller names")
    p.add_argument("--kernel-only", action="store_true", help="time the kernel alone (run_cases)")
    p.add_argument("--threads", type=int, default=None, help="worker threads of run_cases (default: all cores)")
    p.add_argument("--parameter-spread", type=float, default=0.2, help="with --kernel-only: RandomSpec.for_scenario's "
                   "plant perturbation (0.2, the CLI's default, diverges about 20 %% of V-A runs; 0 none)")  # fmt: skip
    args = p.parse_args(argv)
    sc = registry.scenario(args.scenario)
    print(f"CPU: {cpu_model()}; scenario {sc.name}; {args.runs} runs; median of {args.repeats}\n")
    if args.kernel_only:
        print(f"parameter spread {args.parameter_spread}; threads {args.threads or 'all'}\n")
        print("| law | diverged | wall time | CPU time | scenario-steps | per second | per CPU-second |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        for law in [n.strip() for n in args.laws.split(",") if n.strip()]:
            r = measure_kernel(sc, law, args.runs, args.repeats, args.threads, args.parameter_spread)
            print(
                f"| {law} | {100 * r['diverged']:.1f} % | {r['seconds']:.3f} s | {r['cpu_seconds']:.3f} s | "
                f"{r['steps']:.4g} | {r['steps'] / r['seconds']:.3g} | {r['steps'] / r['cpu_seconds']:.3g} |"
            )
        return 0
    for law in [n.strip() for n in args.laws.split(",") if n.strip()]:
        r = measure(sc, law, args.runs, args.repeats)
        total = sum(r["phases"].values())
        print(f"{law} ({100 * r['diverged']:.1f} % of runs diverged)\n")
        print("| phase | median time | share |\n|---|---:|---:|")
        for name, secs in r["phases"].items():
            print(f"| {name} | {secs * 1e3:.1f} ms | {100 * secs / total:.1f} % |")
        print(f"| all phases | {total * 1e3:.1f} ms | 100 % |\n")
        k, e2e = r["steps"] / r["phases"]["kernel"], r["steps"] / r["run_montecarlo"]
        print(
            f"kernel alone {k:.3g} scenario-steps/s; run_montecarlo {e2e:.3g} ({100 * (k / e2e - 1):.0f} % slower); "
            f"all phases {r['steps'] / total:.3g}\n"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
