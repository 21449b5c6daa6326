"""How close the law's linear time-varying MPC (one QP per decision, DAQP) comes to the nonlinear MPC (CasADi, IPOPT)
of the same horizon problem, on random V-A runs.

Both controllers run the same closed loop in Python: the arm (a random V-A variation of ``payloadctl compare``'s
Monte Carlo, seed ``--seed``: payload schedule, set-points, perturbed K and r) integrated by RK4 at the scenario's
1 ms, the reference the set-point through a critically damped second-order prefilter (2 rad/s, as the scenarios'),
a decision every 20 ms held in between. Both models are the nominal arm at the true payload (an oracle: the
comparison is of the optimisation, not of a payload estimate), with the law's default horizon and weights.

- LTV-QP: ``MPC.step`` of ``payloadctl.controllers.mpc`` (the law's kernels: linearised at the measured state and
  the held input, ZOH-discretised, condensed, solved by DAQP);
- NMPC: the same cost and input bounds over the same N decisions, with the nonlinear model ``x1' = x2, x2' = f(x, m)
  + g(x, m) u`` integrated by RK4 (10 steps per decision), multiple shooting, solved by IPOPT through CasADi,
  warm-started from the previous decision's solution shifted.

Reported per run: the IAE of each (``(1/T) int |e| dt``, rad), the largest and the RMS difference of their inputs
along their own closed loops (m), and, along the NMPC's closed loop, the distance of the LTV-QP's decision at the
same state, held input and reference to the NMPC's (median and largest, m); and the median time per decision of
each solver.

Usage::

    python benchmarks/mpc_nonlinear_reference.py [--runs 3] [--duration 10] [--seed 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time

import casadi as ca
import numpy as np
from _common import cpu_model

from payloadctl import scenarios
from payloadctl.montecarlo.generate import variations


def nmpc_solver(arm, N: int, delta: float, q_e: float, q_v: float, r_du: float, substeps: int = 10):
    """A CasADi nlpsol of the horizon problem; parameters ``(x0 (2), u_h, ref (3), m)``."""
    K, L, r, grav = arm.spring_constant, arm.link_length, arm.spring_arm, arm.gravity
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u")
    m = ca.SX.sym("m")
    s = ca.sin(x[0])
    rhs = ca.vertcat(x[1], (grav / L) * s - (K * r / (L * L * m)) * s * u)  # eq. (2)
    f = ca.Function("f", [x, u, m], [rhs])
    h = delta / substeps
    xk = x
    for _ in range(substeps):
        k1 = f(xk, u, m)
        k2 = f(xk + h / 2 * k1, u, m)
        k3 = f(xk + h / 2 * k2, u, m)
        k4 = f(xk + h * k3, u, m)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("step", [x, u, m], [xk])
    P = ca.SX.sym("P", 7)
    X = ca.SX.sym("X", 2, N)
    U = ca.SX.sym("U", N)
    cost, g = 0, []
    prev, u_prev = P[0:2], P[2]
    for j in range(N):
        nxt = step(prev, U[j], P[6])
        g.append(X[:, j] - nxt)
        tau = (j + 1) * delta
        r1 = P[3] + P[4] * tau + P[5] * tau**2 / 2
        r2 = P[4] + P[5] * tau
        cost += q_e * (r1 - X[0, j]) ** 2 + q_v * (r2 - X[1, j]) ** 2 + r_du * (U[j] - u_prev) ** 2
        prev, u_prev = X[:, j], U[j]
    nlp = {"x": ca.vertcat(U, ca.vec(X)), "p": P, "f": cost, "g": ca.vertcat(*g)}
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.tol": 1e-10, "ipopt.sb": "yes"}
    return ca.nlpsol("nmpc", "ipopt", nlp, opts), step


def prefilter_step(z, r, omega, Ts):
    """One RK4 step of ``y'' = omega^2 (r - y) - 2 omega y'``; returns the new (y, y') and y''."""

    def d(v):
        return np.array([v[1], omega**2 * (r - v[0]) - 2 * omega * v[1]])

    k1 = d(z)
    k2 = d(z + Ts / 2 * k1)
    k3 = d(z + Ts / 2 * k2)
    k4 = d(z + Ts * k3)
    return z + Ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def closed_loop(plant, law, var, duration, Ts, decide):
    """Run one controller (``decide(x, ref, u_h, m, started) -> u``) on ``plant`` (perturbed); returns t, e, u."""
    steps = int(round(duration / Ts))
    hold = int(round(law.decision_interval / Ts))
    x = np.array([math.pi / 2, 0.0])
    z = x.copy()
    payload, setpoint = var["payload"], var["setpoint"]
    e, us, times = np.empty(steps + 1), np.empty(steps), []
    u = 0.0
    for k in range(steps):
        t = k * Ts
        m, r = float(payload(t)), float(setpoint(t))
        ref = np.array([z[0], z[1], 2.0**2 * (r - z[0]) - 2 * 2.0 * z[1]])
        e[k] = ref[0] - x[0]
        if k % hold == 0:
            t0 = time.perf_counter()
            u = decide(x, ref, u, m, k > 0)
            times.append(time.perf_counter() - t0)
        us[k] = u

        def rhs(xx, m=m, u=u):
            return plant.derivative(xx, u, m)

        k1 = rhs(x)
        k2 = rhs(x + Ts / 2 * k1)
        k3 = rhs(x + Ts / 2 * k2)
        k4 = rhs(x + Ts * k3)
        x = x + Ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        z = prefilter_step(z, r, 2.0, Ts)
    e[steps] = z[0] - x[0]
    iae = float(np.trapezoid(np.abs(e), dx=Ts) / duration)
    return iae, us, times


class LTV:
    """The law's decision through its kernels (``MPC.step`` from a state at a decision)."""

    def __init__(self, law):
        self.law = law
        self._by_payload: dict = {}

    def __call__(self, x, ref, u_h, m, started):
        c = self._by_payload.get(m)
        if c is None:
            c = self._by_payload[m] = dataclasses.replace(self.law, estimator=None, payload=m)
        state = np.array([m, 0.0, u_h, 1.0 if started else 0.0])
        limits = (c.model.input_min, c.model.input_max)
        return c.step(x, ref, state, sample_time=1e-3, input_limits=limits)[0]


