"""Closed-loop arm throughput (the engine's arm loop), and one 10 s PUMA closed loop against Pinocchio in Python.

(a) Batches: ``--runs`` random pick-and-place cycles of ``two_link_payload`` (8 s) and ``six_joint_payload``
    (7 s) at 1 kHz through ``payloadctl.arms.control.run_arm_batch`` (end to end: scenario packing, the kernel on
    ``--threads`` threads, results), for the decentralised SMC and computed torque with the true payload. One
    scenario-step = one controller sample of one arm (the law on every joint, the structure, one RK4 step of the
    arm's dynamics, the tool's error). Reported: scenario-steps per second of wall time and per CPU-second.
(b) One 10 s run of ``six_joint_payload`` under computed torque with the true payload (10,000 samples):
    ``simulate_arm`` against the same closed loop stepped in Python: the prefilter by its exact transition matrix,
    ``tau = pinocchio.rnea(q, dq, v)`` at the true payload, the torque limits, and RK4 with ``pinocchio.aba`` for
    the dynamics, the payload switched at its sample instants. The final joint angles of the two are compared.

Usage::

    python benchmarks/bench_arm_loop.py [--repeats 5] [--runs 256] [--threads 2] [--json benchmarks/arm_loop.json]

Medians of ``--repeats`` runs ((b): of as many interleaved pairs); compilation is done before timing.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.linalg import expm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import cpu_model, timed  # noqa: E402

from payloadctl import arms  # noqa: E402
from payloadctl.arms.control import run_arm_batch, simulate_arm  # noqa: E402
from payloadctl.arms.scenarios import arm_scenario, random_arm_scenarios  # noqa: E402


def batch(name: str, controller: str, runs: int, threads: int, repeats: int) -> dict:
    scen = random_arm_scenarios(name, controller, runs, seed=0)
    run_arm_batch(scen[:32], threads=threads)  # compile
    out = {}

    def go():
        out["r"], _ = run_arm_batch(scen, threads=threads)

    wall, cpu = timed(go, repeats)
    steps = float(np.sum(np.where(out["r"].ok, scen[0].samples, out["r"].last)))
    return {
        "scenario": name, "controller": controller, "runs": runs, "threads": threads, "samples": scen[0].samples,
        "completed": int(out["r"].ok.sum()), "seconds": wall, "cpu_seconds": cpu,
        "steps_per_second": steps / wall, "steps_per_cpu_second": steps / cpu,
    }  # fmt: skip


def _pinocchio_closed_loop(sc, model_of, steps):
    """The closed loop of ``sc`` (computed torque, true payload) in Python with Pinocchio."""
    import pinocchio as pin

    arm = sc.arm
    n, Ts, w = arm.dof, sc.sample_time, sc.prefilter_frequency
    kd, kp = sc.controller.joints[0].feedback
    E = expm(np.array([[0.0, 1.0], [-w * w, -2 * w]]) * Ts)
    z = np.zeros((n, 2))
    z[:, 0] = sc.x0[:n]
    x = np.array(sc.x0, float)
    lim = arm.torque_limit
    for k in range(steps):
        t = k * Ts
        r = np.array([s(t + 1e-12).item() for s in sc.setpoints])
        ref_dd = -(w * w) * (z[:, 0] - r) - 2 * w * z[:, 1]
        q, dq = x[:n], x[n:]
        model, data = model_of(sc.payload(t + 1e-12).item())
        v = ref_dd + kd * (z[:, 1] - dq) + kp * (z[:, 0] - q)
        tau = np.clip(pin.rnea(model, data, q, dq, v), -lim, lim)

        def f(y, model=model, data=data, tau=tau):
            return np.concatenate([y[n:], pin.aba(model, data, y[:n], y[n:], tau)])

        k1 = f(x)
        k2 = f(x + 0.5 * Ts * k1)
        k3 = f(x + 0.5 * Ts * k2)
        k4 = f(x + Ts * k3)
        x = x + (Ts / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        d = z - np.outer(r, [1.0, 0.0])
        z = np.outer(r, [1.0, 0.0]) + d @ E.T
    return x


def single_run(repeats: int) -> dict:
    import pinocchio as pin

    sc = dataclasses.replace(arm_scenario("six_joint_payload", "ct_oracle"), duration=10.0)
    steps = sc.samples
    with resources.as_file(arms.model_path("puma560")) as path:
        base = pin.buildModelFromUrdf(str(path))
    models = {}

    def model_of(m):
        if m not in models:
            model = pin.Model(base)
            model.inertias[sc.arm.dof] = model.inertias[sc.arm.dof] + pin.Inertia(
                m, sc.arm.tool_offset, np.zeros((3, 3))
            )
            models[m] = (model, model.createData())
        return models[m]

    simulate_arm(sc)  # compile
    result = {}

    def ours():
        result["ours"] = simulate_arm(sc).q[-1]

    def theirs():
        result["pinocchio"] = _pinocchio_closed_loop(sc, model_of, steps)[: sc.arm.dof]

    pairs = [timed(ours, 1) + timed(theirs, 1) for _ in range(repeats)]
    t_ours, c_ours, t_pin, c_pin = (statistics.median(p[j] for p in pairs) for j in range(4))
    return {
        "scenario": "six_joint_payload (10 s, ct_oracle)", "samples": steps, "pairs": repeats,
        "payloadctl_seconds": t_ours, "pinocchio_python_loop_seconds": t_pin, "speedup": t_pin / t_ours,
        "speedup_cpu": c_pin / c_ours,
        "final_angles_max_difference_rad": float(np.max(np.abs(result["ours"] - result["pinocchio"]))),
        "pinocchio_version": pin.__version__,
    }  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--runs", type=int, default=256)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=None, help="write the results to this file")
    args = ap.parse_args(argv)
    report = {"cpu": cpu_model(), "command": " ".join(["python", "benchmarks/bench_arm_loop.py", *sys.argv[1:]])}
    report["batch"] = [
        batch(name, c, args.runs if name == "two_link_payload" else max(args.runs // 4, 32), args.threads, args.repeats)
        for name in ("two_link_payload", "six_joint_payload")
        for c in ("smc", "ct_oracle")
    ]
    for b in report["batch"]:
        print(
            f"{b['scenario']:>17} {b['controller']:>9}: {b['runs']} runs x {b['samples']} samples, {b['threads']} "
            f"threads: {b['steps_per_second']:.3g} scenario-steps/s ({b['steps_per_cpu_second']:.3g} per CPU-s), "
            f"{b['completed']} completed"
        )
    s = report["single"] = single_run(args.repeats)
    print(
        f"one {s['scenario']} run: payloadctl {1e3 * s['payloadctl_seconds']:.1f} ms, Pinocchio in Python "
        f"{s['pinocchio_python_loop_seconds']:.2f} s: {s['speedup']:.0f}x (CPU {s['speedup_cpu']:.0f}x); final "
        f"angles differ by {s['final_angles_max_difference_rad']:.2g} rad"
    )
    print(f"CPU: {report['cpu']}")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
