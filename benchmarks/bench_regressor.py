"""Throughput of the arm regressors (PUMA 560, 6 joints): evaluations of ``Y(q, dq, ddq)`` per second.

(a) ``arm_payload_regressor_lanes`` (n x 10) and ``arm_regressor_lanes`` (n x 60) over ``S`` random states in
    groups of ``--lanes`` lanes, one thread, inside one compiled driver (the way an arm law calls them).
(b) The same kernels one state at a time (one lane per call, from the compiled driver).
(c) Pinocchio's ``computeJointTorqueRegressor`` (the full n x 60 regressor; it has no payload-only one) called
    from Python on the same states, one call per state; and ``SerialArm.payload_regressor`` called from Python.

Usage::

    python benchmarks/bench_regressor.py [--repeats 5] [--states 65536] [--lanes 16] [--json PATH]

Every figure is evaluations per second from the median of ``--repeats`` runs on one thread, of wall time and of
this process's CPU time (less sensitive to other load on a shared machine); compilation is done before timing.
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources
from pathlib import Path

import numba
import numpy as np

from payloadctl import _io, arms
from payloadctl._jit import jit_exact_loop
from payloadctl.arms import regressor as reg
from payloadctl.arms._regressor import arm_payload_regressor_lanes, arm_regressor_lanes, regressor_scratch_size

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpu_model, timed  # noqa: E402


@jit_exact_loop
def _drive(params, targets, x, ddq, out, scratch, groups, L, n, full):
    """Every group of ``L`` lanes in turn (``x`` (groups, 2 n L), ``ddq`` (groups, n L), ``out`` one group's)."""
    acc = 0.0
    for g in range(groups):
        if full:
            arm_regressor_lanes(params, targets, x[g], ddq[g], out, scratch, 0, L, L, n)
        else:
            arm_payload_regressor_lanes(params, targets, x[g], ddq[g], out, scratch, 0, L, L, n)
        acc += out[0]
    return acc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--states", type=int, default=65536)
    ap.add_argument("--lanes", type=int, default=16)
    ap.add_argument("--pinocchio-states", type=int, default=20000)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    numba.set_num_threads(1)
    arm = arms.puma560()
    n, rng = arm.dof, np.random.default_rng(0)
    params, targets = arm.parameters(), reg.regressor_targets(arm)
    rows: dict[str, tuple[float, float]] = {}  # evaluations per second of wall time, of CPU time
    for lanes in (a.lanes, 1):
        groups = a.states // lanes
        x = rng.uniform(-3, 3, (groups, 2 * n * lanes))
        ddq = rng.uniform(-5, 5, (groups, n * lanes))
        scratch = np.empty(regressor_scratch_size(n) * lanes)
        for full, cols in ((False, 10), (True, 10 * n)):
            out = np.empty(n * cols * lanes)
            _drive(params, targets, x, ddq, out, scratch, groups, lanes, n, full)  # compile
            wall, cpu = timed(lambda: _drive(params, targets, x, ddq, out, scratch, groups, lanes, n, full), a.repeats)  # noqa: B023
            rows[f"{'full' if full else 'payload'} regressor, {lanes} lane(s) per call"] = (
                groups * lanes / wall,
                groups * lanes / cpu,
            )
    import pinocchio as pin

    with resources.as_file(arms.model_path("puma560")) as path:
        model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    count = a.pinocchio_states
    qs, dqs, ddqs = (rng.uniform(-3, 3, (count, n)) for _ in range(3))

    def pinocchio_loop():
        for t in range(count):
            pin.computeJointTorqueRegressor(model, data, qs[t], dqs[t], ddqs[t])

    def python_loop():
        for t in range(count // 10):
            arm.payload_regressor(qs[t], dqs[t], ddqs[t])

    wall, cpu = timed(pinocchio_loop, a.repeats)
    rows["Pinocchio computeJointTorqueRegressor from Python, per call"] = (count / wall, count / cpu)
    python_loop()
    wall, cpu = timed(python_loop, a.repeats)
    rows["SerialArm.payload_regressor from Python, per call"] = ((count // 10) / wall, (count // 10) / cpu)
    print(f"CPU: {cpu_model()}; PUMA 560 (6 joints), one thread, median of {a.repeats}")
    print(f"  {'':62s} {'per wall s':>14s} {'per CPU s':>14s}")
    for k, (wall, cpu) in rows.items():
        print(f"  {k:62s} {wall:14,.0f} {cpu:14,.0f}")
    if a.json:
        _io.write_json(a.json, {"cpu": cpu_model(), "evaluations_per_s": rows, "repeats": a.repeats})


if __name__ == "__main__":
    main()
