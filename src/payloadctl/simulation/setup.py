"""From plant, controller and signals to the packed arrays the kernels take (``Case``), with argument checks."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import IntEnum
from math import comb

import numpy as np

from .. import _validate as v
from .. import metrics as mt
from ..actuation import pack_blocks
from ..plants import ARM_FULL, GENERIC
from ..schedules import Schedule, pack
from . import _loop
from ._kernels import law_inputs


class Status(IntEnum):
    """Outcome of a run; anything but OK means the run diverged and its metrics are NaN."""

    OK = _loop.OK
    NONFINITE_STATE = _loop.NONFINITE_STATE
    OUT_OF_BOUNDS = _loop.OUT_OF_BOUNDS
    ERROR_BOUND = _loop.ERROR_BOUND
    NONFINITE_INPUT = _loop.NONFINITE_INPUT


DEFAULT_MAX_ERROR = math.pi
"""Default error bound of a one-joint run, rad: an output half a turn from its reference has lost the joint (a
plant with state bounds is usually stopped by them first). Without it, a plant that states no bounds could spin
away and still report a completed run."""


def status_message(status: int, time: float, state=None, bounds=None, max_error=None) -> str:
    """Human-readable reason for a run's status."""
    s = Status(int(status))
    if s is Status.OK:
        return "completed"
    where = f"at t = {time:.4f} s"
    if s is Status.NONFINITE_STATE:
        return f"diverged: state became non-finite or exceeded 1e9 {where}"
    if s is Status.NONFINITE_INPUT:
        return f"diverged: the controller produced a non-finite input {where}"
    if s is Status.ERROR_BOUND:
        return f"diverged: |e| exceeded max_error = {max_error} rad {where}"
    detail = ""
    if state is not None and bounds is not None:
        lo, hi = bounds
        for i, x in enumerate(np.asarray(state)):
            if not lo[i] < x < hi[i]:
                detail = f": x{i + 1} = {x:.4f} left ({lo[i]:.4f}, {hi[i]:.4f})"
                break
    return f"diverged: state left the admissible range{detail} {where}"


def prefilter_matrices(order: int, omega: float):
    """Coefficients ``a_i`` of ``(s + omega)^n`` and powers ``N^j`` of the nilpotent ``A + omega I``."""
    n = order
    a = np.array([comb(n, i) * omega ** (n - i) for i in range(n)], dtype=float)
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -a
    Nm = A + omega * np.eye(n)
    powers = np.empty((n, n, n))
    P = np.eye(n)
    for j in range(n):
        powers[j] = P
        P = P @ Nm
    return a, powers


@dataclass
class Case:
    """Packed kernel inputs of one scenario (internal)."""

    plant: object
    pkind: int
    pp: np.ndarray
    x0: np.ndarray
    xlo: np.ndarray
    xhi: np.ndarray
    ulo: float
    uhi: float
    law: object
    cp: np.ndarray
    bp: np.ndarray
    cs: np.ndarray
    work_size: int
    layout: tuple
    model_kind: int
    mp: np.ndarray
    sch_t: np.ndarray
    sch_v: np.ndarray
    Ts: float
    N: int
    substeps: int
    pf_omega: float
    pf_a: np.ndarray
    pf_np: np.ndarray
    E_Ts: np.ndarray
    noise_std: np.ndarray
    quant: float
    seed: int
    max_error: float
    blocks: np.ndarray
    ev_end: np.ndarray
    ev_ws: np.ndarray
    end_start: int
    event_times: np.ndarray
    duration: float
    other_schedules: tuple  # output disturbance, state disturbance, torque (what ``vary`` keeps)


def _check_inputs(plant, controller) -> None:
    """A law of two inputs (u and a torque) needs a plant of two (``plant.inputs``: :class:`DelftArmFull`)."""
    inputs = law_inputs(controller.kernels)
    has = int(getattr(plant, "inputs", 1))
    if inputs > has:
        raise ValueError(
            f"{type(controller).__name__} commands {inputs} inputs (u and a torque, N m) but {type(plant).__name__} "
            f"takes {has}; allowed: a plant with a second input, DelftArmFull (arm_full)"
        )


def _check_nominal_model(plant, controller) -> None:
    """A user plant as a controller's model must be the simulated plant's own functions.

    The loop evaluates a built-in model plant with the built-in kernels, and an :class:`InputAffinePlant`
    model with the functions the loop was compiled for, which are the simulated plant's.
    """
    nominal = controller.model_plant()
    if nominal is None or nominal.kind != GENERIC:
        return
    own = (nominal.f_function, nominal.g_function)
    if plant.kind != GENERIC or own != (plant.f_function, plant.g_function):
        raise ValueError(
            "nominal_plant (the controller's model plant) is an InputAffinePlant whose functions are not the "
            "simulated plant's; "
            "allowed: a built-in plant (DelftArm, DelftArmFull, DCServo) or the simulated plant's own f and g"
        )


_PREFILTERS: dict = {}


