"""The sliding surface and nominal model shared by the sliding-mode laws (smc, st_smc, adaptive_smc).

Each of these laws ends its parameter vector with one block, at an offset ``base`` of its own (the law's head):
``[model flag, f0, g0, m0, c_0, ..., c_(n-1)]`` (rows ``base + USE_MODEL`` ...). The flag is 1 when f0 and g0
come from the loop's model rows (the nominal plant's f and g at the measured state and ``m0``), 0 for the
constants; ``c_i`` are the surface coefficients of ``sigma = (d/dt + lambda)^(n-1) e``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ._base import ControllerBase
from ._law_tools import check_model_payload, check_model_plant, nonzero, surface_coefficients

USE_MODEL, F0, G0, M0, SURFACE = range(5)
"""Rows of the block relative to its offset; the surface coefficients start at ``SURFACE``."""


class SurfaceLaw(ControllerBase):
    """Mixin of the sliding-mode laws: the surface, nominal model and parameter block from their common fields.

    The law's frozen dataclass has the fields ``order``, ``surface_slope`` (1/s), ``nominal_drift``,
    ``nominal_gain``, ``nominal_plant`` and ``nominal_payload`` (kg).
    """

    surface_slope: float
    nominal_drift: float
    nominal_gain: float
    nominal_plant: Any
    nominal_payload: float

    def check_surface_and_model(self) -> None:
        """Raise ValueError naming the field: order, surface slope (1/s), nominal drift, gain, plant, payload (kg)."""
        v.positive_int("order", self.order)
        v.positive("surface_slope", self.surface_slope, "1/s")
        v.finite("nominal_drift", self.nominal_drift)
        nonzero("nominal_gain", self.nominal_gain)
        if self.nominal_plant is not None:
            check_model_plant("nominal_plant", self.nominal_plant, self.order)
        check_model_payload("nominal_payload", self.nominal_payload, self.nominal_plant)

    def surface(self) -> np.ndarray:
        """Coefficients ``c_i = C(n-1, i) lambda^(n-1-i)`` of ``sigma = sum_i c_i e^(i)``, shape (n,)."""
        return surface_coefficients(self.order, self.surface_slope)

    def model_plant(self):
        """The nominal plant whose f, g at ``nominal_payload`` replace f0, g0 (None: the constants)."""
        return self.nominal_plant

    def nominal_block(self) -> np.ndarray:
        """The block ``[flag, f0, g0, m0, c_0, ..., c_(n-1)]``; flag 1 with a nominal plant."""
        head = [0.0 if self.nominal_plant is None else 1.0, self.nominal_drift, self.nominal_gain, self.nominal_payload]
        return np.concatenate([head, self.surface()])


@jit_inline
def sliding_terms(cp, xm, ref, model, base, l, L, n):
    """``(sigma, lam_de, f0, g0)`` of lane ``l`` for ``e = y_r - x``: ``sigma = sum_i c_i e^(i)`` (eq. 18),
    ``lam_de = sum_(i>=1) c_(i-1) e^(i)`` and the nominal model, so ``u_eq = (y_r^(n) - f0 + lam_de) / g0``
    (eq. 22). Each law adds the three terms in its own order (the order rounds differently, and the laws
    that switch on sigma amplify a last-bit difference)."""
    sigma = 0.0
    lam_de = 0.0
    for i in range(n):
        e_i = ref[i * L + l] - xm[i * L + l]
        sigma += cp[(base + SURFACE + i) * L + l] * e_i
        if i >= 1:
            lam_de += cp[(base + SURFACE + i - 1) * L + l] * e_i
    use = cp[(base + USE_MODEL) * L + l]
    f0 = use * model[l] + (1.0 - use) * cp[(base + F0) * L + l]  # a select by arithmetic: the model rows are finite
    g0 = use * model[L + l] + (1.0 - use) * cp[(base + G0) * L + l]
    return sigma, lam_de, f0, g0


@jit_inline
def block_payload(cp, base, l, L):
    """The nominal payload m0 of the block, kg (the payload at which the loop evaluates the model)."""
    return cp[(base + M0) * L + l]
