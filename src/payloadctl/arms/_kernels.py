"""numba kernels of serial-arm dynamics over lanes: recursive Newton-Euler (bias, inverse dynamics), the
composite-rigid-body algorithm (mass matrix) and an ``L D L'`` solve (forward dynamics).

Layout (as the plants of :mod:`payloadctl.plants`): every array is flat, component ``i`` of lane ``l`` at
``i * L + l``; the kernels work on lanes ``lo <= l < hi`` of ``L``. The state is ``x = (q_1..q_n, dq_1..dq_n)``
(rad, rad/s), torques ``tau`` (N m) have ``n`` components, the payload ``m`` (kg) has shape (L,), the mass matrix
entry ``(i, j)`` is component ``i * n + j``. ``scratch`` holds :func:`scratch_size` ``(n)`` components.
Every step of the algorithms is a loop over lanes with a straight body (the loops over joints are outside it),
so that LLVM vectorises it over lanes whatever ``n`` is.

Parameter vector (:meth:`SerialArm.parameters`, shared by all lanes): ``[n, gravity (3), tool_offset (3)]``
then for each joint a block of ``BLOCK`` numbers: ``cos alpha``, ``sin alpha``, ``theta`` and the origin ``p``
(3) of the joint's frame in the parent's, which is ``Rx(alpha) Rz(theta + q)`` away (modified Denavit-Hartenberg
frames, see ``_pack.py``); the link's mass, first moment ``m c`` (3) and inertia about the frame's origin
``(xx, yy, zz, xy, xz, yz)``; the joint's damping. Gravity is given in the base frame, frame 0 at q = 0.
"""

from __future__ import annotations

import numba

from .._elementary import _C1, _C2, _C3, _C4, _C5, _C6, _PIO2_1, _PIO2_2, _PIO2_2T, _ROUND, _TWO_OVER_PI  # isort: skip
from .._elementary import _S1, _S2, _S3, _S4, _S5, _S6  # isort: skip
from .._jit import jit_inline, row_count

kernel = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"}, forceinline=True)
"""Decorator of the arm kernels: compiled on their own and inlined by LLVM into a caller (as ``_jit.jit_leaf``),
where the lane and joint counts are often compile-time constants; a division by zero gives inf/NaN, no
exception check in the loops over lanes."""

HEAD = 7
BLOCK = 17


@jit_inline
def sincos(x):
    """(sin x, cos x) for x in rad, without branches (the reduction and polynomials of ``_elementary.sin``)."""
    k = (x * _TWO_OVER_PI + _ROUND) - _ROUND
    y = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_2T
    z = y * y
    z2 = z * z
    z4 = z2 * z2
    ps = (_S1 + z * _S2) + z2 * (_S3 + z * _S4) + z4 * (_S5 + z * _S6)
    pc = (_C1 + z * _C2) + z2 * (_C3 + z * _C4) + z4 * (_C5 + z * _C6)
    s = y + (y * z) * ps
    c = 1.0 - (0.5 * z - z2 * pc)
    q = int(k) if abs(k) < 4e15 else 0
    sv = c if (q & 1) else s
    cv = -s if (q & 1) else c
    return (-sv if (q & 2) else sv), (-cv if (q & 2) else cv)


# The scratch of one lane is n + 1 blocks of _block(n) components: block 0 the base (its velocity slots), block
# i + 1 joint i. Every quantity of a joint is in its block, so that the accesses of a loop over lanes are a
# constant number of rows apart (a multiple of L) and LLVM needs no run-time overlap checks between them (with
# the quantities in separate regions it needed more than its limit and left every long loop scalar: measured).
_CS = 0  # cos, sin of theta_i + q_i
_W, _DW, _A = 2, 5, 8  # angular velocity, angular acceleration, origin acceleration of the link, in its frame
_F, _N = 11, 14  # force and moment on the link at its origin; the CRBA then carries column i in these slots
_IC = 17  # composite inertia of the subtree: mass, first moment (3), inertia about the origin (6)
_RHS, _RD = 27, 28  # bias, then right-hand side and solution; 1 / D_i of the L D L' factors
_MM = 29  # row i of the mass matrix, k <= i (the lower triangle)


