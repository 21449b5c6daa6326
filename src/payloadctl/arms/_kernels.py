"""numba kernels of serial-arm dynamics over lanes: recursive Newton-Euler (bias, inverse dynamics), the
composite-rigid-body algorithm (mass matrix) and an ``L D L'`` solve (forward dynamics).

Layout (as the plants of :mod:`payloadctl.plants`): every array is flat, component ``i`` of lane ``l`` at
``i * L + l``; the kernels work on lanes ``lo <= l < hi`` of ``L``. The state is ``x = (q_1..q_n, dq_1..dq_n)``
(rad, rad/s), torques ``tau`` (N m) have ``n`` components, the payload ``m`` (kg) has shape (L,), the mass matrix
entry ``(i, j)`` is component ``i * n + j``. ``scratch`` holds :func:`~payloadctl.arms.scratch_size` ``(n)``
components, laid out as ``_lanes.py`` describes. Every step of the algorithms is a loop over lanes with a straight
body (the loops over joints are outside it), so that LLVM vectorises it over lanes whatever ``n`` is.

Parameter vector (:meth:`~payloadctl.arms.SerialArm.parameters`, shared by all lanes):
``[n, gravity (3), tool_offset (3)]`` then for each joint a block of ``BLOCK`` numbers: ``cos alpha``,
``sin alpha``, ``theta`` and the origin ``p`` (3) of the joint's frame in the parent's, which is
``Rx(alpha) Rz(theta + q)`` away (modified Denavit-Hartenberg
frames, see ``_pack.py``); the link's mass, first moment ``m c`` (3) and inertia about the frame's origin
``(xx, yy, zz, xy, xz, yz)``; the joint's damping. Gravity is given in the base frame, which is frame 0 at
q = 0 (``_pack.py`` gives joint 0 alpha = 0 and p = 0): joint 0 turns about the base's z axis.
"""

from __future__ import annotations

from .._jit import jit_inline, row_count

from ._lanes import BLOCK, CS, DW, HEAD, IC, MM, RD, RHS, A, F, N, W, at, block, carry, cross, down  # isort: skip
from ._lanes import add3, frame_of, get3, inertia_of, kernel, set3, set_inertia, sincos, tool_of, up  # isort: skip
from ._lanes import lever_acceleration, with_payload  # isort: skip


@jit_inline
def scratch_size(n):
    """Scratch components per lane of the dynamics kernels for ``n`` joints."""
    return n * block(n)


@kernel
def _first(sc, x, ddq, g, inertia, l, L, n):
    """Joint 0, lane ``l``: its link's motion, and of the link's own force only the moment about the joint (the
    rest goes to the base, not to a joint). Its parent is the base, at rest and accelerating against gravity."""
    c, s = sc[CS * L + l], sc[(CS + 1) * L + l]
    qd, qdd = x[n * L + l], 0.0 if ddq is None else ddq[l]
    gx, gy, gz = g
    a0, a1, a2 = -(c * gx + s * gy), s * gx - c * gy, -gz  # Rz(q)' (-g)
    _, hx, hy, _, _, _, Izz, _, _, _ = inertia
    set3(sc, W * L, l, L, 0.0, 0.0, qd)
    set3(sc, DW * L, l, L, 0.0, 0.0, qdd)
    set3(sc, A * L, l, L, a0, a1, a2)
    nz = hx * a1 - hy * a0  # z . (I dw + w x (I w) + h x a), w and dw along z
    sc[(N + 2) * L + l] = nz if ddq is None else Izz * qdd + nz


