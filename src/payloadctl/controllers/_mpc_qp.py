"""The model predictive controller's decision: linearise, discretise, condense, and solve every lane's QP.

:func:`decide` is compiled on its own (not inlined into the loop: it holds a ``numba.objmode`` block, which numba
cannot type inside an ``inline="always"`` function) and without fast-math flags, so a lane's QP is rounded the same
in a batch of any lane count and in a single run. It builds each deciding lane's QP in numba and hands them all to
:func:`solve_lanes`, plain Python calling the solver DAQP, in one object-mode call (which takes the GIL).

Per lane, at the measured state ``x0``, the held input ``u_h`` and the model's payload ``m``:

1. linearise ``x^(n) = F(x, u) = f(x, m) + g(x, m) u``: ``F ~ F0 + J (x - x0) + g0 (u - u_h)``, J by central
   differences (of the model plant's kernel ``plants.plant_fg``; 0 for a user's plant, whose functions the law
   cannot call: its f and g at x0 are held over the horizon);
2. discretise the affine model ``x' = A x + B u + c`` over the decision interval Delta by the exponential of the
   augmented matrix ``[[A, B, c], [0, 0, 0]] Delta`` (zero-order hold): ``x_(j+1) = A_d x_j + B_d u_j + c_d``;
3. condense over N decisions: ``x_j = Phi_j + G_j u``, u = (u_0, ..., u_(N-1));
4. the QP ``min 1/2 u^T H u + h^T u`` of the cost ``sum_j (x_j - r_j)^T Q (x_j - r_j) + r_du sum_j (u_j -
   u_(j-1))^2`` (``u_(-1) = u_h``; the factor 2 of both terms dropped), ``u_min <= u_j <= u_max`` and, with a rate
   limit rho, ``|u_j - u_(j-1)| <= rho Delta``.
"""

from __future__ import annotations

import numba
import numpy as np

from ..plants import GENERIC, plant_fg

_jit_exact = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=False)
_jit_objmode = numba.njit(cache=True, error_model="numpy", fastmath=False)
"""For :func:`decide`, which takes the GIL in its object-mode block (called from the GIL-free loop, it needs no
``nogil`` of its own; numba warns about one on a function with an object-mode block)."""

MODEL_PARAMETERS = 7
"""Rows of the model plant's parameters in the law's vector (the servo's 7; the arm uses the first 4)."""

# the rows of the law's block in its parameter vector, from its first row ``E`` (see mpc.MPC.parameters)
HORIZON, DELTA, Q_ERROR, Q_VELOCITY, R_RATE, RATE, U_MIN, U_MAX, PREDICT, MODEL_KIND, MODEL0 = range(11)
BLOCK = MODEL0 + MODEL_PARAMETERS

# the controller state's rows (see mpc.MPC.init_state); row 0 is the payload estimate
COUNT, HELD, STARTED = 1, 2, 3

_TAYLOR = 14  # degree of the truncated exponential series, after scaling the matrix below 1/2 in norm


@_jit_exact
def expm(M, out):
    """``exp(M)`` of a small square matrix into ``out``: scaling by 2^-s (infinity norm <= 1/2), the Taylor series
    to degree 14 (truncation below 1e-19 relative), then s squarings."""
    k = M.shape[0]
    norm = 0.0
    for i in range(k):
        row = 0.0
        for j in range(k):
            row += abs(M[i, j])
        norm = max(norm, row)
    s = 0
    while norm > 0.5 and s < 64:
        norm *= 0.5
        s += 1
    scale = 0.5**s
    term = np.eye(k)
    nxt = np.empty((k, k))
    for i in range(k):
        for j in range(k):
            out[i, j] = 1.0 if i == j else 0.0
    for d in range(1, _TAYLOR + 1):
        for i in range(k):
            for j in range(k):
                acc = 0.0
                for q in range(k):
                    acc += term[i, q] * M[q, j]
                nxt[i, j] = acc * scale / d
        for i in range(k):
            for j in range(k):
                term[i, j] = nxt[i, j]
                out[i, j] += nxt[i, j]
    for _ in range(s):
        for i in range(k):
            for j in range(k):
                acc = 0.0
                for q in range(k):
                    acc += out[i, q] * out[q, j]
                nxt[i, j] = acc
        for i in range(k):
            for j in range(k):
                out[i, j] = nxt[i, j]


@_jit_exact
def _accel(kind, p, x, m, u):
    """``F(x, u) = f(x, m) + g(x, m) u`` of the model plant (one lane)."""
    f, g = plant_fg(kind, p, x, 0, 1, m)
    return f + g * u, f, g


