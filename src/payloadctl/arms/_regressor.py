"""numba kernels of the arm's inverse-dynamics regressor over lanes: ``tau = Y(q, dq, ddq) pi``, linear in the
inertial parameters ``pi`` of the links (the full regressor, ``n x 10 n``) or of a load rigidly held by the last
link (the payload regressor, ``n x 10``).

Method: the outward Newton-Euler pass gives each link's angular velocity ``w``, angular acceleration ``dw`` and
origin acceleration ``a`` (gravity as an upward acceleration of the base), and carries the body Jacobian of the
link (the twists ``(omega_i, v_i)`` of the joints ``i <= j`` in link ``j``'s frame) from link to link. The torque
of joint ``i`` due to the wrench ``(f, n)`` on link ``j`` is ``v_i . f + omega_i . n``, and ``(f, n)`` is linear in
link ``j``'s parameters: ``f = m a + dw x h + w x (w x h)``, ``n = I dw + w x (I w) + h x a``. So the row block is

``[v . a,  v x dw + w x (w x v) + a x omega,  L(dw)' omega + L(w)' (omega x w)]``

with ``L(x)`` the 3 x 6 matrix of ``I x = L(x) (Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``. Every quantity is taken in the
frame the parameters are given in (``targets``), not in the kernels' Denavit-Hartenberg frames.

Parameter order of a body (Pinocchio's ``Inertia.toDynamicParameters``): ``m`` (kg), ``m c`` (3, kg m), inertia
about the frame's origin ``Ixx, Ixy, Iyy, Ixz, Iyz, Izz`` (kg m^2).

Layout: as :mod:`._kernels` (component ``i`` of lane ``l`` at ``i * L + l``); ``out`` entry ``(i, k)`` of lane
``l`` at ``(i * cols + k) * L + l`` with ``cols`` 10 or ``10 n``. ``targets`` holds, for each link then for the
tool, 12 numbers: the rotation ``R`` (row-major 3 x 3) that takes a vector of the kernel frame into the target
frame's axes, and the target frame's origin ``r`` (3, m) in the kernel frame (``regressor.regressor_targets``).
"""

from __future__ import annotations

from .._jit import row_count

from ._lanes import BLOCK, HEAD, cross, down, frame_of, kernel, lever_acceleration, sincos  # isort: skip

CS, W, DW, A = 0, 2, 5, 8  # cos, sin; w; dw; a (origin, with gravity), in the kernel frame of the link
TW, TDW, TA = 11, 14, 17  # w, dw, a at the target frame's origin, in its axes
COL = 20  # then 6 per Jacobian column: omega_i, v_i (at the link's origin), kernel frame


@kernel
def regressor_scratch_size(n):
    """Scratch components per lane of the regressor kernels for ``n`` joints."""
    return COL + 6 * n


@kernel
def rot(t, b, v0, v1, v2):
    """``R v`` with the rotation of target block ``b``."""
    return (
        t[b] * v0 + t[b + 1] * v1 + t[b + 2] * v2,
        t[b + 3] * v0 + t[b + 4] * v1 + t[b + 5] * v2,
        t[b + 6] * v0 + t[b + 7] * v1 + t[b + 8] * v2,
    )


@kernel
def target_twist(targets, b, sc, o, l, L):
    """A joint's twist (slots from row ``o``: omega, v at the link's origin, kernel frame) at target frame ``b``'s
    origin, in its axes: ``(R omega, R (v + omega x r))``."""
    rx, ry, rz = targets[b + 9], targets[b + 10], targets[b + 11]
    o0, o1, o2 = sc[o + l], sc[o + L + l], sc[o + 2 * L + l]
    e0, e1, e2 = cross(o0, o1, o2, rx, ry, rz)
    v0, v1, v2 = rot(targets, b, sc[o + 3 * L + l] + e0, sc[o + 4 * L + l] + e1, sc[o + 5 * L + l] + e2)
    o0, o1, o2 = rot(targets, b, o0, o1, o2)
    return o0, o1, o2, v0, v1, v2