@kernel
def _outward(sc, x, ddq, frame, inertia, l, L, n, i):
    """Joint ``i > 0``, lane ``l``: its link's motion from its parent's, and the force on it (Newton-Euler)."""
    ca, sa, px, py, pz = frame
    M, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
    op, o = at(n, L, i - 1, 0), at(n, L, i, 0)
    c, s = sc[o + CS * L + l], sc[o + (CS + 1) * L + l]
    qd = x[(n + i) * L + l]
    w0, w1, w2 = get3(sc, op + W * L, l, L)
    d0, d1, d2 = get3(sc, op + DW * L, l, L)
    a0, a1, a2 = get3(sc, op + A * L, l, L)
    # acceleration of the joint origin in the parent frame: a + dw x p + w x (w x p)
    a0, a1, a2 = lever_acceleration(a0, a1, a2, (d0, d1, d2), (w0, w1, w2), (w0, w1, w2), (px, py, pz))
    a0, a1, a2 = down(ca, sa, c, s, a0, a1, a2)
    w0, w1, w2 = down(ca, sa, c, s, w0, w1, w2)
    d0, d1, d2 = down(ca, sa, c, s, d0, d1, d2)
    d0, d1 = d0 + qd * w1, d1 - qd * w0  # + (w_parent x z) dq + z ddq (None: ddq = 0)
    d2 = d2 if ddq is None else d2 + ddq[i * L + l]
    w2 = w2 + qd
    # f = M a + dw x h + w x (w x h);  n = I dw + w x (I w) + h x a
    f0, f1, f2 = lever_acceleration(M * a0, M * a1, M * a2, (d0, d1, d2), (w0, w1, w2), (w0, w1, w2), (hx, hy, hz))
    set3(sc, o + F * L, l, L, f0, f1, f2)
    j0 = Ixx * w0 + Ixy * w1 + Ixz * w2
    j1 = Ixy * w0 + Iyy * w1 + Iyz * w2
    j2 = Ixz * w0 + Iyz * w1 + Izz * w2
    e0, e1, e2 = cross(w0, w1, w2, j0, j1, j2)
    u0, u1, u2 = cross(hx, hy, hz, a0, a1, a2)
    n0 = Ixx * d0 + Ixy * d1 + Ixz * d2 + e0 + u0
    n1 = Ixy * d0 + Iyy * d1 + Iyz * d2 + e1 + u1
    n2 = Ixz * d0 + Iyz * d1 + Izz * d2 + e2 + u2
    set3(sc, o + N * L, l, L, n0, n1, n2)
    set3(sc, o + W * L, l, L, w0, w1, w2)
    set3(sc, o + DW * L, l, L, d0, d1, d2)
    set3(sc, o + A * L, l, L, a0, a1, a2)


@jit_inline
def _moved_inertia(frame, c, s, sc, o, l, L):
    """The composite inertia of subtree ``i`` (slots ``IC`` from ``o``) in its parent's frame, about its origin."""
    ca, sa, px, py, pz = frame
    M = sc[o + IC * L + l]
    hx, hy, hz = get3(sc, o + (IC + 1) * L, l, L)
    hx, hy, hz = up(ca, sa, c, s, hx, hy, hz)
    Ixx, Iyy, Izz = get3(sc, o + (IC + 4) * L, l, L)
    Ixy, Ixz, Iyz = get3(sc, o + (IC + 7) * L, l, L)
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
    return (
        M, hx + M * px, hy + M * py, hz + M * pz,
        Bxx + M * (pp - px * px) + 2.0 * (ph - px * hx), Byy + M * (pp - py * py) + 2.0 * (ph - py * hy),
        Bzz + M * (pp - pz * pz) + 2.0 * (ph - pz * hz), Bxy - M * px * py - px * hy - hx * py,
        Bxz - M * px * pz - px * hz - hx * pz, Byz - M * py * pz - py * hz - hy * pz,
    )  # fmt: skip


@jit_inline
def _sum(a, b):
    """Sum of two inertias (as :func:`~._lanes.inertia_of`)."""
    return (
        a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5], a[6] + b[6], a[7] + b[7],
        a[8] + b[8], a[9] + b[9],
    )  # fmt: skip


@kernel
def _angles(params, x, sc, lo, hi, L, n):
    """The cosines and sines of ``theta_i + q_i`` into the ``CS`` slots."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n):
        theta, o = params[HEAD + BLOCK * i + 2], at(n, L, i, CS)
        for l in range(lo, hi):
            s, c = sincos(x[i * L + l] + theta)
            sc[o + l], sc[o + L + l] = c, s


@kernel
def _composite(params, m, sc, lo, hi, L, n):
    """Composite inertia of each subtree, payload included, into the ``IC`` slots (of joint 0 only zz)."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    tool, inertia, k = tool_of(params), inertia_of(params, n - 1), at(n, L, n - 1, IC)
    for l in range(lo, hi):  # the last link carries the payload; its subtree is itself
        set_inertia(sc, k, l, L, with_payload(inertia, m[l], tool))
    for i in range(n - 1, 1, -1):  # subtree i - 1: link i - 1 and subtree i, in frame i - 1
        frame, inertia, o, op = frame_of(params, i), inertia_of(params, i - 1), at(n, L, i, 0), at(n, L, i - 1, 0)
        for l in range(lo, hi):
            moved = _moved_inertia(frame, sc[o + CS * L + l], sc[o + (CS + 1) * L + l], sc, o, l, L)
            set_inertia(sc, op + IC * L, l, L, _sum(inertia, moved))
    if n > 1:  # the base joint's: only the inertia about its axis is used
        frame, Izz, o = frame_of(params, 1), inertia_of(params, 0)[6], at(n, L, 1, 0)
        for l in range(lo, hi):
            c, s = sc[o + CS * L + l], sc[o + (CS + 1) * L + l]
            sc[(IC + 6) * L + l] = Izz + _moved_inertia(frame, c, s, sc, o, l, L)[6]


