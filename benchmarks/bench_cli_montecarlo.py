"""`payloadctl montecarlo` end to end against the kernel alone, on the same runs (issue 14, point 1).

The command's own cost of ``N`` runs is the difference of two invocations, ``--runs N`` and ``--runs BASE``
(start-up, imports, loading the compiled loops and the summary cancel). The kernel's is the same difference: runs
``0 .. N - 1`` and ``0 .. BASE - 1`` of that seed are prepared here and run through ``run_cases`` alone (the
kernel, with its grouping and packing), one batch each. Both sides run the same runs in the same batches when ``N``
is at most the command's ``--chunk`` (2000); a batch's kernel call regroups its runs, so a batch of other runs or
another size would not cost the same per run. Median of the rounds, wall and CPU time (the command's CPU time
from ``getrusage`` of its child process). Rounds interleave the command and the kernel.

    python benchmarks/bench_cli_montecarlo.py --laws smc,afc --runs 2000,10000 --rounds 3
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import cpu_model, timed  # noqa: E402
from bench_batch_path import _prepare_all  # noqa: E402

from payloadctl import registry  # noqa: E402
from payloadctl.montecarlo import RandomSpec, variations  # noqa: E402
from payloadctl.simulation.batch import run_cases  # noqa: E402


def command(law: str, runs: int, seed: int, out: str) -> tuple[float, float]:
    """Wall and CPU time (s) of one ``payloadctl montecarlo`` process, without figures or progress bar."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "payloadctl", "montecarlo", "--controllers", law, "--runs", str(runs),
         "--seed", str(seed), "--out", out, "--no-figures", "--no-progress"],
        check=True, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper_va")
    p.add_argument("--laws", default="smc,afc")
    p.add_argument("--runs", default="2000", help="comma-separated run counts N")
    p.add_argument("--base", type=int, default=200, help="runs of the shorter invocation (200)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    sc = registry.scenario(args.scenario)
    laws = [x.strip() for x in args.laws.split(",") if x.strip()]
    sizes = [int(x) for x in args.runs.split(",")]
    spec = RandomSpec.for_scenario(sc)  # the command's default distributions (parameter spread 0.2)
    cases = {(law, n): _prepare_all(sc, sc.controller(law), variations(sc, n, args.seed, spec)) for law in laws
             for n in [args.base, *sizes]}  # fmt: skip
    rows: dict = {(law, n): {"cmd": [], "cmd_cpu": [], "kernel": [], "kernel_cpu": []} for law in laws for n in sizes}
    with tempfile.TemporaryDirectory() as tmp:
        for law in laws:  # compile or load every loop, and warm the file cache
            command(law, args.base, args.seed, str(Path(tmp) / "warm"))
            run_cases(cases[(law, sizes[0])][:64])  # the 32-lane loop
        for _ in range(args.rounds):
            for law in laws:
                short = command(law, args.base, args.seed, str(Path(tmp) / "short"))
                k_short = timed(lambda b=cases[(law, args.base)]: run_cases(b), 1)
                for n in sizes:
                    long_ = command(law, n, args.seed, str(Path(tmp) / "long"))
                    wall, cpu = timed(lambda b=cases[(law, n)]: run_cases(b), 1)
                    r = rows[(law, n)]
                    r["cmd"].append(long_[0] - short[0])
                    r["cmd_cpu"].append(long_[1] - short[1])
                    r["kernel"].append(wall - k_short[0])
                    r["kernel_cpu"].append(cpu - k_short[1])
    print(f"CPU: {cpu_model()}; scenario {sc.name}; seed {args.seed}; runs 0 .. N - 1 less runs 0 .. {args.base - 1};"
          f" median of {args.rounds} rounds\n")  # fmt: skip
    print("| law | N | command (wall) | kernel alone (wall) | command / kernel | command (CPU) | kernel (CPU) | "
          "command / kernel (CPU) |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for (law, n), r in rows.items():
        m = {k: statistics.median(v) for k, v in r.items()}
        print(
            f"| {law} | {n} | {m['cmd']:.2f} s | {m['kernel']:.2f} s | {m['cmd'] / m['kernel']:.3f} | "
            f"{m['cmd_cpu']:.2f} s | {m['kernel_cpu']:.2f} s | {m['cmd_cpu'] / m['kernel_cpu']:.3f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
