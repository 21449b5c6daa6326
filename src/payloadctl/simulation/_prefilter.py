"""The loop's reference: the critically damped prefilter ``(s + omega)^n``, exact over a sample and across a set-point
switch inside one, and ``(y_r, ..., y_r^(n))`` from its state."""

from __future__ import annotations

import math

from .._jit import jit
from .._jit import jit_inline as _inline
from ..schedules import SETPOINT
from ._channels import _refresh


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
def _prefilter_apply(E, z, r, zt, l, L, n):
    """``z <- r e1 + E (z - r e1)`` in lane ``l`` of ``L`` (flat ``z``): the exact response to a set-point ``r``."""
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += E[a, b] * (z[b * L + l] - (r if b == 0 else 0.0))
        zt[a * L + l] = acc
    for a in range(n):
        z[a * L + l] = zt[a * L + l] + (r if a == 0 else 0.0)


@_inline
def _reference(pf_on, pf_a, z, r, ref, l, L, n):
    """Lane ``l``'s ``(y_r, ..., y_r^(n))`` into flat ``ref`` from the prefilter state ``z`` and set-point ``r``."""
    if not pf_on:
        for i in range(n + 1):
            ref[i * L + l] = 0.0
        ref[l] = r
        return
    top = 0.0
    for i in range(n):
        ref[i * L + l] = z[i * L + l]
        top -= pf_a[i] * (z[i * L + l] - (r if i == 0 else 0.0))
    ref[n * L + l] = top


@_inline
def _prefilter_step(pf_np, pf_omega, E_Ts, E, z, zt, zsave, sch_t, sch_v, sid, idx, cur, nxt, t, t1, tol, L, n):
    """Every lane's prefilter over ``[t, t1]``; a lane with a set-point switch inside is split at it, exactly."""
    any_split = False
    for l in range(L):
        any_split = any_split or nxt[SETPOINT, l] < t1 - tol
    if any_split:
        for j in range(z.shape[0]):
            zsave[j] = z[j]
    for l in range(L):
        _prefilter_apply(E_Ts, z, cur[SETPOINT * L + l], zt, l, L, n)
    if not any_split:
        return
    _prefilter_split(pf_np, pf_omega, E, z, zt, zsave, sch_t, sch_v, sid, idx, cur, nxt, t, t1, tol)


@jit
def _prefilter_split(pf_np, pf_omega, E, z, zt, zsave, sch_t, sch_v, sid, idx, cur, nxt, t, t1, tol):
    """The prefilter of the lanes with a set-point switch inside ``[t, t1]``, from their saved states, exactly."""
    L = nxt.shape[1]
    n = E.shape[0]
    Ls = sch_t.shape[2]
    for l in range(L):
        if nxt[SETPOINT, l] < t1 - tol:
            s = sid[l]
            for j in range(l, z.shape[0], L):
                z[j] = zsave[j]
            tp = t
            while idx[SETPOINT, l] + 1 < Ls and sch_t[s, SETPOINT, idx[SETPOINT, l] + 1] < t1 - tol:
                t_sw = sch_t[s, SETPOINT, idx[SETPOINT, l] + 1]
                _prefilter_transition(pf_np, pf_omega, t_sw - tp, E)
                _prefilter_apply(E, z, sch_v[s, SETPOINT, idx[SETPOINT, l]], zt, l, L, n)
                tp = t_sw
                idx[SETPOINT, l] += 1
            _refresh(sch_t, sch_v, s, idx, cur, nxt, SETPOINT, l)
            _prefilter_transition(pf_np, pf_omega, t1 - tp, E)
            _prefilter_apply(E, z, cur[SETPOINT * L + l], zt, l, L, n)
