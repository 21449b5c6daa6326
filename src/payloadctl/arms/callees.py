"""The kernels ``run_arm_lanes`` calls without numba inlining them, with the argument types it calls them with.

The arms' counterpart of ``simulation/_callees.py``: ``warmup.precompile`` compiles these before an arm's loop,
shared out between its processes, and the loop then loads them from numba's disk cache. A callee missing here, or
listed with other types, is still compiled by the loop itself, so the list decides only where the time goes, never
what runs (``tests/test_warmup_arms.py`` checks every entry against the types a run compiles). The adaptive
computed torque's leaves (``_loop._adaptive_torques``, ``_loop._adapt``) are compiled by its own loop only.
"""

from __future__ import annotations

from numba.core import types

from .. import metrics as mt
from .._exact import exact
from ..simulation.engine import ARRAY_1D as _A1
from ..simulation.engine import ARRAY_2D as _A2
from ..simulation.engine import ARRAY_3D as _A3
from ..simulation.engine import BOOL_1D as _BOOL1
from ..simulation.engine import FLOAT as _F8
from ..simulation.engine import INT as _I8
from ..simulation.engine import INT_1D as _I1
from ..simulation.engine import INT_2D as _I2
from ..simulation.engine import engine_common
from ..simulation.engine import is_leaf as _leaf
from . import _loop

ORDER = 2
"""The order of every joint law of an arm (``ArmController``): position and velocity."""


def shared(joints: int, lanes: int) -> list[tuple]:
    """``(kernel, argument types)`` of the law-independent callees of the loop of an arm of ``joints`` joints run
    ``lanes`` arms side by side, as the loop calls them (their exact copies, ``payloadctl._exact``), the costliest
    to compile first (two-link arm, cold, BENCHMARKS.md: the integration with the arm's dynamics and the controller
    structure's inverse dynamics about 5 to 6 s each, the rest under 1 s)."""
    La, J = types.literal(lanes), types.literal(joints)
    listed = [
        (
            _loop._integrate_arms,
            (*(_A1,) * 4, _F8, _F8, _I8, _A3, _A3, _I1, _I2, _A1, _A2, _F8, _A1, _BOOL1, _A1, La, J, _I8),
        ),  # fmt: skip
        (_loop._torques, (_I8, *(_A1,) * 7, La, J, _I8)),
        (_loop._retire_arm, (*(_I8,) * 6, _A1, _A2, _A2, _A2, _I1, _I1)),
        *engine_common(),
        (mt.accumulator, (_I8,)),
    ]
    return [(exact(kernel), argtypes) for kernel, argtypes in listed]  # the copies the arm loop calls


def law_specific(law) -> list[tuple]:
    """``(kernel, argument types)`` of the callees of ``law``'s arm loop that belong to that law: its ``command``
    and ``update`` if they are leaves (the AFC's), as the arm loop compiles them (``control.joint_law``), called
    with the joint-lane count as an int64."""
    from .control import joint_law

    law = joint_law(law)
    out: list[tuple] = []
    order = types.literal(ORDER)
    if _leaf(law.command):
        out.append((law.command, (*(_A1,) * 9, _I8, order)))
    if _leaf(law.update):
        out.append((law.update, (*(_A1,) * 8, _F8, _I8, order)))
    return out