def _prefilter(n: int, omega: float, Ts: float):
    """``prefilter_matrices(n, omega)`` and the transition matrix over one sample, computed once per (n, omega,
    Ts) in a process (the kernels only read them)."""
    key = (n, omega, Ts)
    hit = _PREFILTERS.get(key)
    if hit is None:
        pf_a, pf_np = prefilter_matrices(n, omega)
        E_Ts = np.empty((n, n))
        _loop._prefilter_transition(pf_np, omega, Ts, E_Ts)
        if len(_PREFILTERS) >= 256:
            _PREFILTERS.clear()
        hit = _PREFILTERS[key] = (pf_a, pf_np, E_Ts)
    return hit


def _controller_fields(controller) -> dict:
    """The controller's fields of a :class:`Case`: law, parameters, basis, initial state, scratch, model plant."""
    model = controller.model_plant()
    law = controller.kernels
    if model is not None and not getattr(law, "USES_MODEL", True):
        raise ValueError(
            f"{type(controller).__name__} has a model plant, but its law {law.__name__} declares USES_MODEL = False "
            "(its loop has no model rows); allowed: model_plant() None for this law"
        )
    return dict(
        law=law, cp=controller.parameters(), bp=controller.basis_parameters(), cs=controller.init_state(),
        work_size=controller.work_size(), layout=controller.layout(),
        model_kind=-1 if model is None else int(model.kind), mp=np.zeros(0) if model is None else model.parameters(),
    )  # fmt: skip


class PackMemo:
    """What :func:`prepare` derives from a controller or a plant object, kept for the other runs of one batch that
    share the object (the packers copy every array, so the runs may share them). Keyed by identity; each entry
    holds its object, so an identity is not reused while the memo lives."""

    def __init__(self) -> None:
        self._controllers: dict = {}
        self._plants: dict = {}

    def controller(self, controller) -> dict:
        """The controller's fields of a :class:`Case` (``cs``: its initial state)."""
        hit = self._controllers.get(id(controller))
        if hit is None or hit[0] is not controller:
            fields = _controller_fields(controller)
            hit = self._controllers[id(controller)] = (controller, fields)
        return hit[1]

    def plant(self, plant) -> dict:
        """The plant's parameters, state box and actuator limits as fields of a :class:`Case`."""
        hit = self._plants.get(id(plant))
        if hit is None or hit[0] is not plant:
            lo, hi = plant.state_bounds()
            fields = dict(pp=plant.parameters(), xlo=lo, xhi=hi, ulo=float(plant.input_min), uhi=float(plant.input_max))
            hit = self._plants[id(plant)] = (plant, fields)
        return hit[1]


def _schedule(name, value, default) -> Schedule:
    return Schedule.coerce(name, default if value is None else value)


def prepare(
    plant,
    controller,
    *,
    duration=100.0,
    sample_time=1e-3,
    substeps=1,
    x0=None,
    payload=None,
    setpoint=None,
    output_disturbance=0.0,
    state_disturbance=0.0,
    torque=0.0,
    prefilter_frequency=2.0,
    noise_std=0.0,
    quantization=0.0,
    seed=0,
    max_error=DEFAULT_MAX_ERROR,
    actuator=None,
    sensor=None,
    controller_state=None,
    memo: PackMemo | None = None,
) -> Case:
    """Check every argument and pack one scenario (see :func:`payloadctl.simulate` for the meaning).

    ``memo`` (one per batch) keeps what is derived from a controller or plant object for the batch's other runs
    that share the object; the cases are the same with or without it.
    """
    memo = PackMemo() if memo is None else memo
    T = v.positive("duration", duration, "s")
    Ts = v.positive("sample_time", sample_time, "s")
    N = int(round(T / Ts))
    if N < 1 or abs(N * Ts - T) > 1e-9 * T:
        raise ValueError(
            f"sample_time={sample_time!r} does not divide duration={duration!r}; allowed: "
            "duration / sample_time a whole number >= 1"
        )
    substeps = v.positive_int("substeps", substeps)
    n = plant.order
    _check_nominal_model(plant, controller)
    check_sample_time = getattr(controller, "check_sample_time", None)  # a law bound to the loop's rate (MPC)
    if check_sample_time is not None:
        check_sample_time(Ts)
    _check_inputs(plant, controller)
    if controller.order != n:
        raise ValueError(f"controller order {controller.order} does not match the plant order {n}; allowed: {n}")
    x0 = np.zeros(n) if x0 is None else v.finite_array("x0", x0)
    if x0.size != n:
        raise ValueError(f"x0={x0.tolist()!r} has {x0.size} components; allowed: {n}")
    pay = _payload_schedule(plant, payload)
    sp = _schedule("setpoint", setpoint, float(x0[0]))
    schedules = [
        pay,
        sp,
        _schedule("output_disturbance", output_disturbance, 0.0),
        _schedule("state_disturbance", state_disturbance, 0.0),
        _schedule("torque", torque, 0.0),
    ]
    if any(s.values != (0.0,) for s in schedules[4:]) and plant.kind != ARM_FULL:
        raise ValueError("torque is not allowed for this plant; allowed: a torque schedule with DelftArmFull only")
    omega = v.nonnegative("prefilter_frequency", prefilter_frequency, "rad/s")
    pf_a, pf_np, E_Ts = _prefilter(n, omega, Ts)
    if type(noise_std) in (float, int) and noise_std == 0:  # the common case, without numpy's checks
        ns = np.zeros(n)
    else:
        ns = (
            np.broadcast_to(np.asarray(noise_std, float), (n,)).copy()
            if np.ndim(noise_std) == 0
            else v.finite_array("noise_std", noise_std)
        )
        if ns.size != n or np.any(ns < 0) or not np.all(np.isfinite(ns)):
            raise ValueError(f"noise_std={noise_std!r} is not allowed; allowed: {n} finite numbers >= 0")
    quant = v.nonnegative("quantization", quantization, "rad")
    _check_seed(seed)
    max_err = float(max_error)
    if not max_err > 0:
        raise ValueError(f"max_error={max_error!r} is not allowed; allowed: a number > 0 (rad) or inf")
    blocks = pack_blocks(actuator, sensor, Ts, n)
    # the switching times in (0, T) of every channel, sorted and unique (``Schedule.switch_times``, in floats)
    sch_t, sch_v, events, ev_end, ev_ws = _signals(schedules, T)
    packed = memo.controller(controller)
    init = packed["cs"]
    cs = init if controller_state is None else np.array(controller_state, dtype=float)
    if cs.shape != init.shape:
        raise ValueError(f"controller_state has shape {cs.shape}; allowed: {init.shape}")
    return Case(
        plant=plant, pkind=plant.kind, **memo.plant(plant), x0=x0.astype(float), **{**packed, "cs": cs},
        sch_t=sch_t, sch_v=sch_v, Ts=Ts, N=N, substeps=substeps,
        pf_omega=omega, pf_a=pf_a, pf_np=pf_np, E_Ts=E_Ts, noise_std=ns, quant=quant, seed=int(seed),
        max_error=max_err, blocks=blocks, ev_end=ev_end, ev_ws=ev_ws, end_start=mt.end_start_index(T, Ts),
        event_times=events, duration=T, other_schedules=tuple(schedules[2:]),
    )  # fmt: skip


