"""What bounds the closed loop's speed: libm's sin, a minimal scalar RK4 loop, and the same loop SIMD across runs.

The batch targets of issue 4 (5e7 scenario-steps/s for sliding mode, 2e7 for the adaptive fuzzy controller, on
2 cores) ask for 40 ns and 100 ns per step and core. One step of the Delft arm (eq. 2) with RK4 evaluates sin
four times, one after the other. This script measures, in one process:

1. ``math.sin`` under numba (glibc's): latency (each call waits for the previous) and throughput (independent
   calls);
2. the smallest loop that still is paper V-A with sliding mode (eq. 2, boundary-layer SMC, RK4, a running
   sum of |e|), hand-written for n = 2, run scalar, one scenario: the floor of a one-scenario-per-thread
   design;
3. the same loop over ``lanes`` scenarios in lock-step, structure of arrays, with the package's branch-free
   ``sin`` (``payloadctl._elementary``) so that LLVM vectorises across scenarios; and the accuracy and latency of
   that ``sin``.

It measures the headroom of the design behind the lane kernel (``run_lanes``), recorded in BENCHMARKS.md.
Usage::

    python benchmarks/bench_floor.py [--repeats 7] [--json benchmarks/floor.json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numba
import numpy as np

from payloadctl import _elementary

branch_free_sin = _elementary.sin  # the package's own (fdlibm's polynomials, selects in place of branches)


@numba.njit
def own_sin_latency(n):
    x = 0.5
    for _ in range(n):
        x = branch_free_sin(x + 0.7)
    return x


@numba.njit
def sin_latency(n):
    x = 0.5
    for _ in range(n):
        x = math.sin(x + 0.7)
    return x


@numba.njit
def sin_throughput(n, a):
    s = 0.0
    for i in range(n):
        s += math.sin(a[i & 1023])
    return s


@numba.njit
def sin_table(x, branch_free):
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = branch_free_sin(x[i]) if branch_free else math.sin(x[i])
    return out


# paper V-A numbers: arm (K, L, r, g) and the SMC of design_sliding_mode (decimals=2), 1 ms sample time
K_, L_, R_, G_ = 8.0, 0.3, 0.06, 9.81
A_, B_ = G_ / L_, K_ * R_ / (L_ * L_)
F0, G0, LAM, KS, PHI, H = 24.52, -226.59, 10.0, 10.0 / 226.59, 10.0, 1e-3


@numba.njit(inline="always")
def _accel(x1, u, m, branch_free):
    s = branch_free_sin(x1) if branch_free else math.sin(x1)
    return A_ * s - (B_ / m) * s * u


@numba.njit(inline="always")
def _smc(r, x1, x2):
    e1, e2 = r - x1, -x2
    sigma = LAM * e1 + e2
    u = (-F0 + LAM * e2) / G0 - KS * min(max(sigma / PHI, -1.0), 1.0)
    return min(max(u, 0.02), 0.2)


@numba.njit(nogil=True, error_model="numpy")
def scalar_loop(steps, m, r):
    """One scenario, scalar, libm sin: the floor of a one-scenario-per-thread kernel."""
    x1, x2, iae = 1.2, 0.0, 0.0
    for _ in range(steps):
        u = _smc(r, x1, x2)
        iae += abs(r - x1)
        a1 = _accel(x1, u, m, False)
        b0, b1 = x1 + 0.5 * H * x2, x2 + 0.5 * H * a1
        a2 = _accel(b0, u, m, False)
        c0, c1 = x1 + 0.5 * H * b1, x2 + 0.5 * H * a2
        a3 = _accel(c0, u, m, False)
        d0, d1 = x1 + H * c1, x2 + H * a3
        a4 = _accel(d0, u, m, False)
        x1 += (H / 6.0) * (x2 + 2.0 * b1 + 2.0 * c1 + d1)
        x2 += (H / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return iae


@numba.njit(nogil=True, error_model="numpy")
def lane_loop(steps, m, r, out):
    """``m.size`` scenarios in lock-step, one array per quantity (structure of arrays), branch-free sin."""
    W = m.size
    x1, x2, u = np.full(W, 1.2), np.zeros(W), np.zeros(W)
    a1, a2, a3, a4 = np.zeros(W), np.zeros(W), np.zeros(W), np.zeros(W)
    b1, c1, d1, iae = np.zeros(W), np.zeros(W), np.zeros(W), np.zeros(W)
    for _ in range(steps):
        for w in range(W):
            u[w] = _smc(r[w], x1[w], x2[w])
            iae[w] += abs(r[w] - x1[w])
            a1[w] = _accel(x1[w], u[w], m[w], True)
        for w in range(W):
            b1[w] = x2[w] + 0.5 * H * a1[w]
            a2[w] = _accel(x1[w] + 0.5 * H * x2[w], u[w], m[w], True)
        for w in range(W):
            c1[w] = x2[w] + 0.5 * H * a2[w]
            a3[w] = _accel(x1[w] + 0.5 * H * b1[w], u[w], m[w], True)
        for w in range(W):
            d1[w] = x2[w] + H * a3[w]
            a4[w] = _accel(x1[w] + H * c1[w], u[w], m[w], True)
        for w in range(W):
            x1[w] += (H / 6.0) * (x2[w] + 2.0 * b1[w] + 2.0 * c1[w] + d1[w])
            x2[w] += (H / 6.0) * (a1[w] + 2.0 * a2[w] + 2.0 * a3[w] + a4[w])
    out[:] = iae


def _median_time(f, repeats, *args):
    f(*args)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f(*args)
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--json", default=None, help="write the numbers to this JSON file")
    args = p.parse_args()
    out: dict = {}
    n = 10_000_000
    a = np.random.default_rng(0).uniform(0.3, 1.3, 1024)
    lat = _median_time(sin_latency, args.repeats, n) / n
    thr = _median_time(sin_throughput, args.repeats, n, a) / n
    out.update(sin_latency_ns=lat * 1e9, sin_throughput_ns=thr * 1e9)
    print(f"math.sin under numba: latency {lat * 1e9:.2f} ns, throughput {thr * 1e9:.2f} ns per call")
    own = _median_time(own_sin_latency, args.repeats, n) / n
    out["own_sin_latency_ns"] = own * 1e9
    print(f"payloadctl's branch-free sin: latency {own * 1e9:.2f} ns")
    print(f"  4 sin per RK4 step: >= {4 * thr * 1e9:.1f} ns per step and core even when overlapped")
    x = np.random.default_rng(1).uniform(0.0, math.pi, 2_000_000)
    ref = np.sin(x)
    ulp = np.abs(sin_table(x, True) - ref) / np.spacing(np.abs(ref))
    out.update(branch_free_sin_max_ulp=float(ulp.max()), branch_free_sin_differ=float(np.mean(ulp > 0)))
    print(f"branch-free sin on (0, pi): max {ulp.max():.0f} ulp from numpy, {np.mean(ulp > 0) * 100:.1f} % differ")
    steps = 100_000
    t_scalar = _median_time(scalar_loop, args.repeats, steps, 1.0, 1.0) / steps
    out["scalar_loop_ns_per_step"] = t_scalar * 1e9
    print(f"minimal V-A SMC loop, scalar, libm sin: {t_scalar * 1e9:.1f} ns per step")
    print(f"  -> at most {2 / t_scalar:.3g} scenario-steps/s on 2 cores (target 5e7)")
    for lanes in (8, 16, 32):
        m, r, iae = np.linspace(0.35, 2.0, lanes), np.full(lanes, 1.3), np.empty(lanes)
        t = _median_time(lane_loop, args.repeats, steps, m, r, iae) / (steps * lanes)
        print(f"same loop, {lanes} scenarios in lock-step, branch-free sin: {t * 1e9:.1f} ns per scenario-step")
        print(f"  -> {2 / t:.3g} scenario-steps/s on 2 cores")
        out.setdefault("lane_loop_ns_per_scenario_step", {})[str(lanes)] = t * 1e9
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
