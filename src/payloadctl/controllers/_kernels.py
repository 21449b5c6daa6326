"""Controller kernels: one ``command`` and one ``update`` per control law, dispatched on an integer kind.

Shared by single runs and batches. Parameter vectors ``cp`` are packed by the dataclasses in
``adaptive_fuzzy.py`` and ``sliding_mode.py``; the controller state ``cs`` (adaptive weights) is an array that
the caller owns and passes in; ``work`` is per-run scratch space (basis values, e_s).
"""

from __future__ import annotations

import math

from .._jit import jit_inline
from ..fuzzy import basis_raw_into

ADAPTIVE_FUZZY = 0
SLIDING_MODE = 1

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
def uses_nominal_model(kind, cp):
    """True when the controller needs the nominal plant model f0(x), g0(x) at each sample."""
    return kind == SLIDING_MODE and cp[SMC_MODEL] == 1.0


@jit_inline
def command(kind, cp, bp, cs, work, xm, ref, f_nom, g_nom):
    """Commanded input from measured state ``xm`` (n,) and reference ``ref`` = (y_r, ..., y_r^(n)), (n+1,)."""
    n = xm.shape[0]  # a compile-time constant inside the simulation loop
    if kind == ADAPTIVE_FUZZY:
        R = int(cp[AFC_RULES])
        lam = AFC_HEAD  # lambda = [lambda_n ... lambda_1] from here, then p_n
        pn = AFC_HEAD + n
        scale = basis_raw_into(bp, xm, work, 1 + R, work, 1)  # unnormalised phi = work[1 : 1 + R]
        f_hat = 0.0  # eq. (6): w^T phi, with phi = activations * scale
        g_hat = 0.0
        for i in range(R):
            f_hat += cs[i] * work[1 + i]
            g_hat += cs[R + i] * work[1 + i]
        f_hat *= scale
        g_hat *= scale
        if scale != 1.0:
            for i in range(R):
                work[1 + i] *= scale  # the normalised phi, for the adaptation (eqs. 13-14)
        lam_e = 0.0
        e_s = 0.0
        for i in range(n):
            e_i = ref[i] - xm[i]  # e = y_r - y and its derivatives
            lam_e += cp[lam + n - 1 - i] * e_i  # lambda^T e, lambda = [lambda_n ... lambda_1]
            e_s += e_i * cp[pn + i]  # e_s = e^T p_n (eq. 12)
        work[0] = e_s
        return (-f_hat + ref[n] + lam_e) / g_hat  # eq. (7), y_r^(n) for the paper's y_r
    # sliding mode, sigma = (d/dt + lambda)^(n-1) e (eq. 18), c_i = C(n-1, i) lambda^(n-1-i)
    k, boundary, code = cp[SMC_K], cp[SMC_PHI], int(cp[SMC_SWITCH])
    if cp[SMC_MODEL] == 1.0:
        f0, g0 = f_nom, g_nom
    else:
        f0, g0 = cp[SMC_F0], cp[SMC_G0]
    sigma = 0.0
    lam_de = 0.0
    for i in range(n):
        c_i = cp[SMC_HEAD + i]
        e_i = ref[i] - xm[i]
        sigma += c_i * e_i
        if i >= 1:
            lam_de += cp[SMC_HEAD + i - 1] * e_i
    u_eq = (-f0 + ref[n] + lam_de) / g0  # eq. (22) for e = x_d - x
    psi = switching(code, sigma if code == SIGN else sigma / boundary)
    return u_eq + math.copysign(k, g0) * psi  # eq. (23): the switching term opposes the sign of g0


@jit_inline
def update(kind, cp, cs, work, u, dt):
    """Advance the controller state over one sample ``dt`` (s) with the applied input ``u``."""
    if kind != ADAPTIVE_FUZZY:
        return
    n = int(cp[0])
    R = int(cp[AFC_RULES])
    gamma_f, gamma_g, leak = cp[AFC_GAMMA_F], cp[AFC_GAMMA_G], cp[AFC_LEAK]
    sign, bound = cp[AFC_SIGN], cp[AFC_BOUND]
    w0 = AFC_HEAD + 2 * n
    e_s = work[0]
    cf = -gamma_f * e_s
    cg = -gamma_g * e_s
    for i in range(R):
        phi_i = work[1 + i]
        dwf = cf * phi_i  # eq. (13)
        dwg = cg * phi_i * u  # eq. (14), applied (saturated) input
        if leak > 0.0:  # sigma-modification towards the initial weights
            dwf -= leak * (cs[i] - cp[w0 + i])
            dwg -= leak * (cs[R + i] - cp[w0 + R + i])
        cs[i] += dt * dwf
        wg = cs[R + i] + dt * dwg
        # projection (Assumption 1): every g-weight keeps the plant's sign and |w_g,i| >= bound
        cs[R + i] = min(wg, -bound) if sign < 0.0 else max(wg, bound)