@jit_inline
def _block(n):
    return _MM + n


@jit_inline
def scratch_size(n):
    """Scratch components per lane of the dynamics kernels for ``n`` joints."""
    return (n + 1) * _block(n)


@jit_inline
def _at(n, L, i, slot):
    """Offset of ``slot`` of joint ``i`` (-1: the base) for lane 0; lane ``l`` is ``l`` after it."""
    return ((i + 1) * _block(n) + slot) * L


@jit_inline
def _down(ca, sa, c, s, v0, v1, v2):
    """A vector of the parent frame in the child frame: ``Rz(theta + q)' Rx(alpha)' v``."""
    u1 = ca * v1 + sa * v2
    u2 = ca * v2 - sa * v1
    return c * v0 + s * u1, c * u1 - s * v0, u2


@jit_inline
def _up(ca, sa, c, s, v0, v1, v2):
    """A vector of the child frame in the parent frame: ``Rx(alpha) Rz(theta + q) v``."""
    t0 = c * v0 - s * v1
    t1 = s * v0 + c * v1
    return t0, ca * t1 - sa * v2, sa * t1 + ca * v2


@jit_inline
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@jit_inline
def _get3(sc, o, l, L):
    return sc[o + l], sc[o + L + l], sc[o + 2 * L + l]


@jit_inline
def _set3(sc, o, l, L, v0, v1, v2):
    sc[o + l], sc[o + L + l], sc[o + 2 * L + l] = v0, v1, v2


@kernel
def _sincos_lanes(params, x, sc, lo, hi, L, n):
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n):
        theta, o = params[HEAD + BLOCK * i + 2], _at(n, L, i, _CS)
        for l in range(lo, hi):
            s, c = sincos(x[i * L + l] + theta)
            sc[o + l], sc[o + L + l] = c, s


@jit_inline
def _link(params, i):
    """Joint ``i``'s fixed frame (cos alpha, sin alpha, p) and its link's mass, first moment, inertia."""
    b = HEAD + BLOCK * i
    return (params[b], params[b + 1], params[b + 3], params[b + 4], params[b + 5]), (
        params[b + 6], params[b + 7], params[b + 8], params[b + 9], params[b + 10], params[b + 11],
        params[b + 12], params[b + 13], params[b + 14], params[b + 15],
    )  # fmt: skip


@jit_inline
def _tool(params):
    """The payload point ``r`` (3) in the last link's frame and the inertia of a unit mass there (6)."""
    rx, ry, rz = params[4], params[5], params[6]
    return rx, ry, rz, ry * ry + rz * rz, rx * rx + rz * rz, rx * rx + ry * ry, -rx * ry, -rx * rz, -ry * rz


@jit_inline
def _with_payload(inertia, m, tool):
    """``inertia`` (mass, m c, I about the origin) with a point mass ``m`` at the tool (:func:`_tool`) added."""
    M, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
    rx, ry, rz, pxx, pyy, pzz, pxy, pxz, pyz = tool
    return (
        M + m, hx + m * rx, hy + m * ry, hz + m * rz, Ixx + m * pxx, Iyy + m * pyy, Izz + m * pzz,
        Ixy + m * pxy, Ixz + m * pxz, Iyz + m * pyz,
    )  # fmt: skip


