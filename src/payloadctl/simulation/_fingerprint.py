"""A fingerprint of a user plant's functions: what numba compiles from them, so their loops can be cached on disk.

numba compiles a function from its byte code, the values of the globals it reads (frozen at compilation) and the
contents of its closure cells, and it compiles every function it calls the same way. The fingerprint hashes all
of these, following the functions it calls: two plants with the same fingerprint compile to the same machine
code, and a changed body, constant, global value or callee gives another one (so a stale loop is never loaded).
A function that reads something the fingerprint cannot hash exactly has none, and its loop is compiled in each
process and not cached: an object other than a number, string, tuple of those, numpy array, the modules
``math``, ``cmath``, ``numpy`` or ``numba`` and their functions, or a numba dispatcher; a plain Python function
called from compiled code (its ``@overload`` has its body elsewhere); a called dispatcher that has compiled code
already (it froze its globals then, perhaps to other values). The plant's own two functions are compiled afresh
for its loop (``_kernels._fresh``), so their globals are read when the loop is compiled.
"""

from __future__ import annotations

import builtins
import hashlib
import types

import numpy as np

_SIMPLE = (bool, int, float, complex, str, bytes, type(None))
_LIBRARIES = {"math", "cmath", "numpy", "numba"}  # modules whose attributes a fingerprint need not follow


class _Unhashable(Exception):
    pass


def fingerprint(*functions) -> str | None:
    """Hex digest of what numba compiles from ``functions`` and everything they call, or None when a function
    reads an object it cannot hash exactly (then nothing may be cached for it)."""
    h = hashlib.sha256()
    seen: dict = {}
    try:
        for f in functions:  # the plant's own functions may be plain Python: the loop compiles them with numba.njit
            _function(f, h, seen, own=True)
    except _Unhashable:
        return None
    return h.hexdigest()[:16]


def _function(f, h, seen, own=False) -> None:
    options = getattr(f, "targetoptions", None)  # a numba dispatcher: its compile options shape the code too
    py = getattr(f, "py_func", f)
    if not own and getattr(f, "overloads", None):  # a callee compiled before: its frozen globals may be other values
        raise _Unhashable(f)
    if not isinstance(py, types.FunctionType):
        raise _Unhashable(f)
    if id(py) in seen:  # recursion, or a callee met twice: its position names it
        h.update(b"seen:%d" % seen[id(py)])
        return
    seen[id(py)] = len(seen)
    h.update(f"function:{py.__module__}.{py.__qualname__}:{sorted((options or {}).items())!r}".encode())
    _code(py.__code__, py.__globals__, h, seen)
    for default in (*(py.__defaults__ or ()), *sorted((py.__kwdefaults__ or {}).items())):
        _value(default, h, seen)
    for cell in py.__closure__ or ():
        _value(cell.cell_contents, h, seen)


def _code(code: types.CodeType, module_globals: dict, h, seen) -> None:
    h.update(code.co_code)
    h.update(repr((code.co_names, code.co_varnames, code.co_freevars, code.co_cellvars)).encode())
    for const in code.co_consts:
        if isinstance(const, types.CodeType):  # a nested function or comprehension
            _code(const, module_globals, h, seen)
        else:
            h.update(f"{type(const).__name__}:{const!r}".encode())  # repr is exact for floats
    for name in code.co_names:  # the globals it reads (attribute names too: those are looked up and skipped)
        if name in module_globals:
            h.update(f"global:{name}".encode())
            _value(module_globals[name], h, seen)
        elif not hasattr(builtins, name):
            h.update(f"missing:{name}".encode())  # an attribute, or a global defined later


def _value(value, h, seen) -> None:
    if isinstance(value, _SIMPLE):
        h.update(f"{type(value).__name__}:{value!r}".encode())
    elif isinstance(value, np.ndarray):
        h.update(f"array:{value.dtype.str}:{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, np.generic):
        h.update(f"scalar:{value.dtype.str}:".encode() + value.tobytes())
    elif isinstance(value, tuple):
        h.update(b"tuple:%d" % len(value))
        for item in value:
            _value(item, h, seen)
    elif isinstance(value, types.ModuleType):
        # a library's attributes are its functions and constants; a user's module could hold values that change
        if value.__name__.partition(".")[0] not in _LIBRARIES:
            raise _Unhashable(value)
        h.update(f"module:{value.__name__}".encode())
    elif hasattr(value, "py_func"):  # a numba dispatcher the plant calls
        _function(value, h, seen)
    elif callable(value) and _library(value):  # ``from math import sin``: numba's own implementation of it
        h.update(f"library:{value.__module__}.{getattr(value, '__qualname__', value.__name__)}".encode())
    else:
        raise _Unhashable(value)


def _library(value) -> bool:
    module = getattr(value, "__module__", None)
    return isinstance(module, str) and module.partition(".")[0] in _LIBRARIES and hasattr(value, "__name__")
