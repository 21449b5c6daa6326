"""The one integration loop: sampled controller with zero-order hold, RK4 plant, in-kernel metrics.

``run_scenario`` is the single-scenario kernel used by ``simulate`` and, unchanged, by the batch loop.
Functions that call the plant (``_PLANT_DEPENDENT``) are rebuilt with user plant functions for
:class:`~payloadctl.plants.InputAffinePlant` (same code objects, other globals); see ``_kernels.py``.
"""

from __future__ import annotations

import math

import numpy as np

from .. import metrics as mt
from .._jit import jit
from ..controllers import _kernels as ctrl
from ..plants import plant_accel, plant_fg
from ..schedules import OUTPUT_DISTURBANCE, PAYLOAD, SETPOINT, STATE_DISTURBANCE, TORQUE

OK = 0
NONFINITE_STATE = 1
OUT_OF_BOUNDS = 2
ERROR_BOUND = 3
NONFINITE_INPUT = 4

_BLOWUP = 1e9  # a state component beyond this is treated as diverged


@jit
def _advance(sch_t, idx, c, t, tol):
    """Move channel ``c`` to the piece holding at time ``t``."""
    L = sch_t.shape[1]
    while idx[c] + 1 < L and sch_t[c, idx[c] + 1] <= t + tol:
        idx[c] += 1


@jit
def _derivative(kind, pp, x, u, m, tau, d, dx):
    """Chain-of-integrators derivative (eq. 3) with acceleration disturbance ``d``."""
    n = x.shape[0]
    for i in range(n - 1):
        dx[i] = x[i + 1]
    dx[n - 1] = plant_accel(kind, pp, x, u, m, tau) + d


@jit
def _rk4_step(kind, pp, x, u, m, tau, d, h, w):
    """One classical RK4 step of size ``h`` (s), in place; ``w`` is scratch, shape (5, n)."""
    n = x.shape[0]
    xs, k1, k2, k3, k4 = w[0], w[1], w[2], w[3], w[4]
    _derivative(kind, pp, x, u, m, tau, d, k1)
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k1[i]
    _derivative(kind, pp, xs, u, m, tau, d, k2)
    for i in range(n):
        xs[i] = x[i] + 0.5 * h * k2[i]
    _derivative(kind, pp, xs, u, m, tau, d, k3)
    for i in range(n):
        xs[i] = x[i] + h * k3[i]
    _derivative(kind, pp, xs, u, m, tau, d, k4)
    for i in range(n):
        x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@jit
def _next_plant_switch(sch_t, idx):
    """Earliest pending switch of the channels that act on the plant (payload, state disturbance, torque)."""
    L = sch_t.shape[1]
    t = np.inf
    for c in (PAYLOAD, STATE_DISTURBANCE, TORQUE):
        if idx[c] + 1 < L and sch_t[c, idx[c] + 1] < t:
            t = sch_t[c, idx[c] + 1]
    return t


@jit
def _integrate(kind, pp, x, u, t0, t1, substeps, sch_t, sch_v, idx, tol, w):
    """Integrate the plant from ``t0`` to ``t1`` with input ``u`` held, splitting steps at switching times."""
    h = (t1 - t0) / substeps
    t = t0
    for s in range(substeps):
        t_end = t1 if s == substeps - 1 else t0 + (s + 1) * h
        while True:
            for c in (PAYLOAD, STATE_DISTURBANCE, TORQUE):
                _advance(sch_t, idx, c, t, tol)
            m = sch_v[PAYLOAD, idx[PAYLOAD]]
            d = sch_v[STATE_DISTURBANCE, idx[STATE_DISTURBANCE]]
            tau = sch_v[TORQUE, idx[TORQUE]]
            t_sw = _next_plant_switch(sch_t, idx)
            if t_sw < t_end - tol:
                _rk4_step(kind, pp, x, u, m, tau, d, t_sw - t, w)
                t = t_sw
            else:
                _rk4_step(kind, pp, x, u, m, tau, d, t_end - t, w)
                t = t_end
                break


@jit
def _prefilter_transition(pf_np, omega, tau, E):
    """``E = exp(A tau)`` of the critically damped prefilter, exact: ``e^(-omega tau) sum_j N^j tau^j / j!``."""
    n = E.shape[0]
    E[:, :] = 0.0
    c = 1.0
    for j in range(n):
        for a in range(n):
            for b in range(n):
                E[a, b] += c * pf_np[j, a, b]
        c *= tau / (j + 1)
    E *= math.exp(-omega * tau)


@jit
def _prefilter_apply(E, z, r, zt):
    """``z <- r e1 + E (z - r e1)``: exact response to a constant set-point ``r``."""
    n = z.shape[0]
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += E[a, b] * (z[b] - (r if b == 0 else 0.0))
        zt[a] = acc
    for a in range(n):
        z[a] = zt[a] + (r if a == 0 else 0.0)


@jit
def _reference(pf_on, pf_a, z, r, ref):
    """``ref = (y_r, ..., y_r^(n))`` from the prefilter state ``z`` and set-point ``r``."""
    n = z.shape[0]
    if not pf_on:
        ref[:] = 0.0
        ref[0] = r
        return
    top = 0.0
    for i in range(n):
        ref[i] = z[i]
        top -= pf_a[i] * (z[i] - (r if i == 0 else 0.0))
    ref[n] = top


