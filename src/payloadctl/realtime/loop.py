"""The real-time loop: every period read the device, compute the reference and the input, write it, log the sample.

Sample ``k`` is due at ``t0 + k Ts`` (absolute deadlines, :mod:`~payloadctl.realtime.timing`). Its work, in
order: a READ answered within ``read_timeout``; the reference at ``t_k``
(:class:`~payloadctl.realtime.stepper.Reference`, whose prefilter starts at the first reading, as
:func:`payloadctl.simulate` starts it at x(0)); the law (:class:`~payloadctl.realtime.stepper.Stepper`, the
simulation's kernels); a COMMAND; one row of the log (:class:`~payloadctl.realtime.runlog.RunLog`). Overrun
policy: a sample whose work ends after the next deadline is an *overrun*; every deadline already passed is then
skipped (a *missed* row: the device holds the last input, the reference is advanced, the controller is not),
and the loop goes on at the first deadline still ahead. Emergency stops (the run ends, the device gets STOP, the
log is complete up to the stop): the state outside the bounds, no valid answer for ``device_timeout``, more than
``max_consecutive_overruns`` overruns in a row, a non-finite input. SIGINT and SIGTERM end the run the same way
(outcome ``INTERRUPTED``). The log is allocated and touched before the first sample; the garbage collector is
off while the loop runs.
"""

from __future__ import annotations

import contextlib
import enum
import gc
import math
import signal
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as v
from .. import metrics as mt
from . import protocol as pr
from .offline import event_times
from .runlog import (
    CLAMPED,
    DEVICE_WATCHDOG,
    MISSED,
    NO_REPLY,
    OVERRUN,
    VELOCITY_ESTIMATED,
    RunLog,
    difference_velocity,
    log_metrics,
)
from .stepper import Reference, Stepper
from .timing import check_rate, scheduling, timing_report, wait_until

VELOCITY_SOURCES = ("auto", "device", "difference")


class Outcome(enum.Enum):
    """How a real-time run ended; anything but COMPLETED and INTERRUPTED is an emergency stop."""

    COMPLETED = "completed"
    INTERRUPTED = "interrupted"
    STATE_BOUNDS = "state outside the bounds"
    DEVICE_TIMEOUT = "device timeout"
    OVERRUNS = "too many consecutive overruns"
    NONFINITE_INPUT = "non-finite input"

    @property
    def emergency(self) -> bool:
        return self not in (Outcome.COMPLETED, Outcome.INTERRUPTED)


@dataclass(frozen=True)
class LoopConfig:
    """Timing and safety of the loop.

    Parameters
    ----------
    rate : float
        Sample rate, Hz (Ts = 1 / rate): finite, > 0 and at most
        :data:`~payloadctl.realtime.timing.MAX_RATE` (10 kHz, the ceiling the measured cost of a sample allows).
    duration : float or None
        Run length, s (default the scenario's).
    spin : float
        The loop sleeps until this long before a deadline, then spins, s.
    read_timeout : float or None
        How long a READ waits for its answer, s (default half a period).
    device_timeout : float
        Emergency stop when no valid answer came for this long, s.
    max_consecutive_overruns : int
        Emergency stop after more overruns in a row.
    velocity : str
        ``device`` (the STATE's velocity), ``difference`` (the filtered difference of the angle) or ``auto``
        (the device's when it reports one).
    velocity_cutoff : float
        Cut-off of the first-order filter on the difference, rad/s.
    max_angle : float
        Emergency stop when |x1| reaches this, rad (inf: only the plant's own bounds).
    priority, cpu : int or None
        SCHED_FIFO priority (1..99) and CPU to pin the loop to, where the OS permits.
    progress_interval : float
        Seconds of samples between progress calls.
    """

    rate: float = 1000.0
    duration: float | None = None
    spin: float = 2e-4
    read_timeout: float | None = None
    device_timeout: float = 0.05
    max_consecutive_overruns: int = 10
    velocity: str = "auto"
    velocity_cutoff: float = 2 * math.pi * 100.0
    max_angle: float = math.inf
    priority: int | None = None
    cpu: int | None = None
    progress_interval: float = 0.5

    def __post_init__(self) -> None:
        check_rate("rate", self.rate)
        if self.duration is not None:
            v.positive("duration", self.duration, "s")
        v.nonnegative("spin", self.spin, "s")
        if self.read_timeout is not None:
            v.positive("read_timeout", self.read_timeout, "s")
        v.positive("device_timeout", self.device_timeout, "s")
        v.positive_int("max_consecutive_overruns", self.max_consecutive_overruns)
        v.choice("velocity", self.velocity, VELOCITY_SOURCES)
        v.positive("velocity_cutoff", self.velocity_cutoff, "rad/s")
        if not self.max_angle > 0:
            raise ValueError(f"max_angle={self.max_angle!r} is not allowed; allowed: a number > 0 (rad) or inf")
        v.positive("progress_interval", self.progress_interval, "s")


