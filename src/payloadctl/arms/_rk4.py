"""Classical RK4 over lanes for the arm state ``x = (q, dq)``, with the torque held over the step.

For the arm tests and benchmarks; the simulation engine keeps its own integrator and calls
:func:`~payloadctl.arms._kernels.arm_accel_lanes` as its derivative.
"""

from __future__ import annotations

from .._jit import jit_exact_loop, jit_inline
from ._kernels import arm_accel_lanes, kernel, scratch_size

driver = jit_exact_loop
"""Decorator of the entry points that fix the lane and joint counts at compile time (the kernels inline)."""


@jit_inline
def rk4_scratch_size(n):
    """Scratch components per lane of :func:`arm_rk4_lanes` for ``n`` joints."""
    return scratch_size(n) + 5 * n


@kernel
def arm_rk4_lanes(params, x, tau, m, h, scratch, lo, hi, L, n):
    """One RK4 step of ``h`` (s) for lanes ``lo..hi`` of ``L``, ``x`` (2 n L,) updated in place.

    ``tau`` (n L,) torques (N m) held over the step, ``m`` (L,) payloads (kg), ``scratch`` (``rk4_scratch_size(n)
    L``,). The stages' point ``xs`` (2 n), the sum ``k1 + 2 k2 + 2 k3 + k4`` (2 n) and the acceleration (n) live
    after the dynamics scratch.
    """
    base = scratch_size(n) * L
    dyn = scratch[:base]
    xs = scratch[base : base + 2 * n * L]
    ks = scratch[base + 2 * n * L : base + 4 * n * L]
    acc = scratch[base + 4 * n * L : base + 5 * n * L]
    for i in range(2 * n):
        for l in range(lo, hi):
            xs[i * L + l] = x[i * L + l]
            ks[i * L + l] = 0.0
    for stage in range(4):
        arm_accel_lanes(params, xs, tau, m, acc, dyn, lo, hi, L, n)
        w = 2.0 if stage == 1 or stage == 2 else 1.0
        c = h if stage == 2 else 0.5 * h
        for i in range(n):
            for l in range(lo, hi):
                kq, kv = xs[(n + i) * L + l], acc[i * L + l]
                ks[i * L + l] += w * kq
                ks[(n + i) * L + l] += w * kv
                xs[i * L + l] = x[i * L + l] + c * kq
                xs[(n + i) * L + l] = x[(n + i) * L + l] + c * kv
    for i in range(2 * n):
        for l in range(lo, hi):
            x[i * L + l] += (h / 6.0) * ks[i * L + l]


@driver
def arm_run_lanes(params, x, tau, m, h, steps, scratch, lanes, joints):
    """``steps`` RK4 steps of ``h`` (s), torques ``tau`` (n L,, N m) held, every lane, ``x`` (2 n L,) in place.

    ``lanes`` and ``joints`` are tuples of ``L`` and ``n`` zeros (as ``simulation._loop.lanes_token``): numba
    compiles one version per count, and with both counts constants the inlined kernels' loops over lanes
    vectorise (measured: 2.5 to 5 times the speed of the same kernels with run-time counts).
    """
    L, n = len(lanes), len(joints)
    for _ in range(steps):
        arm_rk4_lanes(params, x, tau, m, h, scratch, 0, L, L, n)


def token(count: int) -> tuple:
    """A tuple of ``count`` zeros: the ``lanes`` or ``joints`` argument of :func:`arm_run_lanes`.

    Parameters
    ----------
    count : int
        Number of lanes or of joints.

    Returns
    -------
    tuple of float
        ``(0.0,) * count``; numba compiles one version of :func:`arm_run_lanes` per length.
    """
    return (0.0,) * int(count)
