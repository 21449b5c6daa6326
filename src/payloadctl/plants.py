"""Plants: the Delft arm joint (eqs. 1-2), the DC servo (eq. 28) and any n-th order input-affine SISO plant.

Every plant is a frozen dataclass of physical parameters (SI units) plus a pair of numba kernels shared by
single runs and batches: ``plant_fg(kind, p, x, l, m)`` gives the input-affine parts ``f(x)``, ``g(x)`` of
``x^(n) = f(x) + g(x) u`` and ``plant_accel(kind, p, x, l, u, m, tau)`` the highest derivative actually
integrated, in lane ``l`` of ``lanes`` scenarios run side by side (see ``plant_fg`` for the layout).
The payload ``m`` (kg) is a scheduled signal, not a parameter: it changes abruptly during a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _validate as v
from ._elementary import sin
from ._jit import jit_inline

ARM = 0
ARM_FULL = 1
SERVO = 2
GENERIC = 3

TORQUE_LIMIT = 4
"""Row of a two-input plant's parameter vector (``inputs = 2``: :class:`DelftArmFull`) holding the limit of its
second input, the micro-actuator torque (N m): the loop clips the law's second output to +- that value."""

MICRO_TORQUE_LIMIT = 1.5
"""Default micro-actuator peak torque of :class:`DelftArmFull`, N m. The paper gives no micro-actuator data: this
is an assumption, a small direct-drive motor, a fifth of the 7.8 N m gravity torque of 2 kg at 0.4 m, so that the
micro-actuator alone cannot hold the payload range and the macro-actuator must."""


@jit_inline
def plant_fg(kind, p, x, l, lanes, m):
    """Input-affine parts ``(f, g)`` of ``x^(n) = f + g u`` in lane ``l`` of ``lanes``, payload ``m`` (kg).

    The loop runs lanes of scenarios side by side, every array flat: parameter ``j`` of lane ``l`` at
    ``p[j * lanes + l]`` and state component ``i`` at ``x[i * lanes + l]`` (with one lane, ``p`` and ``x`` are
    the parameter vector and the state themselves). With the lane count a compile-time constant, LLVM then knows
    that no store of one lane overlaps a load of another, and vectorises the loop over lanes.
    Every branch reads its parameters before it calls ``sin``: in that order LLVM vectorises the loop over lanes
    that calls this (measured; with the reads after ``sin`` it does not).
    """
    if kind == ARM or kind == ARM_FULL:
        K, L, r, grav = p[l], p[lanes + l], p[2 * lanes + l], p[3 * lanes + l]
        s = sin(x[l])
        return (grav / L) * s, -(K * r / (L * L * m)) * s  # eq. (2)
    # SERVO, eq. (28); J_eff = J + m L^2 when the payload inertia is included (model mismatch option)
    K, b, R, J = p[l], p[lanes + l], p[2 * lanes + l], p[3 * lanes + l]
    L, grav, with_inertia = p[4 * lanes + l], p[5 * lanes + l], p[6 * lanes + l]
    x2 = x[lanes + l]
    s = sin(x[l])
    J_eff = J + with_inertia * m * L * L
    return -((K * K + b * R) / (R * J_eff)) * x2 - (m * grav * L / J_eff) * s, K / (R * J_eff)


@jit_inline
def plant_accel(kind, p, x, l, lanes, u, m, tau):
    """Highest state derivative ``x^(n)`` in lane ``l`` for input ``u`` (plant units), torque ``tau`` (N m)."""
    if kind == ARM_FULL:
        K, L, r, grav = p[l], p[lanes + l], p[2 * lanes + l], p[3 * lanes + l]
        s = sin(x[l])
        # eq. (1): m L^2 phi'' + (K u r - m g L) sin(phi) = tau
        return (tau - (K * u * r - m * grav * L) * s) / (m * L * L)
    f, g = plant_fg(kind, p, x, l, lanes, m)
    return f + g * u


def _as_state(x, n: int) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float).reshape(-1)
    if a.size != n:
        raise ValueError(f"x={x!r} has {a.size} components; allowed: a state of {n} components")
    return a