@jit_inline
def _outward(sc, x, ddq, frame, inertia, l, L, n, i):
    """Velocities and accelerations of link ``i`` from its parent's, and the force on it (Newton-Euler), lane ``l``."""
    ca, sa, px, py, pz = frame
    M, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
    op, o = _at(n, L, i - 1, 0), _at(n, L, i, 0)
    c, s = sc[o + l], sc[o + L + l]
    qd, qdd = x[(n + i) * L + l], ddq[i * L + l]
    w0, w1, w2 = _get3(sc, op + _W * L, l, L)
    d0, d1, d2 = _get3(sc, op + _DW * L, l, L)
    a0, a1, a2 = _get3(sc, op + _A * L, l, L)
    # acceleration of the joint origin in the parent frame: a + dw x p + w x (w x p)
    e0, e1, e2 = _cross(w0, w1, w2, px, py, pz)
    t0, t1, t2 = _cross(w0, w1, w2, e0, e1, e2)
    u0, u1, u2 = _cross(d0, d1, d2, px, py, pz)
    a0, a1, a2 = _down(ca, sa, c, s, a0 + u0 + t0, a1 + u1 + t1, a2 + u2 + t2)
    w0, w1, w2 = _down(ca, sa, c, s, w0, w1, w2)
    d0, d1, d2 = _down(ca, sa, c, s, d0, d1, d2)
    d0, d1, d2 = d0 + qd * w1, d1 - qd * w0, d2 + qdd  # + (w_parent x z) dq + z ddq
    w2 = w2 + qd
    # f = M a + dw x h + w x (w x h);  n = I dw + w x (I w) + h x a
    e0, e1, e2 = _cross(w0, w1, w2, hx, hy, hz)
    t0, t1, t2 = _cross(w0, w1, w2, e0, e1, e2)
    u0, u1, u2 = _cross(d0, d1, d2, hx, hy, hz)
    _set3(sc, o + _F * L, l, L, M * a0 + u0 + t0, M * a1 + u1 + t1, M * a2 + u2 + t2)
    j0 = Ixx * w0 + Ixy * w1 + Ixz * w2
    j1 = Ixy * w0 + Iyy * w1 + Iyz * w2
    j2 = Ixz * w0 + Iyz * w1 + Izz * w2
    e0, e1, e2 = _cross(w0, w1, w2, j0, j1, j2)
    u0, u1, u2 = _cross(hx, hy, hz, a0, a1, a2)
    n0 = Ixx * d0 + Ixy * d1 + Ixz * d2 + e0 + u0
    n1 = Ixy * d0 + Iyy * d1 + Iyz * d2 + e1 + u1
    n2 = Ixz * d0 + Iyz * d1 + Izz * d2 + e2 + u2
    _set3(sc, o + _N * L, l, L, n0, n1, n2)
    _set3(sc, o + _W * L, l, L, w0, w1, w2)
    _set3(sc, o + _DW * L, l, L, d0, d1, d2)
    _set3(sc, o + _A * L, l, L, a0, a1, a2)


