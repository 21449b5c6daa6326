"""Copies of kernels compiled without fast-math flags, with every kernel they call copied alike.

numba compiles a kernel that states no ``fastmath`` option with the flags of the first kernel that calls it
(``inherit_if_not_set``), and keeps one compiled version per argument types, in memory and in its disk cache. A
helper shared by a loop compiled with ``fastmath={"contract"}`` and by one compiled without it would then carry
fused multiply-adds into the exact loop, or not, depending on which loop a process (or the cache) compiled first.
The project's decorators therefore all state their flags (``payloadctl._jit``), and a loop that must round every
operation as the source writes it (the arm loop) calls copies made here: the same Python code, its globals
rebound to copies of the kernels and kernel modules it names, each compiled with ``fastmath=False``.
"""

from __future__ import annotations

import types
from types import ModuleType

import numba
from numba.core.dispatcher import Dispatcher

_COPIES: dict[int, object] = {}
"""``id(original)`` -> its exact copy (the originals live as long as their modules, so ids are not reused)."""

_KEEP: list = []
"""The originals copied, kept alive so that their ids stay theirs."""


def _names(code: types.CodeType) -> set[str]:
    """Every global name ``code`` and the code objects nested in it may read."""
    out = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            out |= _names(const)
    return out


def _holds_kernels(module: ModuleType) -> bool:
    return any(isinstance(v, Dispatcher) for v in vars(module).values())


def exact_module(module: ModuleType, overrides: dict | None = None) -> ModuleType:
    """A namespace with ``module``'s attributes, its kernels replaced by their exact copies (``overrides`` first).

    numba reads a module's attributes when it types a loop that names them (``law.command``, ``mt.finish``), so a
    module object stands in for the original one."""
    key = id(module)
    if overrides is None and key in _COPIES:
        return _COPIES[key]  # type: ignore[return-value]
    copy = ModuleType(f"{module.__name__}__exact")
    values = dict(vars(module))
    for name, value in values.items():
        if isinstance(value, Dispatcher):
            values[name] = exact(value)
    values.update(overrides or {})
    vars(copy).update({k: v for k, v in values.items() if not k.startswith("__")})
    if overrides is None:
        _KEEP.append(module)
        _COPIES[key] = copy
    return copy


def exact(kernel, replacements: dict | None = None, tag: str = "exact"):
    """``kernel`` compiled with ``fastmath=False`` (and ``cache=True``), calling exact copies of every kernel it names.

    Parameters
    ----------
    kernel : numba dispatcher or function
        The original. A plain function (e.g. under ``NUMBA_DISABLE_JIT=1``) is returned as it is, or as a copy
        with ``replacements``: plain Python rounds every operation as written.
    replacements : dict, optional
        Globals of the copy to set in place of the original's (e.g. ``{"law": exact_module(law)}``); a copy made
        with replacements is not shared.
    tag : str
        The copy is named ``<name>__<tag>``: numba names its cache files and symbols after it, so a copy whose
        inlined sources a digest covers carries that digest in its tag.
    """
    if not isinstance(kernel, Dispatcher):
        if not replacements:
            return kernel
        g = {**kernel.__globals__, **replacements}
        return types.FunctionType(kernel.__code__, g, kernel.__name__, kernel.__defaults__, kernel.__closure__)
    key = id(kernel)
    shared = replacements is None and tag == "exact"
    if shared and key in _COPIES:
        return _COPIES[key]
    py = kernel.py_func
    g = dict(py.__globals__)
    for ref in _names(py.__code__):
        value = g.get(ref)
        if value is kernel:
            continue  # a recursive kernel calls itself: rebound below
        if isinstance(value, Dispatcher):
            g[ref] = exact(value)
        elif isinstance(value, ModuleType) and _holds_kernels(value):
            g[ref] = exact_module(value)
    g.update(replacements or {})
    fn = types.FunctionType(py.__code__, g, f"{py.__name__}__{tag}", py.__defaults__, py.__closure__)
    fn.__qualname__ = f"{py.__qualname__}__{tag}"
    fn.__module__ = py.__module__
    options = {k: v for k, v in kernel.targetoptions.items() if k != "nopython"}
    options.update(fastmath=False, cache=True)
    copy = numba.njit(**options)(fn)
    for ref, value in g.items():
        if value is kernel:
            g[ref] = copy
    if shared:
        _KEEP.append(kernel)
        _COPIES[key] = copy
    return copy
