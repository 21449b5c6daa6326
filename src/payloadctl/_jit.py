"""The project's numba decorators, all `cache=True`; plain Python under NUMBA_DISABLE_JIT=1."""

from __future__ import annotations

import numba

jit = numba.njit(cache=True, nogil=True)
"""Decorator for every kernel: numba nopython mode, cached on disk, GIL released."""

jit_inline = numba.njit(cache=True, nogil=True, inline="always")
"""Decorator for the per-sample helpers (plant, controller, basis, loop pieces): inlined into the loop."""

jit_loop = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})
"""Decorator for the simulation loop: a division by zero gives inf/NaN (a flagged run), not an exception.

``fastmath={"contract"}`` only lets LLVM fuse ``a * b + c`` into one fused multiply-add (rounded once, so no
less accurate); nothing is reordered. Compiled results can then differ from ``NUMBA_DISABLE_JIT=1`` in the last
bits (a test bounds the difference at 1e-12); a run's result does not depend on how it is called.
"""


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
