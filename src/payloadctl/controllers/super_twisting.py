"""Super-twisting sliding-mode control: a continuous input that drives sigma and sigma' to zero in finite time.

Parameter layout ``cp``: order, k1, k2, integral limit, then the nominal block of ``_sliding_surface`` (model
flag, f0, g0, nominal payload in kg, the surface coefficients ``c_0 .. c_(n-1)``). Controller state ``cs``: the integral
term z (units of x^(n)). ``work`` row 0: sigma of this sample.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import LawSpec, Range, paper_plants
from ._law_tools import sgn
from ._sliding_surface import SurfaceLaw, block_payload, sliding_terms

SCRATCH_ROWS = (0.0,)

N, K1, K2, Z_MAX, HEAD = range(5)


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """``u = (y_r^(n) + sum_i c_(i-1) e^(i) - f0 + k1 |sigma|^(1/2) sgn(sigma) + z) / g0``."""
    for l in range(L):
        sigma, lam_de, f0, g0 = sliding_terms(cp, xm, ref, model, HEAD, l, L, n)
        w = cp[K1 * L + l] * math.sqrt(abs(sigma)) * sgn(sigma) + cs[l]
        work[l] = sigma
        u_out[l] = (ref[n * L + l] + lam_de - f0 + w) / g0


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """``z' = k2 sgn(sigma)`` by forward Euler, ``|z| <= integral_limit``."""
    for l in range(L):
        z_max = cp[Z_MAX * L + l]
        z = cs[l] + dt * cp[K2 * L + l] * sgn(work[l])
        cs[l] = min(max(z, -z_max), z_max)


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The nominal payload of the model, kg (used only with a model plant)."""
    return block_payload(cp, HEAD, l, L)


@dataclass(frozen=True)
class SuperTwisting(SurfaceLaw):
    """Super-twisting sliding mode on ``sigma = (d/dt + lambda)^(n-1) e``, ``e = y_r - x`` (as the paper's eq. 18).

    ``u = (y_r^(n) + sum_(i>=1) c_(i-1) e^(i) - f0 + k1 |sigma|^(1/2) sgn(sigma) + z) / g0`` and
    ``z' = k2 sgn(sigma)``: with ``sigma' = -(g / g0) w + rho`` for ``w = k1 |sigma|^(1/2) sgn sigma + z`` the
    super-twisting algorithm (Levant) brings sigma and sigma' to zero in finite time when the perturbation's
    derivative is bounded and k1, k2 are large enough. The input is continuous (no boundary layer); the
    discontinuity is integrated into z. With a ``nominal_plant``, f0 and g0 are its f and g at the measured state and
    ``nominal_payload``, else the constants ``nominal_drift`` and ``nominal_gain``; dividing by g0 handles the sign
    of the plant's input gain. z is bounded by ``integral_limit`` (an anti-windup while the actuator saturates).
    See :meth:`from_perturbation_bound` for gains from a bound on the perturbation's derivative.

    Parameters
    ----------
    order : int
        Plant order n >= 1.
    surface_slope : float
        lambda, 1/s, > 0.
    k1 : float
        Gain of the square-root term, > 0, units of x^(n) per (sigma unit)^(1/2) (rad^(1/2) s^(-3/2) for the arm).
    k2 : float
        Gain of the integral term, > 0, units of x^(n) per s (rad/s^3 for the arm).
    nominal_drift, nominal_gain : float
        Constant f0 (units of x^(n)) and g0 != 0 (units of x^(n) per input unit) without a nominal plant.
    nominal_plant : plant or None
        Model plant of order n whose f and g the loop evaluates at ``nominal_payload``.
    nominal_payload : float
        kg, > 0.
    integral_limit : float
        Bound on |z|, units of x^(n), > 0 (inf: none).

    References
    ----------
    A. Levant, "Higher-order sliding modes, differentiation and output-feedback control", Int. J. Control 76(9-10),
    2003, pp. 924-941 (and "Sliding order and sliding accuracy in sliding mode control", Int. J. Control 58, 1993);
    J. A. Moreno and M. Osorio, "Strict Lyapunov functions for the super-twisting algorithm", IEEE Trans. Automatic
    Control 57(4), 2012, pp. 1035-1040 (finite-time convergence and the admissible gains).
    """

    order: int = 2
    surface_slope: float = 10.0
    k1: float = 20.0
    k2: float = 300.0
    nominal_drift: float = 24.52
    nominal_gain: float = -226.59
    nominal_plant: Any = None
    nominal_payload: float = 1.175
    integral_limit: float = math.inf

    def __post_init__(self) -> None:
        self.check_surface_and_model()
        v.positive("k1", self.k1)
        v.positive("k2", self.k2)
        if not self.integral_limit > 0:  # inf allowed
            raise ValueError(f"integral_limit={self.integral_limit!r} is not allowed; allowed: a number > 0 or inf")

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    @classmethod
    def from_perturbation_bound(cls, bound: float, **kwargs) -> SuperTwisting:
        """Gains ``k1 = 1.5 sqrt(C)``, ``k2 = 1.1 C`` for ``|rho'| <= C`` (units of x^(n) per s): Levant's choice.

        Check the resulting gains against the sufficient conditions of Moreno and Osorio (2012) for the
        perturbation class at hand; this rule is the usual starting point.
        """
        c = v.positive("bound", bound)
        return cls(k1=1.5 * math.sqrt(c), k2=1.1 * c, **kwargs)

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, k1, k2, z_max, model, f0, g0, m0, c_0, ..., c_(n-1)]``."""
        head = [self.order, self.k1, self.k2, self.integral_limit]
        return np.concatenate([head, self.nominal_block()])

    def work_size(self) -> int:
        """Scratch rows: sigma."""
        return 1

    def init_state(self) -> np.ndarray:
        """``[z(0)] = [0]``."""
        return np.zeros(1)


SPEC = LawSpec(
    name="st_smc",
    cls=SuperTwisting,
    default=paper_plants(
        arm=lambda arm: SuperTwisting(),
        servo=lambda servo: SuperTwisting(surface_slope=15.0, nominal_plant=servo, nominal_payload=0.03),
        other=lambda plant, point: SuperTwisting(
            order=plant.order,
            nominal_drift=point.f0,
            nominal_gain=point.g0,
            nominal_plant=plant,
            nominal_payload=point.payload,
        ),
    ),
    space={
        "k1": Range(0.1, 1e4, log=True),
        "k2": Range(1.0, 1e6, log=True),
        "surface_slope": Range(1.0, 1000.0, log=True),
    },
)
"""Super-twisting sliding mode, ``st_smc``: the class defaults on the arm, surface 15 1/s and the servo model at
30 g on the servo."""
