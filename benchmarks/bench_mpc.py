"""Model predictive control: the time per decision, and the wall time of a 500-run V-A league entry.

Per decision: the QPs of the decisions of one V-A run (the law's default, recorded states, reference, held inputs
and payload estimates every 20 ms; the reference derivatives by differences of the recorded y_r) are built and
solved by the law's own ``_mpc_qp.decide`` (linearise, discretise, condense in numba, then one object-mode call to
DAQP for every lane that decides), in calls of 16 lanes and of 1 lane; reported the median time per decision. Also
DAQP's own ``solve`` per QP from Python (the same QPs), and the setup and solve time DAQP reports.

League: ``payloadctl compare --scenario paper_va --controllers mpc --runs 500 --seed 2`` (``--no-figures``, a
temporary ``--out``) in a subprocess, its wall time, after a warm-up compare of 4 runs (compilation).

Usage::

    python benchmarks/bench_mpc.py [--runs 500] [--no-league]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from _common import cpu_model

from payloadctl import scenarios, simulate
from payloadctl.controllers import _mpc_qp as qp
from payloadctl.controllers._base import model_rows


def decision_inputs(sc):
    """(cp, xs, refs, held, payloads, models) of every decision of the law's default on ``sc``, one run."""
    c = sc.controller("mpc")
    r = simulate(sc.plant, c, record_weights=True, **sc.simulation_kwargs())
    Ts = sc.sample_time
    hold = int(round(c.decision_interval / Ts))
    d1 = np.gradient(r.y_ref, Ts)
    d2 = np.gradient(d1, Ts)
    ks = np.arange(hold, len(r.t) - 1, hold)
    xs = r.x[ks]
    refs = np.stack([r.y_ref[ks], d1[ks], d2[ks]], axis=1)
    held = r.u[ks - 1]
    payloads = r.weights[ks, 0]
    models = np.array([model_rows(c.model, x, m) for x, m in zip(xs, payloads, strict=True)])
    return c.parameters(), xs, refs, held, payloads, models


def lanes(a: np.ndarray) -> np.ndarray:
    """Rows (L, R) of per-lane values as the loop's lane-flat array (row j of lane l at j * L + l)."""
    return np.ascontiguousarray(a.T).reshape(-1)


def time_decide(cp, xs, refs, held, payloads, models, L: int, repeats: int = 3) -> float:
    """Median time per decision, s, of ``decide`` on L lanes at a time (every lane deciding)."""
    n = xs.shape[1]
    per = []
    cpl = np.repeat(cp, L)
    work = np.zeros(2 * L)
    for _ in range(repeats):
        for i in range(0, len(xs) - L + 1, L):
            sl = slice(i, i + L)
            cs = lanes(np.stack([payloads[sl], np.zeros(L), held[sl], np.ones(L)], axis=1))
            xm, ref, model = lanes(xs[sl]), lanes(refs[sl]), lanes(models[sl])
            t0 = time.perf_counter()
            qp.decide(cpl, cs, xm, ref, model, work, 1, L, n)
            per.append((time.perf_counter() - t0) / L)
    return statistics.median(per)


def time_daqp(cp, xs, refs, held, payloads, models) -> tuple[float, float]:
    """Median time of ``daqp.solve`` per QP from Python, and of the setup and solve time DAQP reports, s."""
    import daqp

    n = xs.shape[1]
    E = 4 + 2 * n
    N = int(cp[E + qp.HORIZON])
    delta = cp[E + qp.DELTA]
    kind = int(cp[E + qp.MODEL_KIND])
    p = cp[E + qp.MODEL0 : E + qp.MODEL0 + qp.MODEL_PARAMETERS].copy()
    q = np.array([cp[E + qp.Q_ERROR], cp[E + qp.Q_VELOCITY]])
    Ad, Bd, cd = np.empty((n, n)), np.empty(n), np.empty(n)
    H, h = np.empty((N, N)), np.empty(N)
    upper, lower = np.full(N, cp[E + qp.U_MAX]), np.full(N, cp[E + qp.U_MIN])
    sense = np.zeros(N, dtype=np.intc)
    A = np.zeros((0, N))
    wall, own = [], []
    for x, ref, u_h, m, rows in zip(xs, refs, held, payloads, models, strict=True):
        f0, g0 = rows[0], rows[1]
        qp.discretise(kind, p, x, m, u_h, f0, g0, delta, Ad, Bd, cd)
        qp.condense(Ad, Bd, cd, x, ref, N, delta, q, cp[E + qp.R_RATE], u_h, True, H, h)
        t0 = time.perf_counter()
        _, _, _, info = daqp.solve(H, h, A, upper, lower, sense)
        wall.append(time.perf_counter() - t0)
        own.append(info["setup_time"] + info["solve_time"])
    return statistics.median(wall), statistics.median(own)


def league(runs: int) -> float:
    """Wall time, s, of the compare command for mpc on V-A (after a 4-run warm-up)."""
    with tempfile.TemporaryDirectory() as tmp:
        base = [sys.executable, "-m", "payloadctl", "compare", "--scenario", "paper_va", "--controllers", "mpc",
                "--seed", "2", "--no-figures"]  # fmt: skip
        subprocess.run([*base, "--runs", "4", "--out", f"{tmp}/warm"], check=True, capture_output=True)
        t0 = time.perf_counter()
        out = subprocess.run([*base, "--runs", str(runs), "--out", f"{tmp}/league"], check=True, capture_output=True,
                             text=True)  # fmt: skip
        wall = time.perf_counter() - t0
        print(out.stdout.strip())
    return wall


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=500)
    p.add_argument("--no-league", action="store_true", help="only the time per decision")
    args = p.parse_args(argv)
    print(f"CPU: {cpu_model()}; load average {os.getloadavg()[0]:.2f} (1 min) at the start")
    sc = scenarios.paper_va()
    data = decision_inputs(sc)
    c = sc.controller("mpc")
    print(f"V-A, the law's default: horizon {c.horizon}, decision interval {c.decision_interval} s; "
          f"{len(data[1])} decisions of one run")  # fmt: skip
    time_decide(*data, L=16, repeats=1)  # compile
    for L in (16, 1):
        t = time_decide(*data, L=L)
        print(f"decide, {L:2d} lanes per call: median {t * 1e6:.2f} us per decision (build + object mode + DAQP)")
    wall, own = time_daqp(*data)
    print(
        f"daqp.solve from Python: median {wall * 1e6:.2f} us per QP; DAQP's own setup + solve time {own * 1e6:.2f} us"
    )
    if not args.no_league:
        t = league(args.runs)
        print(f"league entry, {args.runs} runs: {t:.1f} s wall; load average {os.getloadavg()[0]:.2f} (1 min) after")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