@jit_inline
def _inward(sc, frame, inertia, l, L, n, i):
    """Force of subtree ``i`` onto its parent's link, and the parent subtree's composite inertia, lane ``l``."""
    ca, sa, px, py, pz = frame
    o, op = _at(n, L, i, 0), _at(n, L, i - 1, 0)
    c, s = sc[o + l], sc[o + L + l]
    f0, f1, f2 = _get3(sc, o + _F * L, l, L)
    n0, n1, n2 = _get3(sc, o + _N * L, l, L)
    f0, f1, f2 = _up(ca, sa, c, s, f0, f1, f2)
    n0, n1, n2 = _up(ca, sa, c, s, n0, n1, n2)
    e0, e1, e2 = _cross(px, py, pz, f0, f1, f2)
    k = op + _F * L
    sc[k + l] += f0
    sc[k + L + l] += f1
    sc[k + 2 * L + l] += f2
    k = op + _N * L
    sc[k + l] += n0 + e0
    sc[k + L + l] += n1 + e1
    sc[k + 2 * L + l] += n2 + e2
    # composite inertia of subtree i, moved to the parent's frame and origin, plus the parent link's own
    k = o + _IC * L
    M = sc[k + l]
    hx, hy, hz = _get3(sc, k + L, l, L)
    hx, hy, hz = _up(ca, sa, c, s, hx, hy, hz)
    Ixx, Iyy, Izz = _get3(sc, k + 4 * L, l, L)
    Ixy, Ixz, Iyz = _get3(sc, k + 7 * L, l, L)
    # Rz I Rz'
    cc, ss, cs2 = c * c, s * s, c * s
    Axx = cc * Ixx - 2.0 * cs2 * Ixy + ss * Iyy
    Ayy = ss * Ixx + 2.0 * cs2 * Ixy + cc * Iyy
    Axy = cs2 * (Ixx - Iyy) + (cc - ss) * Ixy
    Axz, Ayz, Azz = c * Ixz - s * Iyz, s * Ixz + c * Iyz, Izz
    # Rx(alpha) A Rx(alpha)'
    caa, saa, csa = ca * ca, sa * sa, ca * sa
    Bxx, Bxy, Bxz = Axx, ca * Axy - sa * Axz, sa * Axy + ca * Axz
    Byy = caa * Ayy - 2.0 * csa * Ayz + saa * Azz
    Bzz = saa * Ayy + 2.0 * csa * Ayz + caa * Azz
    Byz = csa * (Ayy - Azz) + (caa - saa) * Ayz
    # shift of origin by p: + M ((p.p) 1 - p p') + 2 (p.h) 1 - p h' - h p'
    pp, ph = px * px + py * py + pz * pz, px * hx + py * hy + pz * hz
    M0, h0x, h0y, h0z, I0xx, I0yy, I0zz, I0xy, I0xz, I0yz = inertia
    k = op + _IC * L
    sc[k + l] = M0 + M
    _set3(sc, k + L, l, L, h0x + (hx + M * px), h0y + (hy + M * py), h0z + (hz + M * pz))
    _set3(
        sc, k + 4 * L, l, L, I0xx + (Bxx + M * (pp - px * px) + 2.0 * (ph - px * hx)),
        I0yy + (Byy + M * (pp - py * py) + 2.0 * (ph - py * hy)), I0zz + (Bzz + M * (pp - pz * pz) + 2.0 * (ph - pz * hz)),
    )  # fmt: skip
    _set3(
        sc, k + 7 * L, l, L, I0xy + (Bxy - M * px * py - px * hy - hx * py),
        I0xz + (Bxz - M * px * pz - px * hz - hx * pz), I0yz + (Byz - M * py * pz - py * hz - hy * pz),
    )  # fmt: skip