@dataclass(frozen=True)
class RunResult:
    """A real-time run: the log, how it ended, the metrics and the timing.

    Parameters
    ----------
    log : RunLog
        Every sample of the run.
    outcome : Outcome
        How the run ended.
    message : str
        One line: why the run ended.
    metrics : Metrics
        From the log (:func:`log_metrics`).
    timing : dict
        :func:`~payloadctl.realtime.timing.timing_report` (s).
    sample_time : float
        Ts, s.
    dropped : dict
        Frames the host dropped, by reason.
    device_status : dict
        The device's counters in its last STATE (commands, stops, watchdog trips, frames it dropped).
    scheduling : dict
        What :func:`~payloadctl.realtime.timing.scheduling` obtained.
    stop_acknowledged : bool
        The device answered the final STOP.
    device_description : dict
        What the device said it is (its DESCRIPTION, or what ``assume`` stated: then ``assumed`` is true) and the
        wire-format ``version`` spoken.
    """

    log: RunLog
    outcome: Outcome
    message: str
    metrics: mt.Metrics
    timing: dict
    sample_time: float
    dropped: dict
    device_status: dict
    scheduling: dict = field(default_factory=dict)
    stop_acknowledged: bool = False
    device_description: dict = field(default_factory=dict)


@contextlib.contextmanager
def _stop_on_signals(flag: list):
    """SIGINT and SIGTERM set ``flag[0]`` (the loop checks it every sample) instead of raising."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum, frame):
        flag[0] = signal.Signals(signum).name

    for s in old:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _gc_off():
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _device_status(frame: pr.Frame | None) -> dict:
    if frame is None:
        return {}
    return dict(zip(pr.FIELDS[pr.STATE], frame.values, strict=True))


def run(device, scenario, controller: str, config: LoopConfig | None = None, progress=None) -> RunResult:
    """Run ``scenario``'s references and ``controller`` against ``device`` in real time.

    Parameters
    ----------
    device : Device
        Not yet opened (:func:`~payloadctl.realtime.device.open_device`); opened and stopped here. Before its first
        COMMAND its DESCRIPTION is checked against the scenario's plant and ``config.rate``
        (:func:`~payloadctl.realtime.describe.check`).
    scenario : Scenario
        Set-point, x0, prefilter, input limits, bounds and event windows of the metrics.
    controller : str
        Short name in the scenario (``smc``, ``afc``).
    config : LoopConfig or None
    progress : callable or None
        ``progress(k, N, log)`` every ``config.progress_interval`` s of samples.

    Returns
    -------
    RunResult
        Emergency stops and interrupts are outcomes, not exceptions; a device that cannot be opened raises
        :class:`~payloadctl.realtime.device.DeviceError`, one that does not match the scenario (or gives no
        description and was opened without ``assume``) a :class:`~payloadctl.realtime.describe.DeviceMismatch`
        (a ValueError naming what differs), before any COMMAND was sent.
    """
    config = LoopConfig() if config is None else config
    law = scenario.controller(controller)
    plant = scenario.plant
    if plant.order != 2:
        raise ValueError(f"plant order {plant.order} is not allowed; allowed: 2 (angle and velocity)")
    Ts = 1.0 / config.rate
    duration = float(scenario.duration if config.duration is None else config.duration)
    N = int(round(duration / Ts))
    if N < 1:
        raise ValueError(f"duration={duration!r} is not allowed; allowed: at least one sample of {Ts} s")
    read_timeout = 0.5 * Ts if config.read_timeout is None else config.read_timeout
    # compile (or load) the kernels before the device is opened: a throw-away sample of each
    Stepper(law, Ts, (plant.input_min, plant.input_max)).step(np.asarray(scenario.x0, float), np.zeros(3))
    Reference(scenario.setpoint, 2, scenario.prefilter_frequency, Ts, scenario.x0).step(0)
    mt.evaluate(np.zeros(2), np.zeros(1), Ts)
    stepper = Stepper(law, Ts, (plant.input_min, plant.input_max))
    reference = Reference(scenario.setpoint, 2, scenario.prefilter_frequency, Ts, scenario.x0)
    lo, hi = plant.state_bounds()
    lo0, hi0 = max(float(lo[0]), -config.max_angle), min(float(hi[0]), config.max_angle)
    log = RunLog(N + 1)
    x = np.array(scenario.x0, dtype=float)
    flag: list = [None]
    state: dict = {"outcome": Outcome.COMPLETED, "message": f"completed {N} samples"}
    Ts_ns, spin_ns = int(round(Ts * 1e9)), int(config.spin * 1e9)
    every = max(1, int(round(config.progress_interval / Ts)))
    use_device_velocity = config.velocity != "difference"
    clock = time.perf_counter_ns

    def stop(outcome: Outcome, why: str, k: int) -> None:
        state["outcome"] = outcome
        t = f"at t = {k * Ts:.3f} s"
        state["message"] = f"{'emergency stop: ' if outcome.emergency else ''}{why} {t}"

    expected = device.expect(plant, config.rate, f"scenario {scenario.name!r}")
    with _stop_on_signals(flag), scheduling(config.priority, config.cpu) as sched, _gc_off(), expected:
        first = device.last_state
        if config.velocity == "device" and not (first is not None and first.field("flags") & pr.VELOCITY_VALID):
            raise ValueError(
                f"velocity='device' is not allowed: {device.url} reports no velocity; allowed: 'difference' or 'auto'"
            )
        if first is not None:  # the device's state at the opening STOP: where a replay starts
            log.initial = (first.time_ns * 1e-9, first.field("angle"), first.field("velocity"))
        t0 = clock() + 2 * Ts_ns
        last_valid = t0
        prev_time = math.nan
        vel = float(x[1])
        u_cmd = u = 0.0
        overruns_in_row = 0
        watchdog_trips = first.field("watchdog_trips") if first is not None else 0
        k = 0
        while k <= N:
            if flag[0] is not None:
                stop(Outcome.INTERRUPTED, f"interrupted by {flag[0]}", k)
                break
            start = wait_until(t0 + k * Ts_ns, spin_ns)
            reading = device.read(k + 1, read_timeout)
            t_read = clock()
            if k == 0 and reading is not None:  # the prefilter starts at the measured x(0), as in simulate
                reference.reset((reading.angle, reading.velocity if math.isfinite(reading.velocity) else 0.0))
            ref = reference.step(k)
            flags = 0
            if reading is None:
                flags |= NO_REPLY
                if (t_read - last_valid) * 1e-9 > config.device_timeout:
                    log.size = k  # this row has no reading
                    stop(Outcome.DEVICE_TIMEOUT, f"no valid answer from {device.url} for {config.device_timeout:g} s",
                         k)  # fmt: skip
                    break
            else:
                last_valid = t_read
                dt = reading.time - prev_time
                if use_device_velocity and reading.flags & pr.VELOCITY_VALID and math.isfinite(reading.velocity):
                    vel = reading.velocity
                else:
                    flags |= VELOCITY_ESTIMATED
                    vel = difference_velocity(vel, reading.angle, x[0], dt, config.velocity_cutoff)
                prev_time = reading.time
                trips = reading.frame.values[8]
                if reading.flags & pr.WATCHDOG or trips > watchdog_trips:  # a trip since the last reading
                    flags |= DEVICE_WATCHDOG
                watchdog_trips = trips
                if 1 <= reading.ack <= k:  # the device reports when the last command arrived
                    log.t_applied[reading.ack - 1] = reading.applied
                x[0], x[1] = reading.angle, vel
                log.t_device[k] = reading.time
            log.t[k], log.t_start[k] = k * Ts, (start - t0) * 1e-9
            log.read_latency[k] = (t_read - start) * 1e-9
            log.y[k], log.velocity[k], log.y_ref[k] = x[0], x[1], ref[0]
            if reading is not None and not lo0 < x[0] < hi0:
                log.u_cmd[k], log.u[k], log.flags[k], log.size = u_cmd, u, flags, k + 1
                stop(Outcome.STATE_BOUNDS, f"x1 = {x[0]:.4f} rad left ({lo0:.4f}, {hi0:.4f})", k)
                break
            if k == N:  # the last sample closes the metrics; no input follows it
                log.u_cmd[k], log.u[k], log.flags[k], log.size = u_cmd, u, flags, k + 1
                break
            t_comp = t_read
            if reading is not None:
                u_cmd, u = stepper.step(x, ref)
                if not math.isfinite(u):
                    log.u_cmd[k], log.u[k], log.flags[k], log.size = u_cmd, 0.0, flags, k + 1
                    stop(Outcome.NONFINITE_INPUT, "the controller produced a non-finite input", k)
                    break
                if u != u_cmd:
                    flags |= CLAMPED
                t_comp = clock()
                device.write(k + 1, u)
            t_write = clock()
            log.compute_latency[k], log.write_latency[k] = (t_comp - t_read) * 1e-9, (t_write - t_comp) * 1e-9
            log.u_cmd[k], log.u[k] = u_cmd, u
            k_next = k + 1
            if t_write > t0 + k_next * Ts_ns:
                flags |= OVERRUN
                overruns_in_row += 1
                k_next = min(N, -(-(t_write - t0) // Ts_ns))  # the first deadline still ahead
                for j in range(k + 1, k_next):  # skipped: the device holds u, the reference moves on
                    log.t[j], log.y[j], log.velocity[j] = j * Ts, x[0], x[1]
                    log.y_ref[j] = reference.step(j)[0]
                    log.u_cmd[j], log.u[j], log.flags[j] = u_cmd, u, MISSED
            else:
                overruns_in_row = 0
            log.flags[k] = flags
            log.size = k_next
            if overruns_in_row > config.max_consecutive_overruns:
                stop(Outcome.OVERRUNS, f"{overruns_in_row} consecutive overruns", k)
                break
            if progress is not None and k // every != k_next // every:
                progress(k_next, N, log)
            k = k_next
        stop_ok = device.stop()
        status = _device_status(device.last_state)
        described = {} if device.description is None else device.description._asdict()
        described.update(assumed=device.assumed, version=device.version)
    return RunResult(
        log=log, outcome=state["outcome"], message=state["message"],
        metrics=log_metrics(log, Ts, event_times(scenario, duration)), timing=timing_report(log, Ts),
        sample_time=Ts, dropped=dict(device.dropped), device_status=status, scheduling=sched,
        stop_acknowledged=stop_ok, device_description=described,
    )  # fmt: skip
