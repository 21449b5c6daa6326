"""Piecewise-constant signals with exact switching times: payload, set-point, disturbances, torque."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# kernel channels, in this order in the packed schedule table
PAYLOAD, SETPOINT, OUTPUT_DISTURBANCE, STATE_DISTURBANCE, TORQUE = range(5)
CHANNELS = ("payload", "setpoint", "output_disturbance", "state_disturbance", "torque")


@dataclass(frozen=True)
class Schedule:
    """Piecewise-constant signal: ``values[j]`` holds for ``times[j] <= t < times[j+1]``.

    Parameters
    ----------
    times : tuple of float
        Switching times, s, strictly increasing, starting at 0.
    values : tuple of float
        One finite value per piece (signal units: kg, rad, N m, ...).
    """

    times: tuple
    values: tuple

    def __post_init__(self) -> None:
        if _plain_floats(self.times) and _plain_floats(self.values):  # the common case, checked without numpy
            tp, yp = self.times, self.values
            if len(tp) == 0 or len(tp) != len(yp):
                raise ValueError(f"times={self.times!r}, values={self.values!r}: allowed: equally long, non-empty")
            if (
                not all(map(math.isfinite, tp))
                or tp[0] != 0.0
                or any(b <= a for a, b in zip(tp[:-1], tp[1:], strict=True))
            ):
                raise ValueError(
                    f"times={self.times!r} is not allowed; allowed: strictly increasing finite times starting at 0 s"
                )
            if not all(map(math.isfinite, yp)):
                raise ValueError(f"values={self.values!r} is not allowed; allowed: finite numbers")
            return
        t = np.atleast_1d(np.asarray(self.times, dtype=float))
        y = np.atleast_1d(np.asarray(self.values, dtype=float))
        if t.ndim != 1 or t.size == 0 or t.size != y.size:
            raise ValueError(f"times={self.times!r}, values={self.values!r}: allowed: equally long, non-empty")
        if not np.all(np.isfinite(t)) or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise ValueError(
                f"times={self.times!r} is not allowed; allowed: strictly increasing finite times starting at 0 s"
            )
        if not np.all(np.isfinite(y)):
            raise ValueError(f"values={self.values!r} is not allowed; allowed: finite numbers")
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "values", tuple(y.tolist()))

    @classmethod
    def constant(cls, value: float) -> Schedule:
        """One value for the whole run."""
        v = float(value)
        if v == 0.0 and math.copysign(1.0, v) > 0 and cls is Schedule:
            return _ZERO  # immutable: every run without a disturbance shares it
        return cls((0.0,), (v,))

    @classmethod
    def every(cls, period: float, values) -> Schedule:
        """``values[j]`` from ``j * period`` on (s)."""
        if not (math.isfinite(period) and period > 0):
            raise ValueError(f"period={period!r} is not allowed; allowed: a finite number > 0 (s)")
        vals = tuple(float(x) for x in values)
        return cls(tuple(j * period for j in range(len(vals))), vals)

    @classmethod
    def pulse(cls, start: float, end: float, amplitude: float) -> Schedule:
        """``amplitude`` for ``start <= t < end``, zero elsewhere (s)."""
        if not (0 < start < end):
            raise ValueError(f"start={start!r}, end={end!r} are not allowed; allowed: 0 < start < end (s)")
        return cls((0.0, float(start), float(end)), (0.0, float(amplitude), 0.0))

    @classmethod
    def coerce(cls, name: str, value) -> Schedule:
        """A schedule from a number or a schedule (the simulate() edge)."""
        if isinstance(value, Schedule):
            return value
        try:
            return cls.constant(float(value))
        except (TypeError, ValueError):
            raise ValueError(f"{name}={value!r} is not allowed; allowed: a number or a Schedule") from None

    def __call__(self, t) -> np.ndarray:
        """Value at time(s) ``t`` (right-continuous)."""
        idx = np.searchsorted(np.asarray(self.times), np.asarray(t, dtype=float), side="right") - 1
        return np.asarray(self.values)[np.clip(idx, 0, None)]

    def switch_times(self, duration: float) -> np.ndarray:
        """Switching times in (0, duration)."""
        t = np.asarray(self.times[1:])
        return t[t < duration]


def _plain_floats(a) -> bool:
    return type(a) is tuple and all(type(x) is float for x in a)


_ZERO = Schedule((0.0,), (0.0,))


def pack(schedules) -> tuple[np.ndarray, np.ndarray]:
    """Kernel table ``(times, values)``, shape (channels, longest), padded with +inf times."""
    L = max(len(s.times) for s in schedules)
    # one array from padded tuples of floats: the same values as row-by-row assignment, without its per-row cost
    times = np.array([(*s.times, *(math.inf,) * (L - len(s.times))) for s in schedules], dtype=float)
    values = np.array([(*s.values, *(s.values[-1],) * (L - len(s.values))) for s in schedules], dtype=float)
    return times, values