@kernel
def _kinematics(params, x, ddq, sc, lo, hi, L, n, j):
    """Link ``j``'s ``w``, ``dw``, ``a`` (its kernel frame) from link ``j - 1``'s, and the Jacobian carried on."""
    theta = params[HEAD + BLOCK * j + 2]
    if j == 0:
        gx, gy, gz = params[1], params[2], params[3]
        for l in range(lo, hi):
            s, c = sincos(x[l] + theta)
            sc[CS * L + l], sc[(CS + 1) * L + l] = c, s
            sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l] = 0.0, 0.0, x[n * L + l]
            sc[DW * L + l], sc[(DW + 1) * L + l], sc[(DW + 2) * L + l] = 0.0, 0.0, ddq[l]
            sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l] = -(c * gx + s * gy), s * gx - c * gy, -gz
    else:
        ca, sa, px, py, pz = frame_of(params, j)
        for l in range(lo, hi):
            s, c = sincos(x[j * L + l] + theta)
            sc[CS * L + l], sc[(CS + 1) * L + l] = c, s
            qd, qdd = x[(n + j) * L + l], ddq[j * L + l]
            w0, w1, w2 = sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l]
            d0, d1, d2 = sc[DW * L + l], sc[(DW + 1) * L + l], sc[(DW + 2) * L + l]
            a0, a1, a2 = sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l]
            a0, a1, a2 = lever_acceleration(a0, a1, a2, (d0, d1, d2), (w0, w1, w2), (w0, w1, w2), (px, py, pz))
            a0, a1, a2 = down(ca, sa, c, s, a0, a1, a2)
            w0, w1, w2 = down(ca, sa, c, s, w0, w1, w2)
            d0, d1, d2 = down(ca, sa, c, s, d0, d1, d2)
            sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l] = w0, w1, w2 + qd
            sc[DW * L + l], sc[(DW + 1) * L + l] = d0 + qd * w1, d1 - qd * w0
            sc[(DW + 2) * L + l] = d2 + qdd
            sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l] = a0, a1, a2
    jacobian(params, sc, lo, hi, L, j, COL)


@kernel
def jacobian(params, sc, lo, hi, L, j, col):
    """The body Jacobian carried into link ``j``'s frame: the twists ``(omega_i, v_i)`` of the joints ``i < j`` (6
    slots each from slot ``col``) moved from link ``j - 1``'s frame, and joint ``j``'s own, ``(z, 0)``; the cosine and
    sine of joint ``j`` in the ``CS`` slots."""
    if j > 0:
        ca, sa, px, py, pz = frame_of(params, j)
        for i in range(j):  # joint i's twist moved from frame j - 1 to frame j: v + omega x p, then rotated
            o = (col + 6 * i) * L
            for l in range(lo, hi):
                c, s = sc[CS * L + l], sc[(CS + 1) * L + l]
                o0, o1, o2 = sc[o + l], sc[o + L + l], sc[o + 2 * L + l]
                e0, e1, e2 = cross(o0, o1, o2, px, py, pz)
                v0, v1, v2 = sc[o + 3 * L + l] + e0, sc[o + 4 * L + l] + e1, sc[o + 5 * L + l] + e2
                o0, o1, o2 = down(ca, sa, c, s, o0, o1, o2)
                v0, v1, v2 = down(ca, sa, c, s, v0, v1, v2)
                sc[o + l], sc[o + L + l], sc[o + 2 * L + l] = o0, o1, o2
                sc[o + 3 * L + l], sc[o + 4 * L + l], sc[o + 5 * L + l] = v0, v1, v2
    o = (col + 6 * j) * L
    for l in range(lo, hi):
        sc[o + l], sc[o + L + l], sc[o + 2 * L + l] = 0.0, 0.0, 1.0
        sc[o + 3 * L + l], sc[o + 4 * L + l], sc[o + 5 * L + l] = 0.0, 0.0, 0.0


