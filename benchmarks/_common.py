"""Helpers shared by the benchmark scripts: the CPU model and the scenario-steps a batch ran."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo ("unknown" elsewhere)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def scenario_steps(result, N: int, Ts: float) -> float:
    """Controller samples a batch ran: ``N`` per completed run, up to its divergence for the others."""
    done = np.where(result.ok, N, np.nan_to_num(result.diverged_at / Ts))
    return float(np.sum(done))


def timed(fn, repeats: int) -> tuple[float, float]:
    """Median wall time and median CPU time of this process (all threads) of ``repeats`` calls of ``fn``, s."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)
