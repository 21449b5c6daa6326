"""Accuracy of payload identification on the shipped arms (simulated: exact inverse dynamics plus torque noise).

(a) Batch: for the 2-link arm and the PUMA 560, a 10 s optimised excitation at 1 kHz, a 2 kg box (centre of mass
    (0.02, 0.01, 0.03) m from the tool point, a 0.1 m cube's inertia), relative torque noise ``--noise``; the
    mass error (%) and the largest centre-of-mass error (mm, over the identified components) of least squares,
    weighted least squares and the consistent estimate, over ``--seeds`` seeds (the worst is reported).
(b) Online on the 2-link arm: 1 kg, then at t = 5 s a 3 kg (and a 1.3 kg) box; the detection delay and the time
    until the mass estimate stays within 5 % of the new mass.

Usage::

    python benchmarks/bench_identification.py [--noise 0.01] [--seeds 5] [--json PATH]
"""

from __future__ import annotations

import argparse

import numpy as np

from payloadctl import _io, arms
from payloadctl import identification as idf

COM, SIDE, MASS = (0.02, 0.01, 0.03), 0.1, 2.0


def batch(noise: float, seeds: int) -> dict:
    out = {}
    for name, arm in (("planar_2link", arms.planar_2link()), ("puma560", arms.puma560())):
        worst: dict[str, list[float]] = {}
        for seed in range(seeds):
            run = idf.identify_tool_load(arm, MASS, COM, np.eye(3) * MASS * SIDE**2 / 6, noise=noise, seed=seed)
            for method in run.estimates:
                m, c = run.errors(method)
                w = worst.setdefault(method, [0.0, 0.0])
                w[0], w[1] = max(w[0], float(100 * m)), max(w[1], float(1e3 * c))
            cond = run.design.condition
        out[name] = {"worst mass error %, com error mm": worst, "condition number (last seed)": cond}
    return out


def online(noise: float) -> dict:
    arm = arms.planar_2link()
    design = idf.design_excitation(arm, maxiter=30, samples=100)
    first, _ = idf.tool_load(arm, 1.0, (0.02, 0.0, 0.01), name="a")
    out = {}
    for new in (3.0, 1.3):
        second, _ = idf.tool_load(arm, new, (0.04, 0.0, -0.02), np.diag([0.003, 0.004, 0.003]), name="b")
        log = idf.simulate_log(arm, design.trajectory, [(0.0, first), (5.0, second)], noise=noise, seed=2)
        y = arm.payload_regressor(log.q, log.dq, log.ddq)
        r = idf.online_estimate(y, idf.payload_torque(arm, log.q, log.dq, log.ddq, log.tau), log.sigma)
        step = int(np.searchsorted(log.t, 5.0))
        later = [int(k) for k in r.detections if k >= step]
        off = np.flatnonzero(np.abs(r.parameters[step:, 0] - new) > 0.05 * new)
        false_alarms = [float(log.t[k]) for k in r.detections if 0.5 < log.t[k] < 5.0]
        out[f"1 kg -> {new} kg"] = {
            "detection delay s": (later[0] - step + 1) / 1000.0 if later else None,
            "within 5 % after s": (int(off[-1]) + 1) / 1000.0 if off.size else 0.001,
            "false alarms": false_alarms,
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    result = {"noise": a.noise, "batch": batch(a.noise, a.seeds), "online": online(a.noise)}
    for name, row in result["batch"].items():
        print(name, row)
    for name, row in result["online"].items():
        print(name, row)
    if a.json:
        _io.write_json(a.json, result)


if __name__ == "__main__":
    main()
