"""Helpers shared by the benchmark scripts: the CPU model and the scenario-steps a batch ran."""

from __future__ import annotations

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
