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

from ..schedules import Schedule
from ..simulation import integrate_open_loop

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
    """State after holding ``u`` over ``[t0, t0 + sample_time]`` (s) by ``substeps`` RK4 steps of
    :func:`~payloadctl.simulation.integrate_open_loop`, each split at the payload switches inside it, as
    :func:`payloadctl.simulate` integrates one sample."""
    t1 = t0 + sample_time
    tol = 1e-9 * sample_time
    switches = np.asarray(payload.times[1:])
    switches = switches[(switches > t0 + tol) & (switches < t1 - tol)]
    h = sample_time / substeps
    t = t0
    x = np.asarray(x, dtype=float)
    for s in range(substeps):
        t_end = t1 if s == substeps - 1 else t0 + (s + 1) * h
        inside = switches[(switches > t + tol) & (switches < t_end - tol)]
        for edge in (*inside.tolist(), t_end):
            x = integrate_open_loop(plant, x, u, edge - t, 1, float(payload(t + tol)))
            t = edge
    return x
