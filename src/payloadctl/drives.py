"""The drives of the paper's two plants as built, as :class:`~payloadctl.actuation.Actuator` models.

The paper neglects the dynamics of the Delft arm's macro-actuator ("we neglect the dynamics of the macro-actuator
motor, i.e., assume the macro-actuator can quickly set the distance u to a desired value", Section II) and gives no
amplifier for the servo. The paper states neither drive's parameters; the defaults here are **assumptions**,
typical of the class of hardware, each derived below from a few catalogue-level quantities that a user with the
real hardware replaces (every one is a field).

Delft arm: a DC motor turning a ball screw of lead ``p`` sets the spring's preload ``u`` (m).

- stroke speed limit ``v_max = p n_max / 60`` (n_max the motor's largest speed, rpm);
- stroke acceleration limit ``a_max = (T_peak - T_load) / J * p / (2 pi)``: the motor's peak torque less the
  torque that holds the spring's largest force ``F = K u_max`` through the screw, ``T_load = F p / (2 pi eta)``,
  over the inertia ``J`` of rotor and screw;
- a position loop of bandwidth ``w_n`` and damping ``zeta`` around the motor.

With the defaults (5 mm lead, 6000 rpm, 1 N m peak, 1.5e-5 kg m^2, efficiency 0.9, 20 Hz loop):
v_max = 0.5 m/s, T_load = 0.100 N m, a_max = 47.7 m/s^2 (:func:`ball_screw_drive`, tested against this
arithmetic).

DC servo: a linear amplifier of bandwidth ``f_a`` (a first-order lag) and slew rate ``s`` (V/s); the voltage limit
is the plant's own input limit (+-10 V).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .actuation import Actuator


@dataclass(frozen=True)
class BallScrewDrive:
    """The Delft arm's macro-actuator: a DC motor, a ball screw and a position loop (assumed values, see module).

    Parameters
    ----------
    lead : float
        Screw lead p, m per revolution.
    motor_speed : float
        Largest motor speed n_max, rpm.
    peak_torque : float
        Motor peak torque, N m.
    inertia : float
        Rotor and screw inertia J, kg m^2.
    efficiency : float
        Ball screw efficiency eta, in (0, 1].
    loop_bandwidth : float
        Position loop natural frequency w_n, rad/s.
    damping : float
        Position loop damping ratio zeta.
    """

    lead: float = 0.005
    motor_speed: float = 6000.0
    peak_torque: float = 1.0
    inertia: float = 1.5e-5
    efficiency: float = 0.9
    loop_bandwidth: float = 2.0 * math.pi * 20.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        for name in ("lead", "motor_speed", "peak_torque", "inertia", "loop_bandwidth", "damping"):
            value = getattr(self, name)
            if not (float(value) > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number > 0")
        if not 0.0 < float(self.efficiency) <= 1.0:
            raise ValueError(f"efficiency={self.efficiency!r} is not allowed; allowed: a number in (0, 1]")

    def speed_limit(self) -> float:
        """Largest stroke speed, m/s."""
        return self.lead * self.motor_speed / 60.0

    def load_torque(self, force: float) -> float:
        """Motor torque that holds the axial ``force`` (N) through the screw, N m."""
        return force * self.lead / (2.0 * math.pi * self.efficiency)

    def acceleration_limit(self, force: float) -> float:
        """Largest stroke acceleration with the axial ``force`` (N) held, m/s^2; refused when the motor cannot
        hold that force."""
        spare = self.peak_torque - self.load_torque(force)
        if not spare > 0.0:
            raise ValueError(
                f"peak_torque={self.peak_torque!r} N m cannot hold the spring force {force:.4g} N through the "
                f"screw ({self.load_torque(force):.4g} N m); allowed: a larger peak_torque or a smaller lead"
            )
        return spare / self.inertia * self.lead / (2.0 * math.pi)

    def actuator(self, plant) -> Actuator:
        """The :class:`Actuator` of this drive on ``plant`` (a :class:`~payloadctl.DelftArm`: its spring
        constant K, N/m, and largest preload, m, give the largest spring force)."""
        force = float(plant.spring_constant) * float(plant.input_max)
        return Actuator(
            bandwidth=self.loop_bandwidth,
            damping=self.damping,
            speed_limit=self.speed_limit(),
            acceleration_limit=self.acceleration_limit(force),
        )


def ball_screw_drive(plant, drive: BallScrewDrive | None = None) -> Actuator:
    """The Delft arm's macro-actuator on ``plant`` with the assumed defaults (or ``drive``)."""
    return (BallScrewDrive() if drive is None else drive).actuator(plant)


@dataclass(frozen=True)
class ServoAmplifier:
    """The DC servo's amplifier (assumed values, see module).

    Parameters
    ----------
    bandwidth : float
        -3 dB bandwidth f_a of the amplifier, Hz (a first-order lag of time constant 1 / (2 pi f_a)).
    slew_rate : float
        Largest rate of change of the output voltage, V/s.
    """

    bandwidth: float = 200.0
    slew_rate: float = 2000.0

    def __post_init__(self) -> None:
        for name in ("bandwidth", "slew_rate"):
            value = getattr(self, name)
            if not (float(value) > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number > 0")

    def actuator(self) -> Actuator:
        """The :class:`Actuator` of this amplifier (its voltage limit is the plant's input limit)."""
        return Actuator(rate_limit=self.slew_rate, time_constant=1.0 / (2.0 * math.pi * self.bandwidth))
