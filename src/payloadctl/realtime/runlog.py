"""The sample log of a real-time run: flags, the preallocated :class:`RunLog`, the metrics computed from it, and the
velocity estimate of the loop."""

from __future__ import annotations

import math

import numpy as np

from .. import metrics as mt

# flags of a log row
MISSED = 1  # the deadline was skipped (overrun policy): nothing was read or written
NO_REPLY = 2  # no valid answer within read_timeout: the last reading is repeated, no input written
OVERRUN = 4  # the sample's work ended after the next deadline
CLAMPED = 8  # the commanded input was outside the input limits
VELOCITY_ESTIMATED = 16  # the velocity is the filtered difference of the angle
DEVICE_WATCHDOG = 32  # the device's watchdog zeroed the input since the last reading (its flag or its count)
FLAG_NAMES = {MISSED: "missed", NO_REPLY: "no_reply", OVERRUN: "overrun", CLAMPED: "clamped",
              VELOCITY_ESTIMATED: "velocity_estimated", DEVICE_WATCHDOG: "device_watchdog"}  # fmt: skip
"""Bit -> name of the flags of a log row (``RunLog.flags``; a row's flags are the sum of its bits)."""


class RunLog:
    """The sample log, allocated (and touched) once: ``rows`` rows, of which the first :attr:`size` are filled.

    Columns (shape (rows,)): ``t`` nominal time k Ts (s); ``t_start`` when the sample's work began, relative
    to t0 (s, NaN when missed); ``t_device`` the device's time stamp of the reading (s); ``t_applied`` the device
    time at which the sample's input was applied, as a later STATE reported it (s, NaN: not applied or not
    reported); ``read_latency``,
    ``compute_latency``, ``write_latency`` (s); ``y`` measured angle (rad); ``velocity`` (rad/s); ``y_ref``
    (rad); ``u_cmd`` and ``u`` commanded and applied input (V, held over the sample); ``flags`` (uint32 bits of
    :data:`FLAG_NAMES`).

    Parameters
    ----------
    rows : int
        Rows allocated: the most samples the log can hold.
    """

    FLOAT_COLUMNS = ("t", "t_start", "t_device", "t_applied", "read_latency", "compute_latency", "write_latency",
                     "y", "velocity", "y_ref", "u_cmd", "u")  # fmt: skip

    def __init__(self, rows: int) -> None:
        self.rows = int(rows)
        self.size = 0
        self.initial: tuple[float, float, float] | None = None
        """``(t_device, angle, velocity)`` the device reported when the run opened it (s, rad, rad/s), or None."""
        for name in self.FLOAT_COLUMNS:
            setattr(self, name, np.full(self.rows, np.nan))  # full, not zeros: every page is touched now
        self.flags = np.zeros(self.rows, dtype=np.uint32)
        self.flags.fill(0)

    t: np.ndarray
    t_start: np.ndarray
    t_device: np.ndarray
    t_applied: np.ndarray
    read_latency: np.ndarray
    compute_latency: np.ndarray
    write_latency: np.ndarray
    y: np.ndarray
    velocity: np.ndarray
    y_ref: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray

    @classmethod
    def from_columns(cls, columns: dict, initial=None) -> RunLog:
        """A log from its columns by name (as :meth:`columns` gives them, or ``output.read_log`` reads them) and
        its :attr:`initial` state (the ``initial_state`` of the metrics file)."""
        rows = len(columns["t"])
        log = cls(rows)
        log.initial = None if initial is None else tuple(float(v) for v in initial)  # type: ignore[assignment]
        for name in (*cls.FLOAT_COLUMNS, "flags"):
            getattr(log, name)[:] = columns[name]
        log.size = rows
        return log

    def columns(self) -> dict[str, np.ndarray]:
        """The filled rows of every column, by name."""
        out = {name: getattr(self, name)[: self.size] for name in self.FLOAT_COLUMNS}
        out["flags"] = self.flags[: self.size]
        return out


def difference_velocity(previous: float, angle: float, previous_angle: float, dt: float, cutoff: float) -> float:
    """Velocity estimate, rad/s: the difference ``(angle - previous_angle) / dt`` (rad, s) through a first-order
    low-pass of ``cutoff`` rad/s, discretised exactly for the interval: ``v = a v_prev + (1 - a) diff`` with
    ``a = exp(-cutoff dt)``; ``previous`` unchanged when ``dt`` is not positive (or NaN)."""
    if not dt > 0.0:
        return previous
    alpha = math.exp(-cutoff * dt)
    return alpha * previous + (1.0 - alpha) * (angle - previous_angle) / dt


def log_metrics(log: RunLog, sample_time: float, events=()) -> mt.Metrics:
    """The Table III measures from the log, as :func:`payloadctl.simulate` defines them.

    The error is ``e = y_ref - y`` of the measured angle y, over the rows filled (NaN when fewer than two). A
    device reports only what it measures, so the ``*_state`` columns are of the same angle (the device's reading
    is the plant's output).

    Parameters
    ----------
    log : RunLog
        The run's samples (its first ``log.size`` rows).
    sample_time : float
        Ts, s.
    events : sequence of float
        Times of payload, set-point and disturbance switches, s (as :func:`payloadctl.metrics.evaluate` takes
        them); those past the log's end are ignored.

    Returns
    -------
    Metrics
        One value per name of :data:`payloadctl.metrics.NAMES`.
    """
    K = log.size - 1
    if K < 1:
        return mt.Metrics.from_array(np.full(len(mt.NAMES), np.nan))
    e = log.y_ref[: K + 1] - log.y[: K + 1]
    # input_limit_share from the CLAMPED flags: the samples whose command the limits changed (a command exactly at
    # a bound is not flagged, where the simulation's metrics.at_input_limit counts it)
    clamped = (log.flags[:K] & CLAMPED) != 0
    return mt.evaluate(
        e, log.u[:K], sample_time, [t for t in events if t < K * sample_time], state_error=e, at_limit=clamped
    )
