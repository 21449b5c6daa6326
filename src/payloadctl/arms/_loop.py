"""The closed loop of an arm: the engine's lanes, one per joint, and the arm's RK4 under them.

An arm of ``J`` joints runs in ``La`` arm-lanes side by side; each joint of each arm is a **joint-lane** of the
simulation engine, ``kl = j * La + a`` of ``L = J * La``. With that numbering the arm's flat state
(``q_j`` of arm-lane ``a`` at ``j * La + a``, ``dq_j`` at ``(J + j) * La + a``, see ``_kernels.py``) *is* the
engine's state of ``L`` second-order lanes (component ``i`` of lane ``kl`` at ``i * L + kl``), and the joint
torques (``tau_j`` at ``j * La + a``) are the engine's inputs. So the engine's pieces run on the joint-lanes
unchanged, from the same definitions as a one-joint run: the schedules (``advance_all``: one row of schedules
per joint, the set-point its own, the payload the arm's), the prefilter and reference (``prefilter_step``,
``reference``), the metrics accumulators (``metrics.add_error``, ``add_input``, ``finish``: metrics per joint),
and the control law's ``command`` and ``update`` (one law per joint, each with its own parameters and state).

What is the arm's own: the plant step (``arm_rk4_lanes`` with the payload switched exactly inside a sample),
the controller structure that maps the joint laws' outputs to torques (decentralised: the outputs are the
torques; computed torque: ``tau = M(q, m) v + C dq + g(q, m) + D dq`` with ``v`` the laws' outputs;
gravity compensation: ``tau = u + g(q, m)``; adaptive computed torque: ``tau = tau_links(q, dq, q_r', q_r'') +
Y_p pi_hat + D dq + u`` with ``q_r'``, ``q_r''`` from the laws' ``work`` rows and the payload estimate ``pi_hat``
the arm's controller state, advanced by ``pi_hat' = -Gamma Y_p' s``), the torque limits, the task-space error of
the tool, and divergence, which retires every joint of an arm together.
"""

from __future__ import annotations

import math

import numpy as np

from .. import metrics as mt
from .._jit import jit_exact_leaf as _loop_leaf
from .._jit import jit_exact_loop as _jit_loop
from .._jit import jit_inline
from ..schedules import CHANNELS, PAYLOAD, SETPOINT
from ..simulation.engine import (
    ERROR_BOUND,
    NONFINITE_INPUT,
    NONFINITE_STATE,
    OK,
    OUT_OF_BOUNDS,
    add_error,
    add_input,
    advance_all,
    advance_channel,
    count,
    prefilter_step,
    reference,
    stack,
)
from ._kernels import arm_inverse_dynamics_lanes, scratch_size
from ._lanes import BLOCK, HEAD, sincos, up
from ._rk4 import arm_rk4_lanes, rk4_scratch_size
from ._slotine_li import (
    arm_reference_dynamics_lanes,
    arm_reference_payload_regressor_lanes,
    reference_dynamics_scratch_size,
    reference_regressor_scratch_size,
)

DECENTRALISED = 0
COMPUTED_TORQUE = 1
GRAVITY_COMPENSATION = 2
ADAPTIVE_COMPUTED_TORQUE = 3
P = 10  # the payload's inertial parameters, adapted by ADAPTIVE_COMPUTED_TORQUE

law = None
"""The joint law's kernel module; ``run_arm_lanes`` is compiled against each law in turn (``_arm_kernels``)."""

ADAPTS_PAYLOAD = True
"""Whether the law runs under ``ADAPTIVE_COMPUTED_TORQUE`` (its joint laws are ``SlotineLi``): set per law in the
loop's compiled copy (``control._kernel``), so that the adaptive structure's code is compiled into that law's loop
only (numba drops a branch on a constant before typing it)."""

_BLOWUP = 1e9
_CHANNEL_ROWS = (0.0,) * len(CHANNELS)
_PARAMETER_ROWS = (0.0,) * P


