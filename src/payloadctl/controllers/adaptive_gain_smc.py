"""Sliding-mode control whose switching gain adapts: it grows while |sigma| exceeds a threshold, shrinks inside.

Parameter layout ``cp``: order, adaptation rate, threshold epsilon, k_min, k_max, 1/boundary layer, then the
nominal block of ``_sliding_surface`` (model flag, f0, g0, nominal payload in kg, the surface coefficients
``c_0 .. c_(n-1)``). Controller state ``cs``: the
gain K (input units). ``work`` rows: sigma, the commanded input.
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
from ._law_tools import sat, sgn
from ._sliding_surface import SurfaceLaw, block_payload, sliding_terms

SCRATCH_ROWS = (0.0,)

N, RATE, EPS, K_MIN, K_MAX, INV_PHI, HEAD = range(7)

_SIGN_SLOPE = 1e300  # 1 / boundary_layer for sgn: sat(sigma * 1e300) is sgn(sigma) for every double, 0 at 0


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """``u = (y_r^(n) + sum_i c_(i-1) e^(i) - f0) / g0 + sign(g0) K sat(sigma / phi)`` (the paper's eqs. 22-23)."""
    for l in range(L):
        sigma, lam_de, f0, g0 = sliding_terms(cp, xm, ref, model, HEAD, l, L, n)
        u = (ref[n * L + l] + lam_de - f0) / g0 + math.copysign(cs[l], g0) * sat(sigma * cp[INV_PHI * L + l])
        work[l] = sigma
        work[L + l] = u
        u_out[l] = u


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """``K' = rate |sigma| sgn(|sigma| - epsilon)``, no growth while the actuator saturates, K in [k_min, k_max]."""
    for l in range(L):
        a = abs(work[l])
        dk = cp[RATE * L + l] * a * sgn(a - cp[EPS * L + l])
        saturated = u[l] != work[L + l]
        dk = min(dk, 0.0) if saturated else dk  # a larger gain cannot act through a saturated actuator
        k = cs[l] + dt * dk
        cs[l] = min(max(k, cp[K_MIN * L + l]), cp[K_MAX * L + l])


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The nominal payload of the model, kg (used only with a model plant)."""
    return block_payload(cp, HEAD, l, L)


@dataclass(frozen=True)
class AdaptiveGainSMC(SurfaceLaw):
    """Sliding mode with the adaptive gain of Plestan et al. (2010) on the paper's surface and nominal model.

    ``sigma = (d/dt + lambda)^(n-1) e``, ``e = y_r - x``;
    ``u = (y_r^(n) + sum_(i>=1) c_(i-1) e^(i) - f0) / g0 + sign(g0) K(t) psi(sigma)`` (the paper's eqs. 18-23 with
    K in place of k) and ``K' = rate |sigma| sgn(|sigma| - epsilon)``, clipped to ``[k_min, k_max]``: the gain
    grows while the surface is not reached to within epsilon and decreases inside, so it stays no larger than the
    uncertainty needs (Plestan et al. keep K >= mu > 0 in the same way). While the actuator saturates (applied input
    != commanded) the gain may only decrease: a larger gain cannot act there. ``psi = sat(sigma / boundary_layer)``,
    or sgn for ``boundary_layer = 0``. Discretised at the sample time by forward Euler.

    Parameters
    ----------
    order : int
        Plant order n >= 1.
    surface_slope : float
        lambda, 1/s, > 0.
    adaptation_rate : float
        Kbar, input units per (sigma unit s), > 0 (m s/rad per s for the arm: m/rad).
    threshold : float
        epsilon, units of sigma (rad/s^(n-1)), > 0.
    min_gain, max_gain : float
        k_min >= 0 and k_max >= k_min, input units.
    initial_gain : float
        K(0) in [k_min, k_max], input units.
    boundary_layer : float
        phi of sat(sigma / phi), units of sigma, >= 0 (0: sgn).
    nominal_drift, nominal_gain : float
        Constant f0 (units of x^(n), rad/s^2 for the arm) and g0 != 0 (units of x^(n) per input unit) without a
        nominal plant.
    nominal_plant : plant or None
        Model plant of order n evaluated at ``nominal_payload``.
    nominal_payload : float
        m0, kg, > 0.

    References
    ----------
    F. Plestan, Y. Shtessel, V. Bregeault and A. Poznyak, "New methodologies for adaptive sliding mode control",
    Int. J. Control 83(9), 2010, pp. 1907-1919, eq. (9); Beyhan et al., CDC 2011, eqs. (18)-(27).
    """

    order: int = 2
    surface_slope: float = 10.0
    adaptation_rate: float = 50.0
    threshold: float = 0.02
    min_gain: float = 0.0
    max_gain: float = 10.0
    initial_gain: float = 0.5
    boundary_layer: float = 0.5
    nominal_drift: float = 24.52
    nominal_gain: float = -226.59
    nominal_plant: Any = None
    nominal_payload: float = 1.175

    def __post_init__(self) -> None:
        self.check_surface_and_model()
        v.positive("adaptation_rate", self.adaptation_rate)
        v.positive("threshold", self.threshold)
        v.nonnegative("min_gain", self.min_gain)
        v.nonnegative("max_gain", self.max_gain)
        if self.max_gain < self.min_gain:
            raise ValueError(f"max_gain={self.max_gain!r} is not allowed; allowed: >= min_gain = {self.min_gain}")
        v.finite("initial_gain", self.initial_gain)
        if not self.min_gain <= self.initial_gain <= self.max_gain:
            raise ValueError(
                f"initial_gain={self.initial_gain!r} is not allowed; allowed: in [{self.min_gain}, {self.max_gain}]"
            )
        v.nonnegative("boundary_layer", self.boundary_layer)

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, rate, eps, k_min, k_max, 1/phi, model, f0, g0, m0, c_0, ..., c_(n-1)]``."""
        inv_phi = _SIGN_SLOPE if self.boundary_layer == 0.0 else 1.0 / self.boundary_layer
        head = [self.order, self.adaptation_rate, self.threshold, self.min_gain, self.max_gain, inv_phi]
        return np.concatenate([head, self.nominal_block()])

    def work_size(self) -> int:
        """Scratch rows: sigma, the commanded input."""
        return 2

    def init_state(self) -> np.ndarray:
        """``[K(0)]``."""
        return np.array([float(self.initial_gain)])


SPEC = LawSpec(
    name="adaptive_smc",
    cls=AdaptiveGainSMC,
    default=paper_plants(
        arm=lambda arm: AdaptiveGainSMC(),
        servo=lambda servo: AdaptiveGainSMC(surface_slope=15.0, nominal_plant=servo, nominal_payload=0.03),
        other=lambda plant, point: AdaptiveGainSMC(
            order=plant.order,
            nominal_drift=point.f0,
            nominal_gain=point.g0,
            nominal_plant=plant,
            nominal_payload=point.payload,
            max_gain=2.0 * point.input_scale(plant),
            initial_gain=0.1 * point.input_scale(plant),
            boundary_layer=0.5,
        ),  # fmt: skip
    ),
    space={
        "adaptation_rate": Range(0.1, 1e4, log=True),
        "threshold": Range(1e-4, 1.0, log=True),
        "boundary_layer": Range(1e-3, 10.0, log=True),
        "surface_slope": Range(1.0, 1000.0, log=True),
    },
)
"""Adaptive-gain sliding mode, ``adaptive_smc``: the class defaults on the arm, surface 15 1/s and the servo model
at 30 g on the servo."""
