"""The plant of the simulated servo under a held input: the device's physics, and the offline replay's.

:class:`HeldPlant` integrates the simulation's plant kernels (RK4 steps of at most ``max_step`` s) from event to
event, so that a run and its replay take the same steps; :mod:`~payloadctl.realtime.servo_sim` serves it, and
:func:`~payloadctl.realtime.offline.replay` runs it again from a log.
"""

from __future__ import annotations

import math

import numpy as np

from ..schedules import Schedule, pack
from ..simulation import engine
from ..simulation.engine import plant_kernels


class HeldPlant:
    """The plant under a held input, integrated from its last *commit*: the device's physics, also the replay's.

    The state is kept at the last commit time ``t`` (s); :meth:`state_at` integrates a copy from there, so a
    reading does not change the partition of the integration. Commits happen only at the events that change the
    input (:meth:`apply`, :meth:`stop`, the watchdog's expiry ``watchdog`` s after the last input) and, while the
    input is held, every :data:`CHECKPOINT` s after the last commit: a run replayed from the same events takes
    exactly the same RK4 steps (of at most ``max_step`` s) and gives bitwise the same states.

    Parameters
    ----------
    plant : plant object
    payload : float
        kg.
    x0 : array, shape (n,)
        State at ``t0`` (rad, rad/s).
    t0 : float
        Device time, s.
    watchdog : float
        s (inf: none).
    max_step : float
        Largest RK4 step, s.
    """

    CHECKPOINT = 0.05
    """Commit interval while the input is held, s."""

    def __init__(self, plant, payload: float, x0, t0: float, watchdog: float, max_step: float) -> None:
        self._K = plant_kernels(plant)
        self._kind, self._pp = plant.kind, plant.parameters()
        zero = Schedule.constant(0.0)
        self._sch_t, self._sch_v = pack([Schedule.constant(payload), zero, zero, zero, zero])
        C = self._sch_t.shape[0]
        self._idx, self._cur, self._nxt = np.zeros(C, dtype=np.int64), np.empty(C), np.empty(C)
        engine.advance_channels(self._sch_t, self._sch_v, self._idx, self._cur, self._nxt, 0.0, 0.0)
        self.x = np.array(x0, dtype=float)
        self.t = float(t0)
        self.u = 0.0
        self.expiry = math.inf
        self.trips = 0
        self.watchdog, self.max_step = float(watchdog), float(max_step)
        self._scratch = np.empty_like(self.x)

    def _integrate(self, x, span: float) -> None:
        steps = max(1, math.ceil(span / self.max_step - 1e-9))
        self._K.integrate_sample(
            self._kind, self._pp, x, self.u, 0.0, span, steps,
            self._sch_t, self._sch_v, self._idx, self._cur, self._nxt, 0.0,
        )  # fmt: skip

    def _commit(self, t1: float) -> None:
        if t1 > self.t:
            self._integrate(self.x, t1 - self.t)
            self.t = t1

    def advance(self, now: float) -> None:
        """Commit the checkpoints and the watchdog's expiry up to ``now`` (s)."""
        while True:
            checkpoint = self.t + self.CHECKPOINT
            event = min(checkpoint, self.expiry)
            if event > now:
                return
            self._commit(event)
            if self.expiry <= checkpoint:  # the watchdog zeroes the input
                self.u, self.expiry = 0.0, math.inf
                self.trips += 1

    def apply(self, now: float, u: float) -> None:
        """The input ``u`` (plant units) from ``now`` (s) on; the watchdog restarts."""
        self.advance(now)
        self._commit(now)
        self.u, self.expiry = float(u), now + self.watchdog

    def stop(self, now: float) -> None:
        """Zero input from ``now`` (s) on; the watchdog is off."""
        self.advance(now)
        self._commit(now)
        self.u, self.expiry = 0.0, math.inf

    def state_at(self, now: float) -> np.ndarray:
        """The state at ``now`` (s, not before the last commit): a scratch array, overwritten by the next call."""
        self.advance(now)
        self._scratch[:] = self.x
        if now > self.t:
            self._integrate(self._scratch, now - self.t)
        return self._scratch