@jit_inline
def tool_point(params, x, a, La, J):
    """Tool position (m, base frame) of arm-lane ``a`` of ``La`` with joint angles ``x[j * La + a]``.

    Folded from the tool inwards: a point of frame ``i`` is ``p_i + Rx(alpha_i) Rz(theta_i + q_i) v`` in frame
    ``i - 1`` (the modified Denavit-Hartenberg frames of ``_pack.py``).
    """
    v0, v1, v2 = params[4], params[5], params[6]
    for jj in range(J):
        i = J - 1 - jj
        b = HEAD + BLOCK * i
        s, c = sincos(params[b + 2] + x[i * La + a])
        w0, w1, w2 = up(params[b], params[b + 1], c, s, v0, v1, v2)
        v0, v1, v2 = params[b + 3] + w0, params[b + 4] + w1, params[b + 5] + w2
    return v0, v1, v2


@jit_inline
def _arm_state_status(x, xlo, xhi, a, La, J):
    """OK, or why arm-lane ``a``'s state left its box (a non-finite component wins over one out of bounds)."""
    st = OK
    for i in range(2 * J):
        xi = x[i * La + a]
        if not math.isfinite(xi) or abs(xi) > _BLOWUP:
            st = NONFINITE_STATE
        elif (xi <= xlo[i] or xi >= xhi[i]) and st == OK:
            st = OUT_OF_BOUNDS
    return st


# _integrate_arms, _torques and _retire_arm are loop leaves (compiled on their own, inlined by LLVM): numba then
# types them once instead of inside every arm loop; the arm loop of a 2-joint PID compiled in 6.5 s instead of 8.2
# s (with _first and _outward as kernels), the same bits and batch throughput (measured with
# benchmarks/bench_cold_start.py; the commit history gives the figures)
@_loop_leaf
def _integrate_arms(params, x, tau, mvec, t, t1, substeps, sch_t, sch_v, sid, idx, cur, nxt, tol, xsave, split,
                    scratch, La, J, L):  # fmt: skip
    """Every arm-lane from ``t`` to ``t1`` with its torques held; an arm whose payload switches inside is then
    integrated again from its saved state on its own, its steps split at the switching times (exactly)."""
    any_split = False
    for a in range(La):
        mvec[a] = cur[PAYLOAD * L + a]  # the payload row of joint 0 (every joint's row holds the arm's payload)
        split[a] = nxt[PAYLOAD, a] < t1 - tol
        any_split = any_split or split[a]
    if any_split:
        for j in range(2 * J * La):
            xsave[j] = x[j]
    h = (t1 - t) / substeps
    tt = t
    for j in range(substeps):
        t_end = t1 if j == substeps - 1 else t + (j + 1) * h
        arm_rk4_lanes(params, x, tau, mvec, t_end - tt, scratch, 0, La, La, J)
        tt = t_end
    if not any_split:
        return
    for a in range(La):
        if not split[a]:
            continue
        for i in range(2 * J):
            x[i * La + a] = xsave[i * La + a]
        tt = t
        for j in range(substeps):
            t_end = t1 if j == substeps - 1 else t + (j + 1) * h
            while True:
                if nxt[PAYLOAD, a] <= tt + tol:
                    advance_channel(sch_t, sch_v, sid[a], idx, cur, nxt, PAYLOAD, a, tt, tol)
                    mvec[a] = cur[PAYLOAD * L + a]
                t_sw = nxt[PAYLOAD, a]
                stop = t_sw if t_sw < t_end - tol else t_end
                arm_rk4_lanes(params, x, tau, mvec, stop - tt, scratch, a, a + 1, La, J)
                tt = stop
                if stop == t_end:
                    break


