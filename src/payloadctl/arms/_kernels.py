"""numba kernels of serial-arm dynamics over lanes: recursive Newton-Euler (bias, inverse dynamics), the
composite-rigid-body algorithm (mass matrix) and an ``L D L'`` solve (forward dynamics).

Layout (as the plants of :mod:`payloadctl.plants`): every array is flat, component ``i`` of lane ``l`` at
``i * L + l``; the kernels work on lanes ``lo <= l < hi`` of ``L``. The state is ``x = (q_1..q_n, dq_1..dq_n)``
(rad, rad/s), torques ``tau`` (N m) have ``n`` components, the payload ``m`` (kg) has shape (L,), the mass matrix
entry ``(i, j)`` is component ``i * n + j``. ``scratch`` holds :func:`~payloadctl.arms.scratch_size` ``(n)`` components.
Every step of the algorithms is a loop over lanes with a straight body (the loops over joints are outside it),
so that LLVM vectorises it over lanes whatever ``n`` is.

Parameter vector (:meth:`~payloadctl.arms.SerialArm.parameters`, shared by all lanes):
``[n, gravity (3), tool_offset (3)]`` then for each joint a block of ``BLOCK`` numbers: ``cos alpha``,
``sin alpha``, ``theta`` and the origin ``p`` (3) of the joint's frame in the parent's, which is
``Rx(alpha) Rz(theta + q)`` away (modified Denavit-Hartenberg
frames, see ``_pack.py``); the link's mass, first moment ``m c`` (3) and inertia about the frame's origin
``(xx, yy, zz, xy, xz, yz)``; the joint's damping. Gravity is given in the base frame, frame 0 at q = 0.
"""

from __future__ import annotations

import numba

from .._elementary import _C1, _C2, _C3, _C4, _C5, _C6, _PIO2_1, _PIO2_2, _PIO2_2T, _ROUND, _TWO_OVER_PI  # isort: skip
from .._elementary import _S1, _S2, _S3, _S4, _S5, _S6  # isort: skip
from .._jit import jit_inline, row_count

kernel = numba.njit(cache=True, nogil=True, error_model="numpy", forceinline=True)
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


@jit_inline
def scratch_size(n):
    """Scratch components per lane of the dynamics kernels for ``n`` joints."""
    return n * n + 19 * n + 9


# slot offsets in the scratch, per lane (times L)
@jit_inline
def _slots(n):
    cs = 0  # cos q_i at 2 i, sin q_i at 2 i + 1
    wa = 2 * n  # the running angular velocity (3), angular acceleration (3), origin acceleration (3)
    fo = wa + 9  # force on each link at its origin (3 n)
    no = fo + 3 * n  # moment (3 n)
    ic = no + 3 * n  # composite inertia of each subtree: mass, first moment (3), inertia (6): 10 n
    mm = ic + 10 * n  # mass matrix (n n)
    rhs = mm + n * n  # bias, then right-hand side and solution (n)
    return cs, wa, fo, no, ic, mm, rhs


@jit_inline
def _down(P, b, c, s, v0, v1, v2):
    """A vector of the parent frame in the child frame: ``Rz(theta + q)' Rx(alpha)' v``, alpha at ``P[b:b + 2]``."""
    ca, sa = P[b], P[b + 1]
    u1 = ca * v1 + sa * v2
    u2 = ca * v2 - sa * v1
    return c * v0 + s * u1, c * u1 - s * v0, u2


@jit_inline
def _up(P, b, c, s, v0, v1, v2):
    """A vector of the child frame in the parent frame: ``Rx(alpha) Rz(theta + q) v``."""
    ca, sa = P[b], P[b + 1]
    t0 = c * v0 - s * v1
    t1 = s * v0 + c * v1
    return t0, ca * t1 - sa * v2, sa * t1 + ca * v2


@jit_inline
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def _sincos_lanes(params, x, sc, lo, hi, L, n):
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    cs = _slots(n)[0]
    for i in range(n):
        theta = params[HEAD + BLOCK * i + 2]
        for l in range(lo, hi):
            s, c = sincos(x[i * L + l] + theta)
            sc[(cs + 2 * i) * L + l] = c
            sc[(cs + 2 * i + 1) * L + l] = s