@kernel
def _rows(targets, b, sc, out, lo, hi, L, n, j, cols, k0):
    """Rows ``i <= j`` of the 10 columns from ``k0`` for a body on link ``j`` whose parameters are given in
    target frame ``b`` (an offset into ``targets``); rows ``i > j`` are zero."""
    rx, ry, rz = targets[b + 9], targets[b + 10], targets[b + 11]
    for l in range(lo, hi):  # the link's motion at the target frame's origin, in its axes (slots TW, TDW, TA)
        w0, w1, w2 = sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l]
        d0, d1, d2 = sc[DW * L + l], sc[(DW + 1) * L + l], sc[(DW + 2) * L + l]
        a0, a1, a2 = sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l]
        a0, a1, a2 = lever_acceleration(a0, a1, a2, (d0, d1, d2), (w0, w1, w2), (w0, w1, w2), (rx, ry, rz))
        a0, a1, a2 = rot(targets, b, a0, a1, a2)
        w0, w1, w2 = rot(targets, b, w0, w1, w2)
        d0, d1, d2 = rot(targets, b, d0, d1, d2)
        sc[TW * L + l], sc[(TW + 1) * L + l], sc[(TW + 2) * L + l] = w0, w1, w2
        sc[TDW * L + l], sc[(TDW + 1) * L + l], sc[(TDW + 2) * L + l] = d0, d1, d2
        sc[TA * L + l], sc[(TA + 1) * L + l], sc[(TA + 2) * L + l] = a0, a1, a2
    for i in range(j + 1):
        o = (COL + 6 * i) * L
        for l in range(lo, hi):
            w0, w1, w2 = sc[TW * L + l], sc[(TW + 1) * L + l], sc[(TW + 2) * L + l]
            d0, d1, d2 = sc[TDW * L + l], sc[(TDW + 1) * L + l], sc[(TDW + 2) * L + l]
            a0, a1, a2 = sc[TA * L + l], sc[(TA + 1) * L + l], sc[(TA + 2) * L + l]
            o0, o1, o2, v0, v1, v2 = target_twist(targets, b, sc, o, l, L)
            h0, h1, h2 = cross(v0, v1, v2, d0, d1, d2)
            e0, e1, e2 = cross(w0, w1, w2, v0, v1, v2)
            t0, t1, t2 = cross(w0, w1, w2, e0, e1, e2)
            g0, g1, g2 = cross(a0, a1, a2, o0, o1, o2)
            u0, u1, u2 = cross(o0, o1, o2, w0, w1, w2)
            r = (i * cols + k0) * L + l
            out[r] = v0 * a0 + v1 * a1 + v2 * a2
            out[r + L] = h0 + t0 + g0
            out[r + 2 * L] = h1 + t1 + g1
            out[r + 3 * L] = h2 + t2 + g2
            out[r + 4 * L] = d0 * o0 + w0 * u0
            out[r + 5 * L] = (d1 * o0 + d0 * o1) + (w1 * u0 + w0 * u1)
            out[r + 6 * L] = d1 * o1 + w1 * u1
            out[r + 7 * L] = (d2 * o0 + d0 * o2) + (w2 * u0 + w0 * u2)
            out[r + 8 * L] = (d2 * o1 + d1 * o2) + (w2 * u1 + w1 * u2)
            out[r + 9 * L] = d2 * o2 + w2 * u2
    for i in range(j + 1, n):
        for k in range(10):
            r = (i * cols + k0 + k) * L
            for l in range(lo, hi):
                out[r + l] = 0.0


@kernel
def arm_payload_regressor_lanes(params, targets, x, ddq, out, scratch, lo, hi, L, n):
    """The payload regressor ``Y`` (n x 10) into ``out`` (10 n L,) for lanes ``lo..hi`` of ``L``.

    ``params`` the arm's kernel parameters (``SerialArm.parameters``), ``targets`` (12 (n + 1),) the frames of
    the parameters (the tool's is the last block), ``x`` (2 n L,) the state (rad, rad/s), ``ddq`` (n L,)
    accelerations (rad/s^2), ``scratch`` (``regressor_scratch_size(n) L``,). ``Y pi`` is the torque (N m) that
    a load of parameters ``pi`` at the tool adds to the inverse dynamics.
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for j in range(n):
        _kinematics(params, x, ddq, scratch, lo, hi, L, n, j)
    _rows(targets, 12 * n, scratch, out, lo, hi, L, n, n - 1, 10, 0)


@kernel
def arm_regressor_lanes(params, targets, x, ddq, out, scratch, lo, hi, L, n):
    """The full-arm regressor ``Y`` (n x 10 n) into ``out`` (10 n n L,): columns ``10 j .. 10 j + 9`` multiply
    link ``j``'s parameters in its own (URDF) frame; arguments as :func:`arm_payload_regressor_lanes`."""
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for j in range(n):
        _kinematics(params, x, ddq, scratch, lo, hi, L, n, j)
        _rows(targets, 12 * j, scratch, out, lo, hi, L, n, j, 10 * n, 10 * j)
