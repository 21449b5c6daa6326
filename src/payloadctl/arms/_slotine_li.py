"""numba kernels of the arm's dynamics at a reference motion: ``M(q) a + C(q, dq) v + g(q)`` and its payload
regressor ``Y_p(q, dq, v, a)`` (n x 10), over lanes: what the adaptive computed torque of Slotine and Li applies
with ``v = q_r'`` and ``a = q_r''``.

Method: the modified recursive Newton-Euler of Niemeyer and Slotine (1991). The outward pass carries, in each
link's kernel frame, the angular velocity ``w`` (from the joint velocities ``dq``), the reference angular velocity
``w_r`` (from ``v``), the reference angular acceleration ``dw_r`` and the reference origin acceleration ``a_r``
(gravity as an upward acceleration of the base)::

    w_i    = R w_(i-1) + z dq_i                 w_r,i = R w_r,(i-1) + z v_i
    dw_r,i = R dw_r,(i-1) + (R w_r,(i-1)) x z dq_i + z a_i
    a_r,i  = R (a_r,(i-1) + dw_r,(i-1) x p + w_(i-1) x (w_r,(i-1) x p))

and the wrench on a body of mass ``m``, first moment ``h`` and inertia ``I`` about the frame's origin is

    f = m a_r + dw_r x h + w x (w_r x h)
    n = I dw_r + h x a_r + (w x I w_r + w_r x I w + I (w x w_r)) / 2

the body-level Coriolis factorisation whose sum over the links gives ``C`` with ``dM/dt - 2 C`` skew-symmetric
(the Christoffel symbols of the first kind: ``tests/test_adaptive_ct.py`` checks it against Pinocchio's
``computeCoriolisMatrix``). With ``v = dq`` and ``a = ddq`` it is the ordinary Newton-Euler: the same numbers as
:mod:`._kernels` and :mod:`._regressor` to rounding. The regressor takes the payload's rows from the body
Jacobian at the tool frame, as :mod:`._regressor` does (its Jacobian and frame pieces): the torque of joint ``i``
is ``v_i . f + omega_i . n`` with ``(f, n)`` linear in the payload's parameters.

Layout: as :mod:`._kernels` (component ``i`` of lane ``l`` at ``i * L + l``); ``out`` of the regressor entry
``(i, k)`` of lane ``l`` at ``(i * 10 + k) * L + l``; ``targets`` as :mod:`._regressor`.
"""

from __future__ import annotations

from .._jit import jit_inline, row_count

from ._lanes import BLOCK, HEAD, F, N, carry, cross, down, frame_of, inertia_of, kernel, sincos  # isort: skip
from ._lanes import lever_acceleration, tool_of, with_payload  # isort: skip
from ._regressor import CS, jacobian, rot, target_twist  # isort: skip

W, WR, DWR, A = 2, 5, 8, 11  # w, w_r, dw_r, a_r of the current link, its kernel frame
TW, TWR, TDWR, TA = 14, 17, 20, 23  # the same at the target frame's origin, in its axes
COL = 26  # then 6 per Jacobian column (regressor); the dynamics' joint blocks start at JOINTS
JOINTS = 14
JOINT_BLOCK = 17  # per joint: cos, sin at CS, force at F, moment at N (the slots of ``_lanes.carry``)


@kernel
def reference_regressor_scratch_size(n):
    """Scratch components per lane of :func:`arm_reference_payload_regressor_lanes` for ``n`` joints."""
    return COL + 6 * n


@kernel
def reference_dynamics_scratch_size(n):
    """Scratch components per lane of :func:`arm_reference_dynamics_lanes` for ``n`` joints."""
    return JOINTS + JOINT_BLOCK * n


