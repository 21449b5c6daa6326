"""Arm batch throughput per law in CPU time: 64 random cycles of ``two_link_payload`` (16 lanes, one thread),
scenario-steps per CPU-second, median of 3 after a compile.

Run: ``python benchmarks/bench_arm_laws_cpu_time.py``.
"""

import time

import numpy as np

from payloadctl.arms.control import run_arm_batch
from payloadctl.arms.scenarios import random_arm_scenarios

for law in ("adaptive_ct", "ct_oracle", "pid"):
    scen = random_arm_scenarios("two_link_payload", law, 64, seed=2)
    run_arm_batch(scen[:32], threads=1)  # compile
    steps = sum(s.samples for s in scen)
    cpu = []
    for _ in range(3):
        t = time.process_time()
        run_arm_batch(scen, threads=1)
        cpu.append(time.process_time() - t)
    print(law, f"{steps / np.median(cpu):.3g} scenario-steps per CPU-s (median of 3, 64 cycles, 16 lanes, one thread)")
