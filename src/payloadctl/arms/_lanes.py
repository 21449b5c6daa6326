"""Building blocks of the arm kernels (:mod:`._kernels`): the scratch layout of a lane, the fields of the parameter
vector, the rotations between modified Denavit-Hartenberg frames and a branch-free sine and cosine, all inlined
into the loops over lanes.

Scratch: lane ``l`` of ``L`` holds one block of :func:`block` ``(n)`` components per joint, slot ``k`` of joint
``i`` at :func:`at` ``(n, L, i, k) + l``. Every quantity of a joint is in its block, so that the accesses of one
loop over lanes are a constant number of rows apart (a multiple of ``L``) and LLVM vectorises it with few or no
run-time overlap checks. With the quantities in separate regions (joint ``i``'s force at ``3 i``, its inertia
at ``10 i``, ...) it needed more checks than its limit and left every long loop over lanes scalar (measured).
"""

from __future__ import annotations

from .._elementary import _C1, _C2, _C3, _C4, _C5, _C6, _PIO2_1, _PIO2_2, _PIO2_2T, _ROUND, _TWO_OVER_PI  # isort: skip
from .._elementary import _S1, _S2, _S3, _S4, _S5, _S6  # isort: skip
from .._jit import jit_exact_leaf, jit_inline

kernel = jit_exact_leaf
"""Decorator of the arm kernels: compiled on their own and inlined by LLVM into a caller (as ``_jit.jit_leaf``),
where the lane and joint counts are often compile-time constants; a division by zero gives inf/NaN, no
exception check in the loops over lanes. No fast-math flags (``_jit.jit_exact_leaf``): every product and sum is
rounded as written, so a lane's result depends neither on how LLVM vectorises the loop nor on the CPU."""

HEAD = 7
BLOCK = 17

CS = 0  # cos, sin of theta_i + q_i
W, DW, A = 2, 5, 8  # angular velocity, angular acceleration, origin acceleration of the link, in its frame
F, N = 11, 14  # force and moment on the link at its origin; the CRBA then carries column i in these slots
IC = 17  # composite inertia of the subtree: mass, first moment (3), inertia about the origin (xx yy zz xy xz yz)
RHS, RD = 27, 28  # bias, then right-hand side and solution; 1 / D_i of the L D L' factors
MM = 29  # row i of the mass matrix, entries k <= i (the lower triangle)


@jit_inline
def block(n):
    """Scratch components per joint and lane."""
    return MM + n


@jit_inline
def at(n, L, i, slot):
    """Offset of ``slot`` of joint ``i`` for lane 0; lane ``l`` is ``l`` components after it."""
    return (i * block(n) + slot) * L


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
def down(ca, sa, c, s, v0, v1, v2):
    """A vector of the parent frame in the child frame: ``Rz(theta + q)' Rx(alpha)' v``."""
    u1 = ca * v1 + sa * v2
    u2 = ca * v2 - sa * v1
    return c * v0 + s * u1, c * u1 - s * v0, u2


@jit_inline
def up(ca, sa, c, s, v0, v1, v2):
    """A vector of the child frame in the parent frame: ``Rx(alpha) Rz(theta + q) v``."""
    t0 = c * v0 - s * v1
    t1 = s * v0 + c * v1
    return t0, ca * t1 - sa * v2, sa * t1 + ca * v2


@jit_inline
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@jit_inline
def lever_acceleration(a0, a1, a2, d, w, r, p):
    """``a + d x p + w x (r x p)`` (``d``, ``w``, ``r``, ``p``: 3-tuples), summed in that order: the Newton-Euler
    step of every recursion here. With ``r = w`` it moves an acceleration ``a`` along a lever ``p`` of a body turning
    at ``w`` with angular acceleration ``d`` (to a child's origin, to a tool frame), and gives the force ``m a + d x
    h + w x (w x h)`` for ``a = m a``, ``p = h`` the first moment; with ``r = w_r`` the modified recursion of
    Niemeyer and Slotine (a reference angular velocity, ``_slotine_li``)."""
    e0, e1, e2 = cross(r[0], r[1], r[2], p[0], p[1], p[2])
    t0, t1, t2 = cross(w[0], w[1], w[2], e0, e1, e2)
    u0, u1, u2 = cross(d[0], d[1], d[2], p[0], p[1], p[2])
    return a0 + u0 + t0, a1 + u1 + t1, a2 + u2 + t2


