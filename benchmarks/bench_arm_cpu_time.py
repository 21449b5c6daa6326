"""Arm-loop throughput in CPU time, one thread: scenario-steps per CPU-second of ``run_arm_batch``.

For comparing two source trees of the arm loop on one machine in one sitting (CPU time on one thread is less
disturbed by other load than wall time): run it alternately with ``PYTHONPATH`` pointing at each tree's ``src``
and its own ``NUMBA_CACHE_DIR``, a few rounds each, and compare the medians.

Usage::

    PYTHONPATH=path/to/src NUMBA_CACHE_DIR=/tmp/cache python benchmarks/bench_arm_cpu_time.py [--repeats 5]

64 random cycles of ``two_link_payload`` (8 s at 1 kHz) under ``smc`` and ``afc``, 32 of ``six_joint_payload``
(7 s) under ``ct_oracle``, the 16-lane loop, error bounds off (every cycle runs to its end); compilation is done
before timing. Prints one JSON line: law -> scenario-steps per CPU-second (median of ``--repeats``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import time

from payloadctl.arms.control import run_arm_batch
from payloadctl.arms.scenarios import random_arm_scenarios


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    out = {}
    for name, law, runs in [("two_link_payload", "smc", 64), ("two_link_payload", "afc", 64),
                            ("six_joint_payload", "ct_oracle", 32)]:  # fmt: skip
        unbounded = {"max_error": math.inf}
        scen = random_arm_scenarios(name, law, runs, seed=0)
        if hasattr(scen[0], "max_tool_error"):
            unbounded["max_tool_error"] = math.inf
        scen = [dataclasses.replace(s, **unbounded) for s in scen]
        run_arm_batch(scen[:32], threads=1)  # compiles the 16-lane loop
        times = []
        for _ in range(args.repeats):
            t0 = time.process_time()
            run_arm_batch(scen, threads=1)
            times.append(time.process_time() - t0)
        out[f"{name}/{law}"] = runs * scen[0].samples / statistics.median(times)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