@kernel
def _motion(params, x, v, a, sc, cs_row, lo, hi, L, n, j):
    """Link ``j``'s ``w``, ``w_r``, ``dw_r``, ``a_r`` (slots ``W`` .. ``A``) from link ``j - 1``'s, in place; the
    cosine and sine of joint ``j`` into rows ``cs_row``, ``cs_row + 1``."""
    theta = params[HEAD + BLOCK * j + 2]
    if j == 0:
        gx, gy, gz = params[1], params[2], params[3]
        for l in range(lo, hi):
            s, c = sincos(x[l] + theta)
            sc[cs_row * L + l], sc[(cs_row + 1) * L + l] = c, s
            sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l] = 0.0, 0.0, x[n * L + l]
            sc[WR * L + l], sc[(WR + 1) * L + l], sc[(WR + 2) * L + l] = 0.0, 0.0, v[l]
            sc[DWR * L + l], sc[(DWR + 1) * L + l], sc[(DWR + 2) * L + l] = 0.0, 0.0, a[l]
            sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l] = -(c * gx + s * gy), s * gx - c * gy, -gz
        return
    ca, sa, px, py, pz = frame_of(params, j)
    for l in range(lo, hi):
        s, c = sincos(x[j * L + l] + theta)
        sc[cs_row * L + l], sc[(cs_row + 1) * L + l] = c, s
        qd = x[(n + j) * L + l]
        w0, w1, w2 = sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l]
        r0, r1, r2 = sc[WR * L + l], sc[(WR + 1) * L + l], sc[(WR + 2) * L + l]
        d0, d1, d2 = sc[DWR * L + l], sc[(DWR + 1) * L + l], sc[(DWR + 2) * L + l]
        a0, a1, a2 = sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l]
        # a_r + dw_r x p + w x (w_r x p), then into the link's frame
        a0, a1, a2 = lever_acceleration(a0, a1, a2, (d0, d1, d2), (w0, w1, w2), (r0, r1, r2), (px, py, pz))
        a0, a1, a2 = down(ca, sa, c, s, a0, a1, a2)
        w0, w1, w2 = down(ca, sa, c, s, w0, w1, w2)
        r0, r1, r2 = down(ca, sa, c, s, r0, r1, r2)
        d0, d1, d2 = down(ca, sa, c, s, d0, d1, d2)
        sc[W * L + l], sc[(W + 1) * L + l], sc[(W + 2) * L + l] = w0, w1, w2 + qd
        sc[WR * L + l], sc[(WR + 1) * L + l], sc[(WR + 2) * L + l] = r0, r1, r2 + v[j * L + l]
        sc[DWR * L + l], sc[(DWR + 1) * L + l] = d0 + qd * r1, d1 - qd * r0  # + (R w_r,(i-1)) x z dq_i
        sc[(DWR + 2) * L + l] = d2 + a[j * L + l]
        sc[A * L + l], sc[(A + 1) * L + l], sc[(A + 2) * L + l] = a0, a1, a2


@jit_inline
def _get(sc, slot, l, L):
    return sc[slot * L + l], sc[(slot + 1) * L + l], sc[(slot + 2) * L + l]


@jit_inline
def _wrench(inertia, w, wr, dwr, acc):
    """``f = m a_r + dw_r x h + w x (w_r x h)``, ``n = I dw_r + h x a_r + (w x I w_r + w_r x I w + I (w x w_r))/2``
    of a body (as ``_lanes.inertia_of``) at its frame's origin."""
    M, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
    w0, w1, w2 = w
    r0, r1, r2 = wr
    d0, d1, d2 = dwr
    a0, a1, a2 = acc
    f = lever_acceleration(M * a0, M * a1, M * a2, (d0, d1, d2), (w0, w1, w2), (r0, r1, r2), (hx, hy, hz))
    j0, j1, j2 = Ixx * r0 + Ixy * r1 + Ixz * r2, Ixy * r0 + Iyy * r1 + Iyz * r2, Ixz * r0 + Iyz * r1 + Izz * r2
    k0, k1, k2 = Ixx * w0 + Ixy * w1 + Ixz * w2, Ixy * w0 + Iyy * w1 + Iyz * w2, Ixz * w0 + Iyz * w1 + Izz * w2
    c0, c1, c2 = cross(w0, w1, w2, r0, r1, r2)
    b0, b1, b2 = cross(w0, w1, w2, j0, j1, j2)
    g0, g1, g2 = cross(r0, r1, r2, k0, k1, k2)
    s0 = b0 + g0 + (Ixx * c0 + Ixy * c1 + Ixz * c2)
    s1 = b1 + g1 + (Ixy * c0 + Iyy * c1 + Iyz * c2)
    s2 = b2 + g2 + (Ixz * c0 + Iyz * c1 + Izz * c2)
    u0, u1, u2 = cross(hx, hy, hz, a0, a1, a2)
    n0 = Ixx * d0 + Ixy * d1 + Ixz * d2 + u0 + 0.5 * s0
    n1 = Ixy * d0 + Iyy * d1 + Iyz * d2 + u1 + 0.5 * s1
    n2 = Ixz * d0 + Iyz * d1 + Izz * d2 + u2 + 0.5 * s2
    return f, (n0, n1, n2)


