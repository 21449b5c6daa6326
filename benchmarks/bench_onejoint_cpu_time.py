"""One-joint batch throughput in CPU time, one thread: scenario-steps per CPU-second of ``simulate_batch``.

For comparing two source trees of the one-joint loop on one machine in one sitting: run it alternately with
``PYTHONPATH`` pointing at each tree's ``src`` and its own ``NUMBA_CACHE_DIR``, a few rounds each, and compare the
medians. It uses only names every tree of the package has had.

Usage::

    PYTHONPATH=path/to/src NUMBA_CACHE_DIR=path/to/cache python benchmarks/bench_onejoint_cpu_time.py [repeats]

256 runs of the Delft arm (10 s at 1 kHz, payloads uniform in [0.35, 2] kg, set-points in [pi/3, 2 pi/3] rad,
seed 0) under the ``paper_va`` SMC and AFC; compilation is done before timing. Prints one JSON line: law ->
scenario-steps per CPU-second (median of ``repeats``, default 5).
"""

from __future__ import annotations

import json
import statistics
import sys
import time

import numpy as np

import payloadctl as pc
from payloadctl import scenarios
from payloadctl.simulation import simulate_batch


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    arm = pc.DelftArm()
    rng = np.random.default_rng(0)
    runs = 256
    payloads, setpoints = rng.uniform(0.35, 2.0, runs), rng.uniform(np.pi / 3, 2 * np.pi / 3, runs)
    variations = [{"payload": float(m), "setpoint": float(r)} for m, r in zip(payloads, setpoints, strict=True)]
    common = dict(duration=10.0, x0=[np.pi / 2, 0.0])
    out = {}
    for law in ("smc", "afc"):
        controller = scenarios.paper_va().controller(law)
        simulate_batch(arm, controller, variations[:32], threads=1, **common)  # compiles
        times = []
        for _ in range(repeats):
            t0 = time.process_time()
            simulate_batch(arm, controller, variations, threads=1, **common)
            times.append(time.process_time() - t0)
        out[law] = runs * 10_000 / statistics.median(times)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
