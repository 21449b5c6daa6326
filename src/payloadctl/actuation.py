"""Actuator and sensor models inside the loop: what lies between the control law and the plant.

The paper's loop applies the law's input to the plant at once and measures the state exactly (up to noise and
encoder quantisation). A real drive moves at a limited speed, lags, is reached after a transport delay and takes
quantised commands; a real sensor is read late and gives velocity by a filtered difference. :class:`Actuator`
and :class:`Sensor` model these as discrete-time blocks at the controller's rate, the same for every plant, every
law, a single run and a batch (``simulate(..., actuator=..., sensor=...)`` and every command built on it).

The actuator's chain, applied every sample to the law's saturated command ``u_k`` (the plant's input unit: m for
the Delft arm's spring preload, V for the servo):

1. quantisation: ``q * round(u / q)`` (a DAC of step ``quantum``);
2. transport delay of ``d`` whole samples: ``u_{k-d}``;
3. slew-rate limit: ``v_k = v_{k-1} + clip(w - v_{k-1}, -r Ts, r Ts)``;
4. one of: a first-order lag ``tau y' + y = v`` (exact for ``v`` held over the sample: ``y_{k+1} = a y_k +
   (1 - a) v_k``, ``a = exp(-Ts / tau)``; the plant is driven by the lag's mean over the sample,
   ``v_k + (y_k - v_k) (tau / Ts) (1 - a)``), or a second-order position loop of a drive
   ``y'' = clip(w_n^2 (v - y) - 2 zeta w_n y', +-a_max)``, ``|y'| <= v_max`` (semi-implicit Euler, 8 steps per
   sample; the plant is driven by the drive's mean position over the sample).

The result is held over the sample (zero-order hold) and clipped to the plant's input limits. The law's own
update sees its saturated command ``u_k`` (what a controller knows); the plant, the recorded ``u`` and the input
metrics (``control_effort``, ``total_variation``) see the actuator's output. A run starts with the actuator settled
at the law's first command (delay line, rate limiter, lag and drive all at that value).

The sensor's chain, applied to the measured state (after noise, quantisation and the output disturbance):

1. velocity by a filtered difference (order >= 2): ``x2`` is replaced by ``(y_k - y_{k-1}) / Ts`` of the measured
   position through a first-order low-pass of cutoff ``velocity_cutoff`` Hz (the filter starts at the measured
   initial velocity), as a real-time loop computes it from an encoder;
2. transport delay of ``d`` whole samples on every component (the first measurement fills the line).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_DELAY_SAMPLES = 64
"""Longest transport delay of an actuator or a sensor, in samples (the length of the delay lines in the loop)."""

DRIVE_SUBSTEPS = 8
"""Semi-implicit Euler steps of the drive's position loop per sample."""

# the packed layout (one float vector per scenario, read by simulation._blocks)
ON, QUANTUM, DELAY, SLEW, LAG_A, LAG_C, DRIVE, WN, ZETA, VMAX, AMAX, SENSOR_DELAY, VEL_A = range(13)
WIDTH = 13


def _nonnegative(name: str, value, unit: str, infinite: bool = False) -> float:
    x = float(value)
    if not (x >= 0.0 and (infinite or math.isfinite(x))):
        allowed = "a number >= 0" + (" or inf" if infinite else "")
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {allowed} ({unit})")
    return x


def _samples(name: str, seconds: float, sample_time: float) -> int:
    """A delay in seconds as a whole number of samples, refused when it is not one."""
    k = round(seconds / sample_time)
    if abs(k * sample_time - seconds) > 1e-9 * max(sample_time, seconds) or k > MAX_DELAY_SAMPLES:
        raise ValueError(
            f"{name}={seconds!r} s is not allowed with sample_time={sample_time!r} s; allowed: a whole number of "
            f"samples, 0 to {MAX_DELAY_SAMPLES} (k * sample_time)"
        )
    return int(k)