@kernel
def _rnea(params, x, ddq, m, sc, lo, hi, L, n):
    """Recursive Newton-Euler: ``M ddq + C dq + g`` into the ``_RHS`` slots, composite inertias into ``_IC``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    gx, gy, gz = params[1], params[2], params[3]
    tool = _tool(params)
    o = _at(n, L, -1, 0)
    for l in range(lo, hi):  # the base: at rest, accelerating against gravity
        _set3(sc, o + _W * L, l, L, 0.0, 0.0, 0.0)
        _set3(sc, o + _DW * L, l, L, 0.0, 0.0, 0.0)
        _set3(sc, o + _A * L, l, L, -gx, -gy, -gz)
    for i in range(n - 1):  # outward: velocities and accelerations, then each link's own force
        frame, inertia = _link(params, i)
        for l in range(lo, hi):
            _outward(sc, x, ddq, frame, inertia, l, L, n, i)
    frame, inertia = _link(params, n - 1)
    k = _at(n, L, n - 1, _IC)
    for l in range(lo, hi):  # the last link carries the payload: its composite inertia is its own
        link = _with_payload(inertia, m[l], tool)
        _outward(sc, x, ddq, frame, link, l, L, n, n - 1)
        for j in range(10):
            sc[k + j * L + l] = link[j]
    for i in range(n - 1, -1, -1):  # inward: each subtree's force on its joint, and its composite inertia
        o = _at(n, L, i, 0)
        for l in range(lo, hi):
            sc[o + _RHS * L + l] = sc[o + (_N + 2) * L + l]  # tau_i = z . n_i
        if i == 0:
            break
        frame, inertia = _link(params, i)[0], _link(params, i - 1)[1]
        for l in range(lo, hi):
            _inward(sc, frame, inertia, l, L, n, i)


@kernel
def _crba(params, sc, lo, hi, L, n):
    """Composite-rigid-body algorithm: the lower triangle of the mass matrix into the ``_MM`` slots.

    The force that accelerates subtree ``j`` at one rad/s^2 about its joint is carried inward joint by joint;
    all columns cross joint ``i`` together (independent work side by side, for a single lane's latency), each in
    the force slots of its joint, free once the RNEA has left the bias in ``_RHS``.
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n - 1, -1, -1):
        o = _at(n, L, i, 0)
        for l in range(lo, hi):  # column i starts at its own joint: (z x h, I z) of the composite inertia
            _set3(sc, o + _F * L, l, L, -sc[o + (_IC + 2) * L + l], sc[o + (_IC + 1) * L + l], 0.0)
            sc[o + _N * L + l] = sc[o + (_IC + 8) * L + l]
            sc[o + (_N + 1) * L + l] = sc[o + (_IC + 9) * L + l]
            sc[o + (_N + 2) * L + l] = sc[o + (_IC + 6) * L + l]
            sc[o + (_MM + i) * L + l] = sc[o + (_IC + 6) * L + l]
        if i == 0:
            break
        ca, sa, px, py, pz = _link(params, i)[0]
        for j in range(i, n):  # every column j >= i carried across joint i to joint i - 1
            oj = _at(n, L, j, 0)
            for l in range(lo, hi):
                c, s = sc[o + l], sc[o + L + l]
                f0, f1, f2 = _get3(sc, oj + _F * L, l, L)
                n0, n1, n2 = _get3(sc, oj + _N * L, l, L)
                f0, f1, f2 = _up(ca, sa, c, s, f0, f1, f2)
                n0, n1, n2 = _up(ca, sa, c, s, n0, n1, n2)
                e0, e1, e2 = _cross(px, py, pz, f0, f1, f2)
                _set3(sc, oj + _F * L, l, L, f0, f1, f2)
                _set3(sc, oj + _N * L, l, L, n0 + e0, n1 + e1, n2 + e2)
                sc[oj + (_MM + i - 1) * L + l] = n2 + e2  # the lower triangle only (the solve reads it)


