"""Adapters to other libraries: python-control systems and a Gymnasium environment.

Importing :mod:`payloadctl.interop` imports neither ``control`` nor ``gymnasium``: each adapter is loaded when
it is first used (``from payloadctl.interop import plant_system`` imports python-control then).

==============================  ============================================================================
name                            what it is
==============================  ============================================================================
:func:`plant_system`            a plant as a python-control ``NonlinearIOSystem`` (continuous, or sampled)
:func:`controller_system`       a controller as a discrete-time python-control ``NonlinearIOSystem``
:class:`PayloadEnv`             one scenario as a Gymnasium environment (random payload schedule per episode)
:func:`register_envs`           register ``payloadctl/DelftArm-v0`` and ``payloadctl/DCServo-v0``
==============================  ============================================================================
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

import numpy as np

from ..schedules import Schedule, pack
from ..simulation import engine
from ..simulation.engine import plant_kernels

if TYPE_CHECKING:
    from .control import controller_system as controller_system
    from .control import plant_system as plant_system
    from .gym import PayloadEnv as PayloadEnv
    from .gym import register_envs as register_envs

_LAZY = {
    "plant_system": ".control",
    "controller_system": ".control",
    "PayloadEnv": ".gym",
    "register_envs": ".gym",
}

__all__ = ["PayloadEnv", "controller_system", "plant_system", "register_envs"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def _hold(plant, x, u: float, t0: float, sample_time: float, substeps: int, payload: Schedule) -> np.ndarray:
    """State after holding ``u`` over ``[t0, t0 + sample_time]`` (s): the simulation loop's own plant step
    (``substeps`` RK4 steps, each split at the payload switches inside it)."""
    zero = Schedule.constant(0.0)
    sch_t, sch_v = pack([payload, zero, zero, zero, zero])  # the loop's channel order, payload first
    C = sch_t.shape[0]
    idx, cur, nxt = np.zeros(C, dtype=np.int64), np.empty(C), np.empty(C)
    tol = 1e-9 * sample_time
    engine.advance_channels(sch_t, sch_v, idx, cur, nxt, float(t0), tol)
    x = np.array(x, dtype=float)
    plant_kernels(plant).integrate_sample(
        plant.kind, plant.parameters(), x, float(u), float(t0), float(t0) + sample_time, int(substeps),
        sch_t, sch_v, idx, cur, nxt, tol,
    )  # fmt: skip
    return x
