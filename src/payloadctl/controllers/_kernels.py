"""Controller kernels: one ``command`` and one ``update`` per control law, dispatched on an integer kind.

Shared by single runs and batches. The loop runs lanes of scenarios side by side and every array is flat, entry
``j`` of lane ``l`` at ``[j * L + l]``; with one lane the arrays are the plain vectors. Parameter vectors ``cp``
are packed by the dataclasses in ``adaptive_fuzzy.py`` and ``sliding_mode.py``; the controller state ``cs``
(adaptive weights) is an array that the caller owns and passes in; ``work`` is per-run scratch space (e_s, basis
values).
"""

from __future__ import annotations

import math

from .._jit import jit_inline, row_count
from ..fuzzy import basis_lanes, divisor

ADAPTIVE_FUZZY = 0
SLIDING_MODE = 1

SUM_ROWS = 6  # rows of lane values in the ``sums`` scratch of command and update

# switching functions of the sliding-mode controller
SIGN = 0
SATURATION = 1
TANH = 2

# AdaptiveFuzzy parameter layout
AFC_N, AFC_GAMMA_F, AFC_GAMMA_G, AFC_LEAK, AFC_SIGN, AFC_BOUND, AFC_RULES, AFC_HEAD = 0, 1, 2, 3, 4, 5, 6, 7
# SlidingMode parameter layout
SMC_N, SMC_LAM, SMC_K, SMC_PHI, SMC_SWITCH, SMC_F0, SMC_G0, SMC_MODEL, SMC_M0, SMC_KIND, SMC_HEAD = range(11)


@jit_inline
def switching(code, s):
    """Switching function psi: sgn (eq. 24, sgn(0) = +1), sat (eq. 27) or tanh."""
    if code == SIGN:
        return 1.0 if s >= 0.0 else -1.0
    if code == SATURATION:
        return min(max(s, -1.0), 1.0)
    return math.tanh(s)


@jit_inline
def _sliding_mode(cp, xm, ref, f_nom, g_nom, l, L, n):
    """Sliding-mode input of lane ``l``; sigma = (d/dt + lambda)^(n-1) e (eq. 18), c_i = C(n-1, i) lambda^(n-1-i)."""
    k, boundary, code = cp[SMC_K * L + l], cp[SMC_PHI * L + l], int(cp[SMC_SWITCH * L + l])
    if cp[SMC_MODEL * L + l] == 1.0:
        f0, g0 = f_nom, g_nom
    else:
        f0, g0 = cp[SMC_F0 * L + l], cp[SMC_G0 * L + l]
    sigma = 0.0
    lam_de = 0.0
    for i in range(n):
        c_i = cp[(SMC_HEAD + i) * L + l]
        e_i = ref[i * L + l] - xm[i * L + l]
        sigma += c_i * e_i
        if i >= 1:
            lam_de += cp[(SMC_HEAD + i - 1) * L + l] * e_i
    u_eq = (-f0 + ref[n * L + l] + lam_de) / g0  # eq. (22) for e = x_d - x
    psi = switching(code, sigma if code == SIGN else sigma / boundary)
    return u_eq + math.copysign(k, g0) * psi  # eq. (23): the switching term opposes the sign of g0