@dataclass(frozen=True)
class Actuator:
    """A drive between the law and the plant (all limits in the plant's input unit ``U``: m or V).

    Parameters
    ----------
    rate_limit : float
        Slew-rate limit r, U/s (inf: none).
    time_constant : float
        First-order lag tau, s (0: none). Exclusive with ``bandwidth``.
    bandwidth : float
        Natural frequency w_n of a second-order position loop, rad/s (0: none).
    damping : float
        Damping ratio zeta of the position loop (> 0).
    speed_limit : float
        Largest |y'| of the position loop, U/s (inf: none).
    acceleration_limit : float
        Largest |y''| of the position loop, U/s^2 (inf: none).
    delay : float
        Transport delay, s: a whole number of samples, at most :data:`MAX_DELAY_SAMPLES`.
    quantum : float
        Command quantisation step, U (0: none).
    """

    rate_limit: float = math.inf
    time_constant: float = 0.0
    bandwidth: float = 0.0
    damping: float = 1.0
    speed_limit: float = math.inf
    acceleration_limit: float = math.inf
    delay: float = 0.0
    quantum: float = 0.0

    def __post_init__(self) -> None:
        if not float(self.rate_limit) > 0.0:
            raise ValueError(f"rate_limit={self.rate_limit!r} is not allowed; allowed: a number > 0 or inf (U/s)")
        _nonnegative("time_constant", self.time_constant, "s")
        _nonnegative("bandwidth", self.bandwidth, "rad/s")
        if self.time_constant > 0.0 and self.bandwidth > 0.0:
            raise ValueError(
                f"time_constant={self.time_constant!r} and bandwidth={self.bandwidth!r} are both set; allowed: "
                "a first-order lag (time_constant) or a position loop (bandwidth), not both"
            )
        if not float(self.damping) > 0.0 or not math.isfinite(self.damping):
            raise ValueError(f"damping={self.damping!r} is not allowed; allowed: a finite number > 0")
        for name in ("speed_limit", "acceleration_limit"):
            if not float(getattr(self, name)) > 0.0:
                raise ValueError(f"{name}={getattr(self, name)!r} is not allowed; allowed: a number > 0 or inf")
        _nonnegative("delay", self.delay, "s")
        _nonnegative("quantum", self.quantum, "U")

    @property
    def ideal(self) -> bool:
        """True when the actuator passes its input through unchanged."""
        return self == Actuator()


@dataclass(frozen=True)
class Sensor:
    """What the law reads of the plant's state beyond noise and encoder quantisation.

    Parameters
    ----------
    delay : float
        Transport delay of every measured component, s: a whole number of samples, at most
        :data:`MAX_DELAY_SAMPLES`.
    velocity_cutoff : float or None
        If set, x2 is measured as the filtered difference of the measured position, cutoff in Hz (> 0); None: the
        measured x2 (the plant's velocity, with its noise).
    """

    delay: float = 0.0
    velocity_cutoff: float | None = None

    def __post_init__(self) -> None:
        _nonnegative("delay", self.delay, "s")
        if self.velocity_cutoff is not None:
            f = float(self.velocity_cutoff)
            if not (f > 0.0 and math.isfinite(f)):
                raise ValueError(
                    f"velocity_cutoff={self.velocity_cutoff!r} is not allowed; allowed: a finite number > 0 (Hz) "
                    "or None"
                )

    @property
    def ideal(self) -> bool:
        """True when the sensor passes the measured state through unchanged."""
        return self == Sensor()


def pack_blocks(actuator: Actuator | None, sensor: Sensor | None, sample_time: float, order: int) -> np.ndarray:
    """The loop's float vector of ``actuator`` and ``sensor`` at ``sample_time`` s for a plant of ``order``.

    Refuses a delay that is not a whole number of samples and a filtered velocity for a first-order plant."""
    out = np.zeros(WIDTH)
    out[SLEW] = math.inf
    out[LAG_A] = -1.0
    out[VEL_A] = -1.0
    a = Actuator() if actuator is None else actuator
    s = Sensor() if sensor is None else sensor
    if not isinstance(a, Actuator):
        raise ValueError(f"actuator={actuator!r} is not allowed; allowed: an Actuator or None")
    if not isinstance(s, Sensor):
        raise ValueError(f"sensor={sensor!r} is not allowed; allowed: a Sensor or None")
    Ts = float(sample_time)
    out[QUANTUM] = a.quantum
    out[DELAY] = _samples("actuator.delay", a.delay, Ts)
    out[SLEW] = a.rate_limit * Ts
    if a.time_constant > 0.0:
        out[LAG_A] = math.exp(-Ts / a.time_constant)
        out[LAG_C] = (a.time_constant / Ts) * (1.0 - out[LAG_A])
    if a.bandwidth > 0.0:
        out[DRIVE] = 1.0
        out[WN], out[ZETA], out[VMAX], out[AMAX] = a.bandwidth, a.damping, a.speed_limit, a.acceleration_limit
    out[SENSOR_DELAY] = _samples("sensor.delay", s.delay, Ts)
    if s.velocity_cutoff is not None:
        if order < 2:
            raise ValueError(
                f"sensor.velocity_cutoff={s.velocity_cutoff!r} is not allowed for a plant of order {order}; "
                "allowed: None (a first-order plant has no velocity to estimate)"
            )
        out[VEL_A] = math.exp(-2.0 * math.pi * float(s.velocity_cutoff) * Ts)
    out[ON] = 0.0 if (a.ideal and s.ideal) else 1.0
    return out