@_jit_exact
def discretise(kind, p, x0, m, u_h, f_row, g_row, delta, Ad, Bd, cd):
    """``A_d`` (n, n), ``B_d`` (n,), ``c_d`` (n,) of the model linearised at ``(x0, u_h)`` and payload ``m``, held
    over ``delta`` s. A built-in model's Jacobian is taken by central differences of its kernel; a user's plant
    (``GENERIC``: the law cannot call its functions) has only ``f_row, g_row``, f and g at x0 from the loop's model
    rows, which the prediction holds over the horizon (Jacobian 0)."""
    n = x0.size
    M = np.zeros((n + 2, n + 2))
    for i in range(n - 1):
        M[i, i + 1] = delta  # x_i' = x_(i+1)
    if kind == GENERIC:
        g0 = g_row
        c = f_row
    else:
        F0, _, g0 = _accel(kind, p, x0, m, u_h)
        xp = x0.copy()
        c = F0
        for i in range(n):
            h = 1e-6 * max(1.0, abs(x0[i]))
            xp[i] = x0[i] + h
            Fp = _accel(kind, p, xp, m, u_h)[0]
            xp[i] = x0[i] - h
            Fm = _accel(kind, p, xp, m, u_h)[0]
            xp[i] = x0[i]
            J = (Fp - Fm) / (2.0 * h)
            M[n - 1, i] = J * delta
            c -= J * x0[i]
        c -= g0 * u_h
    M[n - 1, n] = g0 * delta
    M[n - 1, n + 1] = c * delta
    E = np.empty((n + 2, n + 2))
    expm(M, E)
    for i in range(n):
        for j in range(n):
            Ad[i, j] = E[i, j]
        Bd[i] = E[i, n]
        cd[i] = E[i, n + 1]


@_jit_exact
def condense(Ad, Bd, cd, x0, ref, N, delta, q, r_rate, u_h, derivatives, H, h):
    """The QP's ``H`` (N, N) and ``h`` (N,) over N decisions from ``x0``; ``ref`` = (y_r, ..., y_r^(n)) predicted by
    its Taylor series (``derivatives``) or held (y_r, 0, ...); ``q`` the state weights diag(Q) (n,)."""
    n = x0.size
    Phi = x0.copy()
    G = np.zeros((N, n))  # row i: d x_j / d u_i for the stage j at hand
    nxtG = np.empty(n)
    nxt = np.empty(n)
    r = np.empty(n)
    for a in range(N):
        h[a] = 0.0
        for b in range(N):
            H[a, b] = 0.0
    for j in range(1, N + 1):
        for i in range(n):  # Phi_j = A_d Phi_(j-1) + c_d
            acc = cd[i]
            for k in range(n):
                acc += Ad[i, k] * Phi[k]
            nxt[i] = acc
        for i in range(n):
            Phi[i] = nxt[i]
        for a in range(j - 1):  # G_j = A_d G_(j-1) for the earlier inputs, B_d for u_(j-1)
            for i in range(n):
                acc = 0.0
                for k in range(n):
                    acc += Ad[i, k] * G[a, k]
                nxtG[i] = acc
            for i in range(n):
                G[a, i] = nxtG[i]
        for i in range(n):
            G[j - 1, i] = Bd[i]
        tau = j * delta
        for i in range(n):  # r_i(tau) = sum_(k >= i) y_r^(k) tau^(k-i) / (k-i)!
            if derivatives:
                acc = 0.0
                c = 1.0
                for k in range(i, n + 1):
                    acc += ref[k] * c
                    c *= tau / (k - i + 1)
                r[i] = acc
            else:
                r[i] = ref[0] if i == 0 else 0.0
        for a in range(j):
            for i in range(n):
                w = q[i] * G[a, i]
                h[a] += w * (Phi[i] - r[i])
                for b in range(j):
                    H[a, b] += w * G[b, i]
    for a in range(N):  # r_du sum (u_j - u_(j-1))^2 with u_(-1) = u_h
        H[a, a] += 2.0 * r_rate if a < N - 1 else r_rate
        if a > 0:
            H[a, a - 1] -= r_rate
            H[a - 1, a] -= r_rate
    h[0] -= r_rate * u_h


