"""The kernels ``run_lanes`` calls without numba inlining them, with the argument types it calls them with.

numba compiles such a callee when it types the loop, one after the other, in the process that compiles the loop.
Known in advance, the callees can be compiled before the loop, on other cores: ``warmup.precompile`` shares them
out between its processes, which then load each other's from numba's disk cache instead of each compiling all of
them (``_kernels`` notes which are the same for every law). A callee missing here is still compiled by the loop
itself, so the list decides only where the time goes, never what runs (``tests/test_warmup.py`` checks that the
loop compiles none of them again).
"""

from __future__ import annotations

from numba.core import types

from .. import metrics as mt
from ..fuzzy import GaussianBasis, _basis_rows
from . import _loop
from ._channels import _advance_all
from ._lanes import _load_group, _park, _unpark
from ._outcome import _retire
from ._prefilter import _prefilter_split, _prefilter_transition

_F8, _I8, _B1 = types.float64, types.int64, types.boolean
_A1, _A2, _A3 = (types.Array(types.float64, d, "C") for d in (1, 2, 3))
_I1, _I2 = types.Array(types.int64, 1, "C"), types.Array(types.int64, 2, "C")
_BOOL1 = types.Array(types.boolean, 1, "C")


def shared(order: int, lanes: int) -> list[tuple]:
    """``(kernel, argument types)`` of the law-independent callees of the loop for a built-in plant of order
    ``order`` run ``lanes`` scenarios side by side, the costliest to compile first (measured with
    ``benchmarks/bench_cold_start.py``: the plant's integration about 2.8 s, the rest under 1 s each)."""
    n_t, l_t = types.UniTuple(_F8, order), types.UniTuple(_F8, lanes)
    outs = types.Tuple((_A3, _A2, _A2, _A2, _A2, _A2, _A2, _A3))  # out_x, out_yref, ... out_w of run_lanes
    load = (  # _load_group's groups: see its docstring
        types.Tuple((_I1, _I8, _I8)),
        types.Tuple((l_t, n_t)),
        types.Tuple((_I1, _BOOL1)),
        types.UniTuple(_A2, 5),
        types.UniTuple(_A1, 5),
        types.Tuple((_A2, _A1, _A1)),
        types.Tuple((*(_A2,) * 3, *(_A1,) * 4)),
        types.UniTuple(_A1, 7),
        types.Tuple((_A1, _A2, _A1)),
        types.Tuple((_A3, _A3, _I2, _A1, _A2, _A1, _F8)),
    )
    park = (*(_I8,) * 4, _A1, _A1, _A1, _A2, _A1, _A2, _I2, _A1, _A2, _I2)
    regroup = [(_park, park), (_unpark, park)] if lanes > 1 else []  # one lane never regroups
    return [
        (_loop._integrate, integrate_signature(order, lanes, 1)),
        *engine_common(),
        (_retire, (*(_I8,) * 5, _A1, _A2, _A2, _I1, _I1, _B1, _B1, outs)),
        (_load_group, load),
        (mt.accumulator, (types.literal(lanes),)),
        (_prefilter_transition, (_A3, _F8, _F8, _A2)),  # called by setup.prepare before every loop
        *regroup,
    ]


def integrate_signature(order: int, lanes: int, inputs: int) -> tuple:
    """Argument types of the plant's integration over every lane (``_integration._integrate``) for a plant of
    ``order``, ``lanes`` lanes and a law of ``inputs`` inputs."""
    n_t, l_t, i_t = types.UniTuple(_F8, order), types.UniTuple(_F8, lanes), types.UniTuple(_F8, inputs)
    return (_I8, n_t, l_t, i_t, *(_A1,) * 3, _F8, _F8, _I8, _A3, _A3, _I1, _I2, _A1, _A2, _F8, *(_A1,) * 5, _BOOL1)


def engine_common() -> list[tuple]:
    """``(kernel, argument types)`` of the callees that the one-joint loop and the arms' loop both call with the
    same types: the prefilter's split step, the schedules' advance and the metrics' end."""
    return [
        (_prefilter_split, (_A3, _F8, _A2, _A1, _A1, _A1, _A3, _A3, _I1, _I2, _A1, _A2, _F8, _F8, _F8)),
        (_advance_all, (_A3, _A3, _I8, _I2, _A1, _A2, _I8, _F8, _F8)),
        (mt.finish, (_A2, _I8, _I8, _F8, _A1)),
    ]


def _leaf(kernel) -> bool:
    """Whether ``kernel`` is compiled on its own (numba does not inline it into its callers)."""
    return hasattr(kernel, "compile") and getattr(kernel, "targetoptions", {}).get("inline") != "always"


def law_specific(kernels, law, order: int, lanes: int) -> list[tuple]:
    """``(kernel, argument types)`` of the callees of ``law``'s loop (``kernels``: its ``_kernels.kernels_for``
    namespace) that belong to that law: its ``command`` and ``update`` if they are leaves (the AFC's), the model
    rows if it can have a model plant (``USES_MODEL``)."""
    out: list[tuple] = []
    lit = (types.literal(lanes), types.literal(order))
    if _leaf(law.command):
        out.append((law.command, (*(_A1,) * 9, *lit)))
    if _leaf(law.update):
        out.append((law.update, (*(_A1,) * 8, _F8, *lit)))
    if getattr(law, "USES_MODEL", True):
        out.append((kernels._model, (_I8, types.UniTuple(_F8, lanes), *(_A1,) * 6)))
    inputs = getattr(law, "INPUTS", 1)
    if inputs > 1:  # the plant's integration with a second input: compiled for the two-input laws only
        out.append((kernels._integrate, integrate_signature(order, lanes, inputs)))
    return out


def analysis(controller) -> list[tuple]:
    """``(kernel, argument types)`` of what the analysis of a single run of ``controller`` compiles after it: the
    fuzzy basis along the run (``experiments.basis_along``) for a controller with one."""
    fuzzy = isinstance(getattr(controller, "basis", None), GaussianBasis)
    return [(_basis_rows, (_A1, _A2, _A1, _A2))] if fuzzy else []


def compile_all(callees) -> None:
    """Compile every ``(kernel, argument types)`` of ``callees`` (loaded from the disk cache where it is there)."""
    for kernel, signature in callees:
        kernel.compile(signature)