@kernel
def arm_reference_dynamics_lanes(params, x, v, a, m, out, scratch, lo, hi, L, n):
    """``tau = M(q, m) a + C(q, dq, m) v + g(q, m)`` (N m, no friction) into ``out`` (n L,) for lanes ``lo..hi``.

    ``x`` (2 n L,) the state (rad, rad/s), ``v`` (n L,) reference velocities (rad/s), ``a`` (n L,) reference
    accelerations (rad/s^2), ``m`` (L,) point payloads at the tool (kg), ``scratch``
    (``reference_dynamics_scratch_size(n) L``,). ``C`` is the Christoffel factorisation (module docstring); with
    ``v = dq`` this is :func:`~payloadctl.arms.arm_inverse_dynamics_lanes` to rounding.
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    tool = tool_of(params)
    for j in range(n):  # outward: the motion, then each link's own wrench into its joint block
        b = JOINTS + JOINT_BLOCK * j
        _motion(params, x, v, a, scratch, b + CS, lo, hi, L, n, j)
        inertia = inertia_of(params, j)
        for l in range(lo, hi):
            body = with_payload(inertia, m[l], tool) if j == n - 1 else inertia
            f, t = _wrench(body, _get(scratch, W, l, L), _get(scratch, WR, l, L), _get(scratch, DWR, l, L),
                           _get(scratch, A, l, L))  # fmt: skip
            scratch[(b + F) * L + l], scratch[(b + F + 1) * L + l], scratch[(b + F + 2) * L + l] = f
            scratch[(b + N) * L + l], scratch[(b + N + 1) * L + l], scratch[(b + N + 2) * L + l] = t
    for j in range(n - 1, 0, -1):  # inward: each subtree's wrench added to its parent link's
        o, op = (JOINTS + JOINT_BLOCK * j) * L, (JOINTS + JOINT_BLOCK * (j - 1)) * L
        frame = frame_of(params, j)
        for l in range(lo, hi):
            f0, f1, f2, n0, n1, n2 = carry(frame, scratch[o + CS * L + l], scratch[o + (CS + 1) * L + l], scratch,
                                           o, l, L)  # fmt: skip
            scratch[op + F * L + l] += f0
            scratch[op + (F + 1) * L + l] += f1
            scratch[op + (F + 2) * L + l] += f2
            scratch[op + N * L + l] += n0
            scratch[op + (N + 1) * L + l] += n1
            scratch[op + (N + 2) * L + l] += n2
    for j in range(n):
        o = (JOINTS + JOINT_BLOCK * j + N + 2) * L
        for l in range(lo, hi):
            out[j * L + l] = scratch[o + l]  # tau_j = z . n_j


@jit_inline
def _sym(x0, x1, x2, y0, y1, y2):
    """The coefficients of ``x' I y`` in ``(Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` (``I`` symmetric)."""
    return x0 * y0, x0 * y1 + x1 * y0, x1 * y1, x0 * y2 + x2 * y0, x1 * y2 + x2 * y1, x2 * y2


