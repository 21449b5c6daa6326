"""Sliding-mode control, Section IV of Beyhan et al. (2011), and the design rules of Section V."""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import ArmUse, LawSpec, Range, paper_plants
from ..plants import DCServo, DelftArm
from ._sliding_surface import SurfaceLaw, block_payload, sliding_terms

# switching functions psi (the values of :class:`Switching`)
SIGN = 0
SATURATION = 1
TANH = 2

# parameter layout of parameters(): a head, then the nominal block of ``_sliding_surface`` (flag, f0, g0, m0,
# c_0 .. c_(n-1)) from row SMC_HEAD
SMC_N, SMC_LAM, SMC_K, SMC_PHI, SMC_SWITCH, SMC_HEAD = range(6)
SCRATCH_ROWS = (0.0,)
"""Rows of lane values in the loop's ``sums`` scratch (the law uses none; the loop allocates at least one)."""


class Switching(IntEnum):
    """Switching function psi of the sliding-mode law."""

    SIGN = SIGN  #: sgn, eq. (24), sgn(0) = +1
    SATURATION = SATURATION  #: sat, eq. (27), linear inside the boundary layer
    TANH = TANH  #: tanh(sigma / boundary_layer)


@dataclass(frozen=True)
class SlidingMode(SurfaceLaw):
    """Sliding-mode controller with surface ``sigma = (d/dt + lambda)^(n-1) e``, ``e = x_d - x`` (eq. 18).

    ``u = u_eq + sign(g0) k psi(sigma / boundary_layer)`` with
    ``u_eq = (-f0 + x_d^(n) + sum_i c_i e^(i+1)) / g0`` (eqs. 22-23); for ``g0 < 0`` this is the paper's
    ``u_eq - k sgn(sigma)``. The gain ``k`` is in plant input units (m for the arm, V for the servo).

    Parameters
    ----------
    order : int
        Plant order n >= 1.
    surface_slope : float
        lambda of eq. (18), 1/s, > 0.
    gain : float
        k, input units, >= 0.
    boundary_layer : float
        Width of the linear zone of sat/tanh, units of sigma (rad/s^(n-1) for the arm), > 0.
    switching : Switching
        ``Switching.SIGN``, ``SATURATION`` or ``TANH``.
    nominal_drift, nominal_gain : float
        Constant f0 and g0 (g0 != 0), used when ``nominal_plant`` is None.
    nominal_plant : plant or None
        If given, ``f0(x), g0(x)`` are this plant's ``f`` and ``g`` at ``nominal_payload``.
    nominal_payload : float
        Payload of the nominal model, kg.

    References
    ----------
    Beyhan et al., CDC 2011, eqs. (18)-(27); Slotine and Li, "Applied Nonlinear Control", ch. 7.
    """

    order: int = 2
    surface_slope: float = 10.0
    gain: float = 10.0
    boundary_layer: float = 10.0
    switching: Switching = Switching.SATURATION
    nominal_drift: float = 24.52
    nominal_gain: float = -226.59
    nominal_plant: Any = None
    nominal_payload: float = 1.175

    def __post_init__(self) -> None:
        self.check_surface_and_model()
        v.nonnegative("gain", self.gain)
        v.positive("boundary_layer", self.boundary_layer)
        if not isinstance(self.switching, Switching):
            try:
                object.__setattr__(self, "switching", Switching(self.switching))
            except ValueError:
                raise ValueError(
                    f"switching={self.switching!r} is not allowed; allowed: {', '.join(s.name for s in Switching)}"
                ) from None

    @property
    def kernels(self):
        """The module holding this law's loop kernels (``command``, ``update``, ``model_payload``)."""
        return sys.modules[__name__]

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, lambda, k, phi, psi, model, f0, g0, m0, c_0, ..., c_(n-1)]``."""
        head = [self.order, self.surface_slope, self.gain, self.boundary_layer, float(int(self.switching))]
        return np.concatenate([head, self.nominal_block()])

    def work_size(self) -> int:
        return 1

    def init_state(self) -> np.ndarray:
        """Sliding mode is static: an empty state."""
        return np.zeros(0)


def _truncate(x: float, decimals: int | None) -> float:
    if decimals is None:
        return x
    s = 10.0**decimals
    return math.trunc(x * s + math.copysign(1e-9, x)) / s


@dataclass(frozen=True)
class SlidingModeDesign:
    """Result of :func:`design_sliding_mode`: nominal model, ranges and the gain bound (25).

    Parameters
    ----------
    f0, f_min, f_max, F : float
        Nominal drift, its range over the design region and F = f_max - f_min, units of x^(n).
    g0, g_abs_min, g_abs_max : float
        Nominal input gain and the range of |g|, units of x^(n) per input unit.
    beta : float
        sqrt(g_abs_max / g_abs_min), dimensionless.
    u_eq : float
        |f0 / g0|, input units.
    input_limit : float
        The largest input magnitude the plant's actuator allows, ``max(|input_min|, |input_max|)`` (input units).
    """

    f0: float
    g0: float
    f_min: float
    f_max: float
    g_abs_min: float
    g_abs_max: float
    F: float
    beta: float
    u_eq: float
    input_limit: float = math.inf

    @property
    def gain_bound_intercept(self) -> float:
        """``beta F + (beta - 1) |u_eq|``: the bound (25) at eta = 0 (mixes the paper's units as (25) does)."""
        return self.beta * self.F + (self.beta - 1.0) * self.u_eq

    @property
    def gain_bound_slope(self) -> float:
        """``beta``: the coefficient of eta in (25)."""
        return self.beta

    def gain_bound(self, eta: float) -> float:
        """Lower bound (25) on k as the paper prints it: ``beta (F + eta) + (beta - 1) |u_eq|``; it adds an
        acceleration to an input (docs/paper.rst), so it is in no one unit."""
        return self.gain_bound_intercept + self.gain_bound_slope * eta

    @property
    def exceeds_input_limit(self) -> bool:
        """Whether the unit-consistent bound at eta = 0 exceeds ``input_limit``: no admissible switching gain keeps
        the sliding condition over the design's ranges (the Delft arm's is 0.206 m against its 0.2 m)."""
        return self.consistent_gain_bound(0.0) > self.input_limit

    def consistent_gain_bound(self, eta: float = 0.0) -> float:
        """The bound (25) in input units: ``(beta (F + eta) + (beta - 1) |f0|) / |g0|``.

        With ``u = u_eq - k psi`` the switching term acts as the acceleration ``k |g0|``; the sliding condition of
        (25), written in accelerations (``F + eta``, ``|f0|``) and divided by ``|g0|``, bounds k in the input's own
        unit (m for the arm, V for the servo, A for a current-driven motor) at rest (no reference acceleration).

        Parameters
        ----------
        eta : float
            The reaching rate of (25), units of x^(n).

        Returns
        -------
        float
            k, input units.
        """
        return (self.beta * (self.F + eta) + (self.beta - 1.0) * abs(self.f0)) / abs(self.g0)

    def controller(self, gain: float, **kwargs) -> SlidingMode:
        """A :class:`SlidingMode` with this design's constant f0, g0 and the given gain."""
        return SlidingMode(gain=gain, nominal_drift=self.f0, nominal_gain=self.g0, **kwargs)


def design_sliding_mode(
    plant,
    payload_range=None,
    angle_range=None,
    velocity_range=(0.0, 0.0),
    nominal_angle=None,
    nominal_payload=None,
    decimals: int | None = None,
    grid: int = 2001,
) -> SlidingModeDesign:
    """Nominal model and bound (25) of Section V from a plant and its payload and angle ranges.

    Parameters
    ----------
    plant : DelftArm, DCServo or InputAffinePlant (order 2)
    payload_range : (float, float) or None
        Payload interval, kg (0 <= low <= high). None: the paper's (0.35, 2) kg for the paper's plants; required
        for any other plant.
    angle_range : (float, float) or None
        x1 interval, rad. The paper's numbers hold for [pi/3, 2pi/3] (not the stated [pi/6, 5pi/6]), the default
        for the paper's plants; required for any other plant.
    velocity_range : (float, float)
        x2 interval, rad/s (matters for the servo's friction).
    nominal_angle : float or None
        x1 of the nominal model, rad: pi/2 for the paper's plants, the middle of ``angle_range`` for others.
    nominal_payload : float or None
        m0, kg; the midpoint of ``payload_range`` by default (the paper's 1.175 kg).
    decimals : int or None
        Truncate f and g values to this many decimals, as the paper does (2 reproduces its numbers).
    grid : int
        Grid points per range.

    Returns
    -------
    SlidingModeDesign
        f0, g0, the ranges, F, beta, u_eq, the bound (25) as printed (``gain_bound``, the paper's numbers with
        ``decimals=2``) and in input units (``consistent_gain_bound``).

    Warns
    -----
    UserWarning
        For a plant other than the paper's, when the unit-consistent bound exceeds the plant's input limit
        (``exceeds_input_limit``): no admissible switching gain satisfies the sliding condition over these ranges.
        The paper's arm is at that edge (0.206 m against 0.2 m; docs/paper.rst) and is not warned about.
    """
    paper = isinstance(plant, DelftArm | DCServo)
    if not paper and (payload_range is None or angle_range is None):
        missing = "payload_range" if payload_range is None else "angle_range"
        raise ValueError(
            f"{missing}=None is not allowed for {type(plant).__name__}; allowed: the plant's own ranges, "
            "payload_range=(low, high) kg and angle_range=(low, high) rad (the paper's are the Delft arm's)"
        )
    payload_range = (0.35, 2.0) if payload_range is None else payload_range
    angle_range = (math.pi / 3, 2 * math.pi / 3) if angle_range is None else angle_range
    if nominal_angle is None:
        nominal_angle = math.pi / 2 if paper else 0.5 * (float(angle_range[0]) + float(angle_range[1]))
    lo_m, hi_m = (float(payload_range[0]), float(payload_range[1]))
    if not (0 <= lo_m <= hi_m):
        raise ValueError(f"payload_range={payload_range!r} is not allowed; allowed: 0 <= low <= high (kg)")
    if not angle_range[0] <= angle_range[1]:
        raise ValueError(f"angle_range={angle_range!r} is not allowed; allowed: low <= high (rad)")
    m0 = 0.5 * (lo_m + hi_m) if nominal_payload is None else float(nominal_payload)
    x_nom = np.array([nominal_angle, 0.0])
    f0 = _truncate(plant.f(x_nom, m0), decimals)
    g0 = _truncate(plant.g(x_nom, m0), decimals)
    fs, gs = [], []
    for a in np.linspace(angle_range[0], angle_range[1], grid):
        for w in np.unique(np.linspace(velocity_range[0], velocity_range[1], 3)):
            for m in np.linspace(lo_m, hi_m, 5):
                x = np.array([a, w])
                fs.append(plant.f(x, m))
                gs.append(abs(plant.g(x, m)))
    f_min, f_max = _truncate(min(fs), decimals), _truncate(max(fs), decimals)
    g_min, g_max = _truncate(min(gs), decimals), _truncate(max(gs), decimals)
    if g_min <= 0:
        raise ValueError(
            f"angle_range={angle_range!r} includes a state where g(x) = 0; allowed: a range "
            "with control authority everywhere"
        )
    F = f_max - f_min
    beta = _truncate(math.sqrt(g_max / g_min), decimals)
    limit = max(abs(float(plant.input_min)), abs(float(plant.input_max)))
    design = SlidingModeDesign(
        f0=f0, g0=g0, f_min=f_min, f_max=f_max, g_abs_min=g_min, g_abs_max=g_max, F=F, beta=beta, u_eq=abs(f0 / g0),
        input_limit=limit,
    )  # fmt: skip
    if not paper and design.exceeds_input_limit:  # the paper's arm sits at its edge: docs/paper.rst
        warnings.warn(
            f"the sliding-mode gain bound {design.consistent_gain_bound(0.0):.4g} (input units, eta = 0) exceeds the "
            f"input limit {limit:.4g}: no admissible gain keeps sliding over payload_range={payload_range!r}, "
            f"angle_range={angle_range!r}",
            UserWarning,
            stacklevel=2,
        )
    return design


# ------------------------------------------------------------------------------------------- loop kernels
@jit_inline
def switching(code, s):
    """Switching function psi: sgn (eq. 24, sgn(0) = +1), sat (eq. 27) or tanh."""
    if code == SIGN:
        return 1.0 if s >= 0.0 else -1.0
    if code == SATURATION:
        return min(max(s, -1.0), 1.0)
    return math.tanh(s)


@jit_inline
def _sliding_mode(cp, xm, ref, model, l, L, n):
    """Sliding-mode input of lane ``l``; sigma = (d/dt + lambda)^(n-1) e (eq. 18), c_i = C(n-1, i) lambda^(n-1-i)."""
    k, boundary, code = cp[SMC_K * L + l], cp[SMC_PHI * L + l], int(cp[SMC_SWITCH * L + l])
    sigma, lam_de, f0, g0 = sliding_terms(cp, xm, ref, model, SMC_HEAD, l, L, n)
    u_eq = (-f0 + ref[n * L + l] + lam_de) / g0  # eq. (22) for e = x_d - x
    psi = switching(code, sigma if code == SIGN else sigma / boundary)
    return u_eq + math.copysign(k, g0) * psi  # eq. (23): the switching term opposes the sign of g0


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """Sliding-mode inputs ``u_out[l]`` of all ``L`` lanes (eqs. 18-27).

    Flat lane arrays as in the loop (entry ``j`` of lane ``l`` at ``[j * L + l]``); ``model`` rows 0 and 1 hold
    the nominal plant's f and g at the measured state and ``nominal_payload`` when the law uses a model.
    """
    for l in range(L):
        u_out[l] = _sliding_mode(cp, xm, ref, model, l, L, n)


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """The sliding-mode law is static: nothing to advance."""
    return


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """Payload at which the nominal model is evaluated: ``nominal_payload``, kg."""
    return block_payload(cp, SMC_HEAD, l, L)


def _arm_joint_laws(inertias, torque_limits, design) -> tuple:
    """The paper's law per joint, model ``ddq = tau / J_i``: gain ``f min(tau_max, 100 J_i w^2)`` N m, a sat
    boundary layer ``design.boundary_layer`` rad/s (``w`` = ``design.bandwidth`` rad/s, ``f`` its gain fraction)."""
    w, f, phi = design.bandwidth, design.gain_fraction, design.boundary_layer
    return tuple(
        SlidingMode(surface_slope=w, gain=min(f * float(lim), 100.0 * f * j * w * w), boundary_layer=phi,
                    nominal_drift=0.0, nominal_gain=1.0 / j, nominal_plant=None)
        for j, lim in zip(inertias, torque_limits, strict=True)
    )  # fmt: skip


def _for_plant(plant, point) -> SlidingMode:
    """A plant of one's own: its own f, g as the nominal model at its nominal payload, surface slope 10 1/s, gain a
    quarter of the input span (:meth:`~payloadctl.lawspec.PlantPoint.input_scale`) and the sat boundary layer
    ``|g0| k Ts`` at Ts = 1 ms (the linear zone's stability needs ``|g| k Ts / phi < 2``)."""
    k = point.input_scale(plant)
    return SlidingMode(order=plant.order, surface_slope=10.0, gain=k, boundary_layer=abs(point.g0) * k * 1e-3,
                       switching=Switching.SATURATION, nominal_drift=point.f0, nominal_gain=point.g0,
                       nominal_plant=plant, nominal_payload=point.payload)  # fmt: skip


SPEC = LawSpec(
    name="smc",
    cls=SlidingMode,
    default=paper_plants(
        arm=lambda arm: SlidingMode(
            surface_slope=10.0,
            gain=10.0,
            boundary_layer=10.0,
            switching=Switching.SATURATION,
            nominal_drift=24.52,
            nominal_gain=-226.59,
        ),
        servo=lambda servo: SlidingMode(
            surface_slope=15.0,
            gain=10.0,
            boundary_layer=1.0,
            switching=Switching.SATURATION,
            nominal_plant=servo,
            nominal_payload=0.03,
        ),
        other=_for_plant,
    ),  # fmt: skip
    space={
        "gain": Range(1e-3, 100.0, log=True),
        "boundary_layer": Range(1e-2, 100.0, log=True),
        "surface_slope": Range(1.0, 1000.0, log=True),
    },
    arm=ArmUse(
        _arm_joint_laws,
        space={
            "bandwidth": Range(2.0, 60.0, log=True),
            "boundary_layer": Range(0.05, 20.0, log=True),
            "gain_fraction": Range(0.05, 1.0, log=True),
        },
    ),
)
"""The paper's sliding-mode law (Section IV), ``smc``: Section V-A's and V-B's gains, the arms' per-joint SMC."""