@jit_inline
def get3(sc, o, l, L):
    return sc[o + l], sc[o + L + l], sc[o + 2 * L + l]


@jit_inline
def set3(sc, o, l, L, v0, v1, v2):
    sc[o + l], sc[o + L + l], sc[o + 2 * L + l] = v0, v1, v2


@jit_inline
def add3(sc, o, l, L, v0, v1, v2):
    sc[o + l] += v0
    sc[o + L + l] += v1
    sc[o + 2 * L + l] += v2


@jit_inline
def set_inertia(sc, o, l, L, inertia):
    """Store ``inertia`` (as :func:`inertia_of`) into the 10 slots from ``o``."""
    M, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
    sc[o + l] = M
    set3(sc, o + L, l, L, hx, hy, hz)
    set3(sc, o + 4 * L, l, L, Ixx, Iyy, Izz)
    set3(sc, o + 7 * L, l, L, Ixy, Ixz, Iyz)


@jit_inline
def carry(frame, c, s, sc, o, l, L):
    """The force and moment (slots ``F``, ``N`` from ``o``) in the parent's frame, the moment about its origin.

    A caller that uses only some of the six values gets only their arithmetic (LLVM drops the rest)."""
    ca, sa, px, py, pz = frame
    f0, f1, f2 = get3(sc, o + F * L, l, L)
    n0, n1, n2 = get3(sc, o + N * L, l, L)
    f0, f1, f2 = up(ca, sa, c, s, f0, f1, f2)
    n0, n1, n2 = up(ca, sa, c, s, n0, n1, n2)
    e0, e1, e2 = cross(px, py, pz, f0, f1, f2)
    return f0, f1, f2, n0 + e0, n1 + e1, n2 + e2


@jit_inline
def frame_of(params, i):
    """Joint ``i``'s fixed frame in its parent's: cos alpha, sin alpha, origin p (3)."""
    b = HEAD + BLOCK * i
    return params[b], params[b + 1], params[b + 3], params[b + 4], params[b + 5]


@jit_inline
def inertia_of(params, i):
    """Link ``i``'s mass (kg), first moment (3, kg m) and inertia about its frame's origin (6, kg m^2)."""
    b = HEAD + BLOCK * i + 6
    return (
        params[b], params[b + 1], params[b + 2], params[b + 3], params[b + 4], params[b + 5], params[b + 6],
        params[b + 7], params[b + 8], params[b + 9],
    )  # fmt: skip


@jit_inline
def tool_of(params):
    """The payload point ``r`` (3) in the last link's frame and the inertia of a unit mass there (6)."""
    rx, ry, rz = params[4], params[5], params[6]
    return rx, ry, rz, ry * ry + rz * rz, rx * rx + rz * rz, rx * rx + ry * ry, -rx * ry, -rx * rz, -ry * rz


@jit_inline
def with_payload(inertia, m, tool):
    """``inertia`` (as :func:`inertia_of`) with a point mass ``m`` (kg) at the tool (:func:`tool_of`) added."""
    M, hx, hy, hz, Ixx, Iyy, Izz, Ixy, Ixz, Iyz = inertia
    rx, ry, rz, pxx, pyy, pzz, pxy, pxz, pyz = tool
    return (
        M + m, hx + m * rx, hy + m * ry, hz + m * rz, Ixx + m * pxx, Iyy + m * pyy, Izz + m * pzz,
        Ixy + m * pxy, Ixz + m * pxz, Iyz + m * pyz,
    )  # fmt: skip