@kernel
def _rnea(params, x, ddq, m, sc, lo, hi, L, n):
    """Recursive Newton-Euler: ``M ddq + C dq + g`` into the ``rhs`` slots, composite inertias into ``ic``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    cs, wa, fo, no, ic, mm, rhs = _slots(n)
    gx, gy, gz, rx, ry, rz = params[1], params[2], params[3], params[4], params[5], params[6]
    for l in range(lo, hi):  # the base: at rest, accelerating against gravity
        for j in range(6):
            sc[(wa + j) * L + l] = 0.0
        sc[(wa + 6) * L + l] = -gx
        sc[(wa + 7) * L + l] = -gy
        sc[(wa + 8) * L + l] = -gz
    for i in range(n):  # outward: velocities and accelerations, then each link's own force
        b = HEAD + BLOCK * i
        px, py, pz = params[b + 3], params[b + 4], params[b + 5]
        sel = 1.0 if i == n - 1 else 0.0  # the payload rides on the last link
        M0, h0x, h0y, h0z = params[b + 6], params[b + 7], params[b + 8], params[b + 9]
        I0xx, I0yy, I0zz = params[b + 10], params[b + 11], params[b + 12]
        I0xy, I0xz, I0yz = params[b + 13], params[b + 14], params[b + 15]
        pxx, pyy, pzz = sel * (ry * ry + rz * rz), sel * (rx * rx + rz * rz), sel * (rx * rx + ry * ry)
        pxy, pxz, pyz = -sel * rx * ry, -sel * rx * rz, -sel * ry * rz
        for l in range(lo, hi):
            c, s = sc[(cs + 2 * i) * L + l], sc[(cs + 2 * i + 1) * L + l]
            qd, qdd = x[(n + i) * L + l], ddq[i * L + l]
            w0, w1, w2 = sc[wa * L + l], sc[(wa + 1) * L + l], sc[(wa + 2) * L + l]
            d0, d1, d2 = sc[(wa + 3) * L + l], sc[(wa + 4) * L + l], sc[(wa + 5) * L + l]
            a0, a1, a2 = sc[(wa + 6) * L + l], sc[(wa + 7) * L + l], sc[(wa + 8) * L + l]
            # acceleration of the joint origin in the parent frame: a + dw x p + w x (w x p)
            e0, e1, e2 = _cross(w0, w1, w2, px, py, pz)
            t0, t1, t2 = _cross(w0, w1, w2, e0, e1, e2)
            u0, u1, u2 = _cross(d0, d1, d2, px, py, pz)
            a0, a1, a2 = _down(params, b, c, s, a0 + u0 + t0, a1 + u1 + t1, a2 + u2 + t2)
            w0, w1, w2 = _down(params, b, c, s, w0, w1, w2)
            d0, d1, d2 = _down(params, b, c, s, d0, d1, d2)
            d0, d1, d2 = d0 + qd * w1, d1 - qd * w0, d2 + qdd  # + (w_parent x z) dq + z ddq
            w2 = w2 + qd
            mp = sel * m[l]
            M = M0 + mp
            hx, hy, hz = h0x + mp * rx, h0y + mp * ry, h0z + mp * rz
            Ixx, Iyy, Izz = I0xx + mp * pxx, I0yy + mp * pyy, I0zz + mp * pzz
            Ixy, Ixz, Iyz = I0xy + mp * pxy, I0xz + mp * pxz, I0yz + mp * pyz
            # f = M a + dw x h + w x (w x h);  n = I dw + w x (I w) + h x a
            e0, e1, e2 = _cross(w0, w1, w2, hx, hy, hz)
            t0, t1, t2 = _cross(w0, w1, w2, e0, e1, e2)
            u0, u1, u2 = _cross(d0, d1, d2, hx, hy, hz)
            f0, f1, f2 = M * a0 + u0 + t0, M * a1 + u1 + t1, M * a2 + u2 + t2
            j0 = Ixx * w0 + Ixy * w1 + Ixz * w2
            j1 = Ixy * w0 + Iyy * w1 + Iyz * w2
            j2 = Ixz * w0 + Iyz * w1 + Izz * w2
            e0, e1, e2 = _cross(w0, w1, w2, j0, j1, j2)
            u0, u1, u2 = _cross(hx, hy, hz, a0, a1, a2)
            n0 = Ixx * d0 + Ixy * d1 + Ixz * d2 + e0 + u0
            n1 = Ixy * d0 + Iyy * d1 + Iyz * d2 + e1 + u1
            n2 = Ixz * d0 + Iyz * d1 + Izz * d2 + e2 + u2
            sc[wa * L + l], sc[(wa + 1) * L + l], sc[(wa + 2) * L + l] = w0, w1, w2
            sc[(wa + 3) * L + l], sc[(wa + 4) * L + l], sc[(wa + 5) * L + l] = d0, d1, d2
            sc[(wa + 6) * L + l], sc[(wa + 7) * L + l], sc[(wa + 8) * L + l] = a0, a1, a2
            sc[(fo + 3 * i) * L + l], sc[(fo + 3 * i + 1) * L + l], sc[(fo + 3 * i + 2) * L + l] = f0, f1, f2
            sc[(no + 3 * i) * L + l], sc[(no + 3 * i + 1) * L + l], sc[(no + 3 * i + 2) * L + l] = n0, n1, n2
            o = ic + 10 * i
            sc[o * L + l], sc[(o + 1) * L + l], sc[(o + 2) * L + l], sc[(o + 3) * L + l] = M, hx, hy, hz
            sc[(o + 4) * L + l], sc[(o + 5) * L + l], sc[(o + 6) * L + l] = Ixx, Iyy, Izz
            sc[(o + 7) * L + l], sc[(o + 8) * L + l], sc[(o + 9) * L + l] = Ixy, Ixz, Iyz
    for i in range(n - 1, -1, -1):  # inward: each subtree's force on its joint, and its composite inertia
        b = HEAD + BLOCK * i
        px, py, pz = params[b + 3], params[b + 4], params[b + 5]
        for l in range(lo, hi):
            sc[(rhs + i) * L + l] = sc[(no + 3 * i + 2) * L + l]  # tau_i = z . n_i
        if i == 0:
            break
        for l in range(lo, hi):
            c, s = sc[(cs + 2 * i) * L + l], sc[(cs + 2 * i + 1) * L + l]
            f0, f1, f2 = _up(
                params, b, c, s, sc[(fo + 3 * i) * L + l], sc[(fo + 3 * i + 1) * L + l], sc[(fo + 3 * i + 2) * L + l]
            )
            n0, n1, n2 = _up(
                params, b, c, s, sc[(no + 3 * i) * L + l], sc[(no + 3 * i + 1) * L + l], sc[(no + 3 * i + 2) * L + l]
            )
            e0, e1, e2 = _cross(px, py, pz, f0, f1, f2)
            k = 3 * (i - 1)
            sc[(fo + k) * L + l] += f0
            sc[(fo + k + 1) * L + l] += f1
            sc[(fo + k + 2) * L + l] += f2
            sc[(no + k) * L + l] += n0 + e0
            sc[(no + k + 1) * L + l] += n1 + e1
            sc[(no + k + 2) * L + l] += n2 + e2
            # composite inertia of subtree i, moved to the parent's frame and origin
            o = ic + 10 * i
            M = sc[o * L + l]
            hx, hy, hz = _up(params, b, c, s, sc[(o + 1) * L + l], sc[(o + 2) * L + l], sc[(o + 3) * L + l])
            Ixx, Iyy, Izz = sc[(o + 4) * L + l], sc[(o + 5) * L + l], sc[(o + 6) * L + l]
            Ixy, Ixz, Iyz = sc[(o + 7) * L + l], sc[(o + 8) * L + l], sc[(o + 9) * L + l]
            # Rz I Rz'
            cc, ss, cs2 = c * c, s * s, c * s
            Axx = cc * Ixx - 2.0 * cs2 * Ixy + ss * Iyy
            Ayy = ss * Ixx + 2.0 * cs2 * Ixy + cc * Iyy
            Axy = cs2 * (Ixx - Iyy) + (cc - ss) * Ixy
            Axz, Ayz, Azz = c * Ixz - s * Iyz, s * Ixz + c * Iyz, Izz
            # Rx(alpha) A Rx(alpha)'
            ca, sa = params[b], params[b + 1]
            caa, saa, csa = ca * ca, sa * sa, ca * sa
            Bxx, Bxy, Bxz = Axx, ca * Axy - sa * Axz, sa * Axy + ca * Axz
            Byy = caa * Ayy - 2.0 * csa * Ayz + saa * Azz
            Bzz = saa * Ayy + 2.0 * csa * Ayz + caa * Azz
            Byz = csa * (Ayy - Azz) + (caa - saa) * Ayz
            # shift of origin by p: + M ((p.p) 1 - p p') + 2 (p.h) 1 - p h' - h p'
            pp, ph = px * px + py * py + pz * pz, px * hx + py * hy + pz * hz
            op = ic + 10 * (i - 1)
            sc[op * L + l] += M
            sc[(op + 1) * L + l] += hx + M * px
            sc[(op + 2) * L + l] += hy + M * py
            sc[(op + 3) * L + l] += hz + M * pz
            sc[(op + 4) * L + l] += Bxx + M * (pp - px * px) + 2.0 * (ph - px * hx)
            sc[(op + 5) * L + l] += Byy + M * (pp - py * py) + 2.0 * (ph - py * hy)
            sc[(op + 6) * L + l] += Bzz + M * (pp - pz * pz) + 2.0 * (ph - pz * hz)
            sc[(op + 7) * L + l] += Bxy - M * px * py - px * hy - hx * py
            sc[(op + 8) * L + l] += Bxz - M * px * pz - px * hz - hx * pz
            sc[(op + 9) * L + l] += Byz - M * py * pz - py * hz - hy * pz


@kernel
def _crba(params, sc, lo, hi, L, n):
    """Composite-rigid-body algorithm: the lower triangle of the mass matrix into the ``mm`` slots.

    The force that accelerates subtree ``j`` at one rad/s^2 about its joint is carried inward joint by joint;
    all columns cross joint ``i`` together (independent work side by side, for a single lane's latency), each in
    the ``fo``/``no`` slots of its joint, free once the RNEA has left the bias in ``rhs``.
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    cs, wa, fo, no, ic, mm, rhs = _slots(n)
    for i in range(n - 1, -1, -1):
        o, f, t = ic + 10 * i, fo + 3 * i, no + 3 * i
        for l in range(lo, hi):  # column i starts at its own joint: (z x h, I z) of the composite inertia
            sc[f * L + l] = -sc[(o + 2) * L + l]
            sc[(f + 1) * L + l] = sc[(o + 1) * L + l]
            sc[(f + 2) * L + l] = 0.0
            sc[t * L + l] = sc[(o + 8) * L + l]
            sc[(t + 1) * L + l] = sc[(o + 9) * L + l]
            sc[(t + 2) * L + l] = sc[(o + 6) * L + l]
            sc[(mm + i * n + i) * L + l] = sc[(o + 6) * L + l]
        if i == 0:
            break
        b = HEAD + BLOCK * i
        px, py, pz = params[b + 3], params[b + 4], params[b + 5]
        for j in range(i, n):  # every column j >= i carried across joint i to joint i - 1
            f, t = fo + 3 * j, no + 3 * j
            for l in range(lo, hi):
                c, s = sc[(cs + 2 * i) * L + l], sc[(cs + 2 * i + 1) * L + l]
                f0, f1, f2 = _up(params, b, c, s, sc[f * L + l], sc[(f + 1) * L + l], sc[(f + 2) * L + l])
                n0, n1, n2 = _up(params, b, c, s, sc[t * L + l], sc[(t + 1) * L + l], sc[(t + 2) * L + l])
                e0, e1, e2 = _cross(px, py, pz, f0, f1, f2)
                sc[f * L + l], sc[(f + 1) * L + l], sc[(f + 2) * L + l] = f0, f1, f2
                sc[t * L + l], sc[(t + 1) * L + l], sc[(t + 2) * L + l] = n0 + e0, n1 + e1, n2 + e2
                sc[(mm + j * n + i - 1) * L + l] = n2 + e2  # the lower triangle only (the solve reads it)


@kernel
def _ldl_solve(sc, out, lo, hi, L, n):
    """Solve ``M y = rhs`` (slots ``mm``, ``rhs``) by ``M = L D L'`` (no square roots on the path), ``M``
    overwritten by the unit lower ``L`` and ``D`` on the diagonal, ``1 / D`` in the ``fo`` slots; ``y`` into ``out``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    fo, mm, rhs = _slots(n)[2], _slots(n)[5], _slots(n)[6]
    for j in range(n):
        jj, rj = (mm + j * n + j) * L, (fo + j) * L
        for k in range(j):
            jk, kk = (mm + j * n + k) * L, (mm + k * n + k) * L
            for l in range(lo, hi):
                sc[jj + l] -= (sc[jk + l] * sc[jk + l]) * sc[kk + l]
        for l in range(lo, hi):
            sc[rj + l] = 1.0 / sc[jj + l]
        for i in range(j + 1, n):
            ij = (mm + i * n + j) * L
            for k in range(j):
                ik, jk, kk = (mm + i * n + k) * L, (mm + j * n + k) * L, (mm + k * n + k) * L
                for l in range(lo, hi):
                    sc[ij + l] -= (sc[ik + l] * sc[jk + l]) * sc[kk + l]
            for l in range(lo, hi):
                sc[ij + l] *= sc[rj + l]
    for i in range(n):  # L z = rhs
        ri = (rhs + i) * L
        for k in range(i):
            ik, rk = (mm + i * n + k) * L, (rhs + k) * L
            for l in range(lo, hi):
                sc[ri + l] -= sc[ik + l] * sc[rk + l]
    for i in range(n - 1, -1, -1):  # L' y = z / D
        ri, di = (rhs + i) * L, (fo + i) * L
        for l in range(lo, hi):
            sc[ri + l] *= sc[di + l]
        for k in range(i + 1, n):
            ki, rk = (mm + k * n + i) * L, (rhs + k) * L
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
    rhs = _slots(n)[6]
    _sincos_lanes(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, ddq, m, scratch, lo, hi, L, n)
    for i in range(n):
        for l in range(lo, hi):
            out[i * L + l] = scratch[(rhs + i) * L + l]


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
    mm = _slots(n)[5]
    _sincos_lanes(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, x, m, scratch, lo, hi, L, n)  # for its composite inertias, which depend on q only
    _crba(params, scratch, lo, hi, L, n)
    for i in range(n):
        for j in range(i + 1):
            for l in range(lo, hi):
                out[(i * n + j) * L + l] = out[(j * n + i) * L + l] = scratch[(mm + i * n + j) * L + l]


@kernel
def arm_accel_lanes(params, x, tau, m, out, scratch, lo, hi, L, n):
    """Forward dynamics ``ddq = M^-1 (tau - D dq - C dq - g)`` (rad/s^2) into ``out`` (n L,), lanes ``lo..hi``.

    ``x`` (2 n L,) the state (rad, rad/s), ``tau`` (n L,) joint torques (N m, not clipped), ``m`` (L,) payloads
    (kg), ``scratch`` (``scratch_size(n) L``,). RNEA for the bias (O(n)), CRBA for M (O(n^2)), ``L D L'`` (O(n^3)).
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    rhs = _slots(n)[6]
    for i in range(n):
        for l in range(lo, hi):
            out[i * L + l] = 0.0
    _sincos_lanes(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, out, m, scratch, lo, hi, L, n)
    _crba(params, scratch, lo, hi, L, n)
    for i in range(n):
        damping = params[HEAD + BLOCK * i + 16]
        for l in range(lo, hi):
            r = (rhs + i) * L + l
            scratch[r] = tau[i * L + l] - damping * x[(n + i) * L + l] - scratch[r]
    _ldl_solve(scratch, out, lo, hi, L, n)