@jit_inline
def command(kind, cp, bp, cs, work, sums, xm, ref, f_nom, g_nom, u_out, L, n):
    """Commanded inputs ``u_out[l]`` of all ``L`` lanes from their measured states and references.

    Every array is flat, entry ``j`` of lane ``l`` at ``[j * L + l]`` (with one lane: the plain vectors):
    parameters ``cp``, basis ``bp``, controller state ``cs``, scratch ``work`` (e_s, the unnormalised phi,
    memberships) and ``sums`` (``SUM_ROWS`` rows of ``L``: it ends with the weighted sums F and G, then the
    divisor S of phi, which :func:`update` reads); ``xm`` is the measured state and ``ref``
    ``(y_r, ..., y_r^(n))``; ``f_nom``, ``g_nom`` (L,) the nominal model when the law uses one. ``L`` and the
    order ``n`` are compile-time constants in the simulation loop: the memberships and the weighted sums are
    computed by vectorised loops (over lanes; with one lane, the memberships over rules).
    """
    if kind == ADAPTIVE_FUZZY:
        R = row_count(cp[AFC_RULES * L])  # the same in every lane; bounded, so the loops over lanes vectorise
        lam = AFC_HEAD  # lambda = [lambda_n ... lambda_1] from here, then p_n
        pn = AFC_HEAD + n
        # the activations a of all lanes into work rows 1 .. R, in vectorised loops (sums, zeroed below, as scratch)
        basis_lanes(bp, xm, L, work, 1 + R, work, 1, sums)
        normalised = bp[0] == 1.0
        # eq. (6): F = w_f^T a, G = w_g^T a and S = sum(a) (phi = a / S) for every lane, even and odd rules in
        # two chains each (half the latency of one), accumulated in rows of sums: 0, 1 for F, 2, 3 for G, 4, 5 for
        # S. The loops over lanes vectorise; with one lane (a single run) sums is in registers (see run_lanes)
        for j in range(SUM_ROWS * L):
            sums[j] = 0.0
        for q in range(R // 2):  # not range(0, R - 1, 2): LLVM bounds this counter, so no index can be negative
            i = 2 * q
            for l in range(L):
                p0, p1 = work[(1 + i) * L + l], work[(2 + i) * L + l]
                sums[l] += cs[i * L + l] * p0
                sums[L + l] += cs[(i + 1) * L + l] * p1
                sums[2 * L + l] += cs[(R + i) * L + l] * p0
                sums[3 * L + l] += cs[(R + i + 1) * L + l] * p1
                sums[4 * L + l] += p0
                sums[5 * L + l] += p1
        if R % 2 == 1:
            for l in range(L):
                p0 = work[R * L + l]
                sums[l] += cs[(R - 1) * L + l] * p0
                sums[2 * L + l] += cs[(2 * R - 1) * L + l] * p0
                sums[4 * L + l] += p0
        for l in range(L):
            f, g, total = sums[l] + sums[L + l], sums[2 * L + l] + sums[3 * L + l], sums[4 * L + l] + sums[5 * L + l]
            sums[l] = f
            sums[L + l] = g
            sums[2 * L + l] = divisor(total, normalised)  # the order of fuzzy._pair_sum
        for l in range(L):
            lam_e = 0.0
            e_s = 0.0
            for i in range(n):
                e_i = ref[i * L + l] - xm[i * L + l]  # e = y_r - y and its derivatives
                lam_e += cp[(lam + n - 1 - i) * L + l] * e_i  # lambda^T e, lambda = [lambda_n ... lambda_1]
                e_s += e_i * cp[(pn + i) * L + l]  # e_s = e^T p_n (eq. 12)
            work[l] = e_s
            # eq. (7), y_r^(n) for the paper's y_r: u = (-f_hat + v) / g_hat with f_hat = F / S, g_hat = G / S for
            # the weighted sums F, G and the activations' sum S; as (v S - F) / G it waits for one division, not two
            u_out[l] = ((ref[n * L + l] + lam_e) * sums[2 * L + l] - sums[l]) / sums[L + l]
        return
    for l in range(L):
        u_out[l] = _sliding_mode(cp, xm, ref, f_nom[l], g_nom[l], l, L, n)


@jit_inline
def _weight_step(w, w_init, dw, leak, dt):
    """One explicit Euler step of a weight: ``dw`` (eqs. 13-14) plus the sigma-modification towards ``w_init``."""
    if leak > 0.0:
        dw -= leak * (w - w_init)
    return w + dt * dw


@jit_inline
def _project(w, sign, bound):
    """Projection (Assumption 1): a g-weight keeps the plant's sign and ``|w| >= bound``."""
    return min(w, -bound) if sign < 0.0 else max(w, bound)


@jit_inline
def update(kind, cp, cs, work, sums, u, dt, L, n):
    """Advance the controller states ``cs`` of all ``L`` lanes over one sample ``dt`` (s), applied inputs ``u``.

    ``work`` holds e_s and the unnormalised phi of :func:`command`, ``sums[2L:3L]`` their divisors (applied here,
    to one coefficient per lane, not to every phi). The loops over lanes (with one lane: over rules) have no
    branch (the projection is a select) and are vectorised.
    """
    if kind != ADAPTIVE_FUZZY:
        return
    R = row_count(cp[AFC_RULES * L])
    w0 = AFC_HEAD + 2 * n
    for l in range(L):
        c = work[l] / sums[2 * L + l]  # e_s over the activations' sum (phi = activations / sum)
        sums[l] = -cp[AFC_GAMMA_F * L + l] * c  # eq. (13): dw_f,i = -gamma_f e_s phi_i
        sums[L + l] = -cp[AFC_GAMMA_G * L + l] * c * u[l]  # eq. (14), with the applied (saturated) input
    if L == 1:
        # one lane (a single run): the lane's parameters in registers, then one loop over the rules for both
        # weights, which LLVM vectorises; the same arithmetic as the loops over lanes below
        leak, sign, bound = cp[AFC_LEAK], cp[AFC_SIGN], cp[AFC_BOUND]
        cf, cg = sums[0], sums[1]
        for i in range(R):
            p = work[1 + i]
            cs[i] = _weight_step(cs[i], cp[w0 + i], cf * p, leak, dt)
            cs[R + i] = _project(_weight_step(cs[R + i], cp[w0 + R + i], cg * p, leak, dt), sign, bound)
        return
    for i in range(R):
        # the f- and g-weights in loops of their own: each writes one row of cs, so the lanes vectorise; every
        # load comes before the branch (a load under a condition stops LLVM from vectorising)
        for l in range(L):
            leak, w, w_init = cp[AFC_LEAK * L + l], cs[i * L + l], cp[(w0 + i) * L + l]
            cs[i * L + l] = _weight_step(w, w_init, sums[l] * work[(1 + i) * L + l], leak, dt)
        for l in range(L):
            leak, w, w_init = cp[AFC_LEAK * L + l], cs[(R + i) * L + l], cp[(w0 + R + i) * L + l]
            sign, bound = cp[AFC_SIGN * L + l], cp[AFC_BOUND * L + l]
            wg = _weight_step(w, w_init, sums[L + l] * work[(1 + i) * L + l], leak, dt)
            cs[(R + i) * L + l] = _project(wg, sign, bound)
