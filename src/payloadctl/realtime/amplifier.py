"""A device's own actuator: the loop's actuator block (:class:`payloadctl.Actuator`) applied to every command it
receives, so that ``payloadctl servo-sim`` serves an actuated scenario (``paper_vb_actuated``: the amplifier's
bandwidth and slew rate) with the very definition the simulation uses.

The block is discrete at the control rate, as in the simulation: command ``k`` is passed through it with the
scenario's sample time ``Ts`` and its output (for a lag, the mean over the sample) is held on the plant until the
next command. The first command after a start or a STOP settles the block at that command, as a run's first
sample does.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ..actuation import Actuator, pack_blocks
from ..simulation import engine


@jit
def _step(blocks, st, u, k, Ts, ulo, uhi):
    """One sample of the block of scenario row 0 in one lane: the output for the command ``u``."""
    return engine.actuate(blocks, 0, st, u, k, Ts, ulo, uhi, 0, 1)


class ActuatorStage:
    """The actuator block of one device, stepped once per command.

    Parameters
    ----------
    actuator : Actuator
        The block's parameters (the input's unit: V for the servo, m for the arm).
    sample_time : float
        The control rate's sample time Ts, s (the scenario's); the block's discrete coefficients and a delay's
        samples are computed for it.
    order : int
        The plant's order (the block state's rows).
    input_limits : tuple of float
        (lo, hi) the output is clipped to, input unit.
    """

    def __init__(self, actuator: Actuator, sample_time: float, order: int, input_limits) -> None:
        if not isinstance(actuator, Actuator):
            raise ValueError(f"actuator={actuator!r} is not allowed; allowed: a payloadctl.Actuator")
        self.actuator = actuator
        self.sample_time = float(sample_time)
        self._blocks = pack_blocks(actuator, None, self.sample_time, order).reshape(1, -1)
        self._st = np.zeros(int(engine.block_state_rows(int(order))))
        self._lo, self._hi = float(input_limits[0]), float(input_limits[1])
        self.k = 0

    def reset(self) -> None:
        """The next command settles the block again (after a STOP)."""
        self.k = 0

    def step(self, u: float) -> float:
        """The block's output for the command ``u`` (input unit), held until the next command."""
        out = float(_step(self._blocks, self._st, float(u), self.k, self.sample_time, self._lo, self._hi))
        self.k += 1
        return out
