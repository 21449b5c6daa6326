"""The project's numba decorators, all `cache=True` (plain Python under NUMBA_DISABLE_JIT=1), and ``row_count``,
how every kernel reads a count from a float parameter vector."""

from __future__ import annotations

import numba

CONTRACT = frozenset({"contract"})
"""The fast-math flags of the one-joint loop and of every kernel compiled on its own: only fused multiply-adds.

Every decorator here states its flags. numba compiles a kernel that states none with the flags of whichever kernel
calls it first and keeps that version, in memory and in its disk cache, for every later caller with the same
argument types; a helper shared by the one-joint loop (contracting) and the arm loop (exact) would otherwise
depend on which of the two a process, or the cache, compiled first. The arm loop calls copies compiled without
flags (:mod:`payloadctl._exact`)."""

jit = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=set(CONTRACT))
"""Decorator for every kernel: numba nopython mode, cached on disk, GIL released, fast-math :data:`CONTRACT`, and
numpy's error model (a division by zero gives inf or NaN, as in the loops that call these kernels; numba would
otherwise also take the error model of the first caller)."""

jit_inline = numba.njit(cache=True, nogil=True, inline="always")
"""Decorator for the per-sample helpers (plant, controller, loop pieces): inlined into the loop by numba."""

jit_leaf = numba.njit(cache=True, nogil=True, error_model="numpy", forceinline=True, fastmath=set(CONTRACT))
"""Decorator for the fuzzy basis kernels: compiled on their own, then inlined into the loop by LLVM.

``forceinline`` marks the compiled function ``alwaysinline``, so it is still inlined (no call, constants such as
the lane count propagate into it), but numba does not copy its IR into every caller. Measured with the paper's
basis, against ``inline="always"``: the AFC batch of 1,000 runs at 36-39 in place of 55-63 ns of CPU time per
scenario-step (the same results, bitwise), and the first compilation of a loop kernel takes 25 s in place of
35 s. The plant, the controller laws and the loop pieces stay with numba's inlining: with ``forceinline`` on
them the sliding-mode batch ran 15-25 % slower.
"""

jit_loop = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=set(CONTRACT))
"""Decorator for the simulation loop: a division by zero gives inf/NaN (a flagged run), not an exception.

``fastmath={"contract"}`` only lets LLVM fuse ``a * b + c`` into one fused multiply-add (rounded once, so no
less accurate); nothing is reordered. Compiled results can then differ from ``NUMBA_DISABLE_JIT=1`` in the last
bits (a test bounds the difference at 1e-12); a run's result does not depend on how it is called.
"""


jit_loop_leaf = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=set(CONTRACT), forceinline=True)
"""Decorator for the loop's pieces compiled on their own with the loop's options, then inlined into it by LLVM (as
``jit_leaf``): those that do not depend on the control law (the plant's RK4 integration), compiled once for every
law's loop, and a long law's ``command`` and ``update`` (the AFC's), which numba then does not type again inside
the loop. Measured in BENCHMARKS.md, "Cold start"."""


jit_exact_loop = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=False)
"""Decorator for the arm loop: as :data:`jit_loop`, without fast-math flags, so that every operation is rounded as
the source writes it (IEEE 754), whatever the CPU and however LLVM vectorises the loops over lanes.

With ``fastmath={"contract"}`` LLVM may fuse ``a * b + c * d`` as ``fma(a, b, c * d)`` or as ``fma(c, d, a * b)``,
and which one it picks depends on the code it generates for the lane count and the CPU: a 4-lane arm loop
compiled for an AMD Zen 5 differed from the same runs in one lane in the last bit. Without contraction the scalar
and the vector code round alike, on a CPU with FMA or without, so an arm's run is bitwise the same in any lane
count and for any x86-64 target numba compiles for (tested under ``NUMBA_CPU_NAME=generic`` against the host).
"""

jit_exact_leaf = numba.njit(cache=True, nogil=True, error_model="numpy", forceinline=True, fastmath=False)
"""Decorator for the arm loop's pieces compiled on their own: :data:`jit_loop_leaf` without fast-math flags."""


def python_function(f):
    """The plain-Python function behind a kernel (the kernel itself when JIT is disabled)."""
    return getattr(f, "py_func", f)


MAX_ROWS = 1 << 24
"""Largest count of rows (rules, memberships) a kernel loops over; :class:`~payloadctl.fuzzy.GaussianBasis` refuses
more rules."""


@jit_inline
def row_count(value):
    """A count stored in a float parameter vector, as an integer clamped to ``[0, MAX_ROWS]``.

    numba wraps negative indices around, and LLVM keeps that select unless it can prove an index ``i * L + l``
    non-negative. For a loop counter below a bounded count it can (no product overflows), and the loops over lanes
    then load consecutive lanes; without the bound they gather lane by lane (measured: the adaptation alone 2.5
    times as slow, the AFC batch 1.5 times).
    """
    return min(max(int(value), 0), MAX_ROWS)
