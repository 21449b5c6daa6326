"""The one numba decorator of the project: ``cache=True`` everywhere, plain Python under NUMBA_DISABLE_JIT=1."""

from __future__ import annotations

import numba

jit = numba.njit(cache=True, nogil=True)
"""Decorator for every kernel: numba nopython mode, cached on disk, GIL released."""

jit_parallel = numba.njit(cache=True, nogil=True, parallel=True)
"""Decorator for the batch loops (``numba.prange`` over scenarios)."""

prange = numba.prange


def python_function(f):
    """The plain-Python function behind a kernel (the kernel itself when JIT is disabled)."""
    return getattr(f, "py_func", f)
