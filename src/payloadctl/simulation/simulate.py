"""``simulate``: one closed-loop run with named result arrays, metrics and a divergence flag."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..metrics import NAMES, Metrics, at_input_limit
from ._kernels import kernels_for, plant_kernels
from ._loop import lanes_token, order_token
from ._pack import controller_arguments, grid_arguments, outcome_arrays, plant_arguments, signal_arguments
from .setup import DEFAULT_MAX_ERROR, Case, Status, prepare, status_message


@dataclass(frozen=True)
class SimulationResult:
    """One run. Arrays are sampled at ``t_k = k Ts``, ``k = 0..N`` (shape (N+1,) or (N+1, n)).

    Parameters
    ----------
    t : ndarray, shape (N+1,)
        Time, s.
    x : ndarray, shape (N+1, n)
        Plant state (rad, rad/s, ...).
    y_ref : ndarray, shape (N+1,)
        Filtered reference y_r, rad.
    y_measured : ndarray, shape (N+1,)
        What the controller saw (noise, quantisation and output disturbance included), rad.
    e : ndarray, shape (N+1,)
        Tracking error ``y_ref - y_measured``, rad (the paper's convention).
    u_cmd, u : ndarray, shape (N+1,)
        Commanded and applied (saturated) input held over ``[t_k, t_k+1)``, plant input units (m for the arm,
        V for the servo); the last entry repeats the held value.
    payload : ndarray, shape (N+1,)
        Scheduled payload, kg.
    weights : ndarray, shape (N+1, state size), or None
        Controller state (adaptive weights, estimates) per sample, or None if not recorded.
    metrics : Metrics
        The run's measures (NaN when the run diverged).
    status : Status
        Why the run ended; ``message`` says it in words, ``diverged_at`` is the time, s (None when OK).
    message : str
        The status in words.
    diverged_at : float or None
        Time of divergence, s.
    controller_state : ndarray
        Final controller state (pass it to another run to continue adapting).
    event_times : ndarray
        Switching times of all schedules, s.
    input_limits : tuple of float
        The input's bounds ``(lower, upper)`` the loop saturated the command to, plant input units.

    Notes
    -----
    The sampled arrays (``t`` to ``weights``) are views of one memory block, so keeping one keeps them all; a
    signal the run did not reach (after a divergence) is NaN.
    """

    t: np.ndarray
    x: np.ndarray
    y_ref: np.ndarray
    y_measured: np.ndarray
    e: np.ndarray
    u_cmd: np.ndarray
    u: np.ndarray
    payload: np.ndarray
    weights: np.ndarray | None
    metrics: Metrics
    status: Status
    message: str
    diverged_at: float | None
    controller_state: np.ndarray
    event_times: np.ndarray
    input_limits: tuple[float, float] = (-np.inf, np.inf)

    @property
    def y(self) -> np.ndarray:
        """Plant output x1, rad."""
        return self.x[:, 0]

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def input_limit_share(self) -> float:
        """Share of the samples (0 to 1) at which the input sat at the actuator limit: the in-kernel metric
        ``input_limit_share`` of a completed run; of a diverged run (whose metrics are NaN), over the samples it
        reached, where the command was at or beyond a bound of :attr:`input_limits` (the same test,
        ``metrics.at_input_limit``; an actuator's lag or slew between the command and ``u`` does not count)."""
        if self.ok:
            return self.metrics.input_limit_share
        cmd = self.u_cmd[:-1]
        reached = cmd[np.isfinite(cmd)]
        lower, upper = self.input_limits
        at = [at_input_limit(float(c), lower, upper) for c in reached]
        return float(sum(at) / len(at)) if at else float("nan")

    @property
    def at_input_limit(self) -> bool:
        """Whether the law sat at its input limit for more than :data:`INPUT_LIMIT_SHARE` of the samples: a run
        that completes so is a warning (the law has no authority left, and a larger load or error would lose it)."""
        return bool(self.input_limit_share > INPUT_LIMIT_SHARE)


INPUT_LIMIT_SHARE = 0.5
"""Share of the samples above which a run that sat at its input limit is flagged
(:attr:`SimulationResult.at_input_limit`, the ``at_input_limit`` field of ``payloadctl simulate``'s JSON and the
warning it prints): 0.5, more than half."""


MEMORY_SHARE = 0.25
"""Largest share of the machine's physical memory that the recorded signals of one :func:`simulate` run may take;
a longer run is refused before anything is allocated (:func:`simulate_batch` records no signals)."""


def memory_budget() -> int:
    """Bytes one run's recorded signals may take: :data:`MEMORY_SHARE` of the physical memory (4 GiB if unknown)."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        total = 16 * 2**30
    return int(MEMORY_SHARE * total)


def check_memory(case: Case, record_weights: bool) -> None:
    """Refuse a run whose recorded signals would exceed :func:`memory_budget`, naming samples and bytes."""
    width = case.x0.size + 7 + (case.cs.size if record_weights else 0)
    need = (case.N + 1) * width * 8
    budget = memory_budget()
    if need > budget:
        T = case.N * case.Ts
        raise ValueError(
            f"duration={T:g} s at sample_time={case.Ts:g} s is {case.N + 1} samples, whose recorded signals need "
            f"{need / 1e9:.3g} GB; allowed: at most {budget / 1e9:.3g} GB ({MEMORY_SHARE:.0%} of this machine's "
            "memory): shorten the run, or use simulate_batch (metrics only)"
        )


def run_case(plant, case: Case, record_weights: bool = False) -> SimulationResult:
    """Run a prepared case through the loop kernel (one lane) and wrap the outputs."""
    check_memory(case, record_weights)
    N, n = case.N, case.x0.size
    K = kernels_for(plant, case.law)
    # every entry is written by the kernel (NaN after a divergence). All signals, t included, are views of one
    # block: numpy backs a large block with huge pages, where separate arrays take a page fault every 4 KiB
    # (3 to 5 ms per 100 s run on this machine). Keeping one signal keeps the block.
    width = n + 7 + (case.cs.size if record_weights else 0)
    block = np.empty((N + 1) * width)
    t = block[(N + 1) * (width - 1) :]
    np.multiply(np.arange(N + 1), case.Ts, out=t)  # t_k = k Ts
    # the kernel's per-scenario arrays have a leading scenario axis: here of length one
    out_x = block[: (N + 1) * n].reshape(1, N + 1, n)
    vec = [block[(N + 1) * (n + j) : (N + 1) * (n + j + 1)].reshape(1, N + 1) for j in range(6)]
    if record_weights:
        out_w = block[(N + 1) * (n + 6) : (N + 1) * (width - 1)].reshape(1, N + 1, case.cs.size)
    else:
        out_w = np.empty((1, 1, max(case.cs.size, 1)))
    cases = [case]
    controller = controller_arguments(cases)
    metrics, status_a, last_a = outcome_arrays(1, len(NAMES))
    outputs = (True, record_weights, out_x, *vec, out_w, metrics, status_a, last_a)
    K.run_lanes(
        order_token(n), lanes_token(1), 0, 1,
        plant_arguments(cases), controller, signal_arguments(cases), grid_arguments(cases), outputs,
    )  # fmt: skip
    cs = controller[2]
    status, last = Status(int(status_a[0])), int(last_a[0])
    out_x = out_x[0]
    vec = [a[0] for a in vec]
    out_w = out_w[0]
    metrics = metrics[0]
    cs = cs[0]
    t_stop = last * case.Ts
    msg = status_message(status, t_stop, out_x[min(last, N)], (case.xlo, case.xhi), case.max_error)
    y_ref, y_meas, e, u_cmd, u, payload = vec
    return SimulationResult(
        t=t, x=out_x, y_ref=y_ref, y_measured=y_meas, e=e, u_cmd=u_cmd, u=u,
        payload=payload, weights=out_w if record_weights else None, metrics=Metrics.from_array(metrics),
        status=status, message=msg, diverged_at=None if status is Status.OK else t_stop, controller_state=cs,
        event_times=case.event_times, input_limits=(case.ulo, case.uhi),
    )  # fmt: skip


def simulate(
    plant,
    controller,
    *,
    duration: float = 100.0,
    sample_time: float = 1e-3,
    substeps: int = 1,
    x0=None,
    payload=None,
    setpoint=None,
    output_disturbance=0.0,
    state_disturbance=0.0,
    torque=0.0,
    prefilter_frequency: float = 2.0,
    noise_std=0.0,
    quantization: float = 0.0,
    seed: int = 0,
    max_error: float = DEFAULT_MAX_ERROR,
    actuator=None,
    sensor=None,
    controller_state=None,
    record_weights: bool = False,
) -> SimulationResult:
    """Simulate a sampled-data closed loop: controller every ``sample_time`` with zero-order hold, plant by RK4.

    Parameters
    ----------
    plant : DelftArm, DelftArmFull, DCServo or InputAffinePlant
    controller : control law
        A one-joint law of ``payloadctl.laws.LAWS`` (``AdaptiveFuzzy``, ``SlidingMode``, ``PID``,
        ``ComputedTorque``, ``SuperTwisting``, ``AdaptiveGainSMC``, ``RobustFuzzy``, ``PayloadEstimator``, ...), or
        a law registered by another distribution; of the same order as the plant.
    duration : float
        T, s; a whole number of samples.
    sample_time : float
        Ts, s.
    substeps : int
        RK4 steps per sample (a step is split at any switching time inside it, so switches are exact).
    x0 : array, shape (n,)
        Initial state (default zeros).
    payload : float or Schedule
        m(t), kg (default: the plant's ``default_payload``). Negative raises, and so does 0 kg
        on the :class:`~payloadctl.plants.DelftArm` (its input gain divides by the payload); outside the arm's
        [0.35, 2] kg warns once.
    setpoint : float or Schedule
        Set-point r(t), rad (default x0[0]).
    output_disturbance : float or Schedule
        Added to the measured output, rad (the paper's +0.2 rad at 53 s).
    state_disturbance : float or Schedule
        Added to the highest derivative x^(n) (rad/s^2 for the arm).
    torque : float or Schedule
        Micro-actuator torque tau, N m (DelftArmFull only).
    prefilter_frequency : float
        omega_n of the critically damped order-n reference prefilter, rad/s; 0 feeds r(t) unfiltered.
        The prefilter starts at x(0) and gives ``y_r, ..., y_r^(n)`` exactly (closed form).
    noise_std : float or array, shape (n,)
        Standard deviation of Gaussian sensor noise per state component (state units).
    quantization : float
        Encoder resolution on x1, rad (0: none).
    seed : int
        Noise seed; the same seed gives an identical run.
    max_error : float
        A run whose |e| exceeds this (rad; > 0, inf allowed) is flagged as diverged (``ERROR_BOUND``); default
        :data:`~payloadctl.simulation.setup.DEFAULT_MAX_ERROR`, pi rad.
    actuator : payloadctl.Actuator or None
        The drive between the law and the plant (rate limit, lag or position loop, delay, quantisation); None:
        the law's saturated input reaches the plant at once. ``result.u`` is then the actuator's output and
        ``result.u_cmd`` the law's command.
    sensor : payloadctl.Sensor or None
        Sensor delay and velocity by a filtered difference; None: the state as measured (noise, quantisation).
    controller_state : array or None
        Initial controller state (default ``controller.init_state()``).
    record_weights : bool
        Keep the controller state at every sample in ``result.weights``.

    Returns
    -------
    SimulationResult
        A diverged run is returned with ``ok = False`` and its reason in ``message``; it does not raise.
    """
    case = prepare(
        plant,
        controller,
        duration=duration,
        sample_time=sample_time,
        substeps=substeps,
        x0=x0,
        payload=payload,
        setpoint=setpoint,
        output_disturbance=output_disturbance,
        state_disturbance=state_disturbance,
        torque=torque,
        prefilter_frequency=prefilter_frequency,
        noise_std=noise_std,
        quantization=quantization,
        seed=seed,
        max_error=max_error,
        actuator=actuator,
        sensor=sensor,
        controller_state=controller_state,
    )
    return run_case(plant, case, record_weights)


def integrate_open_loop(plant, x0, u: float, duration: float, steps: int, payload: float | None = None) -> np.ndarray:
    """Integrate the plant with a constant input by ``steps`` RK4 steps of the simulation's own step function.

    Parameters
    ----------
    plant : plant object
        The plant.
    x0 : array, shape (n,)
        Initial state.
    u : float
        Constant input, plant input units.
    duration : float
        Time span, s.
    steps : int
        RK4 steps.
    payload : float or None
        Payload, kg (default the plant's ``default_payload``).

    Returns
    -------
    ndarray, shape (n,)
        The state at ``duration`` (used to verify the integrator's order).
    """
    K = plant_kernels(plant)
    x = np.array(x0, dtype=float)
    m = plant.default_payload if payload is None else float(payload)
    h = float(duration) / int(steps)
    pp = plant.parameters()
    for _ in range(int(steps)):
        K._rk4_step(plant.kind, pp, x, float(u), m, 0.0, 0.0, h)
    return x
