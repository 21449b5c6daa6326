"""Cost of the actuator and sensor blocks: one-joint batch throughput in CPU time, one thread, with and without.

Usage::

    python benchmarks/bench_blocks.py [--repeats 5] [--runs 256]

``--runs`` random ``paper_va`` scenarios of 10 s at 1 kHz (payloads and set-points from the scenario's Monte Carlo
ranges are not needed: a fixed payload and set-point per run, spread over the arm's range), under ``smc`` and
``afc``, five ways in one process: the loop as the paper runs it (no blocks: the same compiled loop, whose block
branches are skipped), a slew-rate limit, a lag, a position loop and that loop with a 1 ms sensor delay and
filtered-difference velocity, each fast enough that the runs complete (the share completed is printed: a lost run
would end early and flatter its figure). Compilation is done before timing; CPU time on one thread is less
disturbed by other load than wall time. Prints one JSON line: ``law/variant`` -> scenario-steps per CPU-second
(median of ``--repeats``), and the CPU model.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import payloadctl as pc
from payloadctl import scenarios
from payloadctl.simulation import simulate_batch


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return "unknown"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--runs", type=int, default=256)
    args = ap.parse_args()
    arm = pc.DelftArm()
    fast = pc.Actuator(bandwidth=2 * np.pi * 50, speed_limit=4.0, acceleration_limit=200.0)
    variants = {  # fast enough that every run completes: a lost run would stop early and flatter the figure
        "ideal": {},
        "slew": {"actuator": pc.Actuator(rate_limit=5.0)},
        "lag": {"actuator": pc.Actuator(time_constant=0.002)},
        "drive": {"actuator": fast},
        "drive+sensor": {"actuator": fast, "sensor": pc.Sensor(delay=0.001, velocity_cutoff=100.0)},
    }
    rng = np.random.default_rng(0)
    payloads, setpoints = rng.uniform(0.35, 2.0, args.runs), rng.uniform(np.pi / 3, 2 * np.pi / 3, args.runs)
    out: dict = {"cpu": _cpu()}
    for law in ("smc", "afc"):
        controller = scenarios.paper_va().controller(law)
        for name, blocks in variants.items():
            runs = [
                {"payload": float(m), "setpoint": float(r), **blocks} for m, r in zip(payloads, setpoints, strict=True)
            ]
            common = dict(duration=10.0, x0=[np.pi / 2, 0.0])
            simulate_batch(arm, controller, runs[:32], threads=1, **common)  # compiles
            times = []
            for _ in range(args.repeats):
                t0 = time.process_time()
                simulate_batch(arm, controller, runs, threads=1, **common)
                times.append(time.process_time() - t0)
            batch = simulate_batch(arm, controller, runs, threads=1, **common)
            out[f"{law}/{name}"] = args.runs * 10_000 / statistics.median(times)
            out[f"{law}/{name}/completed"] = float(np.mean(batch.ok))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
