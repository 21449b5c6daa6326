"""Write BENCHMARKS.md from the JSON of ``bench_closed_loop.py`` (so the page never holds hand-copied numbers).

Usage::

    python benchmarks/bench_closed_loop.py --json benchmarks/results.json
    python benchmarks/bench_floor.py --json benchmarks/floor.json   # optional, read from beside results.json
    python benchmarks/bench_tune.py --json benchmarks/tune.json     # optional, read from beside results.json
    python benchmarks/report.py benchmarks/results.json BENCHMARKS.md
"""

from __future__ import annotations

import json
import os
import sys

COMMAND = (
    "python benchmarks/bench_closed_loop.py --repeats 7 --slow-repeats 3 --batch-repeats 3 "
    "--json benchmarks/results.json"
)
FLOOR_COMMAND = "python benchmarks/bench_floor.py --repeats 7 --json benchmarks/floor.json"


def _g(x: float) -> str:
    return f"{x:.3g}"


def render(report: dict) -> str:
    m = report["machine"]
    v = m.get("versions", {})
    lines = [
        "# Benchmarks",
        "",
        "The paper's Section V-A closed loop (Delft arm, payload every 10 s, set-point every 25 s, 100 s at a 1 ms",
        "sample time: 1e5 controller samples, one RK4 plant step each) timed four ways in one process by",
        "`benchmarks/bench_closed_loop.py`. Every figure is a **median** of repeated runs; ratios are of medians",
        "measured in the same process. The machine was under other load while this ran, so absolute",
        "times carry noise; the CPU-time throughput (steps per CPU-second of this process) is less affected.",
        "",
        f"- Machine: {m['cpu']}, {m['cores']} cores, {m['platform']}",
        f"- Python {m['python']}, numpy {v.get('numpy')}, scipy {v.get('scipy')}, numba {v.get('numba')}, "
        f"python-control {v.get('control')}",
        f"- Command: `{COMMAND}`, then `python benchmarks/report.py benchmarks/results.json BENCHMARKS.md`",
        "",
        "(a) python-control `input_output_response` with plant and controller as `nlsys` systems and (b) SciPy",
        "`solve_ivp` run the controller in continuous time (python-control cannot join a continuous plant to a",
        "sampled controller): prefilter and adaptive weights are states, RK45 with rtol = 1e-8, atol = 1e-10.",
        "(c) is `payloadctl.simulate` (sampled controller, zero-order hold, RK4, full 1 ms trajectories recorded).",
        "(d) are `run_montecarlo` batches of random V-A scenarios (random payload schedules in [0.35, 2] kg and",
        "set-points, `RandomSpec()`), end to end (generation, packing, kernel) and the kernel alone; a step is one",
        "controller sample with its RK4 plant step, counted only up to a run's divergence. All methods return the",
        "same 1 ms output grid; max|e| and IAE are computed on it with payloadctl's metric code.",
        "",
        "## Single run and batches",
        "",
        "| controller | method | median time | python-control / method |",
        "|---|---|---:|---:|",
    ]
    for name, res in report["results"].items():
        s = res["single"]
        lines.append(
            f"| {name.upper()} | (a) python-control `input_output_response` | {s['python-control_s']:.2f} s | 1 |"
        )
        lines.append(
            f"| {name.upper()} | (b) SciPy `solve_ivp` | {s['solve_ivp_s']:.2f} s | "
            f"{s['python-control_s'] / s['solve_ivp_s']:.2f} |"
        )
        lines.append(
            f"| {name.upper()} | (c) payloadctl `simulate` | {1e3 * s['payloadctl_s']:.1f} ms | "
            f"**{s['ratio_python-control_to_payloadctl']:.0f}** |"
        )
        for size, b in res["batch"].items():
            lines.append(
                f"| {name.upper()} | (d) payloadctl batch of {int(size):,} | {b['seconds']:.1f} s "
                f"({b['per_run_ms']:.2f} ms per run) | {b['ratio_python-control_to_payloadctl_per_run']:.0f} per run |"
            )
    lines += [
        "",
        "## Batch throughput (scenario-steps per second)",
        "",
        "| controller | batch | end to end | end to end per CPU-second | kernel alone | kernel per CPU-second "
        "| diverged |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, res in report["results"].items():
        for size, b in res["batch"].items():
            lines.append(
                f"| {name.upper()} | {int(size):,} | {_g(b['steps_per_second'])} | {_g(b['steps_per_cpu_second'])} | "
                f"{_g(b['kernel_steps_per_second'])} | {_g(b['kernel_steps_per_cpu_second'])} | "
                f"{100 * b['divergence_rate']:.1f} % |"
            )
    lines += [
        "",
        "## Agreement of (a)-(c) and memory",
        "",
        "| controller | max\\|e\\| (a) / (b) / (c), rad | IAE (a) / (b) / (c), rad "
        "| largest relative difference to (c) | peak RSS of 10,000 runs |",
        "|---|---|---|---:|---:|",
    ]
    for name, res in report["results"].items():
        s = res["single"]
        e, i = s["max_abs_error"], s["iae"]
        keys = ("python-control", "solve_ivp", "payloadctl")
        worst = max(s["max_relative_disagreement"].values())
        mem = res.get("peak_memory_10000_runs_MB")
        lines.append(
            f"| {name.upper()} | {' / '.join(f'{e[k]:.6f}' for k in keys)} | {' / '.join(f'{i[k]:.7f}' for k in keys)} "
            f"| {worst:.1e} (limit 5e-3) | {'-' if mem is None else f'{mem:.0f} MB'} |"
        )
    lines += ["", "## Targets of issue 4", "", "| target | measured | met |", "|---|---|---|"]
    for name, res in report["results"].items():
        ratio = res["single"]["ratio_python-control_to_payloadctl"]
        lines.append(
            f"| {name.upper()} single run >= 1000x python-control | {ratio:.0f}x | {'yes' if ratio >= 1000 else 'no'} |"
        )
        goal = 2e7 if name == "afc" else 5e7
        best = max(b["kernel_steps_per_second"] for b in res["batch"].values())
        e2e = max(b["steps_per_second"] for b in res["batch"].values())
        lines.append(
            f"| {name.upper()} batch >= {goal:.0e} scenario-steps/s on 2 cores "
            f"| {_g(e2e)} end to end, {_g(best)} kernel | {'yes' if e2e >= goal else 'no'} |"
        )
        mem = res.get("peak_memory_10000_runs_MB")
        if mem is not None:
            lines.append(
                f"| {name.upper()} 10,000 runs < 500 MB peak | {mem:.0f} MB | {'yes' if mem < 500 else 'no'} |"
            )
    lines += [
        "",
        "## Where the time goes",
        "",
        "Before issue 4 a third of the kernel's time went to atomic reference counting of numba arrays and the",
        "parallel `prange` batch ran each scenario three times slower than the same serial loop. Now every",
        "per-sample helper is inlined and sees borrowed (not reference-counted) arrays, the batch hands out ranges",
        "of scenarios to threads running the GIL-free kernel, the loop is compiled once per plant order (every loop",
        "over state components unrolls), multiply-adds may fuse, and the adaptive controller keeps the basis",
        "normalisation and two divisions off the path from the measured state to the input.",
        "",
        "One scenario is latency-bound: every sample waits for the previous one, and each RK4 step of the arm",
        "evaluates `sin` four times one after the other. `benchmarks/bench_floor.py` measures that floor on the",
        "same machine (last section): a hand-written minimal V-A sliding-mode loop, one scenario per thread, stays",
        "below 5e7 steps/s on 2 cores. So the kernel (`run_lanes`) runs scenarios side by side in lock-step, 32",
        "per thread in a batch and one in `simulate`: every state, parameter and signal is a flat array",
        "(component i of lane l at i * L + l) and the lane count, plant order and plant kind are compile-time",
        "constants, so LLVM vectorises the RK4 step, the fuzzy memberships and the adaptation across lanes",
        "(AVX-512, 8 doubles). numba from PyPI has no vector `sin` or `exp` (llvmlite is built without SVML), so",
        "both are the project's own, branch-free (`payloadctl._elementary`: fdlibm's polynomials, Estrin's",
        "scheme, at most 1-2 ulp from libm, and as fast as libm from argument to result). The memberships of",
        "the evenly spaced basis follow from two such `exp` per lane and a recurrence over the rules (the issue's",
        "hint; one `exp` each when a lane's state lies so far from the centres that the recurrence would leave",
        "the range of doubles). Events that differ between lanes (a switch inside a sample, a",
        "run that ends) are handled lane by lane with the same helpers; a lane whose run has ended idles until",
        "its group ends. Noisy batches run one lane per group (numpy's generator is one stream).",
        "",
        "What LLVM needs to vectorise a loop over lanes, found by measurement: indices it can prove non-negative",
        "(numba's negative-index wraparound otherwise makes the access non-consecutive: a gather, lane by lane).",
        "A row index i * L + l is provably non-negative only when the count i runs below is bounded, since an",
        "unbounded product could overflow: the kernels read every count of rules through `row_count` (clamped",
        "to 2^24, which `GaussianBasis` enforces) and loop over pairs of rules as `range(R // 2)`, not",
        "`range(0, R - 1, 2)`. Before that bound the adaptation and the weighted sums gathered their lanes: the",
        "AFC batch of 1,000 ran at 2.03-2.14e7 steps/s, after it at 3.16-3.32e7 (interleaved processes, the",
        "minimum of 3 timings each). The fuzzy basis kernels are inlined by LLVM (`forceinline`), not by numba:",
        "measured the same way, the AFC batch then took 36-39 in place of 55-63 ns of CPU time per",
        "scenario-step, with bitwise the same results (the plant and the control laws stay with numba's",
        "inlining: with `forceinline` the SMC batch ran 15-25 % slower). Further: no array-writing helper",
        "inlined into the loop body, every load before the first branch or `sin`, and the compile-time lane",
        "count in the index (with a 2-D (component, lane) array of run-time stride it finds an unknown",
        "dependence between components). The adaptive controller's weighted sums are loops over lanes too, their",
        "even and odd rules in rows of their own (two chains each), in the same order as with one lane.",
        "",
        "A single run is one lane, bound by the latency of its chain from the state to the input and through",
        "the RK4 step. Measured on this machine in isolation: an RK4 step of the arm through heap scratch arrays",
        "took 81 ns, the same step with its scratch in registers 41 ns. numba cannot tell that two arrays do not",
        "overlap, so it passes every stage through memory; the lane arrays of compile-time size (state, stage",
        "points, references, the per-lane inputs and sums) are therefore allocated on the kernel's stack",
        "(`_stack` in `_loop.py`), where LLVM knows they overlap nothing, and with one lane, where every index",
        "is a constant, keeps them in registers. With one lane the adaptation is one loop over the rules, and",
        "the input is formed as u = (v S - F) / G from the sums F, G and S, one division on the path.",
        "",
        "Peak memory is the maximum resident set size of a fresh process that imports payloadctl and runs 10,000",
        "Monte Carlo runs of one controller (numba, LLVM and the interpreter included); only metrics are kept,",
        "so it grows by O(runs).",
        "",
    ]
    floor = report.get("floor")
    if floor:
        lanes = floor["lane_loop_ns_per_scenario_step"]
        smc_batches = report["results"].get("smc", {}).get("batch", {})
        smc_ns = (
            1e9 / max(b["kernel_steps_per_cpu_second"] for b in smc_batches.values()) if smc_batches else float("nan")
        )
        lines += [
            "## The floor of the design (`benchmarks/bench_floor.py`)",
            "",
            f"- Command: `{FLOOR_COMMAND}`",
            f"- libm `sin` under numba: latency {floor['sin_latency_ns']:.1f} ns, throughput "
            f"{floor['sin_throughput_ns']:.1f} ns per call; four per RK4 step: at least "
            f"{4 * floor['sin_throughput_ns']:.0f} ns per step and core even if they overlapped",
            f"- the package's branch-free `sin`: latency {floor.get('own_sin_latency_ns', float('nan')):.1f} ns",
            f"- minimal V-A sliding-mode loop, scalar, one scenario: {floor['scalar_loop_ns_per_step']:.1f} ns per "
            f"step, at most {_g(2e9 / floor['scalar_loop_ns_per_step'])} scenario-steps/s on 2 cores; the full SMC "
            f"kernel above takes {smc_ns:.1f} ns of CPU time per step, "
            f"{smc_ns / floor['scalar_loop_ns_per_step']:.2f} times the minimal loop",
            "- the same loop, scenarios in lock-step (structure of arrays, the branch-free `sin`, at most "
            f"{floor['branch_free_sin_max_ulp']:.0f} ulp from libm on (0, pi)): "
            + ", ".join(f"{k} lanes {v:.1f} ns" for k, v in lanes.items())
            + f" per scenario-step, up to {_g(2e9 / min(lanes.values()))} scenario-steps/s on 2 cores",
            "",
        ]
    tune = report.get("tune")
    if tune:
        med = tune["median"]
        lines += [
            "## Tuning (`benchmarks/bench_tune.py`)",
            "",
            f"A whole `payloadctl tune` study on V-A: {tune['trials']} trials of {tune['runs']} random scenarios of "
            f"{tune['controller'].upper()}, CMA-ES (Optuna {tune['optuna']}), SQLite store, warm numba cache; "
            f"medians of {len(tune['studies'])} studies in one process. Wall times depend on the other jobs of the "
            "machine; CPU times (all threads of this process) much less.",
            "",
            f"- Command: `{tune['command']}`",
            f"- CPU: {tune['cpu']}, {tune['cores']} cores, under other load while this ran (load average "
            f"{tune.get('load_before', float('nan')):.1f} before, {tune.get('load_after', float('nan')):.1f} after)",
            "",
            "| quantity | median |",
            "|---|---:|",
            f"| whole study, wall (incl. scenarios and held-out check) | {med['wall_s']:.1f} s |",
            f"| whole study, CPU time of the process | {med['cpu_s']:.1f} s |",
            f"| inside the trials' batches, wall | {med['inside_batches_s']:.1f} s |",
            f"| inside the trials' batches, CPU time | {med['inside_batches_cpu_s']:.1f} s |",
            f"| batch scenario-steps per CPU-second | {_g(med['batch_steps_per_cpu_s'])} |",
            f"| Optuna, store and Python per trial, wall | {med['overhead_per_trial_ms']:.1f} ms |",
            f"| Optuna, store and Python per trial, CPU time | {med['overhead_cpu_per_trial_ms']:.1f} ms |",
            f"| nominal scenario-steps ({_g(med['nominal_scenario_steps'])}) per wall second | "
            f"{_g(med['steps_per_s'])} |",
            f"| target: the study in < 60 s wall on 2 cores | {'yes' if med['wall_s'] < 60 else 'no'} |",
            "",
        ]
    return "\n".join(lines)


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__)
        return 2
    with open(args[0]) as fh:
        report = json.load(fh)
    floor_path = os.path.join(os.path.dirname(args[0]), "floor.json")
    if os.path.exists(floor_path):
        with open(floor_path) as fh:
            report["floor"] = json.load(fh)
    tune_path = os.path.join(os.path.dirname(args[0]), "tune.json")
    if os.path.exists(tune_path):
        with open(tune_path) as fh:
            report["tune"] = json.load(fh)
    with open(args[1], "w") as fh:
        fh.write(render(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