@_loop_leaf
def _torques(structure, params, x, ucmd, mhat, tau, xg, dyn, La, J, L):
    """Joint torques (N m, before the limits) from the joint laws' outputs ``ucmd`` by the controller structure."""
    if structure == DECENTRALISED:
        for kl in range(L):
            tau[kl] = ucmd[kl]
        return
    if structure == COMPUTED_TORQUE:  # tau = M(q, m) v + C(q, dq) dq + g(q, m) + D dq, v the laws' outputs
        arm_inverse_dynamics_lanes(params, x, ucmd, mhat, tau, dyn, 0, La, La, J)
        for j in range(J):
            damping = params[HEAD + BLOCK * j + 16]
            for a in range(La):
                tau[j * La + a] += damping * x[(J + j) * La + a]
        return
    for j in range(J):  # gravity compensation: tau = u + g(q, m), the bias at dq = 0
        for a in range(La):
            xg[j * La + a] = x[j * La + a]
            xg[(J + j) * La + a] = 0.0
    arm_inverse_dynamics_lanes(params, xg, None, mhat, tau, dyn, 0, La, La, J)
    for kl in range(L):
        tau[kl] += ucmd[kl]


@_loop_leaf
def _adaptive_torques(params, targets, x, work, est, ucmd, tau, vr, ar, mzero, yreg, dyn, rsc, La, J, L):
    """Adaptive computed torque (Slotine and Li 1987, eq. 8): ``tau = M a + C(q, dq) v + g`` of the links at the
    reference motion ``v = q_r'``, ``a = q_r''`` (the laws' ``work`` rows 0 and 1), plus ``Y_p(q, dq, v, a) pi_hat``
    of the payload estimate, plus ``D dq`` and the laws' outputs ``-K_D s``; ``Y_p`` into ``yreg``."""
    for kl in range(L):
        vr[kl] = work[kl]
        ar[kl] = work[L + kl]
    arm_reference_dynamics_lanes(params, x, vr, ar, mzero, tau, dyn, 0, La, La, J)
    arm_reference_payload_regressor_lanes(params, targets, x, vr, ar, yreg, rsc, 0, La, La, J)
    for j in range(J):
        damping = params[HEAD + BLOCK * j + 16]
        for a in range(La):
            t = tau[j * La + a]
            for k in range(P):
                t += yreg[(j * P + k) * La + a] * est[k * La + a]
            tau[j * La + a] = t + damping * x[(J + j) * La + a] + ucmd[j * La + a]


@_loop_leaf
def _adapt(work, yreg, gain, floor, est, Ts, La, J, L):
    """``pi_hat += -Ts Gamma Y_p' s`` (eq. 9 by forward Euler, ``s`` the laws' ``work`` row 2), then the mass
    estimate kept at or above ``floor`` (0 with the projection, -inf without)."""
    for k in range(P):
        for a in range(La):
            ys = 0.0
            for j in range(J):
                ys += yreg[(j * P + k) * La + a] * work[2 * L + j * La + a]
            est[k * La + a] -= Ts * gain[k * La + a] * ys
    for a in range(La):
        est[a] = max(est[a], floor[a])