@kernel
def arm_reference_payload_regressor_lanes(params, targets, x, v, a, out, scratch, lo, hi, L, n):
    """The payload regressor at a reference motion, ``Y_p(q, dq, v, a)`` (n x 10), into ``out`` (10 n L,).

    ``Y_p pi`` is the torque (N m) that a load of parameters ``pi`` (the order of :mod:`payloadctl.arms.regressor`,
    in the tool frame) adds to :func:`arm_reference_dynamics_lanes`; ``Y_p(q, dq, dq, ddq)`` is the payload
    regressor ``Y(q, dq, ddq)``. Arguments as :func:`arm_reference_dynamics_lanes`, ``targets`` as
    :func:`~payloadctl.arms._regressor.arm_payload_regressor_lanes`, ``scratch``
    (``reference_regressor_scratch_size(n) L``,).
    """
    L, n = row_count(L), row_count(n)  # bounded counts: LLVM proves every index >= 0 and vectorises
    lo, hi = row_count(lo), min(row_count(hi), L)
    for j in range(n):
        _motion(params, x, v, a, scratch, CS, lo, hi, L, n, j)
        jacobian(params, scratch, lo, hi, L, j, COL)
    b = 12 * n  # the tool's target frame
    rx, ry, rz = targets[b + 9], targets[b + 10], targets[b + 11]
    for l in range(lo, hi):  # the last link's motion at the tool frame's origin, in its axes
        w0, w1, w2 = _get(scratch, W, l, L)
        r0, r1, r2 = _get(scratch, WR, l, L)
        d0, d1, d2 = _get(scratch, DWR, l, L)
        a0, a1, a2 = _get(scratch, A, l, L)
        a0, a1, a2 = lever_acceleration(a0, a1, a2, (d0, d1, d2), (w0, w1, w2), (r0, r1, r2), (rx, ry, rz))
        a0, a1, a2 = rot(targets, b, a0, a1, a2)
        w0, w1, w2 = rot(targets, b, w0, w1, w2)
        r0, r1, r2 = rot(targets, b, r0, r1, r2)
        d0, d1, d2 = rot(targets, b, d0, d1, d2)
        scratch[TW * L + l], scratch[(TW + 1) * L + l], scratch[(TW + 2) * L + l] = w0, w1, w2
        scratch[TWR * L + l], scratch[(TWR + 1) * L + l], scratch[(TWR + 2) * L + l] = r0, r1, r2
        scratch[TDWR * L + l], scratch[(TDWR + 1) * L + l], scratch[(TDWR + 2) * L + l] = d0, d1, d2
        scratch[TA * L + l], scratch[(TA + 1) * L + l], scratch[(TA + 2) * L + l] = a0, a1, a2
    for i in range(n):
        o = (COL + 6 * i) * L
        for l in range(lo, hi):
            w0, w1, w2 = _get(scratch, TW, l, L)
            r0, r1, r2 = _get(scratch, TWR, l, L)
            d0, d1, d2 = _get(scratch, TDWR, l, L)
            a0, a1, a2 = _get(scratch, TA, l, L)
            o0, o1, o2, v0, v1, v2 = target_twist(targets, b, scratch, o, l, L)
            # first moment: v x dw_r + w_r x (w x v) + a_r x omega (v . f and omega . n linear in h)
            h0, h1, h2 = cross(v0, v1, v2, d0, d1, d2)
            e0, e1, e2 = cross(w0, w1, w2, v0, v1, v2)
            t0, t1, t2 = cross(r0, r1, r2, e0, e1, e2)
            g0, g1, g2 = cross(a0, a1, a2, o0, o1, o2)
            # inertia: omega' I (dw_r + (w x w_r) / 2) + ((omega x w)' I w_r + (omega x w_r)' I w) / 2
            c0, c1, c2 = cross(w0, w1, w2, r0, r1, r2)
            p = _sym(o0, o1, o2, d0 + 0.5 * c0, d1 + 0.5 * c1, d2 + 0.5 * c2)
            u0, u1, u2 = cross(o0, o1, o2, w0, w1, w2)
            q = _sym(u0, u1, u2, r0, r1, r2)
            u0, u1, u2 = cross(o0, o1, o2, r0, r1, r2)
            s = _sym(u0, u1, u2, w0, w1, w2)
            row = i * 10 * L + l
            out[row] = v0 * a0 + v1 * a1 + v2 * a2
            out[row + L] = h0 + t0 + g0
            out[row + 2 * L] = h1 + t1 + g1
            out[row + 3 * L] = h2 + t2 + g2
            for k in range(6):
                out[row + (4 + k) * L] = p[k] + 0.5 * (q[k] + s[k])
