"""Time the paper's V-A closed loop four ways, in one process, and check that they agree.

(a) python-control ``input_output_response`` with the plant and the controller as ``nlsys`` systems,
(b) ``scipy.integrate.solve_ivp`` on the same continuous-time closed loop,
(c) a payloadctl single run (``simulate``: sampled controller, zero-order hold, RK4),
(d) payloadctl batches of 1,000 and 10,000 random V-A scenarios (``run_montecarlo``), and the peak memory of
    10,000 runs in a fresh process.

python-control cannot join a continuous plant to a sampled controller, so in (a) and (b) the controller runs in
continuous time: the prefilter and (for the adaptive controller) the 22 adaptive weights are states, the
projection stops a weight at its bound. Every method returns the 1 ms output grid of payloadctl, on which max|e|
and IAE are computed with payloadctl's own metric code; (a)-(c) must agree to 5e-3 relative.

Usage::

    python benchmarks/bench_closed_loop.py [--repeats 5] [--slow-repeats 3] [--json results.json]

Timings are medians of repeated runs (the machine may be shared); ratios are of medians from this process.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from payloadctl import scenarios
from payloadctl.metrics import evaluate
from payloadctl.montecarlo import RandomSpec, run_montecarlo, variations
from payloadctl.simulation import run_cases, simulate
from payloadctl.simulation.setup import prepare

RTOL, ATOL = 1e-8, 1e-10  # solve_ivp tolerances for (a) and (b)
AGREEMENT = 5e-3


def _schedule_at(sched, t):
    return np.asarray(sched(t), dtype=float)


class ContinuousLoop:
    """The V-A closed loop in continuous time: plant, prefilter and controller as plain numpy functions."""

    def __init__(self, scenario, name: str):
        self.sc = scenario
        self.name = name
        self.plant = scenario.plant
        self.ctrl = scenario.controller(name)
        K, L, r, g = self.plant.parameters()
        self.a_f, self.b_g = g / L, K * r / (L * L)
        self.ulo, self.uhi = self.plant.input_min, self.plant.input_max
        w = scenario.prefilter_frequency
        self.a0, self.a1 = w * w, 2 * w  # (s + omega)^2
        if name == "afc":
            c = self.ctrl
            b = c.basis
            self.centres = np.asarray(b.centres[0])
            self.widths = np.asarray(b.widths[0])
            self.lam1, self.lam2 = c.feedback
            self.pn = c.pn()
            self.R = b.size
            self.gf, self.gg = c.learning_rate_f, c.learning_rate_g
            self.bound, self.sign = c.gain_bound, c.gain_sign
        else:
            c = self.ctrl
            self.lam, self.k, self.phi = c.surface_slope, c.gain, c.boundary_layer
            self.f0, self.g0 = c.nominal_drift, c.nominal_gain

    # signals
    def signals(self, t):
        """(r, m, od) at time t."""
        sc = self.sc
        return (
            float(_schedule_at(sc.setpoint, t)),
            float(_schedule_at(sc.payload, t)),
            float(_schedule_at(sc.output_disturbance, t)),
        )

    def x0(self):
        x = np.asarray(self.sc.x0, float)
        z = x.copy()  # prefilter starts at x(0)
        if self.name == "afc":
            return np.concatenate([x, z, self.ctrl.init_state()])
        return np.concatenate([x, z])

    # the controller: state (z, w) and measured x, exogenous r, od -> (u, d/dt (z, w))
    def controller(self, zw, xm1, xm2, r):
        z1, z2 = zw[0], zw[1]
        z2dot = -self.a0 * (z1 - r) - self.a1 * z2
        e1, e2 = z1 - xm1, z2 - xm2
        if self.name == "smc":
            sigma = e2 + self.lam * e1
            u_eq = (-self.f0 + z2dot + self.lam * e2) / self.g0
            u = u_eq + math.copysign(self.k, self.g0) * min(max(sigma / self.phi, -1.0), 1.0)
            return min(max(u, self.ulo), self.uhi), np.array([z2, z2dot])
        R = self.R
        wf, wg = zw[2 : 2 + R], zw[2 + R : 2 + 2 * R]
        mu = np.exp(-0.5 * ((xm1 - self.centres) / self.widths) ** 2)
        phi = mu / mu.sum()
        u_cmd = (-(wf @ phi) + z2dot + self.lam2 * e1 + self.lam1 * e2) / (wg @ phi)
        u = min(max(u_cmd, self.ulo), self.uhi)
        e_s = e1 * self.pn[0] + e2 * self.pn[1]
        dwf = -self.gf * e_s * phi  # eq. (13)
        dwg = -self.gg * e_s * phi * u  # eq. (14)
        if self.sign < 0:  # projection: a weight at its bound does not move beyond it
            dwg = np.where((wg >= -self.bound) & (dwg > 0), 0.0, dwg)
        else:
            dwg = np.where((wg <= self.bound) & (dwg < 0), 0.0, dwg)
        return u, np.concatenate([[z2, z2dot], dwf, dwg])

    def plant_rhs(self, x1, x2, u, m):
        s = math.sin(x1)
        return np.array([x2, self.a_f * s - (self.b_g / m) * s * u])

    def rhs(self, t, y, r, m, od):
        u, dzw = self.controller(y[2:], y[0] + od, y[1], r)
        return np.concatenate([self.plant_rhs(y[0], y[1], u, m), dzw])

    def input_of(self, y, od):
        return self.controller(y[2:], y[0] + od, y[1], self.signals(0)[0])[0]


def _metrics(t, x1, yr, u, scenario):
    e = yr - x1
    events = np.unique(
        np.concatenate(
            [
                s.switch_times(scenario.duration)
                for s in (scenario.payload, scenario.setpoint, scenario.output_disturbance)
            ]
        )
    )
    m = evaluate(e, u[:-1], scenario.sample_time, events)
    return m.max_abs_error, m.iae


def run_scipy(loop: ContinuousLoop):
    """(b) solve_ivp over each interval between switching times (exact discontinuities), 1 ms output grid."""
    sc = loop.sc
    Ts, T = sc.sample_time, sc.duration
    N = int(round(T / Ts))
    t = np.arange(N + 1) * Ts
    events = np.unique(
        np.concatenate([[0.0, T]] + [s.switch_times(T) for s in (sc.payload, sc.setpoint, sc.output_disturbance)])
    )
    y = loop.x0()
    Y = np.empty((N + 1, y.size))
    for a, b in zip(events[:-1], events[1:], strict=True):
        r, m, od = loop.signals(a)
        k0, k1 = int(math.ceil(a / Ts - 1e-9)), int(math.floor(b / Ts + 1e-9))
        t_eval = t[k0 : k1 + 1]
        on_grid = t_eval.size > 0 and t_eval[-1] == b
        sol = solve_ivp(
            loop.rhs,
            (a, b),
            y,
            t_eval=t_eval if on_grid else np.append(t_eval, b),
            args=(r, m, od),
            rtol=RTOL,
            atol=ATOL,
        )
        Y[k0 : k1 + 1] = sol.y.T[: t_eval.size]
        y = sol.y[:, -1]
    u = np.array(
        [
            loop.controller(Y[k, 2:], Y[k, 0] + loop.signals(t[k])[2], Y[k, 1], loop.signals(t[k])[0])[0]
            for k in range(N + 1)
        ]
    )
    return t, Y[:, 0], Y[:, 2], u


def run_python_control(loop: ContinuousLoop):
    """(a) python-control: plant and controller as ``nlsys``, interconnected, ``input_output_response``."""
    import control as ct

    sc = loop.sc
    Ts, T = sc.sample_time, sc.duration
    N = int(round(T / Ts))
    t = np.arange(N + 1) * Ts
    x0 = loop.x0()
    nz = x0.size - 2

    def plant_update(tt, x, u, params):
        return loop.plant_rhs(x[0], x[1], u[0], u[1])

    plant = ct.nlsys(
        plant_update, lambda tt, x, u, params: x, inputs=["u", "m"], outputs=["x1", "x2"], states=2, name="arm"
    )

    def ctrl_update(tt, zw, v, params):
        return loop.controller(zw, v[0] + v[3], v[1], v[2])[1]

    def ctrl_output(tt, zw, v, params):
        return np.array([loop.controller(zw, v[0] + v[3], v[1], v[2])[0], zw[0]])

    controller = ct.nlsys(
        ctrl_update, ctrl_output, inputs=["x1", "x2", "r", "od"], outputs=["u", "yr"], states=nz, name="ctrl"
    )
    loop_sys = ct.interconnect(
        [plant, controller], inplist=["r", "m", "od"], outlist=["x1", "yr", "u"], name="closed_loop"
    )
    # exogenous signals on a grid that resolves each switch to 1 us (python-control interpolates inputs linearly)
    events = np.unique(np.concatenate([s.switch_times(T) for s in (sc.payload, sc.setpoint, sc.output_disturbance)]))
    tu = np.unique(np.concatenate([t, events - 1e-6]))
    U = np.array([[*loop.signals(tt)] for tt in tu]).T
    U_on_t = np.array([np.interp(t, tu, row) for row in U])
    resp = ct.input_output_response(
        loop_sys,
        timepts=tu,
        inputs=U,
        initial_state=x0,
        evaluation_times=t,
        solve_ivp_method="RK45",
        solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL},
    )
    del U_on_t
    x1, yr, u = resp.outputs
    return t, x1, yr, u


def run_payloadctl(scenario, name):
    r = simulate(scenario.plant, scenario.controller(name), **scenario.simulation_kwargs())
    return r.t, r.x[:, 0], r.y_ref, r.u


def _timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def _timed_cpu(fn, repeats):
    """Median wall time and median CPU time of this process (all threads), s."""
    wall, cpu, out = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), out


def _steps(result, N, Ts):
    done = np.where(result.ok, N, np.nan_to_num(result.diverged_at / Ts))
    return float(np.sum(done))


MEMORY_CHILD = """
import resource, sys
from payloadctl import scenarios
from payloadctl.montecarlo import RandomSpec, run_montecarlo
sc = scenarios.paper_va()
runs = int(sys.argv[1])
r = run_montecarlo(sc, sys.argv[2], runs, 1, RandomSpec(), threads=None)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
"""


def peak_memory_mb(runs: int, controller: str) -> float:
    """Peak resident memory (MB) of a fresh process running ``runs`` Monte Carlo runs."""
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD, str(runs), controller], capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5, help="repeats of the fast methods (payloadctl)")
    p.add_argument("--slow-repeats", type=int, default=3, help="repeats of python-control and solve_ivp")
    p.add_argument("--batch-repeats", type=int, default=3, help="repeats of each batch size")
    p.add_argument("--batches", default="1000,10000", help="batch sizes")
    p.add_argument("--controllers", default="smc,afc")
    p.add_argument("--json", default=None, help="write all numbers to this JSON file")
    p.add_argument("--skip-memory", action="store_true", help="skip the peak-memory measurement")
    args = p.parse_args(argv)

    sc = scenarios.paper_va()
    N = int(round(sc.duration / sc.sample_time))
    report: dict = {
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "results": {},
    }
    try:
        with open("/proc/cpuinfo") as fh:
            report["machine"]["cpu"] = next(ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import control
    import numba
    import scipy

    report["machine"]["versions"] = {
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "control": control.__version__,
    }
    for name in args.controllers.split(","):
        loop = ContinuousLoop(sc, name)
        res: dict = {}
        for _ in range(3):  # warm: numba cache load, allocator growth for the 1 ms outputs
            run_payloadctl(sc, name)
        t_c, _, out_c = _timed(lambda name=name: run_payloadctl(sc, name), args.repeats)
        t_b, _, out_b = _timed(lambda loop=loop: run_scipy(loop), args.slow_repeats)
        t_a, _, out_a = _timed(lambda loop=loop: run_python_control(loop), args.slow_repeats)
        grids = {k: o[0] for k, o in (("python-control", out_a), ("solve_ivp", out_b), ("payloadctl", out_c))}
        assert all(np.array_equal(g, grids["payloadctl"]) for g in grids.values()), "output grids differ"
        m = {
            k: _metrics(o[0], o[1], o[2], o[3], sc)
            for k, o in (("python-control", out_a), ("solve_ivp", out_b), ("payloadctl", out_c))
        }
        ref = m["payloadctl"]
        agree = {
            k: max(abs(v[0] - ref[0]) / ref[0], abs(v[1] - ref[1]) / ref[1]) for k, v in m.items() if k != "payloadctl"
        }
        res["single"] = {
            "python-control_s": t_a,
            "solve_ivp_s": t_b,
            "payloadctl_s": t_c,
            "ratio_python-control_to_payloadctl": t_a / t_c,
            "ratio_solve_ivp_to_payloadctl": t_b / t_c,
            "max_abs_error": {k: v[0] for k, v in m.items()},
            "iae": {k: v[1] for k, v in m.items()},
            "max_relative_disagreement": agree,
            "agree_within_5e-3": all(a <= AGREEMENT for a in agree.values()),
        }
        res["batch"] = {}
        for size in (int(s) for s in args.batches.split(",")):
            run_montecarlo(sc, name, 4, 1, RandomSpec())  # warm
            # end to end: random variations, packing and the kernel
            t_batch, c_batch, out = _timed_cpu(
                lambda size=size, name=name: run_montecarlo(sc, name, size, 1, RandomSpec()), args.batch_repeats
            )
            steps = _steps(out, N, sc.sample_time)
            # the kernel alone, on the same scenarios packed beforehand
            cases = []
            for v in variations(sc, size, 1, RandomSpec()):
                kw = {**sc.simulation_kwargs(), **v}
                cases.append(prepare(kw.pop("plant", sc.plant), sc.controller(name), **kw))
            t_kernel, c_kernel, _ = _timed_cpu(lambda cases=cases: run_cases(cases), args.batch_repeats)
            del cases
            res["batch"][str(size)] = {
                "seconds": t_batch,
                "cpu_seconds": c_batch,
                "scenario_steps": steps,
                "steps_per_second": steps / t_batch,
                "steps_per_cpu_second": steps / c_batch,
                "kernel_seconds": t_kernel,
                "kernel_steps_per_second": steps / t_kernel,
                "kernel_steps_per_cpu_second": steps / c_kernel,
                "per_run_ms": 1e3 * t_batch / size,
                "ratio_python-control_to_payloadctl_per_run": t_a / (t_batch / size),
                "divergence_rate": float(1 - out.ok.mean()),
            }
        if not args.skip_memory:
            res["peak_memory_10000_runs_MB"] = peak_memory_mb(10000, name)
        report["results"][name] = res
        _print(name, res)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(report, fh, indent=2)
    return 0


def _print(name, res):
    s = res["single"]
    print(f"\n== paper V-A, {name.upper()} (medians) ==")
    print(f"  python-control input_output_response : {s['python-control_s']:9.3f} s   ratio 1")
    print(
        f"  scipy solve_ivp                      : {s['solve_ivp_s']:9.3f} s   "
        f"python-control / this = {s['python-control_s'] / s['solve_ivp_s']:.2f}"
    )
    print(
        f"  payloadctl simulate                  : {1e3 * s['payloadctl_s']:9.2f} ms  "
        f"python-control / this = {s['ratio_python-control_to_payloadctl']:.0f}"
    )
    for size, b in res["batch"].items():
        print(
            f"  payloadctl batch of {int(size):>6}          : {b['seconds']:9.3f} s   {b['steps_per_second']:.3g} "
            f"scenario-steps/s, {b['per_run_ms']:.3f} ms per run, python-control / this per run = "
            f"{b['ratio_python-control_to_payloadctl_per_run']:.0f}"
        )
        print(
            f"      per CPU-second {b['steps_per_cpu_second']:.3g}; kernel alone {b['kernel_steps_per_second']:.3g} "
            f"scenario-steps/s ({b['kernel_steps_per_cpu_second']:.3g} per CPU-second)"
        )
    print("  max|e| (rad):", {k: round(v, 6) for k, v in s["max_abs_error"].items()})
    print("  IAE (rad):   ", {k: round(v, 7) for k, v in s["iae"].items()})
    print(f"  largest relative disagreement with payloadctl: {s['max_relative_disagreement']} (limit {AGREEMENT})")
    if "peak_memory_10000_runs_MB" in res:
        print(f"  peak memory of 10,000 runs (fresh process, RSS): {res['peak_memory_10000_runs_MB']:.0f} MB")


if __name__ == "__main__":
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    sys.exit(main())