def _payload_schedule(plant, payload) -> Schedule:
    """The payload schedule (the plant's default payload when None), checked against the plant."""
    pay = _schedule("payload", payload, plant.default_payload)
    for m in {min(pay.values), max(pay.values)}:  # a schedule's values are finite: its extremes stand for all
        plant.check_payload(m)
    return pay


def _check_seed(seed) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**32:
        raise ValueError(f"seed={seed!r} is not allowed; allowed: an integer in [0, 2**32)")


def _signals(schedules: list, T: float) -> tuple:
    """The packed schedules, the switching times in (0, T) of every channel (sorted, unique: as
    ``Schedule.switch_times``, in floats) and the metric windows between them."""
    sch_t, sch_v = pack(schedules)
    events = sorted({t for s in schedules for t in s.times[1:] if t < T})
    ev_end, ev_ws = mt.windows(events, T)
    return sch_t, sch_v, np.array(events, dtype=float), ev_end, ev_ws


PER_RUN = frozenset({"plant", "payload", "setpoint", "seed"})
"""The arguments :func:`vary` changes: a Monte Carlo variation's."""


def vary(template: Case, plant, payload, setpoint, seed, memo: PackMemo) -> Case | None:
    """The case :func:`prepare` gives for ``plant``, ``payload``, ``setpoint`` and ``seed`` with every other
    argument (the controller included) the one ``template`` was prepared with; None when ``plant`` is not of the
    template plant's kind, order and (for a user plant) functions, which :func:`prepare` must then check in full.
    Only these four are checked and packed again: a Monte Carlo's batch path."""
    case = template
    if plant.kind != case.pkind or plant.order != case.x0.size or _functions(plant) != _functions(case.plant):
        return None
    pay = _payload_schedule(plant, payload)
    sp = _schedule("setpoint", setpoint, float(case.x0[0]))
    _check_seed(seed)
    sch_t, sch_v, events, ev_end, ev_ws = _signals([pay, sp, *case.other_schedules], case.duration)
    out = object.__new__(Case)  # the template's fields, then this run's
    out.__dict__.update(case.__dict__)
    out.__dict__.update(memo.plant(plant))
    out.plant, out.sch_t, out.sch_v, out.seed = plant, sch_t, sch_v, int(seed)
    out.event_times, out.ev_end, out.ev_ws = events, ev_end, ev_ws
    return out


def _functions(plant) -> tuple:
    return getattr(plant, "f_function", None), getattr(plant, "g_function", None)


def with_controller(case: Case, controller) -> Case:
    """``case`` with another controller (its parameters, basis, initial state, law and model), the rest as packed.

    What a tuning trial needs: the scenarios are packed once, each trial swaps only the controller. Checked as
    :func:`prepare` checks it (order, model plant).
    """
    _check_nominal_model(case.plant, controller)
    _check_inputs(case.plant, controller)
    if controller.order != case.x0.size:
        raise ValueError(
            f"controller order {controller.order} does not match the plant order {case.x0.size}; "
            f"allowed: {case.x0.size}"
        )
    return dataclasses.replace(case, **_controller_fields(controller))