@_jit_loop
def run_arm_lanes(joints, lanes, lo, hi, arm, controller, signals, grid, outputs):
    """Run arm scenarios ``lo <= s < hi``, ``len(lanes)`` at a time, each ``N`` samples of ``Ts`` s.

    - ``arm = (params, x0, xlo, xhi, tau_max)``: the arm's kernel parameters (shared), initial states (S, 2J),
      the state box (2J,) and the torque limits (J,), N m;
    - ``controller = (cp, bp, cs, work_size, structure, model_payload, adaptation)``: the joint laws' parameters,
      bases and states (one row per joint of each scenario, row ``s * J + j``), the structure (``DECENTRALISED``
      ...), the payload (S,) its model uses (kg; NaN: the true payload) and ``adaptation = (targets, gain, floor,
      estimate)`` of ``ADAPTIVE_COMPUTED_TORQUE``: the regressor's frames (``regressor.regressor_targets``), the
      diagonal of Gamma (S, 10), the lowest mass estimate (S,) and the payload estimate (S, 10), read at the start
      and written back as it is at the end (or where the run diverged);
    - ``signals = (sch_t, sch_v)``: packed schedules, one row per joint;
    - ``grid = (Ts, N, substeps, pf_omega, pf_a, pf_np, E_Ts, max_error, max_tool, ev_end, ev_ws, end_start)``,
      the error bound (rad) per joint row, the tool's error bound (m) and the event windows per scenario;
    - ``outputs = (record, out_x, out_ref, out_u, out_m, out_tool, metrics, task, status, last, out_est)``:
      recorded trajectories (filled where reached), metrics per joint row, task-space metrics (S, 2: max and mean
      of the tool's distance to its reference point, m), status and last sample per scenario, and the recorded
      payload estimate (S, N + 1, 10) of ``ADAPTIVE_COMPUTED_TORQUE``.

    ``joints`` and ``lanes`` are tuples of zeros whose lengths (J, La) are compiled in.
    """
    params, x0, xlo, xhi, tau_max = arm
    cp, bp, cs, work_size, structure, model_payload, adaptation = controller
    targets, gains, floors, estimate = adaptation
    sch_t, sch_v = signals
    Ts, N, substeps, pf_omega, pf_a, pf_np, E_Ts, max_error, max_tool, ev_end, ev_ws, end_start = grid
    record, out_x, out_ref, out_u, out_m, out_tool, metrics, task, status, last, out_est = outputs
    J, La = len(joints), len(lanes)
    L = J * La
    # plain int64s for _retire_arm (with count(k), count(st) at the calls: numba types both as literal 0 on some
    # paths): one compilation of it, not one per literal count, status or sample
    La64, J64, st_bound, st_input = count(La), count(J), count(ERROR_BOUND), count(NONFINITE_INPUT)
    n = 2
    Ns = cs.shape[1]
    tol = 1e-9 * Ts
    jl = joints + joints
    x, z, zt, xm = stack(jl, lanes), stack(jl, lanes), stack(jl, lanes), stack(jl, lanes)
    xsave, zsave, xg = stack(jl, lanes), stack(jl, lanes), stack(jl, lanes)
    ref = stack(jl + joints, lanes)
    cur = np.empty(len(_CHANNEL_ROWS) * L)
    sums = np.empty(len(law.SCRATCH_ROWS) * L)
    model = np.zeros(4 * L)
    ucmd, tau, uu, ulaw = stack(joints, lanes), stack(joints, lanes), stack(joints, lanes), stack(joints, lanes)
    ael, t_any, maxel = stack(joints, lanes), stack(joints, lanes), stack(joints, lanes)
    row = (0.0,)
    mvec, mhat, tool_max, tool_iae = stack(row, lanes), stack(row, lanes), stack(row, lanes), stack(row, lanes)
    tool_now = stack(row, lanes)
    cpl, bpl = np.empty(cp.shape[1] * L), np.empty(bp.shape[1] * L)
    csl, work = np.empty(max(Ns, 1) * L), np.empty(max(work_size, 1) * L)
    C = len(_CHANNEL_ROWS)
    nxt, idx = np.empty((C, L)), np.zeros((C, L), dtype=np.int64)
    acc = mt.accumulator(L)
    sid, sida = np.zeros(L, dtype=np.int64), np.zeros(La, dtype=np.int64)
    live, split = np.zeros(La, dtype=np.bool_), np.zeros(La, dtype=np.bool_)
    E = np.empty((n, n))
    dyn = np.empty(rk4_scratch_size(J) * La)
    dyn2 = np.empty(scratch_size(J) * La)
    est, gain, floor = stack(_PARAMETER_ROWS, lanes), stack(_PARAMETER_ROWS, lanes), stack(row, lanes)
    vr, ar, mzero = stack(joints, lanes), stack(joints, lanes), stack(row, lanes)
    yreg = np.empty(P * J * La)
    dyn3 = np.empty(reference_dynamics_scratch_size(J) * La)
    rsc = np.empty(reference_regressor_scratch_size(J) * La)
    for a in range(La):
        mzero[a] = 0.0  # the links alone: the payload is the estimate's
    for kl in range(L):
        model[L + kl] = 1.0  # the joint laws see a unit double integrator as their model (f = 0, g = 1)
    pf_on = pf_omega > 0.0
    for g0 in range(lo, hi, La):
        used = min(La, hi - g0)
        for a in range(La):
            s = g0 + min(a, used - 1)  # lanes past the last scenario repeat it, and are never written back
            sida[a] = s
            live[a] = a < used
            tool_max[a] = 0.0
            tool_iae[a] = 0.0
            floor[a] = floors[s]
            for k in range(P):
                est[k * La + a] = estimate[s, k]
                gain[k * La + a] = gains[s, k]
            for i in range(2 * J):
                x[i * La + a] = x0[s, i]
            for j in range(J):
                kl = j * La + a
                r = s * J + j
                sid[kl] = r
                z[kl] = x0[s, j]  # the joint's prefilter starts at its (q, dq) of x(0)
                z[L + kl] = x0[s, J + j]
                for i in range(cp.shape[1]):
                    cpl[i * L + kl] = cp[r, i]
                for i in range(bp.shape[1]):
                    bpl[i * L + kl] = bp[r, i]
                for i in range(Ns):
                    csl[i * L + kl] = cs[r, i]
                for i in range(work_size):
                    work[i * L + kl] = 0.0
                maxel[kl] = max_error[r]
                for i in range(acc.shape[0]):
                    acc[i, kl] = 0.0
                for c in range(C):
                    idx[c, kl] = 0
                t_any[kl] = advance_all(sch_t, sch_v, r, idx, cur, nxt, kl, 0.0, tol)
                uu[kl] = 0.0
        k = 0
        while True:
            t = k * Ts
            for kl in range(L):
                if t_any[kl] <= t + tol:
                    t_any[kl] = advance_all(sch_t, sch_v, sid[kl], idx, cur, nxt, kl, t, tol)
            for j in range(2 * L):
                xm[j] = x[j]
            for kl in range(L):
                rr = cur[SETPOINT * L + kl]
                if not pf_on:
                    z[kl] = rr
                reference(pf_on, pf_a, z, rr, ref, kl, L, n)
                ael[kl] = abs(ref[kl] - xm[kl])
                add_error(acc, kl, k, N, Ts, ael[kl], ael[kl])
            w = 0.5 * Ts if (k == 0 or k == N) else Ts
            for a in range(La):
                p0, p1, p2 = tool_point(params, x, a, La, J)
                r0, r1, r2 = tool_point(params, ref, a, La, J)  # ref's first J*La values are the joints' y_r
                dist = math.sqrt((p0 - r0) ** 2 + (p1 - r1) ** 2 + (p2 - r2) ** 2)
                tool_now[a] = dist
                tool_max[a] = max(tool_max[a], dist)
                tool_iae[a] += w * dist
                if record and live[a]:
                    s = sida[a]
                    out_tool[s, k] = dist
                    out_m[s, k] = cur[PAYLOAD * L + a]
                    for i in range(2 * J):
                        out_x[s, k, i] = x[i * La + a]
                    for j in range(J):
                        out_ref[s, k, j] = ref[j * La + a]
                    if ADAPTS_PAYLOAD:
                        for i in range(P):
                            out_est[s, k, i] = est[i * La + a]
            for a in range(La):
                if live[a]:
                    for j in range(J):
                        if ael[j * La + a] > maxel[j * La + a] and live[a]:
                            live[a] = False
                            _retire_arm(sida[a], a, La64, J64, st_bound, count(k), csl, cs, metrics, task, status, last)
                    if tool_now[a] > max_tool[sida[a]] and live[a]:  # the tool strayed: the arm is lost
                        live[a] = False
                        _retire_arm(sida[a], a, La64, J64, st_bound, count(k), csl, cs, metrics, task, status, last)
            if k == N:
                if record:
                    for a in range(La):
                        if live[a]:
                            for j in range(J):
                                out_u[sida[a], k, j] = uu[j * La + a]
                break
            law.command(cpl, bpl, csl, work, sums, xm, ref, model, ucmd, L, n)
            if ADAPTS_PAYLOAD:  # the structure is ADAPTIVE_COMPUTED_TORQUE (ArmController: SlotineLi laws)
                _adaptive_torques(params, targets, xm, work, est, ucmd, tau, vr, ar, mzero, yreg, dyn3, rsc, La, J, L)
            else:
                for a in range(La):
                    mp = model_payload[sida[a]]
                    mhat[a] = cur[PAYLOAD * L + a] if math.isnan(mp) else mp
                _torques(structure, params, xm, ucmd, mhat, tau, xg, dyn2, La, J, L)
            for a in range(La):
                if live[a]:
                    for j in range(J):
                        if not math.isfinite(tau[j * La + a]) and live[a]:
                            live[a] = False
                            _retire_arm(sida[a], a, La64, J64, st_input, count(k), csl, cs, metrics, task, status, last)
            for j in range(J):
                for a in range(La):
                    kl = j * La + a
                    uu[kl] = min(max(tau[kl], -tau_max[j]), tau_max[j])  # the torque limit, applied here only
                    # what the joint's law applied: the torque (decentralised), the torque less gravity, or v
                    ulaw[kl] = uu[kl] - (tau[kl] - ucmd[kl]) if structure != COMPUTED_TORQUE else ucmd[kl]
            t1 = (k + 1) * Ts
            _integrate_arms(params, x, uu, mvec, t, t1, substeps, sch_t, sch_v, sid, idx, cur, nxt, tol, xsave,
                            split, dyn, La, J, L)  # fmt: skip
            law.update(cpl, csl, work, sums, xm, ref, model, ulaw, Ts, L, n)
            if ADAPTS_PAYLOAD:
                _adapt(work, yreg, gain, floor, est, Ts, La, J, L)
                for a in range(La):
                    if live[a]:  # the estimate as it is now: the state written back, also if the arm diverges later
                        for i in range(P):
                            estimate[sida[a], i] = est[i * La + a]
            for j in range(J):
                for a in range(La):
                    kl, s = j * La + a, sida[a]
                    lim = mt.at_input_limit(tau[kl], -tau_max[j], tau_max[j])  # at the joint's torque limit
                    add_input(acc, kl, k, t, ael[kl], ael[kl], uu[kl], Ts, ev_end[s], ev_ws[s], end_start, tol, lim)
            if record:
                for a in range(La):
                    if live[a]:
                        for j in range(J):
                            out_u[sida[a], k, j] = uu[j * La + a]
            if pf_on:
                prefilter_step(
                    pf_np, pf_omega, E_Ts, E, z, zt, zsave, sch_t, sch_v, sid, idx, cur, nxt, t, t1, tol, L, n
                )
            k += 1
            any_live = False
            for a in range(La):
                if live[a]:
                    st = _arm_state_status(x, xlo, xhi, a, La, J)
                    if st != OK:
                        live[a] = False
                        if record:
                            for i in range(2 * J):
                                out_x[sida[a], k, i] = x[i * La + a]
                        _retire_arm(sida[a], a, La64, J64, count(st), count(k), csl, cs, metrics, task, status, last)
                    any_live = any_live or live[a]
            if not any_live:
                break
        for a in range(La):
            if live[a]:  # completed
                s = sida[a]
                for j in range(J):
                    kl = j * La + a
                    mt.finish(acc, kl, N, Ts, metrics[s * J + j])
                    for i in range(Ns):
                        cs[s * J + j, i] = csl[i * L + kl]
                task[s, 0] = tool_max[a]
                task[s, 1] = tool_iae[a] / (N * Ts)
                status[s] = OK
                last[s] = k


@_loop_leaf
def _retire_arm(s, a, La, J, st, k, csl, cs, metrics, task, status, last):
    """Arm scenario ``s`` in arm-lane ``a`` diverged at sample ``k`` with status ``st``: every joint's metrics
    NaN, the laws' states as they were, the status and the sample."""
    L = J * La
    for j in range(J):
        r = s * J + j
        for i in range(cs.shape[1]):
            cs[r, i] = csl[i * L + j * La + a]
        for i in range(metrics.shape[1]):
            metrics[r, i] = np.nan
    task[s, 0] = np.nan
    task[s, 1] = np.nan
    status[s] = st
    last[s] = k