class _PlantBase:
    """Methods shared by all plants; subclasses define ``kind``, ``order``, ``parameters()``."""

    kind: int
    order: int
    input_min: float
    input_max: float
    default_payload: float
    payload_range: tuple[float, float] | None = None
    inputs: int = 1
    """Inputs the plant takes: 1 (u), or 2 for a plant with a second input, a torque (N m) limited by parameter
    row :data:`TORQUE_LIMIT` (:class:`DelftArmFull`)."""

    def parameters(self) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Open box outside which a run is flagged as diverged (state units)."""
        n = self.order
        return np.full(n, -np.inf), np.full(n, np.inf)

    def f(self, x, payload: float | None = None) -> float:
        """Drift ``f(x)`` of ``x^(n) = f(x) + g(x) u`` (units of ``x^(n)``)."""
        m = self.default_payload if payload is None else payload
        return float(plant_fg(self.kind, self.parameters(), _as_state(x, self.order), 0, 1, float(m))[0])

    def g(self, x, payload: float | None = None) -> float:
        """Input gain ``g(x)`` (units of ``x^(n)`` per input unit)."""
        m = self.default_payload if payload is None else payload
        return float(plant_fg(self.kind, self.parameters(), _as_state(x, self.order), 0, 1, float(m))[1])

    def derivative(self, x, u: float, payload: float | None = None, torque: float = 0.0) -> np.ndarray:
        """State derivative ``dx/dt``, shape (n,), for input ``u`` (not saturated here)."""
        xs = _as_state(x, self.order)
        m = self.default_payload if payload is None else payload
        dx = np.empty(self.order)
        dx[:-1] = xs[1:]
        dx[-1] = plant_accel(self.kind, self.parameters(), xs, 0, 1, float(u), float(m), float(torque))
        return dx

    def check_payload(self, payload: float) -> None:
        """Raise for a negative or NaN payload; warn once outside the plant's design range.

        0 kg (an empty gripper) is allowed unless the plant's model divides by the payload (:class:`DelftArm`).
        """
        v.nonnegative("payload", payload, "kg")
        if self.payload_range is not None:
            lo, hi = self.payload_range
            where = "the paper's range" if isinstance(self, DelftArm) else f"{type(self).__name__}'s design range"
            if not lo <= payload <= hi:
                v.warn_once(
                    f"payload-range-{type(self).__name__}",
                    f"payload={payload} kg is outside {where} [{lo}, {hi}] kg; the model still holds",
                )


def _check_input_range(lo: float, hi: float) -> None:
    if not (lo < hi) or math.isnan(lo) or math.isnan(hi):
        raise ValueError(f"input_min={lo!r}, input_max={hi!r} are not allowed; allowed: input_min < input_max")


@dataclass(frozen=True)
class DelftArm(_PlantBase):
    """Macro-actuator joint of the Delft arm, eq. (2) of Beyhan et al. (2011).

    ``x1' = x2``, ``x2' = (g/L) sin x1 - (K r / (L^2 m(t))) sin x1 u``.

    ===========  =====================  ========  ==========================
    symbol       meaning                unit      bounds
    ===========  =====================  ========  ==========================
    x1           joint angle phi        rad       run flagged outside (0, pi)
    x2           angular velocity       rad/s     -
    u            spring set distance    m         [input_min, input_max]
    m            payload (scheduled)    kg        paper range [0.35, 2]
    ===========  =====================  ========  ==========================

    The input gain is negative and vanishes at x1 = 0 and pi (no authority there).

    Parameters
    ----------
    spring_constant : float
        K, N/m.
    link_length : float
        L, m.
    spring_arm : float
        r, m.
    gravity : float
        g, m/s^2.
    input_min, input_max : float
        Actuator limits on u, m (the paper's [2, 20] cm).
    """

    spring_constant: float = 568.0
    link_length: float = 0.4
    spring_arm: float = 0.075
    gravity: float = 9.81
    input_min: float = 0.02
    input_max: float = 0.20
    kind: int = field(default=ARM, init=False, repr=False)
    order: int = field(default=2, init=False, repr=False)
    default_payload: float = field(default=0.35, init=False, repr=False)
    payload_range: tuple[float, float] | None = field(default=(0.35, 2.0), init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("spring_constant", "link_length", "spring_arm", "gravity"):
            v.positive(name, getattr(self, name))
        _check_input_range(self.input_min, self.input_max)

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[K, L, r, g]``."""
        return np.array([self.spring_constant, self.link_length, self.spring_arm, self.gravity])

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The arm has fallen when x1 leaves (0, pi) rad, where the input gain vanishes."""
        return np.array([0.0, -np.inf]), np.array([np.pi, np.inf])

    def check_payload(self, payload: float) -> None:
        """Raise for a payload that is not > 0 kg: the input gain ``-K r sin(x1) / (L^2 m)`` divides by it."""
        if float(payload) == 0.0:
            raise ValueError(
                f"payload={payload!r} is not allowed for {type(self).__name__}: its input gain "
                "-K r sin(x1) / (L^2 m) divides by the payload; allowed: a finite number > 0 kg"
            )
        v.positive("payload", payload, "kg")
        super().check_payload(payload)

    def holding_input(self, payload: float) -> float:
        """Input that holds the payload at any angle, ``u_hold = m g L / (K r)``, m."""
        self.check_payload(payload)
        return payload * self.gravity * self.link_length / (self.spring_constant * self.spring_arm)

    def max_holdable_payload(self) -> float:
        """Largest payload the actuator limit can hold, ``u_max K r / (g L)``, kg."""
        return self.input_max * self.spring_constant * self.spring_arm / (self.gravity * self.link_length)


@dataclass(frozen=True)
class DelftArmFull(DelftArm):
    """The full joint, eq. (1): ``m L^2 phi'' + (K u r - m g L) sin(phi) = tau``.

    Same states, input u (m) and payload as :class:`DelftArm`, plus the torque ``tau`` (N m) on the link: a
    scheduled signal (``simulate(..., torque=...)``, zero by default) plus the micro-actuator's torque, the plant's
    second input, which a two-input law (:class:`payloadctl.controllers.Dual`) commands and the loop limits to
    ``[-torque_limit, torque_limit]``. With ``tau = 0`` it is :class:`DelftArm`.

    Parameters
    ----------
    spring_constant : float
        K, N/m.
    link_length : float
        L, m.
    spring_arm : float
        r, m.
    gravity : float
        g, m/s^2.
    input_min, input_max : float
        Actuator limits on u, m (the paper's [2, 20] cm).
    torque_limit : float
        The micro-actuator's peak torque, N m, >= 0 (inf: unlimited). The paper gives no micro-actuator data: the
        default :data:`MICRO_TORQUE_LIMIT` is an assumption.
    """

    torque_limit: float = MICRO_TORQUE_LIMIT
    kind: int = field(default=ARM_FULL, init=False, repr=False)
    inputs: int = field(default=2, init=False, repr=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        t = self.torque_limit
        if isinstance(t, bool) or not isinstance(t, int | float) or math.isnan(t) or t < 0:
            raise ValueError(f"torque_limit={t!r} is not allowed; allowed: a number >= 0 (N m) or inf")

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[K, L, r, g, torque_limit]`` (the limit at row :data:`TORQUE_LIMIT`)."""
        return np.array([self.spring_constant, self.link_length, self.spring_arm, self.gravity, self.torque_limit])


@dataclass(frozen=True)
class DCServo(_PlantBase):
    """DC servo of the real-time experiment, eq. (28) and Table II of Beyhan et al. (2011).

    ``x2' = -((K^2 + b R)/(R J)) x2 - (m_L g L / J) sin x1 + (K/(R J)) u``.

    ===========  =====================  ========  ==========================
    symbol       meaning                unit      bounds
    ===========  =====================  ========  ==========================
    x1           payload angle          rad       -
    x2           angular velocity       rad/s     -
    u            armature voltage       V         [input_min, input_max]
    m_L          payload (scheduled)    kg        default 0.03
    ===========  =====================  ========  ==========================

    Parameters
    ----------
    torque_constant : float
        K, N m/A.
    damping : float
        b, kg m^2/s (the paper prints kg/s).
    resistance : float
        R, ohm.
    inertia : float
        J, rotor inertia, kg m^2.
    payload_distance : float
        L, m.
    gravity : float
        g, m/s^2.
    include_payload_inertia : bool
        Use ``J + m_L L^2`` in place of J (the mismatch eq. 28 leaves out).
    input_min, input_max : float
        Amplifier limits, V (assumed +-10 V; the paper gives none).
    """

    torque_constant: float = 0.0536
    damping: float = 3e-6
    resistance: float = 9.5
    inertia: float = 1.91e-4
    payload_distance: float = 0.042
    gravity: float = 9.81
    include_payload_inertia: bool = False
    input_min: float = -10.0
    input_max: float = 10.0
    kind: int = field(default=SERVO, init=False, repr=False)
    order: int = field(default=2, init=False, repr=False)
    default_payload: float = field(default=0.03, init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("torque_constant", "resistance", "inertia", "payload_distance", "gravity"):
            v.positive(name, getattr(self, name))
        v.nonnegative("damping", self.damping)
        _check_input_range(self.input_min, self.input_max)

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[K, b, R, J, L, g, include_payload_inertia]``."""
        return np.array(
            [
                self.torque_constant,
                self.damping,
                self.resistance,
                self.inertia,
                self.payload_distance,
                self.gravity,
                1.0 if self.include_payload_inertia else 0.0,
            ]
        )


@dataclass(frozen=True)
class InputAffinePlant(_PlantBase):
    """Any n-th order single-input plant in controllable form, eq. (3): ``x^(n) = f(x, m) + g(x, m) u``.

    ``f`` and ``g`` are user functions of the state ``x`` (float array, shape (n,)) and the scheduled
    payload ``m`` (float), returning floats; they are compiled with numba (they must be numba-compilable).
    A run with such a plant compiles its integration once per pair of functions ``f``, ``g`` and its loop once per
    pair and control law, cached on disk under a fingerprint of the functions (their code, the globals and
    closures they read, their callees), so another process with the same functions loads them. A plant whose
    functions read a value the fingerprint cannot hash exactly (a list, a module of one's own, ...) is compiled in
    each process instead.

    Parameters
    ----------
    order : int
        n >= 1.
    f_function, g_function : callable
        ``f(x, m) -> float`` and ``g(x, m) -> float``, units of ``x^(n)`` and of ``x^(n)`` per input unit.
    input_min, input_max : float
        Actuator limits (input units; default unbounded).
    lower, upper : tuple of float or None
        Open box of admissible states; a run leaving it is flagged as diverged.
    default_payload : float
        Payload used when none is scheduled, kg (>= 0); also the nominal payload of the laws' defaults for this
        plant (:func:`payloadctl.lawspec.plant_point`).
    payload_range : (float, float) or None
        The payloads the plant is designed for, kg (0 <= low <= high); a run outside it warns once. The laws'
        defaults that need a payload range (the payload estimator's bounds) take it from here.
    nominal_state : tuple of float or None
        The state at which the laws' defaults take their nominal model and the sign of g (default zeros, the
        usual initial state), state units.
    input_unit : str
        The input's unit, in reports (``A`` for a current amplifier; empty: ``u``).
    """

    order: int = 2
    f_function: Any = None
    g_function: Any = None
    input_min: float = -np.inf
    input_max: float = np.inf
    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    default_payload: float = 1.0
    payload_range: tuple[float, float] | None = None
    nominal_state: tuple[float, ...] | None = None
    input_unit: str = ""
    kind: int = field(default=GENERIC, init=False, repr=False)

    def __post_init__(self) -> None:
        v.positive_int("order", self.order)
        if not callable(self.f_function) or not callable(self.g_function):
            raise ValueError("f_function and g_function must be callables f(x, m) -> float and g(x, m) -> float")
        _check_input_range(self.input_min, self.input_max)
        for name in ("lower", "upper", "nominal_state"):
            b = getattr(self, name)
            if b is not None and len(b) != self.order:
                raise ValueError(f"{name}={b!r} has {len(b)} entries; allowed: {self.order} (the order)")
        v.nonnegative("default_payload", self.default_payload, "kg")
        if self.payload_range is not None:
            lo, hi = (float(x) for x in self.payload_range)
            if not (0.0 <= lo <= hi and math.isfinite(hi)):
                raise ValueError(
                    f"payload_range={self.payload_range!r} is not allowed; allowed: (low, high), 0 <= low <= high (kg)"
                )
            object.__setattr__(self, "payload_range", (lo, hi))

    def parameters(self) -> np.ndarray:
        """Generic plants keep their parameters inside ``f`` and ``g``: an empty-but-one vector."""
        return np.zeros(1)

    def state_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.full(self.order, -np.inf) if self.lower is None else np.asarray(self.lower, float)
        hi = np.full(self.order, np.inf) if self.upper is None else np.asarray(self.upper, float)
        return lo, hi

    def f(self, x, payload: float | None = None) -> float:
        m = self.default_payload if payload is None else payload
        return float(self.f_function(_as_state(x, self.order), float(m)))

    def g(self, x, payload: float | None = None) -> float:
        m = self.default_payload if payload is None else payload
        return float(self.g_function(_as_state(x, self.order), float(m)))

    def derivative(self, x, u: float, payload: float | None = None, torque: float = 0.0) -> np.ndarray:
        xs = _as_state(x, self.order)
        dx = np.empty(self.order)
        dx[:-1] = xs[1:]
        dx[-1] = self.f(xs, payload) + self.g(xs, payload) * float(u)
        return dx


Plant = DelftArm | DCServo | InputAffinePlant
