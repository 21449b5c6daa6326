"""Throughput of the serial-arm forward dynamics + RK4 over lanes, and one 10 s run against Pinocchio.

(a) Batches: ``S`` scenarios of one shipped arm (random states and payloads, zero torque), in groups of
    ``--lanes`` lanes, run by ``--threads`` threads (``arm_run_lanes`` releases the GIL, as the batches of
    ``simulation/batch.py``), ``--steps`` RK4 steps of 1 ms each. One scenario-step = one RK4 step (four forward
    dynamics evaluations) of one scenario. Reported: scenario-steps per second of wall time and per CPU-second
    of this process (all threads; less sensitive to other load on a shared machine).
(b) One 10 s run of the PUMA 560 at 1 kHz (10,000 RK4 steps, zero motor torque, 1 kg payload, from a fixed
    pose, with joint friction ``DAMPING``): ``arm_run_lanes`` with one lane against the same RK4 loop stepped in
    Python with ``pinocchio.aba`` for the dynamics; the final states are compared. The friction makes the arm
    settle: without it the free PUMA is chaotic (the two runs, equal to 4e-14 after 1 s, part after 5 s, as any
    two integrations differing in the last bit would).

Usage::

    python benchmarks/bench_arms.py [--repeats 7] [--scenarios 8192] [--steps 1000] [--json benchmarks/arms.json]

Every figure is a median of ``--repeats`` runs (for (b), of as many interleaved pairs); compilation is done
before timing.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from pathlib import Path

import numpy as np

from payloadctl import _io, arms

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import timed  # noqa: E402

H = 1e-3
DAMPING = (2.0, 2.0, 1.0, 0.05, 0.05, 0.005)
"""Joint friction of run (b), N m s/rad: time constants of 0.1 to 8 ms at 1 kg, all stable for RK4 at 1 ms."""


def _groups(arm, scenarios, lanes, seed=0):
    """Per group of ``lanes`` scenarios: state (2 n L,), torque (n L,), payload (L,), scratch."""
    rng = np.random.default_rng(seed)
    n = arm.dof
    out = []
    for _ in range(scenarios // lanes):
        x = np.concatenate([rng.uniform(-1.5, 1.5, (n, lanes)), rng.uniform(-0.5, 0.5, (n, lanes))]).reshape(-1)
        tau = np.zeros(n * lanes)  # free motion: a constant torque spins the PUMA's light wrist up without bound
        m = rng.uniform(0.0, 2.0, lanes)
        out.append((x, tau, m, np.empty(arms.rk4_scratch_size(n) * lanes)))
    return out


def batch_throughput(name, scenarios, lanes, threads, steps, repeats):
    arm = arms.ARM_MODELS[name]()
    n, p = arm.dof, arm.parameters()
    groups = _groups(arm, scenarios, lanes)
    lt, jt = arms.token(lanes), arms.token(n)
    arms.arm_run_lanes(p, *groups[0][:3], H, 1, groups[0][3], lt, jt)  # compile

    def one(g):
        x, tau, m, sc = g
        arms.arm_run_lanes(p, x, tau, m, H, steps, sc, lt, jt)

    with ThreadPoolExecutor(max_workers=threads) as pool:
        wall, cpu = timed(lambda: list(pool.map(one, groups)), repeats)
    finite = all(np.all(np.isfinite(g[0])) for g in groups)
    total = len(groups) * lanes * steps
    return {
        "model": name,
        "joints": n,
        "scenarios": len(groups) * lanes,
        "lanes": lanes,
        "threads": threads,
        "steps": steps,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "steps_per_second": total / wall,
        "steps_per_cpu_second": total / cpu,
        "finite": finite,
    }


def _pinocchio_loop(model, data, x0, steps, damping):
    """RK4 at 1 ms with ``pinocchio.aba`` for the dynamics, zero motor torque, friction, stepped in Python."""
    import pinocchio as pin

    n = model.nv
    x = x0.copy()

    def f(z):
        return np.concatenate([z[n:], pin.aba(model, data, z[:n], z[n:], -damping * z[n:])])

    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * H * k1)
        k3 = f(x + 0.5 * H * k2)
        k4 = f(x + H * k3)
        x = x + (H / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def single_run(repeats):
    import pinocchio as pin

    arm = dataclasses.replace(arms.puma560(), damping=DAMPING)
    n, p, payload, steps = arm.dof, arm.parameters(), 1.0, 10_000
    x0 = np.array([0.3, -0.6, 1.2, 0.4, -0.8, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sc, tau, m = np.empty(arms.rk4_scratch_size(n)), np.zeros(n), np.array([payload])
    lt, jt = arms.token(1), arms.token(n)
    arms.arm_run_lanes(p, x0.copy(), tau, m, H, 1, sc, lt, jt)  # compile
    result = {}

    def ours():
        x = x0.copy()
        arms.arm_run_lanes(p, x, tau, m, H, steps, sc, lt, jt)
        result["ours"] = x

    with resources.as_file(arms.model_path("puma560")) as path:
        model = pin.buildModelFromUrdf(str(path))
    model.inertias[n] = model.inertias[n] + pin.Inertia(payload, arm.tool_offset, np.zeros((3, 3)))
    data = model.createData()

    def theirs():
        result["pinocchio"] = _pinocchio_loop(model, data, x0, steps, arm.damping)

    pairs = []  # interleaved, so that a change of the machine's load falls on both
    for _ in range(repeats):
        pairs.append(timed(ours, 1) + timed(theirs, 1))
    t_ours, c_ours, t_pin, c_pin = (statistics.median(p[j] for p in pairs) for j in range(4))
    diff = float(np.max(np.abs(result["ours"] - result["pinocchio"])) / np.max(np.abs(result["pinocchio"])))
    return {
        "model": "puma560",
        "steps": steps,
        "pairs": repeats,
        "payloadctl_seconds": t_ours,
        "pinocchio_python_loop_seconds": t_pin,
        "speedup": t_pin / t_ours,
        "payloadctl_cpu_seconds": c_ours,
        "pinocchio_python_loop_cpu_seconds": c_pin,
        "speedup_cpu": c_pin / c_ours,
        "speedup_per_pair_median": statistics.median(p[2] / p[0] for p in pairs),
        "final_state_relative_difference": diff,
        "damping": list(DAMPING),
        "pinocchio_version": pin.__version__,
    }


def _machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next(ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import numba

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "numba": numba.__version__,
        "platform": platform.platform(),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--scenarios", type=int, default=8192)
    ap.add_argument("--lanes", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--json", default=None, help="write the results to this file")
    args = ap.parse_args(argv)
    report = {"machine": _machine(), "command": " ".join(["python", "benchmarks/bench_arms.py", *sys.argv[1:]])}
    report["batch"] = [
        batch_throughput(name, args.scenarios, args.lanes, args.threads, args.steps, args.repeats)
        for name in ("planar-2link", "puma560")
    ]
    for b in report["batch"]:
        if not b["finite"]:
            print(f"warning: {b['model']}: some states are not finite at the end; the figure is not valid")
        print(
            f"{b['model']:>13}: {b['scenarios']} scenarios x {b['steps']} steps, {b['lanes']} lanes x "
            f"{b['threads']} threads: {b['steps_per_second']:.3g} scenario-steps/s "
            f"({b['steps_per_cpu_second']:.3g} per CPU-second), median {b['wall_seconds']:.3f} s"
        )
    s = single_run(args.repeats)
    report["single"] = s
    print(
        f"PUMA 560, one 10 s run at 1 kHz: payloadctl {s['payloadctl_seconds'] * 1e3:.1f} ms, Python loop over "
        f"pinocchio.aba {s['pinocchio_python_loop_seconds']:.2f} s: {s['speedup']:.1f}x (CPU time "
        f"{s['speedup_cpu']:.1f}x, median of the {s['pairs']} interleaved pairs {s['speedup_per_pair_median']:.1f}x); "
        f"final states agree to {s['final_state_relative_difference']:.1e}"
    )
    if args.json:
        _io.write_json(args.json, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
