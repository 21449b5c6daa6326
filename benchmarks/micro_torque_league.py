"""The micro-actuator's torque over a league's random scenarios: RMS and peak of the applied tau per two-input law.

``payloadctl compare`` ranks by the metrics of u; the micro torque's effort is in each two-input law's final state
(``Dual.torque_effort``: ``int tau^2 dt`` and ``max |tau|``). This runs the same variations as
``payloadctl compare --scenario SCENARIO --runs RUNS --seed SEED`` (``RandomSpec.for_scenario``, common random
numbers) for every :class:`~payloadctl.controllers.Dual` controller of the scenario and prints, per law, the runs
completed, the median RMS torque ``sqrt(int tau^2 dt / T)`` over the completed runs and the largest peak.

Usage::

    PYTHONPATH=src python benchmarks/micro_torque_league.py [--scenario paper_va_dual] [--runs 100] [--seed 2]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from payloadctl import registry
from payloadctl.controllers import Dual
from payloadctl.montecarlo import RandomSpec, variations
from payloadctl.montecarlo.generate import run_variations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_va_dual")
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--seed", type=int, default=2)
    args = parser.parse_args()
    scenario = registry.scenario(args.scenario)
    runs = variations(scenario, args.runs, args.seed, RandomSpec.for_scenario(scenario))
    out = {}
    for name, controller in scenario.controllers:
        if not isinstance(controller, Dual):
            continue
        batch = run_variations(scenario, name, runs)
        effort = np.array([controller.torque_effort(s) for s in batch.final_states])
        ok = batch.ok
        rms = np.sqrt(effort[ok, 0] / scenario.duration)
        out[name] = {
            "completed": int(ok.sum()),
            "median_rms_torque_Nm": float(np.median(rms)) if ok.any() else None,
            "max_peak_torque_Nm": float(effort[ok, 1].max()) if ok.any() else None,
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
