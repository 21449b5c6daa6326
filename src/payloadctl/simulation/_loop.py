"""The one integration loop: sampled controller with zero-order hold, RK4 plant, in-kernel metrics.

``run_scenario`` is the single-scenario kernel used by ``simulate`` and, unchanged, by the batch loop.
Functions that call the plant (``_PLANT_DEPENDENT``) are rebuilt with user plant functions for
:class:`~payloadctl.plants.InputAffinePlant` (same code objects, other globals); see ``_kernels.py``.

Speed: every helper on the per-sample path (plant, controller, fuzzy basis, schedule, metrics) is inlined into
``run_scenario`` (numba ``inline="always"``) and works on whole arrays with offsets, never on array views, so the
loop does no reference counting and no allocation. ``run_scenario`` uses numba's ``error_model="numpy"``: a
division by zero gives inf/NaN (flagged as a diverged run) instead of raising.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic, overload

from .. import metrics as mt
from .._jit import jit, python_function
from .._jit import jit_inline as _inline
from .._jit import jit_loop as _jit_loop
from ..controllers import _kernels as ctrl
from ..plants import GENERIC, plant_accel, plant_fg
from ..schedules import OUTPUT_DISTURBANCE, PAYLOAD, SETPOINT, STATE_DISTURBANCE, TORQUE

# a controller's nominal model of a built-in kind always runs the built-in kernel, also in a loop rebound to a
# user plant's functions (where ``plant_fg`` is the user's); see setup._check_nominal_model
_builtin_plant_fg = plant_fg

# the metric accumulators of ``metrics.py``, same code, inlined into the loop
_add_error = numba.njit(nogil=True, inline="always")(python_function(mt.add_error))
_add_input = numba.njit(nogil=True, inline="always")(python_function(mt.add_input))


def _borrow(a):
    """The array ``a`` without its reference count (identity in Python).

    numba counts references to every array a variable holds, with an atomic operation each time an array is passed
    to an inlined helper; on the per-sample path that costs more than the arithmetic. A borrowed array has no
    meminfo, so those operations vanish. It is valid while ``a`` is alive: arguments are (the caller holds them),
    arrays allocated in the kernel are kept alive to its end by :func:`_keep`.
    """
    return a


@intrinsic
def _borrow_intrinsic(typingctx, a):
    if not isinstance(a, types.Array):
        return None

    def codegen(context, builder, signature, args):
        src = context.make_array(a)(context, builder, value=args[0])
        out = context.make_array(a)(context, builder)
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(out, name, getattr(src, name))
        return out._getvalue()

    return a(a), codegen


@overload(_borrow, jit_options={"cache": True})  # type: ignore[typeddict-unknown-key]
def _borrow_overload(a):
    return lambda a: _borrow_intrinsic(a)


@_inline
def _keep(owners):
    """Use ``owners`` here, so that the arrays borrowed from them stay allocated up to this point."""
    return len(owners)


def order_token(n: int) -> tuple:
    """The ``order`` argument of :func:`run_scenario` for a plant of order ``n``: a tuple of ``n`` zeros."""
    return (0.0,) * int(n)


OK = 0
NONFINITE_STATE = 1
OUT_OF_BOUNDS = 2
ERROR_BOUND = 3
NONFINITE_INPUT = 4

_BLOWUP = 1e9  # a state component beyond this is treated as diverged


@_inline
def _refresh(sch_t, sch_v, idx, cur, nxt, c):
    """Value ``cur[c]`` and next switching time ``nxt[c]`` (inf: none) of channel ``c`` at its piece ``idx[c]``."""
    cur[c] = sch_v[c, idx[c]]
    nxt[c] = sch_t[c, idx[c] + 1] if idx[c] + 1 < sch_t.shape[1] else np.inf


@_inline
def _advance(sch_t, sch_v, idx, cur, nxt, c, t, tol):
    """Move channel ``c`` to the piece holding at time ``t`` and refresh ``cur[c]``, ``nxt[c]``."""
    L = sch_t.shape[1]
    while idx[c] + 1 < L and sch_t[c, idx[c] + 1] <= t + tol:
        idx[c] += 1
    _refresh(sch_t, sch_v, idx, cur, nxt, c)


@_inline
def _next_plant_switch(nxt):
    """Earliest pending switch of the channels that act on the plant (payload, state disturbance, torque)."""
    return min(nxt[PAYLOAD], min(nxt[STATE_DISTURBANCE], nxt[TORQUE]))


@_inline
def _derivative(kind, pp, x, u, m, tau, d, dx):
    """Chain-of-integrators derivative (eq. 3) with acceleration disturbance ``d``."""
    n = x.shape[0]
    for i in range(n - 1):
        dx[i] = x[i + 1]
    dx[n - 1] = plant_accel(kind, pp, x, u, m, tau) + d


@_inline
def _rk4(kind, pp, x, u, m, tau, d, h, xs, k1, k2, k3, k4):
    """One classical RK4 step of size ``h`` (s), in place; ``xs``, ``k1`` .. ``k4`` are scratch, shape (n,)."""
    n = x.shape[0]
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
def _rk4_step(kind, pp, x, u, m, tau, d, h, w):
    """One classical RK4 step of size ``h`` (s), in place; ``w`` is scratch, shape (5, n)."""
    _rk4(kind, pp, x, u, m, tau, d, h, w[0], w[1], w[2], w[3], w[4])


@_inline
def _integrate(kind, pp, x, u, t0, t1, substeps, sch_t, sch_v, idx, cur, nxt, tol, xs, k1, k2, k3, k4):
    """Integrate the plant from ``t0`` to ``t1`` with input ``u`` held, splitting steps at switching times.

    The plant channels are advanced only when their next switch ``nxt`` is due (one comparison per step).
    """
    h = (t1 - t0) / substeps
    t = t0
    t_sw = _next_plant_switch(nxt)
    for s in range(substeps):
        t_end = t1 if s == substeps - 1 else t0 + (s + 1) * h
        while True:
            if t_sw <= t + tol:
                _advance(sch_t, sch_v, idx, cur, nxt, PAYLOAD, t, tol)
                _advance(sch_t, sch_v, idx, cur, nxt, STATE_DISTURBANCE, t, tol)
                _advance(sch_t, sch_v, idx, cur, nxt, TORQUE, t, tol)
                t_sw = _next_plant_switch(nxt)
            if t_sw < t_end - tol:
                _rk4(kind, pp, x, u, cur[PAYLOAD], cur[TORQUE], cur[STATE_DISTURBANCE], t_sw - t, xs, k1, k2, k3, k4)
                t = t_sw
            else:
                _rk4(kind, pp, x, u, cur[PAYLOAD], cur[TORQUE], cur[STATE_DISTURBANCE], t_end - t, xs, k1, k2, k3, k4)
                t = t_end
                break


@_inline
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


@_inline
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


@_inline
def _reference(pf_on, pf_a, z, r, ref):
    """``ref = (y_r, ..., y_r^(n))`` from the prefilter state ``z`` and set-point ``r``."""
    n = z.shape[0]
    if not pf_on:
        for i in range(n + 1):
            ref[i] = 0.0
        ref[0] = r
        return
    top = 0.0
    for i in range(n):
        ref[i] = z[i]
        top -= pf_a[i] * (z[i] - (r if i == 0 else 0.0))
    ref[n] = top


@_jit_loop
def run_scenario(
    order,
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

    ``order`` is a tuple of n zeros (``order_token(n)``): its length, the plant order, is part of the compiled
    type, so each order gets its own specialisation in which every loop over state components unrolls.

    ``cs`` (controller state) is advanced in place and holds the final state on return; ``metrics`` receives
    max|e|, IAE, |e|ss, |e|end, integral u^2 dt and total variation of u (NaN when the run diverged).
    """
    # no reference counting on the per-sample path (see _borrow); arguments are held by the caller
    pp, x0, xlo, xhi, cp, bp, cs, work = (
        _borrow(pp),
        _borrow(x0),
        _borrow(xlo),
        _borrow(xhi),
        _borrow(cp),
        _borrow(bp),
        _borrow(cs),
        _borrow(work),
    )
    sch_t, sch_v, pf_a, pf_np, E_Ts = _borrow(sch_t), _borrow(sch_v), _borrow(pf_a), _borrow(pf_np), _borrow(E_Ts)
    noise_std, ev_end, ev_ws, metrics = _borrow(noise_std), _borrow(ev_end), _borrow(ev_ws), _borrow(metrics)
    out_x, out_yref, out_ym, out_e = _borrow(out_x), _borrow(out_yref), _borrow(out_ym), _borrow(out_e)
    out_ucmd, out_u, out_m, out_w = _borrow(out_ucmd), _borrow(out_u), _borrow(out_m), _borrow(out_w)
    n = len(order)  # a compile-time constant (see order_token)
    C = sch_t.shape[0]
    tol = 1e-9 * Ts
    vectors = np.empty((10, n + 1))  # owns x, z, zt, xm, ref, xs, k1..k4
    channels = np.empty((2, C))  # owns cur, nxt
    E_own = np.empty((n, n))
    idx_own = np.zeros(C, dtype=np.int64)
    acc_own = mt.accumulator()
    nominal = ctrl.uses_nominal_model(ckind, cp)
    nominal_kind = int(cp[ctrl.SMC_KIND]) if nominal else 0
    nominal_own = cp[ctrl.SMC_HEAD + n :].copy() if nominal else np.zeros(1)
    x, z, zt, xm = _borrow(vectors[0, :n]), _borrow(vectors[1, :n]), _borrow(vectors[2, :n]), _borrow(vectors[3, :n])
    ref, xs, k1 = _borrow(vectors[4]), _borrow(vectors[5, :n]), _borrow(vectors[6, :n])
    k2, k3, k4 = _borrow(vectors[7, :n]), _borrow(vectors[8, :n]), _borrow(vectors[9, :n])
    cur, nxt = _borrow(channels[0]), _borrow(channels[1])  # value and next switching time (inf: none) per channel
    E, idx, acc, nominal_p = _borrow(E_own), _borrow(idx_own), _borrow(acc_own), _borrow(nominal_own)
    for i in range(n):
        x[i] = x0[i]
        z[i] = x0[i]  # prefilter state starts at x(0)
    L = sch_t.shape[1]
    for c in range(C):
        _advance(sch_t, sch_v, idx, cur, nxt, c, 0.0, tol)
    t_any = np.inf  # earliest pending switch of any channel
    for c in range(C):
        t_any = min(t_any, nxt[c])
    pf_on = pf_omega > 0.0
    noisy = False
    for i in range(n):
        if noise_std[i] > 0.0:
            noisy = True
    if noisy:
        np.random.seed(seed)
    u_prev = 0.0
    status = OK
    k = 0
    while True:
        t = k * Ts
        if t_any <= t + tol:  # a switch is due: advance every channel
            t_any = np.inf
            for c in range(C):
                _advance(sch_t, sch_v, idx, cur, nxt, c, t, tol)
                t_any = min(t_any, nxt[c])
        r = cur[SETPOINT]
        if not pf_on:
            z[0] = r
        _reference(pf_on, pf_a, z, r, ref)
        e = ref[0] - x[0]  # true tracking error, e = y_r - y
        ae = abs(e)
        _add_error(acc, k, N, Ts, ae)
        if record:
            for i in range(n):
                out_x[k, i] = x[i]
            out_yref[k] = ref[0]
            out_e[k] = e
            out_m[k] = cur[PAYLOAD]
            if record_weights:
                for i in range(cs.shape[0]):
                    out_w[k, i] = cs[i]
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
            xm[i] = x[i]
        if noisy:
            for i in range(n):
                if noise_std[i] > 0.0:
                    xm[i] += np.random.normal(0.0, noise_std[i])
        if quant > 0.0:
            xm[0] = quant * math.floor(xm[0] / quant + 0.5)
        xm[0] += cur[OUTPUT_DISTURBANCE]
        f_nom = 0.0
        g_nom = 0.0
        if nominal:
            if nominal_kind == GENERIC:  # the simulated user plant's own f and g
                f_nom, g_nom = plant_fg(nominal_kind, nominal_p, xm, cp[ctrl.SMC_M0])
            else:
                f_nom, g_nom = _builtin_plant_fg(nominal_kind, nominal_p, xm, cp[ctrl.SMC_M0])
        u_cmd = ctrl.command(ckind, cp, bp, cs, work, xm, ref, f_nom, g_nom)
        if not math.isfinite(u_cmd):
            status = NONFINITE_INPUT
            break
        u = min(max(u_cmd, ulo), uhi)  # the actuator limit, applied here only
        # plant over [t_k, t_k+1] first: the adaptation below does not touch the plant, and issued after the
        # plant step it no longer stands between the input and the RK4 chain in the processor's window
        t1 = (k + 1) * Ts
        _integrate(pkind, pp, x, u, t, t1, substeps, sch_t, sch_v, idx, cur, nxt, tol, xs, k1, k2, k3, k4)
        ctrl.update(ckind, cp, cs, work, u, Ts)
        _add_input(acc, k, t, ae, u, Ts, ev_end, ev_ws, end_start, tol)
        u_prev = u
        if record:
            out_ym[k] = xm[0]
            out_ucmd[k] = u_cmd
            out_u[k] = u
        # prefilter over [t_k, t_k+1]
        if pf_on:
            if nxt[SETPOINT] < t1 - tol:
                # exact prefilter, split at set-point switches inside the sample
                tp = t
                while idx[SETPOINT] + 1 < L and sch_t[SETPOINT, idx[SETPOINT] + 1] < t1 - tol:
                    t_sw = sch_t[SETPOINT, idx[SETPOINT] + 1]
                    _prefilter_transition(pf_np, pf_omega, t_sw - tp, E)
                    _prefilter_apply(E, z, sch_v[SETPOINT, idx[SETPOINT]], zt)
                    tp = t_sw
                    idx[SETPOINT] += 1
                _refresh(sch_t, sch_v, idx, cur, nxt, SETPOINT)
                _prefilter_transition(pf_np, pf_omega, t1 - tp, E)
                _prefilter_apply(E, z, cur[SETPOINT], zt)
            else:
                _prefilter_apply(E_Ts, z, cur[SETPOINT], zt)
        k += 1
        for i in range(n):
            if not math.isfinite(x[i]) or abs(x[i]) > _BLOWUP:
                status = NONFINITE_STATE
            elif x[i] <= xlo[i] or x[i] >= xhi[i]:
                status = OUT_OF_BOUNDS
        if status != OK:
            if record:
                for i in range(n):
                    out_x[k, i] = x[i]
            break
    if status == OK:
        mt.finish(acc, N, Ts, metrics)
    else:
        for i in range(metrics.shape[0]):
            metrics[i] = np.nan
    if record:
        # the samples the run did not reach are NaN (the caller need not pre-fill the outputs)
        first_sample = k if status == NONFINITE_STATE or status == OUT_OF_BOUNDS else k + 1  # y_r, e, m, weights
        first_input = k + 1 if status == OK else k  # measured y, commanded and applied u
        for j in range(k + 1, N + 1):
            for i in range(n):
                out_x[j, i] = np.nan
        for j in range(first_sample, N + 1):
            out_yref[j] = np.nan
            out_e[j] = np.nan
            out_m[j] = np.nan
            if record_weights:
                for i in range(cs.shape[0]):
                    out_w[j, i] = np.nan
        for j in range(first_input, N + 1):
            out_ym[j] = np.nan
            out_ucmd[j] = np.nan
            out_u[j] = np.nan
    _keep((vectors, channels, E_own, idx_own, acc_own, nominal_own))
    return status, k


_PLANT_DEPENDENT = ("_derivative", "_rk4", "_rk4_step", "_integrate", "run_scenario")