class NMPC:
    """The nonlinear horizon problem through IPOPT, warm-started."""

    def __init__(self, law):
        self.law = law
        arm = law.model
        self.N = law.horizon
        self.solver, self.step = nmpc_solver(arm, self.N, law.decision_interval, law.error_weight,
                                             law.velocity_weight, law.input_rate_weight)  # fmt: skip
        self.lbx = np.r_[np.full(self.N, arm.input_min), np.full(2 * self.N, -np.inf)]
        self.ubx = np.r_[np.full(self.N, arm.input_max), np.full(2 * self.N, np.inf)]
        self.guess = None

    def start_input(self, x, m):
        """The first decision's held input, as the law's: the input that holds the model still."""
        arm = self.law.model
        return min(max(-arm.f(x, m) / arm.g(x, m), arm.input_min), arm.input_max)

    def __call__(self, x, ref, u_h, m, started):
        if not started:
            u_h = self.start_input(x, m)
            self.guess = None
        N = self.N
        if self.guess is None:
            xs, cur = [], x
            for _ in range(N):
                cur = np.array(self.step(cur, u_h, m)).reshape(-1)
                xs.append(cur)
            self.guess = np.r_[np.full(N, u_h), np.array(xs).reshape(-1)]
        p = np.r_[x, u_h, ref, m]
        sol = self.solver(x0=self.guess, p=p, lbx=self.lbx, ubx=self.ubx, lbg=0.0, ubg=0.0)
        w = np.array(sol["x"]).reshape(-1)
        U, X = w[:N], w[N:].reshape(N, 2)
        self.guess = np.r_[U[1:], U[-1], X[1:].reshape(-1), X[-1]]  # shifted
        return float(U[0])


def along(plant, law, var, duration, Ts, ltv, nmpc):
    """The NMPC's closed loop, with the LTV-QP's decision at each of its decision points: |u_ltv - u_nmpc|."""
    gaps = []

    def both(x, ref, u_h, m, started):
        u = nmpc(x, ref, u_h, m, started)
        u_h_ltv = u_h if started else nmpc.start_input(x, m)
        gaps.append(abs(ltv(x, ref, u_h_ltv, m, True) - u))
        return u

    closed_loop(plant, law, var, duration, Ts, both)
    return np.array(gaps)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=2)
    args = p.parse_args(argv)
    sc = scenarios.paper_va()
    law = sc.controller("mpc")
    Ts = sc.sample_time
    print(f"CPU: {cpu_model()}; V-A variations 0..{args.runs - 1} of seed {args.seed}, {args.duration} s each; "
          f"horizon {law.horizon}, decision interval {law.decision_interval} s, q_e {law.error_weight}, "
          f"q_v {law.velocity_weight}, r_du {law.input_rate_weight}; both models at the true payload")  # fmt: skip
    print("| run | IAE LTV-QP (rad) | IAE NMPC (rad) | max \\|du\\| (m) | RMS du (m) | decision gap median / max (m) |")
    print("|---|---|---|---|---|---|")
    t_ltv, t_nmpc = [], []
    for i, var in enumerate(variations(sc, args.runs, args.seed)):
        plant = var.get("plant", sc.plant)
        ltv, nmpc = LTV(law), NMPC(law)
        iae_l, u_l, tl = closed_loop(plant, law, var, args.duration, Ts, ltv)
        iae_n, u_n, tn = closed_loop(plant, law, var, args.duration, Ts, nmpc)
        gaps = along(plant, law, var, args.duration, Ts, LTV(law), NMPC(law))
        t_ltv += tl
        t_nmpc += tn
        du = u_l - u_n
        print(f"| {i} | {iae_l:.5g} | {iae_n:.5g} | {np.abs(du).max():.3g} | {np.sqrt(np.mean(du**2)):.3g} | "
              f"{np.median(gaps):.3g} / {gaps.max():.3g} |")  # fmt: skip
    print(f"median time per decision: LTV-QP through MPC.step (Python, one lane) {statistics.median(t_ltv) * 1e6:.0f} "
          f"us; NMPC (CasADi, IPOPT) {statistics.median(t_nmpc) * 1e3:.1f} ms")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
