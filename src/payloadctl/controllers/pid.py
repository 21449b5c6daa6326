"""PID control with derivative on the filtered measurement and back-calculation anti-windup.

Parameter layout ``cp`` (one row per entry, lane-strided): order, Kp, Ki, Kd, T_f, T_t. Controller state ``cs``:
the integral I (input units), the filtered output y_f (rad) and a flag set after the first sample (y_f then
starts at the first measurement, so the derivative does not kick). ``work`` rows: the commanded input v, the error
e and the y_f used by this sample.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import ArmUse, LawSpec, Range, paper_plants
from ._base import ControllerBase
from ._law_tools import nominal_point

SCRATCH_ROWS = (0.0,)
USES_MODEL = False  # never a model plant: the loop drops its model rows (simulation/_loop.py)

N, KP, KI, KD, TF, TT = range(6)


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """Commanded input ``v = Kp e + I + D`` of every lane, ``D = -Kd (y - y_f) / T_f``."""
    for l in range(L):
        y = xm[l]
        e = ref[l] - y  # e = y_r - y
        started = cs[2 * L + l]
        y_f = started * cs[L + l] + (1.0 - started) * y  # y_f(0) = y(0): no derivative kick at the start
        d = -cp[KD * L + l] * (y - y_f) / cp[TF * L + l]  # -Kd s / (T_f s + 1) y: derivative of the measurement
        u = cp[KP * L + l] * e + cs[l] + d
        work[l] = u
        work[L + l] = e
        work[2 * L + l] = y_f
        u_out[l] = u


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """I' = Ki e + (u - v) / T_t (back-calculation with the applied input u); y_f by backward Euler."""
    for l in range(L):
        cs[l] += dt * (cp[KI * L + l] * work[L + l] + (u[l] - work[l]) / cp[TT * L + l])
        y_f = work[2 * L + l]
        cs[L + l] = y_f + dt / (cp[TF * L + l] + dt) * (xm[l] - y_f)  # T_f y_f' = y - y_f, stable for any dt
        cs[2 * L + l] = 1.0


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """PID uses no model: the payload is irrelevant (returns the true one)."""
    return m_true