@kernel
def _rnea(params, x, ddq, m, sc, lo, hi, L, n, factor):
    """Recursive Newton-Euler: ``M ddq + C dq + g`` into the ``RHS`` slots, from the ``CS`` slots (:func:`_angles`).

    With ``factor``, also ``M = L D L'`` (slots ``MM``, :func:`_ldl_column`), a column after each joint of the
    outward pass: in one lane, the core then overlaps the factors' chain of divisions with the RNEA's work.
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    g, tool, inertia = (params[1], params[2], params[3]), tool_of(params), inertia_of(params, 0)
    for l in range(lo, hi):  # outward: velocities and accelerations, then each link's own force
        _first(sc, x, ddq, g, with_payload(inertia, m[l], tool) if n == 1 else inertia, l, L, n)
    if factor:
        _ldl_column(sc, 0, lo, hi, L, n)
    for i in range(1, n):
        frame, inertia = frame_of(params, i), inertia_of(params, i)
        if i < n - 1:
            for l in range(lo, hi):
                _outward(sc, x, ddq, frame, inertia, l, L, n, i)
        else:  # the last link carries the payload
            for l in range(lo, hi):
                _outward(sc, x, ddq, frame, with_payload(inertia, m[l], tool), l, L, n, i)
        if factor:
            _ldl_column(sc, i, lo, hi, L, n)
    for i in range(n - 1, 1, -1):  # inward: each subtree's force added to its parent link's
        frame, o, op = frame_of(params, i), at(n, L, i, 0), at(n, L, i - 1, 0)
        for l in range(lo, hi):
            f0, f1, f2, n0, n1, n2 = carry(frame, sc[o + CS * L + l], sc[o + (CS + 1) * L + l], sc, o, l, L)
            add3(sc, op + F * L, l, L, f0, f1, f2)
            add3(sc, op + N * L, l, L, n0, n1, n2)
    if n > 1:  # to the base joint only the torque about it
        frame, o = frame_of(params, 1), at(n, L, 1, 0)
        for l in range(lo, hi):
            sc[(N + 2) * L + l] += carry(frame, sc[o + CS * L + l], sc[o + (CS + 1) * L + l], sc, o, l, L)[5]
    for i in range(n):
        o = at(n, L, i, 0)
        for l in range(lo, hi):
            sc[o + RHS * L + l] = sc[o + (N + 2) * L + l]  # tau_i = z . n_i


@kernel
def _crba(params, sc, lo, hi, L, n):
    """Composite-rigid-body algorithm: the lower triangle of the mass matrix into the ``MM`` slots.

    The force that accelerates subtree ``j`` at one rad/s^2 about its joint is carried inward joint by joint;
    all columns cross joint ``i`` together (independent work side by side, for a single lane's latency), each in
    the force slots of its joint, free once the RNEA has left the bias in ``RHS``.
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n - 1, 0, -1):
        o = at(n, L, i, 0)
        for l in range(lo, hi):  # column i starts at its own joint: (z x h, I z) of the composite inertia
            set3(sc, o + F * L, l, L, -sc[o + (IC + 2) * L + l], sc[o + (IC + 1) * L + l], 0.0)
            set3(sc, o + N * L, l, L, sc[o + (IC + 8) * L + l], sc[o + (IC + 9) * L + l], sc[o + (IC + 6) * L + l])
            sc[o + (MM + i) * L + l] = sc[o + (IC + 6) * L + l]
        frame = frame_of(params, i)
        for j in range(i, n):  # every column j >= i carried across joint i to joint i - 1
            oj = at(n, L, j, 0)
            if i > 1:
                for l in range(lo, hi):
                    f0, f1, f2, n0, n1, n2 = carry(frame, sc[o + l], sc[o + L + l], sc, oj, l, L)
                    set3(sc, oj + F * L, l, L, f0, f1, f2)
                    set3(sc, oj + N * L, l, L, n0, n1, n2)
                    sc[oj + (MM + i - 1) * L + l] = n2  # the lower triangle only (the solve reads it)
            else:  # to joint 0 only the torque about it
                for l in range(lo, hi):
                    sc[oj + MM * L + l] = carry(frame, sc[o + l], sc[o + L + l], sc, oj, l, L)[5]
    for l in range(lo, hi):
        sc[MM * L + l] = sc[(IC + 6) * L + l]