@_jit_objmode
def decide(cp, cs, xm, ref, model, work, row, L, n):
    """The first input of the QP of every lane whose counter is 0, into ``work`` row ``row`` (other lanes untouched);
    a lane whose data is not finite, or whose QP the solver does not solve, gets NaN (its run ends, flagged)."""
    E = 4 + 2 * n  # the law's block follows the payload estimator's (payload_estimation's layout)
    lanes = np.zeros(L, dtype=np.int64)
    D = 0
    Nmax = 1
    for l in range(L):
        if cs[COUNT * L + l] == 0.0:
            lanes[D] = l
            D += 1
            Nmax = max(Nmax, int(cp[(E + HORIZON) * L + l]))
    Hs = np.zeros((D, Nmax, Nmax))
    hs = np.zeros((D, Nmax))
    lower = np.empty((D, 2 * Nmax))
    upper = np.empty((D, 2 * Nmax))
    shape = np.zeros((D, 2), dtype=np.int64)  # horizon, rate-limit rows
    sol = np.empty(D)
    x0 = np.empty(n)
    rf = np.empty(n + 1)
    p = np.zeros(MODEL_PARAMETERS)
    Ad = np.empty((n, n))
    Bd = np.empty(n)
    cd = np.empty(n)
    q = np.zeros(n)
    for d in range(D):
        l = lanes[d]
        N = int(cp[(E + HORIZON) * L + l])
        delta = cp[(E + DELTA) * L + l]
        u_lo, u_hi = cp[(E + U_MIN) * L + l], cp[(E + U_MAX) * L + l]
        kind = int(cp[(E + MODEL_KIND) * L + l])
        for j in range(MODEL_PARAMETERS):
            p[j] = cp[(E + MODEL0 + j) * L + l]
        for i in range(n):
            x0[i] = xm[i * L + l]
        for i in range(n + 1):
            rf[i] = ref[i * L + l]
        m = cs[l]
        f_row, g_row = model[l], model[L + l]  # f, g at x0 and m (the loop's model rows)
        if cs[STARTED * L + l] == 1.0:
            u_h = cs[HELD * L + l]
        else:  # the first decision: linearised at the input that holds the model still, within the limits
            u_h = min(max(-f_row / g_row, u_lo), u_hi)
        discretise(kind, p, x0, m, u_h, f_row, g_row, delta, Ad, Bd, cd)
        q[0] = cp[(E + Q_ERROR) * L + l]
        if n > 1:
            q[1] = cp[(E + Q_VELOCITY) * L + l]
        H = Hs[d, :N, :N]
        h = hs[d, :N]
        condense(Ad, Bd, cd, x0, rf, N, delta, q, cp[(E + R_RATE) * L + l], u_h, cp[(E + PREDICT) * L + l] == 1.0,
                 H, h)  # fmt: skip
        rate = cp[(E + RATE) * L + l] * delta
        rows = N if (rate < np.inf and cs[STARTED * L + l] == 1.0) else 0
        for j in range(N):
            lower[d, j], upper[d, j] = u_lo, u_hi
        for j in range(rows):  # u_j - u_(j-1), u_(-1) = u_h
            base = u_h if j == 0 else 0.0
            lower[d, N + j], upper[d, N + j] = base - rate, base + rate
        finite = np.isfinite(u_h)
        for a in range(N):
            finite = finite and np.isfinite(h[a])
            for b in range(N):
                finite = finite and np.isfinite(H[a, b])
        shape[d, 0], shape[d, 1] = (N, rows) if finite else (0, 0)
    if D > 0:
        with numba.objmode():
            solve_lanes(Hs, hs, lower, upper, shape, sol)
    for d in range(D):
        work[row * L + lanes[d]] = sol[d]


def solve_lanes(Hs, hs, lower, upper, shape, sol):
    """Solve each QP ``d`` (horizon ``shape[d, 0]``, 0: not finite, NaN; ``shape[d, 1]`` rate rows) with DAQP:
    the first input of the optimum into ``sol[d]``, NaN when DAQP reports no optimum (exit flag < 1)."""
    import daqp

    for d in range(sol.size):
        N, rows = int(shape[d, 0]), int(shape[d, 1])
        if N == 0:
            sol[d] = np.nan
            continue
        A = _rate_rows(N, rows)
        m = N + rows
        x, _, flag, _ = daqp.solve(
            np.ascontiguousarray(Hs[d, :N, :N]), np.ascontiguousarray(hs[d, :N]), A,
            np.ascontiguousarray(upper[d, :m]), np.ascontiguousarray(lower[d, :m]), np.zeros(m, dtype=np.intc),
        )  # fmt: skip
        sol[d] = x[0] if flag >= 1 else np.nan


_RATE_ROWS: dict = {}


def _rate_rows(N: int, rows: int) -> np.ndarray:
    """The rate rows ``u_j - u_(j-1)`` (``rows`` of them, N columns; u_(-1) enters the bounds), one per shape."""
    key = (N, rows)
    A = _RATE_ROWS.get(key)
    if A is None:
        A = np.zeros((rows, N))
        for j in range(rows):
            A[j, j] = 1.0
            if j > 0:
                A[j, j - 1] = -1.0
        _RATE_ROWS[key] = A
    return A