@kernel
def _ldl_solve(sc, out, lo, hi, L, n):
    """Solve ``M y = rhs`` (slots ``_MM``, ``_RHS``) by ``M = L D L'`` (no square roots on the path), ``M``
    overwritten by the unit lower ``L`` and ``D`` on the diagonal, ``1 / D`` in the ``_RD`` slots; ``y`` into ``out``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for j in range(n):
        oj = _at(n, L, j, 0)
        jj, rj = oj + (_MM + j) * L, oj + _RD * L
        for k in range(j):
            jk, kk = oj + (_MM + k) * L, _at(n, L, k, _MM + k)
            for l in range(lo, hi):
                sc[jj + l] -= (sc[jk + l] * sc[jk + l]) * sc[kk + l]
        for l in range(lo, hi):
            sc[rj + l] = 1.0 / sc[jj + l]
        for i in range(j + 1, n):
            oi = _at(n, L, i, 0)
            ij = oi + (_MM + j) * L
            for k in range(j):
                ik, jk, kk = oi + (_MM + k) * L, oj + (_MM + k) * L, _at(n, L, k, _MM + k)
                for l in range(lo, hi):
                    sc[ij + l] -= (sc[ik + l] * sc[jk + l]) * sc[kk + l]
            for l in range(lo, hi):
                sc[ij + l] *= sc[rj + l]
    for i in range(n):  # L z = rhs
        oi = _at(n, L, i, 0)
        ri = oi + _RHS * L
        for k in range(i):
            ik, rk = oi + (_MM + k) * L, _at(n, L, k, _RHS)
            for l in range(lo, hi):
                sc[ri + l] -= sc[ik + l] * sc[rk + l]
    for i in range(n - 1, -1, -1):  # L' y = z / D
        oi = _at(n, L, i, 0)
        ri, di = oi + _RHS * L, oi + _RD * L
        for l in range(lo, hi):
            sc[ri + l] *= sc[di + l]
        for k in range(i + 1, n):
            ki, rk = _at(n, L, k, _MM + i), _at(n, L, k, _RHS)
            for l in range(lo, hi):
                sc[ri + l] -= sc[ki + l] * sc[rk + l]
        for l in range(lo, hi):
            out[i * L + l] = sc[ri + l]


@kernel
def arm_inverse_dynamics_lanes(params, x, ddq, m, out, scratch, lo, hi, L, n):
    """``tau = M(q) ddq + C(q, dq) dq + g(q)`` (N m, no friction) into ``out`` (n L,) for lanes ``lo..hi``.

    ``x`` (2 n L,) the state, ``ddq`` (n L,) accelerations (rad/s^2), ``m`` (L,) payloads (kg).
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    _sincos_lanes(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, ddq, m, scratch, lo, hi, L, n)
    for i in range(n):
        o = _at(n, L, i, _RHS)
        for l in range(lo, hi):
            out[i * L + l] = scratch[o + l]


@kernel
def arm_bias_lanes(params, x, m, out, scratch, lo, hi, L, n):
    """``b = C(q, dq) dq + g(q)`` (N m) into ``out`` (n L,) for lanes ``lo..hi``; ``out`` is read as ddq = 0."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n):
        for l in range(lo, hi):
            out[i * L + l] = 0.0
    arm_inverse_dynamics_lanes(params, x, out, m, out, scratch, lo, hi, L, n)


@kernel
def arm_mass_matrix_lanes(params, x, m, out, scratch, lo, hi, L, n):
    """``M(q)`` (kg m^2) into ``out`` (n n L,), entry ``(i, j)`` of lane ``l`` at ``(i n + j) L + l``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    _sincos_lanes(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, x, m, scratch, lo, hi, L, n)  # for its composite inertias, which depend on q only
    _crba(params, scratch, lo, hi, L, n)
    for i in range(n):
        for j in range(i + 1):
            o = _at(n, L, i, _MM + j)
            for l in range(lo, hi):
                out[(i * n + j) * L + l] = out[(j * n + i) * L + l] = scratch[o + l]


@kernel
def arm_accel_lanes(params, x, tau, m, out, scratch, lo, hi, L, n):
    """Forward dynamics ``ddq = M^-1 (tau - D dq - C dq - g)`` (rad/s^2) into ``out`` (n L,), lanes ``lo..hi``.

    ``x`` (2 n L,) the state (rad, rad/s), ``tau`` (n L,) joint torques (N m, not clipped), ``m`` (L,) payloads
    (kg), ``scratch`` (``scratch_size(n) L``,). RNEA for the bias (O(n)), CRBA for M (O(n^2)), ``L D L'`` (O(n^3)).
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n):
        for l in range(lo, hi):
            out[i * L + l] = 0.0
    _sincos_lanes(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, out, m, scratch, lo, hi, L, n)
    _crba(params, scratch, lo, hi, L, n)
    for i in range(n):
        damping, o = params[HEAD + BLOCK * i + 16], _at(n, L, i, _RHS)
        for l in range(lo, hi):
            scratch[o + l] = tau[i * L + l] - damping * x[(n + i) * L + l] - scratch[o + l]
    _ldl_solve(scratch, out, lo, hi, L, n)