@jit_inline
def _ldl_column(sc, j, lo, hi, L, n):
    """Column ``j`` of ``M = L D L'`` (slots ``MM``, columns ``k < j`` done; no square roots on the path): ``M``'s
    column overwritten by the unit lower ``L``'s and ``D_j`` on the diagonal, ``1 / D_j`` into the ``RD`` slot."""
    oj = at(n, L, j, 0)
    jj, rj = oj + (MM + j) * L, oj + RD * L
    for k in range(j):
        jk, kk = oj + (MM + k) * L, at(n, L, k, MM + k)
        for l in range(lo, hi):
            sc[jj + l] -= (sc[jk + l] * sc[jk + l]) * sc[kk + l]
    for l in range(lo, hi):
        sc[rj + l] = 1.0 / sc[jj + l]
    for i in range(j + 1, n):
        oi = at(n, L, i, 0)
        ij = oi + (MM + j) * L
        for k in range(j):
            ik, jk, kk = oi + (MM + k) * L, oj + (MM + k) * L, at(n, L, k, MM + k)
            for l in range(lo, hi):
                sc[ij + l] -= (sc[ik + l] * sc[jk + l]) * sc[kk + l]
        for l in range(lo, hi):
            sc[ij + l] *= sc[rj + l]


@kernel
def _ldl_solve(sc, out, lo, hi, L, n):
    """Solve ``M y = rhs`` (slot ``RHS``) with the factors of :func:`_ldl_column`; ``y`` into ``out``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for i in range(n):  # L z = rhs
        oi = at(n, L, i, 0)
        ri = oi + RHS * L
        for k in range(i):
            ik, rk = oi + (MM + k) * L, at(n, L, k, RHS)
            for l in range(lo, hi):
                sc[ri + l] -= sc[ik + l] * sc[rk + l]
    for i in range(n - 1, -1, -1):  # L' y = z / D
        oi = at(n, L, i, 0)
        ri, di = oi + RHS * L, oi + RD * L
        for l in range(lo, hi):
            sc[ri + l] *= sc[di + l]
        for k in range(i + 1, n):
            ki, rk = at(n, L, k, MM + i), at(n, L, k, RHS)
            for l in range(lo, hi):
                sc[ri + l] -= sc[ki + l] * sc[rk + l]
        for l in range(lo, hi):
            out[i * L + l] = sc[ri + l]


@kernel
def arm_inverse_dynamics_lanes(params, x, ddq, m, out, scratch, lo, hi, L, n):
    """``tau = M(q) ddq + C(q, dq) dq + g(q)`` (N m, no friction) into ``out`` (n L,) for lanes ``lo..hi``.

    ``x`` (2 n L,) the state, ``ddq`` (n L,) accelerations (rad/s^2) or None for zero, ``m`` (L,) payloads (kg).
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    _angles(params, x, scratch, lo, hi, L, n)
    _rnea(params, x, ddq, m, scratch, lo, hi, L, n, False)
    for i in range(n):
        o = at(n, L, i, RHS)
        for l in range(lo, hi):
            out[i * L + l] = scratch[o + l]


@kernel
def arm_bias_lanes(params, x, m, out, scratch, lo, hi, L, n):
    """``b = C(q, dq) dq + g(q)`` (N m) into ``out`` (n L,) for lanes ``lo..hi``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    arm_inverse_dynamics_lanes(params, x, None, m, out, scratch, lo, hi, L, n)


@kernel
def arm_mass_matrix_lanes(params, x, m, out, scratch, lo, hi, L, n):
    """``M(q)`` (kg m^2) into ``out`` (n n L,), entry ``(i, j)`` of lane ``l`` at ``(i n + j) L + l``."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    _angles(params, x, scratch, lo, hi, L, n)
    _composite(params, m, scratch, lo, hi, L, n)
    _crba(params, scratch, lo, hi, L, n)
    for i in range(n):
        for j in range(i + 1):
            o = at(n, L, i, MM + j)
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
    _angles(params, x, scratch, lo, hi, L, n)
    _composite(params, m, scratch, lo, hi, L, n)
    _crba(params, scratch, lo, hi, L, n)
    _rnea(params, x, None, m, scratch, lo, hi, L, n, True)  # ddq = 0, for the bias; and the L D L' factors of M
    for i in range(n):
        damping, o = params[HEAD + BLOCK * i + 16], at(n, L, i, RHS)
        for l in range(lo, hi):
            scratch[o + l] = tau[i * L + l] - damping * x[(n + i) * L + l] - scratch[o + l]
    _ldl_solve(scratch, out, lo, hi, L, n)