@dataclass(frozen=True)
class PID(ControllerBase):
    """PID on the output ``y = x1`` with derivative on the filtered measurement and back-calculation anti-windup.

    ``v = Kp e + I - Kd s / (T_f s + 1) y`` with ``e = y_r - y``; the loop applies ``u = sat(v)`` and the integral
    follows ``I' = Ki e + (u - v) / T_t``: while the actuator saturates, the integral is pulled back towards the
    value that makes ``v`` equal the limit, so it stops growing, and recovers at once when ``v`` returns inside
    the limits. Discretised at the sample time ``Ts``: ``I`` by forward Euler, the derivative filter
    ``T_f y_f' = y - y_f`` by backward Euler (stable for every ``Ts``); ``D = -Kd (y - y_f) / T_f``.

    The gains carry the sign of the plant's input gain (negative for the arm, whose input lowers the joint's
    acceleration). The law uses only ``x1`` of the measured state, so it fits a plant of any order ``n``
    (for ``n > 2`` a PID may not stabilise it). See :meth:`for_plant` for gains from a desired bandwidth; the
    defaults are ``PID.for_plant(DelftArm())`` (bandwidth 10 rad/s at x1 = pi/2, 1.175 kg) to four digits.

    Parameters
    ----------
    order : int
        Plant order n >= 1 (the state the loop passes has n rows).
    proportional_gain : float
        Kp, input units per rad (m/rad for the arm, V/rad for the servo).
    integral_gain : float
        Ki, input units per (rad s).
    derivative_gain : float
        Kd, input units per (rad/s).
    derivative_filter : float
        T_f, s, > 0: time constant of the first-order filter on the derivative (commonly Kd / (N Kp), N = 5..20).
    tracking_time : float
        T_t, s, > 0: back-calculation time constant (Astrom and Rundqwist suggest sqrt(Ti Td), Ti = Kp/Ki,
        Td = Kd/Kp).
    initial_integral : float
        I(0), input units (e.g. the input that holds the plant at its start).

    References
    ----------
    K. J. Astrom and L. Rundqwist, "Integrator windup and how to avoid it", American Control Conference 1989,
    pp. 1693-1698; K. J. Astrom and T. Hagglund, "Advanced PID Control", ISA 2006, ch. 3 (derivative filter,
    derivative on the measurement).
    """

    order: int = 2
    proportional_gain: float = -1.324
    integral_gain: float = -4.413
    derivative_gain: float = -0.1324
    derivative_filter: float = 0.01
    tracking_time: float = 0.1732
    initial_integral: float = 0.1082

    def __post_init__(self) -> None:
        v.positive_int("order", self.order)
        for name in ("proportional_gain", "integral_gain", "derivative_gain", "initial_integral"):
            v.finite(name, getattr(self, name))
        v.positive("derivative_filter", self.derivative_filter, "s")
        v.positive("tracking_time", self.tracking_time, "s")

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module (``command``, ``update``, ``model_payload``, ``SCRATCH_ROWS``)."""
        return sys.modules[__name__]

    @classmethod
    def for_plant(
        cls, plant, bandwidth: float = 10.0, *, payload: float | None = None, state=None, filter_ratio: float = 10.0
    ) -> PID:
        """Gains placing the three closed-loop poles at ``-bandwidth`` for the plant linearised at a nominal point.

        With ``x'' ~ g0 u`` (the drift's slope neglected), ``s^3 + g0 Kd s^2 + g0 Kp s + g0 Ki = (s + w)^3``:
        ``Kd = 3 w / g0``, ``Kp = 3 w^2 / g0``, ``Ki = w^3 / g0``; ``T_f = Kd / (filter_ratio Kp)``,
        ``T_t = sqrt(Ti Td)`` and ``I(0) = -f(x0) / g(x0)``, the input that holds the plant at ``state``.

        Parameters
        ----------
        plant : DelftArm, DCServo or InputAffinePlant of order 2
        bandwidth : float
            w, rad/s, > 0.
        payload : float or None
            Payload of the design, kg (the middle of the plant's payload range by default: 1.175 kg for the arm).
        state : array, shape (2,), or None
            Nominal state x0 (rad, rad/s); x1 = pi/2 for the arm, zeros otherwise.
        filter_ratio : float
            N of ``T_f = Td / N``, > 0.
        """
        w = v.positive("bandwidth", bandwidth, "rad/s")
        v.positive("filter_ratio", filter_ratio)
        if plant.order != 2:
            raise ValueError(f"plant has order {plant.order}; allowed: 2 for PID.for_plant")
        x, m = nominal_point(plant, payload, state)
        f0, g0 = plant.f(x, m), plant.g(x, m)
        if not math.isfinite(g0) or g0 == 0.0:
            raise ValueError(f"state={tuple(x)!r} gives the input gain g = {g0!r}; allowed: a state where g != 0")
        kp, ki, kd = 3 * w * w / g0, w**3 / g0, 3 * w / g0
        ti, td = kp / ki, kd / kp
        return cls(
            order=2,
            proportional_gain=kp,
            integral_gain=ki,
            derivative_gain=kd,
            derivative_filter=td / filter_ratio,
            tracking_time=math.sqrt(ti * td),
            initial_integral=-f0 / g0,
        )

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, Kp, Ki, Kd, T_f, T_t]``."""
        return np.array(
            [
                self.order,
                self.proportional_gain,
                self.integral_gain,
                self.derivative_gain,
                self.derivative_filter,
                self.tracking_time,
            ],
            dtype=float,
        )

    def work_size(self) -> int:
        """Scratch rows: v, e, y_f."""
        return 3

    def init_state(self) -> np.ndarray:
        """``[I(0), y_f, started]`` = ``[initial_integral, 0, 0]``."""
        return np.array([self.initial_integral, 0.0, 0.0])

    def model_plant(self):
        """PID uses no model of the plant."""
        return None


def _arm_pid(inertias, torque_limits, design, integral_fraction=None, damping_ratio=1.0) -> tuple:
    """PID per joint, poles at ``-w`` (rad/s) for ``J_i ddq = tau`` (the :meth:`PID.for_plant` rule), the integral
    gain times ``design.integral_fraction`` and the derivative gain times ``damping_ratio``."""
    w = design.bandwidth
    fi = design.integral_fraction if integral_fraction is None else integral_fraction
    return tuple(
        PID(proportional_gain=3 * j * w * w, integral_gain=fi * j * w**3, derivative_gain=3 * damping_ratio * j * w,
            derivative_filter=0.1 / w, tracking_time=1.0 / w, initial_integral=0.0)
        for j in inertias
    )  # fmt: skip


def _arm_pd(inertias, torque_limits, design) -> tuple:
    """PD per joint (no integral), derivative gain ``3 zeta J_i w``: the joint laws of ``pd_gravity``."""
    return _arm_pid(inertias, torque_limits, design, integral_fraction=0.0, damping_ratio=design.damping_ratio)


SPEC = LawSpec(
    name="pid",
    cls=PID,
    default=paper_plants(
        arm=lambda arm: PID(),
        servo=lambda servo: PID.for_plant(servo, state=(0.0, 0.0), payload=0.03),
        other=lambda plant, point: PID.for_plant(plant, state=point.state, payload=point.payload),
    ),
    space={
        "proportional_gain": Range(1e-2, 1e3, log=True, signed=True),
        "integral_gain": Range(0.1, 1e6, log=True, signed=True),
        "derivative_gain": Range(1e-3, 100.0, log=True, signed=True),
    },
    arm=ArmUse(
        _arm_pid, space={"bandwidth": Range(2.0, 60.0, log=True), "integral_fraction": Range(0.01, 10.0, log=True)}
    ),
)
"""PID, ``pid``: the class defaults on the arm, ``PID.for_plant`` on the servo at 30 g, decentralised on the arms."""

PD_GRAVITY = LawSpec(
    name="pd_gravity",
    cls=PID,
    default=None,  # an arm structure only: PD per joint plus the arm model's gravity torque at the nominal payload
    arm=ArmUse(
        _arm_pd,
        structure="gravity_compensation",
        nominal_model=True,
        space={"bandwidth": Range(2.0, 60.0, log=True), "damping_ratio": Range(0.3, 3.0, log=True)},
    ),
)
"""PD plus gravity compensation, ``pd_gravity``: an arm controller only (no one-joint law of that name)."""
