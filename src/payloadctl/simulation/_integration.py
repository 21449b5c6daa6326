"""The plant's integration in the loop: RK4 over lanes, and steps split exactly at the plant's switching times.

These functions call the plant (``plant_accel``), so for an :class:`~payloadctl.plants.InputAffinePlant` they are
rebuilt with the user's functions like the loop itself (``_loop._PLANT_DEPENDENT``, ``_kernels.py``): the copies
take ``_loop``'s globals, which import everything these use. ``_integrate`` (every lane, no law in it) is compiled
on its own and inlined by LLVM into every law's loop; ``integrate_sample`` and ``_rk4_step`` run one scenario's
plant outside the loop (the simulated servo, the Gymnasium environment, the integrator's order test).
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._jit import jit_inline as _inline
from .._jit import jit_loop_leaf as _loop_leaf
from ..plants import plant_accel
from ..schedules import PAYLOAD, STATE_DISTURBANCE, TORQUE
from ._channels import _PLANT_CHANNELS, _advance, _next_plant_switch

_ONE_INPUT = (0.0,)
"""The inputs token of a single-input plant step (see :func:`_rk4`)."""


@_inline
def _rk4(kind, pp, x, u, cur, hh, xs, k, ks, lo, hi, L, n, inputs):
    """One classical RK4 step of size ``hh[l]`` (s) for lanes ``lo <= l < hi`` of ``L``, in place.

    ``x`` is flat (component ``i`` of lane ``l`` at ``i * L + l``: LLVM then knows that the components of a lane
    do not overlap, and vectorises the loop over lanes); ``hh`` has shape (L,); ``u`` holds one row of L lanes
    per plant input (``inputs`` is a token, a tuple of one entry per input: its length is a constant, so a
    single-input loop has no trace of the second); the payload, torque and disturbance are ``cur``'s, the
    second input (a torque, N m) adds to the scheduled torque; ``xs`` and ``k`` (the stage's point and
    derivative) are scratch of the shape of ``x``, ``ks`` accumulates k1 + 2 k2 + 2 k3 + k4. The four stages are
    one loop, so the plant is inlined once. ``kind``, ``L`` and ``n`` are compile-time constants in the loop (see
    ``run_lanes``): the loops over components unroll, and the loop over lanes has a straight body, which LLVM
    vectorises.
    """
    for l in range(lo, hi):
        m, tau, d, h = cur[PAYLOAD * L + l], cur[TORQUE * L + l], cur[STATE_DISTURBANCE * L + l], hh[l]
        if len(inputs) > 1:  # eq. (1)'s tau: the scheduled torque plus the micro-actuator's
            tau += u[L + l]
        for i in range(n):
            xs[i * L + l] = x[i * L + l]
            ks[i * L + l] = 0.0
        for stage in range(4):
            # the chain-of-integrators derivative (eq. 3) at the stage's point, with acceleration disturbance d
            for i in range(n - 1):
                k[i * L + l] = xs[(i + 1) * L + l]
            k[(n - 1) * L + l] = plant_accel(kind, pp, xs, l, L, u[l], m, tau) + d
            w = 2.0 if stage == 1 or stage == 2 else 1.0  # k1 + 2 k2 + 2 k3 + k4
            c = h if stage == 2 else 0.5 * h  # the next stage's point: x + c k
            for i in range(n):
                ks[i * L + l] += w * k[i * L + l]
                xs[i * L + l] = x[i * L + l] + c * k[i * L + l]
        for i in range(n):
            x[i * L + l] += (h / 6.0) * ks[i * L + l]


@jit
def _rk4_step(kind, pp, x, u, m, tau, d, h):
    """One classical RK4 step of size ``h`` (s) of one state ``x`` (n,), in place (the loop's own step)."""
    ws = np.empty((3, x.shape[0]))
    cur = np.zeros(5)  # the schedule channels of schedules.py; the plant reads three
    cur[PAYLOAD], cur[STATE_DISTURBANCE], cur[TORQUE] = m, d, tau
    uh = np.array([u, h])
    _rk4(kind, pp, x, uh[0:1], cur, uh[1:2], ws[0], ws[1], ws[2], 0, 1, 1, x.shape[0], _ONE_INPUT)


@jit
def _integrate_lane(kind, pp, x, u, t0, t1, substeps, sch_t, sch_v, s, idx, cur, nxt, tol, xs, k, ks, hh, l, L, n,
                    inputs):  # fmt: skip
    """Integrate lane ``l`` of ``L`` from ``t0`` to ``t1`` with its inputs (``u[l]``, and ``u[L + l]`` for a second
    input, see :func:`_rk4`) held, splitting steps at switching times.

    The plant channels are advanced only when their next switch ``nxt`` is due (one comparison per step).
    """
    h = (t1 - t0) / substeps
    t = t0
    t_sw = _next_plant_switch(nxt, l)
    for j in range(substeps):
        t_end = t1 if j == substeps - 1 else t0 + (j + 1) * h
        while True:
            if t_sw <= t + tol:
                for c in _PLANT_CHANNELS:  # one inlined copy of _advance, not three (compile time)
                    _advance(sch_t, sch_v, s, idx, cur, nxt, c, l, t, tol)
                t_sw = _next_plant_switch(nxt, l)
            stop = t_sw if t_sw < t_end - tol else t_end  # a switch inside the step splits it
            hh[l] = stop - t
            _rk4(kind, pp, x, u, cur, hh, xs, k, ks, l, l + 1, L, n, inputs)
            t = stop
            if stop == t_end:
                break


@_loop_leaf
def _integrate(kind, order, lanes, inputs, pp, x, u, t0, t1, substeps, sch_t, sch_v, sid, idx, cur, nxt, tol, xs, k,
               ks, hh, xsave, split):  # fmt: skip
    """Integrate every lane from ``t0`` to ``t1`` with its inputs held (``u``: one row of lanes per entry of the
    token ``inputs``, see :func:`_rk4`).

    All lanes take the same RK4 steps, a loop over lanes; a lane with a plant switch before ``t1`` is then
    integrated again from its saved state on its own, its steps split at the switching times.
    """
    n, L = len(order), len(lanes)
    any_split = False
    for l in range(L):
        split[l] = _next_plant_switch(nxt, l) < t1 - tol
        any_split = any_split or split[l]
    if any_split:
        for j in range(x.shape[0]):
            xsave[j] = x[j]
    h = (t1 - t0) / substeps
    t = t0
    for j in range(substeps):
        t_end = t1 if j == substeps - 1 else t0 + (j + 1) * h
        for l in range(L):
            hh[l] = t_end - t
        _rk4(kind, pp, x, u, cur, hh, xs, k, ks, 0, L, L, n, inputs)
        t = t_end
    if any_split:
        for l in range(L):
            if split[l]:
                for j in range(l, x.shape[0], L):
                    x[j] = xsave[j]
                _integrate_lane(
                    kind, pp, x, u, t0, t1, substeps, sch_t, sch_v, sid[l], idx, cur, nxt, tol, xs, k, ks, hh, l, L, n,
                    inputs,
                )  # fmt: skip


@jit
def integrate_sample(kind, pp, x, u, t0, t1, substeps, sch_t, sch_v, idx, cur, nxt, tol):
    """One scenario's plant from ``t0`` to ``t1`` (s) with ``u`` held, exactly as in the loop; in place.

    ``x`` (n,), ``pp`` (parameters,), ``sch_t``/``sch_v`` (channels, pieces); ``idx``, ``cur``, ``nxt`` (channels,)
    are the schedule position, value and next switching time, advanced in place.
    """
    C = sch_t.shape[0]
    w = np.empty((3, x.shape[0]))
    hh = np.empty(1)
    uu = np.full(1, u)
    _integrate_lane(
        kind, pp, x, uu, t0, t1, substeps,
        sch_t.reshape((1, C, sch_t.shape[1])), sch_v.reshape((1, C, sch_v.shape[1])), 0,
        idx.reshape((C, 1)), cur, nxt.reshape((C, 1)), tol, w[0], w[1], w[2], hh, 0, 1, x.shape[0], _ONE_INPUT,
    )  # fmt: skip
