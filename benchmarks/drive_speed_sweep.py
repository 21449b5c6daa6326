"""How fast must the Delft arm's macro-actuator be for the paper's V-A task? One 100 s run of ``paper_va`` per law
and drive, macro-actuator only.

Usage::

    python benchmarks/drive_speed_sweep.py

Drives: the assumed ball-screw drive of ``paper_va_actuated`` (20 Hz position loop, 0.5 m/s, 47.7 m/s^2), then a
50 Hz position loop with 200 m/s^2 at stroke speeds of 1, 2 and 4 m/s. Prints, per drive and law, whether the run
completed (or when it lost the arm), its IAE (rad) and the total variation of the delivered preload u (m). The
runs are deterministic: the same numbers on every run of this script.
"""

from __future__ import annotations

import dataclasses
import math

import payloadctl as pc
from payloadctl import registry
from payloadctl.drives import ball_screw_drive


def main() -> None:
    base = registry.SCENARIOS["paper_va"]()
    drives = {"ball screw (assumed)": ball_screw_drive(base.plant)}
    for v in (1.0, 2.0, 4.0):
        drives[f"50 Hz, {v:g} m/s"] = pc.Actuator(bandwidth=2 * math.pi * 50, speed_limit=v, acceleration_limit=200.0)
    print("| drive | " + " | ".join(("ct_oracle", "smc", "afc", "pid")) + " |")
    print("|---|---|---|---|---|")
    for name, drive in drives.items():
        scen = dataclasses.replace(base, actuator=drive)
        cells = []
        for law in ("ct_oracle", "smc", "afc", "pid"):
            r = scen.simulate(law)
            m = r.metrics
            cells.append(f"IAE {m.iae:.3g}, TV {m.total_variation:.3g}" if r.ok else f"lost at {r.diverged_at:.1f} s")
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