@jit
def run_scenario(
    pkind, pp, x0, xlo, xhi, ulo, uhi,
    ckind, cp, bp, cs, work,
    sch_t, sch_v,
    Ts, N, substeps,
    pf_omega, pf_a, pf_np, E_Ts,
    noise_std, quant, seed,
    max_error, ev_end, ev_ws, end_start,
    record, record_weights,
    out_x, out_yref, out_ym, out_e, out_ucmd, out_u, out_m, out_w,
    metrics,
):  # fmt: skip
    """Run one closed-loop scenario of ``N`` samples of ``Ts`` s; returns ``(status, last_sample)``.

    ``cs`` (controller state) is advanced in place and holds the final state on return; ``metrics`` receives
    max|e|, IAE, |e|ss, |e|end, integral u^2 dt and total variation of u (NaN when the run diverged).
    """
    n = x0.shape[0]
    tol = 1e-9 * Ts
    x = x0.copy()
    z = x0.copy()  # prefilter state starts at x(0)
    zt = np.empty(n)
    E = np.empty((n, n))
    xm = np.empty(n)
    ref = np.empty(n + 1)
    w = np.empty((5, n))
    idx = np.zeros(sch_t.shape[0], dtype=np.int64)
    pf_on = pf_omega > 0.0
    noisy = False
    for i in range(n):
        if noise_std[i] > 0.0:
            noisy = True
    if noisy:
        np.random.seed(seed)
    nominal = ctrl.uses_nominal_model(ckind, cp)
    acc = mt.accumulator()
    u_prev = 0.0
    status = OK
    k = 0
    while True:
        t = k * Ts
        for c in range(sch_t.shape[0]):
            _advance(sch_t, idx, c, t, tol)
        r = sch_v[SETPOINT, idx[SETPOINT]]
        if not pf_on:
            z[0] = r
        _reference(pf_on, pf_a, z, r, ref)
        e = ref[0] - x[0]  # true tracking error, e = y_r - y
        ae = abs(e)
        mt.add_error(acc, k, N, Ts, ae)
        if record:
            out_x[k, :] = x
            out_yref[k] = ref[0]
            out_e[k] = e
            out_m[k] = sch_v[PAYLOAD, idx[PAYLOAD]]
            if record_weights:
                out_w[k, :] = cs
        if k == N:
            if record:
                out_ucmd[k] = out_ucmd[k - 1] if k > 0 else 0.0
                out_u[k] = u_prev
                out_ym[k] = out_ym[k - 1] if k > 0 else x[0]
            break
        if ae > max_error:
            status = ERROR_BOUND
            break
        # measurement: sensor noise, encoder quantisation of x1, disturbance added to the measured output
        for i in range(n):
            xm[i] = x[i] + (np.random.normal(0.0, noise_std[i]) if noise_std[i] > 0.0 else 0.0)
        if quant > 0.0:
            xm[0] = quant * math.floor(xm[0] / quant + 0.5)
        xm[0] += sch_v[OUTPUT_DISTURBANCE, idx[OUTPUT_DISTURBANCE]]
        f_nom = 0.0
        g_nom = 0.0
        if nominal:
            f_nom, g_nom = plant_fg(int(cp[ctrl.SMC_KIND]), cp[ctrl.SMC_HEAD + n :], xm, cp[ctrl.SMC_M0])
        u_cmd = ctrl.command(ckind, cp, bp, cs, work, xm, ref, f_nom, g_nom)
        if not math.isfinite(u_cmd):
            status = NONFINITE_INPUT
            break
        u = min(max(u_cmd, ulo), uhi)  # the actuator limit, applied here only
        ctrl.update(ckind, cp, cs, work, u, Ts)
        mt.add_input(acc, k, t, ae, u, Ts, ev_end, ev_ws, end_start, tol)
        u_prev = u
        if record:
            out_ym[k] = xm[0]
            out_ucmd[k] = u_cmd
            out_u[k] = u
        # plant and prefilter over [t_k, t_k+1]
        t1 = (k + 1) * Ts
        _integrate(pkind, pp, x, u, t, t1, substeps, sch_t, sch_v, idx, tol, w)
        if pf_on:
            # exact prefilter, split at set-point switches inside the sample
            tp = t
            L = sch_t.shape[1]
            while idx[SETPOINT] + 1 < L and sch_t[SETPOINT, idx[SETPOINT] + 1] < t1 - tol:
                t_sw = sch_t[SETPOINT, idx[SETPOINT] + 1]
                _prefilter_transition(pf_np, pf_omega, t_sw - tp, E)
                _prefilter_apply(E, z, sch_v[SETPOINT, idx[SETPOINT]], zt)
                tp = t_sw
                idx[SETPOINT] += 1
            if tp == t:
                _prefilter_apply(E_Ts, z, sch_v[SETPOINT, idx[SETPOINT]], zt)
            else:
                _prefilter_transition(pf_np, pf_omega, t1 - tp, E)
                _prefilter_apply(E, z, sch_v[SETPOINT, idx[SETPOINT]], zt)
        k += 1
        for i in range(n):
            if not math.isfinite(x[i]) or abs(x[i]) > _BLOWUP:
                status = NONFINITE_STATE
            elif x[i] <= xlo[i] or x[i] >= xhi[i]:
                status = OUT_OF_BOUNDS
        if status != OK:
            if record:
                out_x[k, :] = x
            break
    if status == OK:
        mt.finish(acc, N, Ts, metrics)
    else:
        metrics[:] = np.nan
    return status, k


_PLANT_DEPENDENT = ("_derivative", "_rk4_step", "_integrate", "run_scenario")
