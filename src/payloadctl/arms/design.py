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
    sliding_gain : float
        Adaptive computed torque's damping of the sliding variable over ``J_i w``, > 0 (``K_D,i = sliding_gain J_i
        w``; its slope is ``Lambda = w``).
    adaptation_rate : float
        Adaptive computed torque's rate of the payload's mass estimate, 1/s, >= 0 (the scale of ``Gamma``, see
        :mod:`payloadctl.controllers.adaptive_ct`; 0: no adaptation).
    """

    bandwidth: float
    damping_ratio: float = 1.0
    integral_fraction: float = 1.0
    boundary_layer: float = 1.0
    gain_fraction: float = 0.5
    learning_rate_f: float = 1e5
    learning_rate_g: float = 0.01
    sliding_gain: float = 2.0
    adaptation_rate: float = 2.0

    def __post_init__(self) -> None:
        v.positive("bandwidth", self.bandwidth, "rad/s")
        v.positive("damping_ratio", self.damping_ratio)
        v.nonnegative("integral_fraction", self.integral_fraction)
        v.positive("boundary_layer", self.boundary_layer, "rad/s")
        if not 0.0 < self.gain_fraction <= 1.0:
            raise ValueError(f"gain_fraction={self.gain_fraction!r} is not allowed; allowed: a number in (0, 1]")
        v.nonnegative("learning_rate_f", self.learning_rate_f)
        v.nonnegative("learning_rate_g", self.learning_rate_g)
        v.positive("sliding_gain", self.sliding_gain)
        v.nonnegative("adaptation_rate", self.adaptation_rate, "1/s")

    def tunable(self) -> dict[str, float]:
        """Knob -> value of every knob a search space may tune (all of them), as a law's ``tunable``."""
        return {f.name: float(getattr(self, f.name)) for f in dataclasses.fields(self)}


def design_for_arm(arm, home, payload_range, error_step: float = 0.1, bandwidth_range=(2.0, 60.0)) -> ArmDesign:
    """Design knobs of an arm's controllers derived from the arm itself: its joint inertias and torque limits.

    With ``J_i = M_ii(home, m_high)`` (kg m^2) the joint inertias at the home pose with the heaviest load, and
    ``tau_free_i = tau_max_i - |g_i(home, m_high)|`` (N m) the torque a joint has left once it holds that load
    there, the bandwidth is the largest at which no joint's proportional torque ``3 J_i w^2 e`` (PID's, poles at
    ``-w``) exceeds its free torque for an error of ``error_step``: ``w = min_i sqrt(tau_free_i / (3 J_i
    error_step))``, within ``bandwidth_range``. The sliding mode's switching gain is the same share of every joint's
    limit: ``gain_fraction = min_i tau_free_i / tau_max_i`` (at most 1). The AFC's learning rates and the other
    knobs keep their defaults (not derived: ``payloadctl tune`` searches them).

    Parameters
    ----------
    arm : SerialArm
        Its ``mass_matrix``, ``bias`` and ``torque_limit``.
    home : sequence of float
        The home pose, rad (one angle per joint).
    payload_range : (float, float)
        Loads of the arm's cycles, kg (0 <= low <= high); the design holds the heaviest.
    error_step : float
        Joint error, rad (> 0), at which the proportional torque reaches the free torque.
    bandwidth_range : (float, float)
        Bounds on the bandwidth, rad/s.

    Returns
    -------
    ArmDesign

    Raises
    ------
    ValueError
        For a load the arm cannot hold at the home pose (a joint with no free torque), naming the joint (1 is the
        first).
    """
    import numpy as np

    q = np.asarray(home, dtype=float)
    if q.size != arm.dof:
        raise ValueError(f"home={tuple(home)!r} has {q.size} angles; allowed: {arm.dof} (the arm's joints)")
    lo, hi = (float(x) for x in payload_range)
    if not 0.0 <= lo <= hi:
        raise ValueError(f"payload_range={payload_range!r} is not allowed; allowed: 0 <= low <= high (kg)")
    v.positive("error_step", error_step, "rad")
    inertia = np.diag(arm.mass_matrix(q, hi))
    limit = np.asarray(arm.torque_limit, dtype=float)
    free = limit - np.abs(arm.bias(q, np.zeros(arm.dof), hi))
    if np.any(free <= 0):
        j = int(np.argmin(free))
        raise ValueError(
            f"payload_range={payload_range!r}: joint {j + 1} needs {limit[j] - free[j]:.4g} N m to hold {hi} kg at the "
            f"home pose, beyond its {limit[j]:.4g} N m; allowed: loads the arm can hold"
        )
    w = float(np.min(np.sqrt(free / (3.0 * inertia * error_step))))
    w = min(max(w, float(bandwidth_range[0])), float(bandwidth_range[1]))
    return ArmDesign(bandwidth=w, gain_fraction=min(1.0, float(np.min(free / limit))))
