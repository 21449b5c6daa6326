"""Scenarios as data: a plant, its controllers and every signal of a run, frozen and changeable by ``replace``.

``paper_va`` and ``paper_vb`` are the paper's Sections V-A and V-B exactly as the project reads them (docs/paper.rst);
the timings, initial weights and the servo's nominal model are choices the paper leaves open.
The named variants change one thing each, by ``dataclasses.replace`` on a paper scenario:

================================  =====================================================================
factory                           what differs from its paper scenario
================================  =====================================================================
:func:`paper_va_sgn`              SMC with sgn (eq. 24) in place of sat (eq. 27)
:func:`paper_va_unnormalised`     AFC with un-normalised Gaussian memberships as its basis
:func:`paper_vb_s15`              AFC with e'' + 15 e' + 50 e = 0 in place of the literal s^2 + 50 s + 15
``paper_vb_pn_from_q``            AFC with p_n recomputed from Q = diag(2000, 20) for the V-B feedback, in
                                  place of the stated p_n = [10, 1]
:func:`paper_vb_experiment`       servo with sensor noise, encoder quantisation and the payload inertia
                                  m_L L^2 that eq. (28) (and so the SMC's nominal model) leaves out
:func:`paper_va_actuated`         the arm's macro-actuator as built: a ball-screw drive with speed,
                                  acceleration and position-loop limits (:mod:`payloadctl.drives`)
:func:`paper_vb_actuated`         servo with its amplifier's bandwidth and slew rate
:func:`paper_va_dual`             the full joint, eq. (1), with both actuators: the ball-screw drive on u and a
                                  torque-limited micro-actuator on the link (macro only, micro only, both)
================================  =====================================================================

Strings become scenarios only in :mod:`payloadctl.registry`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .actuation import Actuator, Sensor
from .controllers import Dual, Switching
from .controllers.dual import held_macro, micro_pd, micro_pid
from .drives import ServoAmplifier, ball_screw_drive
from .fuzzy import GaussianBasis
from .laws import behind_actuator, controllers_for
from .plants import DCServo, DelftArm, DelftArmFull
from .schedules import Schedule
from .simulation import SimulationResult, simulate

PI = math.pi

ENCODER_RESOLUTION = 2 * PI / 4096
"""Encoder resolution of :func:`paper_vb_experiment`, rad: 1024 lines, quadrature decoded (an assumption)."""

SENSOR_NOISE_STD = (0.0, 0.02)
"""Sensor noise of :func:`paper_vb_experiment`: none on the encoder angle beyond its quantisation, 0.02 rad/s
on the measured velocity (an assumption; the paper gives no sensor data)."""


@dataclass(frozen=True)
class MonteCarloRanges:
    """What a Monte Carlo of a scenario draws from: part of the scenario, declared with its plant.

    Parameters
    ----------
    payload : (float, float)
        Payload masses uniform in [low, high], kg (0 <= low <= high).
    setpoint : (float, float)
        Set-points uniform in [low, high], rad.
    perturbed_parameters : tuple of str
        Plant dataclass fields perturbed by a Monte Carlo's parameter spread (empty: none; a user plant keeps its
        parameters inside its functions, so has none).
    payload_interval : (float, float)
        Time between payload switches uniform in [low, high], s (0 < low <= high).
    setpoint_interval : float
        Time between set-point changes, s (0: keep the scenario's set-point schedule).
    """

    payload: tuple[float, float]
    setpoint: tuple[float, float]
    perturbed_parameters: tuple[str, ...] = ()
    payload_interval: tuple[float, float] = (5.0, 15.0)
    setpoint_interval: float = 25.0

    def __post_init__(self) -> None:
        for name, unit in (("payload", "kg"), ("setpoint", "rad"), ("payload_interval", "s")):
            pair = tuple(float(x) for x in getattr(self, name))
            if len(pair) != 2 or not all(math.isfinite(x) for x in pair) or pair[0] > pair[1]:
                given = getattr(self, name)
                raise ValueError(f"{name}={given!r} is not allowed; allowed: (low, high), low <= high ({unit})")
            object.__setattr__(self, name, pair)
        if self.payload[0] < 0:
            raise ValueError(f"payload={self.payload!r} is not allowed; allowed: masses >= 0 kg")
        if self.payload_interval[0] <= 0:
            raise ValueError(f"payload_interval={self.payload_interval!r} is not allowed; allowed: low > 0 s")
        if not (math.isfinite(self.setpoint_interval) and self.setpoint_interval >= 0):
            raise ValueError(f"setpoint_interval={self.setpoint_interval!r} is not allowed; allowed: a number >= 0 s")
        object.__setattr__(self, "perturbed_parameters", tuple(self.perturbed_parameters))


@dataclass(frozen=True)
class Scenario:
    """A reproducible closed-loop experiment.

    Parameters
    ----------
    name, description : str
    plant : plant object
    controllers : tuple of (str, controller)
        The controllers this scenario compares, by short name ("smc", "afc").
    duration, sample_time : float
        T and Ts, s.
    substeps : int
        RK4 steps per sample.
    x0 : tuple of float
        Initial state.
    payload, setpoint, output_disturbance, state_disturbance : Schedule
        Signals (kg, rad, rad, rad/s^2).
    prefilter_frequency : float
        omega_n of the reference prefilter, rad/s.
    noise_std : tuple of float
        Sensor noise per state component (state units).
    quantization : float
        Encoder resolution on x1, rad.
    seed : int
        Noise seed.
    actuator : Actuator or None
        The drive between the law and the plant (None: ideal, the paper's assumption).
    sensor : Sensor or None
        Sensor delay and filtered-difference velocity (None: the state as measured).
    ranges : MonteCarloRanges or None
        What a Monte Carlo of this scenario draws (payloads, set-points, perturbed plant fields); None: the
        scenario has none, and ``montecarlo``, ``compare``, ``tune`` and ``sweep`` refuse it, saying what to
        declare (no range is borrowed from another plant).
    """

    name: str
    description: str
    plant: Any
    controllers: tuple
    duration: float = 100.0
    sample_time: float = 1e-3
    substeps: int = 1
    x0: tuple = (0.0, 0.0)
    payload: Schedule = field(default_factory=lambda: Schedule.constant(0.35))
    setpoint: Schedule = field(default_factory=lambda: Schedule.constant(0.0))
    output_disturbance: Schedule = field(default_factory=lambda: Schedule.constant(0.0))
    state_disturbance: Schedule = field(default_factory=lambda: Schedule.constant(0.0))
    prefilter_frequency: float = 2.0
    noise_std: tuple = (0.0, 0.0)
    quantization: float = 0.0
    seed: int = 0
    actuator: Actuator | None = None
    sensor: Sensor | None = None
    ranges: MonteCarloRanges | None = None

    def __post_init__(self) -> None:
        if self.ranges is not None and not isinstance(self.ranges, MonteCarloRanges):
            raise ValueError(f"ranges={self.ranges!r} is not allowed; allowed: a MonteCarloRanges or None")

    def check_ranges(self, perturbed: bool = True) -> MonteCarloRanges:
        """The scenario's Monte Carlo ranges, checked against its plant (what a Monte Carlo draws from).

        Parameters
        ----------
        perturbed : bool
            Whether the plant fields will be perturbed (then each must be a number field of the plant).

        Returns
        -------
        MonteCarloRanges

        Raises
        ------
        ValueError
            Without ranges (the message says what to declare), or for a perturbed parameter that is not a number
            field of the plant (a plant swapped by ``replace`` keeps the ranges it was given).
        """
        if self.ranges is None:
            raise ValueError(
                f"scenario {self.name!r} declares no Monte Carlo ranges; allowed: a scenario with "
                "ranges=MonteCarloRanges(payload=(low, high) kg, setpoint=(low, high) rad, perturbed_parameters="
                f"(fields of {type(self.plant).__name__}, or none)) (a [montecarlo] table in a scenario file)"
            )
        fields = {f.name for f in dataclasses.fields(self.plant) if f.init}
        for name in self.ranges.perturbed_parameters if perturbed else ():
            if name not in fields or not isinstance(getattr(self.plant, name), float | int):
                allowed = ", ".join(sorted(f for f in fields if isinstance(getattr(self.plant, f), float)))
                raise ValueError(
                    f"ranges.perturbed_parameters contains {name!r}, not a number field of "
                    f"{type(self.plant).__name__}; allowed: {allowed or 'none (leave it empty)'}"
                )
        return self.ranges

    @property
    def controller_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.controllers)

    def controller(self, name: str):
        """The controller registered under ``name`` in this scenario."""
        for key, c in self.controllers:
            if key == name:
                return c
        raise ValueError(
            f"controller={name!r} is not in scenario {self.name!r}; allowed: "
            f"{', '.join(map(repr, self.controller_names))}"
        )

    def with_controller(self, name: str, controller) -> Scenario:
        """A copy whose controller ``name`` is replaced (or added)."""
        pairs = [(k, c) for k, c in self.controllers if k != name] + [(name, controller)]
        order = {k: i for i, (k, _) in enumerate(self.controllers)}
        pairs.sort(key=lambda kc: order.get(kc[0], len(order)))
        return replace(self, controllers=tuple(pairs))

    def simulation_kwargs(self) -> dict:
        """Keyword arguments of :func:`payloadctl.simulate` for this scenario."""
        return dict(
            duration=self.duration,
            sample_time=self.sample_time,
            substeps=self.substeps,
            x0=np.asarray(self.x0, float),
            payload=self.payload,
            setpoint=self.setpoint,
            output_disturbance=self.output_disturbance,
            state_disturbance=self.state_disturbance,
            prefilter_frequency=self.prefilter_frequency,
            noise_std=np.asarray(self.noise_std, float),
            quantization=self.quantization,
            seed=self.seed,
            **({} if self.actuator is None else {"actuator": self.actuator}),
            **({} if self.sensor is None else {"sensor": self.sensor}),
        )

    def simulate(self, controller: str, record_weights: bool = False) -> SimulationResult:
        """Run this scenario with one of its controllers (by name)."""
        return simulate(
            self.plant, self.controller(controller), record_weights=record_weights, **self.simulation_kwargs()
        )


ARM_RANGES = MonteCarloRanges(
    payload=(0.35, 2.0), setpoint=(PI / 3, 2 * PI / 3), perturbed_parameters=("spring_constant", "spring_arm")
)
"""Monte Carlo ranges of the arm's scenarios: the paper's payloads [0.35, 2] kg, set-points [pi/3, 2pi/3] rad
(every 25 s, payloads every 5 to 15 s), K and r perturbed."""

SERVO_RANGES = MonteCarloRanges(
    payload=(0.01, 0.06), setpoint=(PI / 4, 3 * PI / 4), perturbed_parameters=("torque_constant", "inertia"),
    setpoint_interval=20.0,
)  # fmt: skip
"""Monte Carlo ranges of the servo's scenarios: payloads [0.01, 0.06] kg (the paper's is 0.03 kg), set-points
[pi/4, 3pi/4] rad every 20 s (payloads every 5 to 15 s), the torque constant and rotor inertia perturbed."""


def paper_va() -> Scenario:
    """Section V-A: the arm with varying payload and set-points (Table I, Fig. 3); every law of
    :func:`payloadctl.laws.all_laws` with its default for the arm."""
    arm = DelftArm()
    return Scenario(
        name="paper_va",
        description="Delft arm, payload every 10 s, set-point every 25 s, +0.2 rad output disturbance at 53 s",
        plant=arm,
        controllers=controllers_for(arm),
        x0=(PI / 2, 0.0),
        payload=Schedule.every(10.0, [0.35, 1.6, 0.35, 0.9, 0.35, 1.2, 0.35, 0.7, 0.35, 1.8]),
        setpoint=Schedule.every(25.0, [2 * PI / 3, PI / 3, 5 * PI / 6, PI / 2]),
        output_disturbance=Schedule.pulse(53.0, 53.1, 0.2),
        ranges=ARM_RANGES,
    )


def paper_vb() -> Scenario:
    """Section V-B: the DC servo with its constant 30 g payload (Table III, Figs. 5-6); every law of
    :func:`payloadctl.laws.all_laws` with its default for the servo."""
    servo = DCServo()
    return Scenario(
        name="paper_vb",
        description="DC servo, constant 30 g payload, set-point every 20 s",
        plant=servo,
        controllers=controllers_for(servo),
        x0=(0.0, 0.0),
        payload=Schedule.constant(0.03),
        setpoint=Schedule.every(20.0, [PI / 2, PI / 4, 3 * PI / 4, PI / 3, 2 * PI / 3]),
        ranges=SERVO_RANGES,
    )


def _variant(base: Scenario, name: str, description: str, **controllers) -> Scenario:
    """``base`` renamed, with the given controllers (by short name) replaced."""
    out = replace(base, name=name, description=description)
    for key, controller in controllers.items():
        out = out.with_controller(key, controller)
    return out


def paper_va_sgn() -> Scenario:
    """Section V-A with the SMC's switching function sgn (eq. 24): the chattering law of eq. (23)."""
    base = paper_va()
    smc = replace(base.controller("smc"), switching=Switching.SIGN)
    return _variant(base, "paper_va_sgn", "paper_va with SMC switching by sgn (eq. 24) instead of sat", smc=smc)


def paper_va_unnormalised() -> Scenario:
    """Section V-A with the AFC's basis the raw Gaussian memberships ``mu_i`` (not divided by their sum)."""
    base = paper_va()
    afc = replace(base.controller("afc"), basis=GaussianBasis.paper(normalised=False))
    return _variant(base, "paper_va_unnormalised", "paper_va with an un-normalised AFC basis (phi_i = mu_i)", afc=afc)


def paper_vb_s15() -> Scenario:
    """Section V-B with the AFC's error polynomial s^2 + 15 s + 50 (poles -5 and -10), the reading's alternative."""
    base = paper_vb()
    afc = replace(base.controller("afc"), feedback=(15.0, 50.0))
    return _variant(base, "paper_vb_s15", "paper_vb with AFC error dynamics s^2 + 15 s + 50", afc=afc)


def paper_vb_pn_from_q() -> Scenario:
    """Section V-B with the AFC's p_n recomputed from the Lyapunov equation (11) with Q = diag(2000, 20) for the
    V-B feedback (50, 15), a reading of ours; the paper states p_n = [10, 1], which :func:`paper_vb` uses."""
    base = paper_vb()
    afc = replace(base.controller("afc"), p_n=None, lyapunov_q=(2000.0, 20.0))
    return _variant(
        base, "paper_vb_pn_from_q", "paper_vb with AFC p_n from Q = diag(2000, 20) (not the stated [10, 1])", afc=afc
    )


def paper_vb_experiment() -> Scenario:
    """Section V-B with the non-idealities of a real-time experiment.

    The plant includes the payload inertia ``m_L L^2`` (eq. 28 and the SMC's nominal model leave it out, a
    model mismatch of 28 %); the velocity is measured with Gaussian noise (:data:`SENSOR_NOISE_STD`, rad/s);
    the angle is quantised by an encoder (:data:`ENCODER_RESOLUTION`, rad). Seed 0.
    """
    base = paper_vb()
    return replace(
        base,
        name="paper_vb_experiment",
        description="paper_vb with velocity noise, encoder quantisation and the payload inertia eq. (28) omits",
        plant=DCServo(include_payload_inertia=True),
        noise_std=SENSOR_NOISE_STD,
        quantization=ENCODER_RESOLUTION,
    )


def _behind(base: Scenario, name: str, description: str, actuator: Actuator) -> Scenario:
    """``base`` renamed, behind ``actuator``: the fields its laws take from the actuator follow it
    (:func:`payloadctl.laws.behind_actuator`: MPC's rate limit)."""
    controllers = behind_actuator(base.controllers, actuator, base.actuator)
    return replace(base, name=name, description=description, actuator=actuator, controllers=controllers)


def paper_va_actuated() -> Scenario:
    """Section V-A with the macro-actuator as built: the ball-screw drive of :func:`payloadctl.drives.ball_screw_drive`
    (a 20 Hz position loop, stroke speed 0.5 m/s and acceleration 47.7 m/s^2 with the assumed defaults) between
    every law and the spring preload u, in place of the paper's instantaneous actuator."""
    base = paper_va()
    return _behind(
        base, "paper_va_actuated",
        "paper_va with the ball-screw macro-actuator's position loop, speed and acceleration limits",
        ball_screw_drive(base.plant),
    )  # fmt: skip


def paper_vb_actuated() -> Scenario:
    """Section V-B with the servo's amplifier: :class:`payloadctl.drives.ServoAmplifier` (200 Hz, 2000 V/s with the
    assumed defaults) between every law and the motor voltage, limited to +-10 V as in ``paper_vb``."""
    base = paper_vb()
    return _behind(
        base, "paper_vb_actuated", "paper_vb with the amplifier's 200 Hz bandwidth and 2000 V/s slew rate",
        ServoAmplifier().actuator(),
    )  # fmt: skip


def paper_va_dual() -> Scenario:
    """Section V-A on the full joint, eq. (1), with both actuators: the ball-screw drive of
    :func:`paper_va_actuated` on the spring preload u and a micro-actuator torque on the link, limited to
    +- ``DelftArmFull.torque_limit`` (1.5 N m, an assumption: the paper gives no micro-actuator data).

    Controllers: every one-joint law alone on u (macro only, the micro torque zero), ``dual`` (the paper's SMC plus
    a micro PD of 20 rad/s), ``dual_pid`` (SMC plus a micro PID), ``dual_afc`` (the paper's AFC plus the micro
    PD), and micro only: ``micro_pd`` and ``micro_pid`` with u held at the holding input of the middle of the
    payload range, 1.175 kg (``controllers.dual.held_macro``)."""
    base = paper_va()
    plant = DelftArmFull()
    pd, pid = micro_pd(plant), micro_pid(plant)
    out = _behind(
        replace(base, plant=plant, controllers=controllers_for(plant)), "paper_va_dual",
        "paper_va on the full joint with the ball-screw macro-actuator and a 1.5 N m micro-actuator",
        ball_screw_drive(plant),
    )  # fmt: skip
    extra = {
        "dual_pid": Dual(macro=out.controller("smc"), micro=pid),
        "dual_afc": Dual(macro=out.controller("afc"), micro=pd),
        "micro_pd": Dual(macro=held_macro(plant), micro=pd),
        "micro_pid": Dual(macro=held_macro(plant), micro=pid),
    }
    for key, controller in extra.items():
        out = out.with_controller(key, controller)
    return out


PAPER_NAMES = frozenset(
    {"paper_va", "paper_va_sgn", "paper_va_unnormalised", "paper_vb", "paper_vb_s15", "paper_vb_pn_from_q",
     "paper_vb_experiment", "paper_va_actuated", "paper_vb_actuated", "paper_va_dual"}
)  # fmt: skip
"""Names of the paper's scenarios above (what ``payloadctl.registry.SCENARIOS`` registers): their laws carry the
paper's gains (a league table's gains column says "paper" for them, "scenario" for another scenario's own)."""
