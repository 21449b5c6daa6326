"""The design knobs of an arm scenario's controller, from which :mod:`payloadctl.arms.scenarios` builds its joint
laws and which ``payloadctl tune`` searches (:mod:`payloadctl.arms.tuning`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from .. import _validate as v


@dataclass(frozen=True)
class ArmDesign:
    """The design knobs of an arm scenario's controller (SI units); each law reads the ones it uses.

    Parameters
    ----------
    bandwidth : float
        w, rad/s, > 0: the closed-loop poles of PID, PD and computed torque, the SMC's surface slope, the AFC's
        error dynamics.
    damping_ratio : float
        zeta, > 0: computed torque's ``v = y_r'' + 2 zeta w e' + w^2 e``; PD plus gravity's derivative gain
        ``3 zeta J w``.
    integral_fraction : float
        PID's integral gain over ``J w^3``, >= 0.
    boundary_layer : float
        SMC's sat boundary layer, rad/s, > 0.
    gain_fraction : float
        SMC's switching gain as a fraction of the joint's torque limit, in (0, 1].
    learning_rate_f, learning_rate_g : float
        AFC's adaptation rates, >= 0.
    """

    bandwidth: float
    damping_ratio: float = 1.0
    integral_fraction: float = 1.0
    boundary_layer: float = 1.0
    gain_fraction: float = 0.5
    learning_rate_f: float = 1e5
    learning_rate_g: float = 0.01

    def __post_init__(self) -> None:
        v.positive("bandwidth", self.bandwidth, "rad/s")
        v.positive("damping_ratio", self.damping_ratio)
        v.nonnegative("integral_fraction", self.integral_fraction)
        v.positive("boundary_layer", self.boundary_layer, "rad/s")
        if not 0.0 < self.gain_fraction <= 1.0:
            raise ValueError(f"gain_fraction={self.gain_fraction!r} is not allowed; allowed: a number in (0, 1]")
        v.nonnegative("learning_rate_f", self.learning_rate_f)
        v.nonnegative("learning_rate_g", self.learning_rate_g)

    def tunable(self) -> dict[str, float]:
        """Knob -> value of every knob a search space may tune (all of them), as a law's ``tunable``."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}
