"""What a real-time run should give: the loop's compute step against the simulation's plant, with an input delay.

:func:`simulate_delayed` closes the loop of :class:`~payloadctl.realtime.stepper.Stepper` and
:class:`~payloadctl.realtime.stepper.Reference` around the simulation's plant step (``integrate_sample``) in
simulated time: the state is sampled at ``t_k = k Ts`` and the input computed from it reaches the plant at
``t_k + delay`` (the previous input is held until then). With ``delay = 0`` it is :func:`payloadctl.simulate`
(the same kernels, to rounding); a real-time run whose read-to-write latency is ``delay`` should give its
metrics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import metrics as mt
from ..schedules import Schedule, pack
from ..simulation import engine
from ..simulation.engine import plant_kernels
from .amplifier import ActuatorStage
from .held_plant import HeldPlant
from .stepper import Reference, Stepper


@dataclass(frozen=True)
class DelayedRun:
    """Signals of :func:`simulate_delayed` at ``t_k = k Ts``, ``k = 0..N``.

    Attributes
    ----------
    t : ndarray, shape (N + 1,)
        Time, s.
    x : ndarray, shape (N + 1, n)
        Plant state (rad, rad/s).
    y_ref : ndarray, shape (N + 1,)
        Reference y_r, rad.
    u : ndarray, shape (N + 1,)
        Applied input computed at t_k, V; the last entry repeats the held value.
    metrics : Metrics
        Of ``e = y_ref - x1`` and ``u``, as :func:`payloadctl.simulate` defines them.
    """

    t: np.ndarray
    x: np.ndarray
    y_ref: np.ndarray
    u: np.ndarray
    metrics: mt.Metrics


def event_times(scenario, duration: float) -> np.ndarray:
    """Switching times of the scenario's schedules inside ``(0, duration)``, s (the metrics' windows)."""
    schedules = (scenario.payload, scenario.setpoint, scenario.output_disturbance, scenario.state_disturbance)
    return np.unique(np.concatenate([s.switch_times(duration) for s in schedules]))


def simulate_delayed(scenario, controller: str, *, duration: float, delay: float = 0.0, sample_time=None):
    """The scenario's closed loop with the input reaching the plant ``delay`` s after each sample.

    Parameters
    ----------
    scenario : Scenario
        Its plant, payload (first value), set-point, x0 and prefilter are used; noise is not.
    controller : str
        Short name in the scenario (``smc``, ``afc``).
    duration : float
        T, s (a whole number of samples).
    delay : float
        Input delay, s, in ``[0, Ts)``.
    sample_time : float or None
        Ts, s (default the scenario's).

    Returns
    -------
    DelayedRun
    """
    Ts = float(scenario.sample_time if sample_time is None else sample_time)
    N = int(round(duration / Ts))
    if N < 1 or abs(N * Ts - duration) > 1e-9 * duration:
        raise ValueError(f"duration={duration!r} is not allowed; allowed: a whole number >= 1 of {Ts} s samples")
    if not 0.0 <= delay < Ts:
        raise ValueError(f"delay={delay!r} is not allowed; allowed: 0 <= delay < sample_time = {Ts} s")
    plant = scenario.plant
    n = plant.order
    K = plant_kernels(plant)
    stepper = Stepper(scenario.controller(controller), Ts, (plant.input_min, plant.input_max))
    reference = Reference(scenario.setpoint, n, scenario.prefilter_frequency, Ts, scenario.x0)
    zero = Schedule.constant(0.0)
    sch_t, sch_v = pack([scenario.payload, zero, zero, zero, zero])
    C = sch_t.shape[0]
    idx, cur, nxt = np.zeros(C, dtype=np.int64), np.empty(C), np.empty(C)
    tol = 1e-9 * Ts
    engine.advance_channels(sch_t, sch_v, idx, cur, nxt, 0.0, tol)
    x = np.array(scenario.x0, dtype=float)
    xs, yr, us = np.empty((N + 1, n)), np.empty(N + 1), np.empty(N + 1)
    at_limit = np.zeros(N, dtype=bool)  # where the input sat at its limit, for input_limit_share (as the loop's)
    pp = plant.parameters()
    u_prev = 0.0
    for k in range(N + 1):
        t = k * Ts
        xs[k] = x
        yr[k] = reference.step(k)[0]
        if k == N:
            break
        u_cmd, u = stepper.step(x, reference.ref, payload=cur[0])  # an oracle law is told this sample's payload
        us[k] = u
        at_limit[k] = mt.at_input_limit(u_cmd, plant.input_min, plant.input_max)
        if delay > 0.0:
            K.integrate_sample(plant.kind, pp, x, u_prev, t, t + delay, 1, sch_t, sch_v, idx, cur, nxt, tol)
            K.integrate_sample(plant.kind, pp, x, u, t + delay, t + Ts, 1, sch_t, sch_v, idx, cur, nxt, tol)
        else:
            K.integrate_sample(plant.kind, pp, x, u, t, t + Ts, scenario.substeps, sch_t, sch_v, idx, cur, nxt, tol)
        u_prev = u
    us[N] = us[N - 1]
    e = yr - xs[:, 0]
    metrics = mt.evaluate(e, us[:N], Ts, event_times(scenario, N * Ts), state_error=e, at_limit=at_limit)
    return DelayedRun(t=np.arange(N + 1) * Ts, x=xs, y_ref=yr, u=us, metrics=metrics)


@dataclass(frozen=True)
class Replay:
    """The result of :func:`replay`: what the loop should have measured and commanded, row by row of the log.

    Attributes
    ----------
    y_ref : ndarray, shape (rows,)
        The reference at ``t_k = k Ts``, rad.
    y : ndarray, shape (rows,)
        The angle at each sample's device time stamp (held on rows without a reading), rad.
    u : ndarray, shape (rows,)
        The input the law computes from it (held on rows without a write), V.
    metrics : Metrics
        Of ``y_ref - y`` and ``u``, as :func:`~payloadctl.realtime.loop.log_metrics` computes them from a log.
    """

    y_ref: np.ndarray
    y: np.ndarray
    u: np.ndarray
    metrics: mt.Metrics


def replay(
    log, scenario, controller: str, sample_time: float, max_step: float = 1e-3, watchdog: float = 0.1, actuator=None
) -> Replay:
    """The run of ``log`` again, offline, at the instants the device reported: an exact account of its timing.

    Each reading is taken at its device time stamp ``t_device``, and each input reaches the plant at the device
    time ``t_applied`` that a later STATE reported (an input never applied stays unapplied); the plant is the
    scenario's, integrated by the simulation's RK4 step (steps of at most ``max_step`` s between those
    instants, as :class:`~payloadctl.realtime.servo_sim.ServoEngine`), the law and reference are
    :class:`~payloadctl.realtime.stepper.Stepper` and :class:`~payloadctl.realtime.stepper.Reference`. Rows
    without a reading (missed, no reply) repeat the last reading and input, as the loop does. The plant is the
    device's own ``HeldPlant`` (:mod:`payloadctl.realtime.servo_sim`) driven by the same events (inputs, their
    watchdog), so, started from ``log.initial`` (the state the device reported when the run opened it), it takes
    the same RK4 steps as servo-sim and gives bitwise its states; a replay whose watchdog fires where the device
    reported none, or the reverse, raises. Without ``log.initial`` it starts from the
    first reading (angle and velocity as reported), so it needs a device that reports the true state (no noise,
    no quantisation, velocity measured; ``payloadctl servo-sim`` without those options).

    Parameters
    ----------
    log : RunLog
        A real-time run's log.
    scenario : Scenario
        The scenario it ran (plant, payload, set-point, prefilter).
    controller : str
        The controller's short name.
    sample_time : float
        Ts of the run, s.
    max_step : float
        Largest RK4 step, s.
    watchdog : float
        The device's watchdog time, s (servo-sim's default 0.1 s).
    actuator : Actuator or None
        The device's own actuator (``ServoConfig.actuator``, stepped once per applied input at ``sample_time``, as
        servo-sim does); None: none.

    Returns
    -------
    Replay
    """
    from .runlog import DEVICE_WATCHDOG, MISSED, NO_REPLY, VELOCITY_ESTIMATED

    rows = log.size
    flags = log.flags[:rows]
    read = (flags & (MISSED | NO_REPLY)) == 0
    if rows < 2 or not np.any(read):
        raise ValueError(f"log has {rows} rows, {int(np.count_nonzero(read))} with a reading; allowed: a log of at "
                         "least two rows, one with a reading")  # fmt: skip
    if np.any(flags & VELOCITY_ESTIMATED):
        raise ValueError("log has estimated velocities; allowed: a log of a device that reports its velocity")
    plant = scenario.plant
    stepper = Stepper(scenario.controller(controller), sample_time, (plant.input_min, plant.input_max))
    reference = Reference(scenario.setpoint, plant.order, scenario.prefilter_frequency, sample_time, scenario.x0)
    first = int(np.argmax(read))
    # the device's plant from its state when the run opened it (exact: the same commits), else the first reading
    t0, *x0 = log.initial if log.initial is not None else (log.t_device[first], log.y[first], log.velocity[first])
    held = HeldPlant(plant, scenario.payload.values[0], x0, t0, watchdog, max_step)
    limits = (float(plant.input_min), float(plant.input_max))
    stage = None if actuator is None else ActuatorStage(actuator, sample_time, plant.order, limits)
    trips = 0
    if first == 0:
        reference.reset((log.y[0], log.velocity[0]))  # as the loop: the prefilter starts at the first reading
    u_held = 0.0  # the loop's last input
    pending: tuple | None = None
    y_out, u_out, yr_out = np.empty(rows), np.empty(rows), np.empty(rows)
    clamped = np.zeros(rows, dtype=bool)  # as the real-time loop's CLAMPED flag: the limits changed the command
    y_held = float(scenario.x0[0])
    reported = False
    for k in range(rows):
        ref = reference.step(k)
        yr_out[k] = ref[0]
        if not read[k]:
            y_out[k], u_out[k] = y_held, u_held
            continue
        t_k = float(log.t_device[k])
        if pending is not None and pending[0] <= t_k:
            t_apply, u_apply = pending
            held.advance(t_apply)  # (the device's watchdog, if due before, fires here)
            if stage is not None:
                if held.trips > trips:
                    stage.reset()  # as the device: the next input after a trip settles its actuator
                u_apply = stage.step(min(max(u_apply, limits[0]), limits[1]))
            trips = held.trips
            held.apply(t_apply, u_apply)
            pending = None
        x = held.state_at(t_k)
        reported = reported or bool(flags[k] & DEVICE_WATCHDOG)
        y_held = y_out[k] = x[0]
        if k == rows - 1 and not np.isfinite(log.compute_latency[k]):
            u_out[k] = u_held  # the closing sample: nothing written
            break
        u_cmd, u_held = stepper.step(x, ref)
        u_out[k] = u_held
        clamped[k] = u_held != u_cmd
        if np.isfinite(log.t_applied[k]):
            pending = (float(log.t_applied[k]), u_held)
    zeroed = held.trips > 0
    if zeroed != reported:
        raise ValueError(
            f"the replay's watchdog ({watchdog} s) {'fired' if zeroed else 'did not fire'} but the device reported "
            f"{'no' if zeroed else 'a'} watchdog trip; allowed: watchdog the device's own watchdog time, s"
        )
    e = yr_out - y_out
    metrics = mt.evaluate(
        e,
        u_out[: rows - 1],
        sample_time,
        event_times(scenario, (rows - 1) * sample_time),
        state_error=e,
        at_limit=clamped[: rows - 1],
    )
    return Replay(y_ref=yr_out, y=y_out, u=u_out, metrics=metrics)
