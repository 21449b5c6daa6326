"""The paper's adaptive fuzzy controller plus a robust sliding term ``sign(g) k_r sat(e_s / phi)`` (Wang 1994).

The AFC part runs the kernels of :mod:`payloadctl.controllers.adaptive_fuzzy` (called, not copied); this module
adds the robust term after them. Parameter layout ``cp``: the AFC's vector, then ``k_r`` and ``1/phi``
(rows ``AFC_HEAD + 2 n + 2 R`` and the next). State, work and sums: the AFC's (``work`` row 0 is e_s).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .. import _validate as v
from .._jit import jit_inline, row_count
from ..lawspec import LawSpec, Range, paper_plants
from . import adaptive_fuzzy as afc
from ._law_tools import fuzzy_for_plant, sat
from .adaptive_fuzzy import AdaptiveFuzzy

SCRATCH_ROWS = afc.SCRATCH_ROWS
USES_MODEL = False  # never a model plant: the loop drops its model rows (simulation/_loop.py)


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """The AFC's input (eq. 7) plus ``sign(g) k_r sat(e_s / phi)``."""
    afc.command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n)
    R = row_count(cp[afc.AFC_RULES * L])
    kr = afc.AFC_HEAD + 2 * n + 2 * R
    for l in range(L):
        robust = cp[afc.AFC_SIGN * L + l] * cp[kr * L + l] * sat(work[l] * cp[(kr + 1) * L + l])
        u_out[l] += robust


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """The AFC's adaptation (eqs. 13-14) with the applied input, which includes the robust term."""
    afc.update(cp, cs, work, sums, xm, ref, model, u, dt, L, n)


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """No model of the plant: the payload is irrelevant (returns the true one)."""
    return m_true


@dataclass(frozen=True)
class RobustFuzzy(AdaptiveFuzzy):
    """Adaptive fuzzy control (Beyhan et al., Section III) with a robust term on the filtered error e_s.

    ``u = (-f_hat + y_r^(n) + lambda^T e) / g_hat + sign(g) k_r sat(e_s / phi)``, ``e_s = e^T p_n``, ``e = y_r - y``,
    adaptation as the AFC's (eqs. 13-14) with the applied input. The robust term pushes the error towards the
    boundary layer ``|e_s| <= phi`` whatever the approximation error of ``f_hat``, ``g_hat`` (bounded by about
    ``|g| k_r``) while the weights learn; inside it, it is a proportional term on e_s. This is Wang's robust
    compensator (his supervisory control acts only outside a bound; this form acts everywhere, as Slotine and Li's
    adaptive sliding control). ``k_r = 0`` gives the AFC.

    Parameters
    ----------
    feedback : tuple of float
        ``(lambda_1, ..., lambda_n)`` of the error dynamics (eq. 5), 1/s^k; its length is the order n.
    lyapunov_q : tuple of float or array
        Q of eq. (11), diagonal or full; ``p_n`` is the last column of P.
    p_n : tuple of float or None
        Set ``p_n`` directly (overrides ``lyapunov_q``).
    learning_rate_f, learning_rate_g : float
        gamma_f, gamma_g of eqs. (13)-(14), >= 0.
    basis : GaussianBasis
        Fuzzy basis phi(x) of f_hat and g_hat (centres in rad and rad/s).
    gain_sign : int
        Sign of the plant's input gain g(x): -1 for the arm, +1 for the servo.
    gain_bound : float
        Projection bound on ``|w_g,i|``, units of g (rad/s^2 per input unit), > 0.
    initial_f_weights, initial_g_weights : float or tuple
        ``w_f(0)`` (units of f, rad/s^2) and ``w_g(0)`` (units of g): one value for all rules or one per rule.
    leakage : float
        sigma-modification rate, 1/s, >= 0 (0: off).
    robust_gain : float
        k_r, input units, >= 0 (m for the arm, V for the servo).
    robust_boundary_layer : float
        phi, units of e_s (rad for the arm with p_n = [10, 1]: 10 e + e' in rad and rad/s), > 0.

    References
    ----------
    L.-X. Wang, "Adaptive Fuzzy Systems and Control: Design and Stability Analysis", Prentice Hall 1994, ch. 9
    (supervisory control) and "Stable adaptive fuzzy control of nonlinear systems", IEEE Trans. Fuzzy Systems
    1(2), 1993; J.-J. E. Slotine and W. Li, "Applied Nonlinear Control", 1991, ch. 8.4 (adaptive sliding control);
    Beyhan et al., CDC 2011, eqs. (6)-(14).
    """

    robust_gain: float = 0.02
    robust_boundary_layer: float = 0.1

    def __post_init__(self) -> None:
        super().__post_init__()
        v.nonnegative("robust_gain", self.robust_gain)
        v.positive("robust_boundary_layer", self.robust_boundary_layer)

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    def parameters(self) -> np.ndarray:
        """The AFC's parameter vector, then ``[k_r, 1/phi]``."""
        return np.concatenate([super().parameters(), [self.robust_gain, 1.0 / self.robust_boundary_layer]])

    def model_plant(self):
        """No model of the plant."""
        return None


SPEC = LawSpec(
    name="robust_afc",
    cls=RobustFuzzy,
    default=paper_plants(
        arm=lambda arm: RobustFuzzy(),
        servo=lambda servo: RobustFuzzy(
            feedback=(50.0, 15.0),
            learning_rate_f=100.0,
            learning_rate_g=500.0,
            gain_sign=1,
            gain_bound=1.0,
            initial_g_weights=20.0,
            robust_gain=2.0,
            robust_boundary_layer=0.5,
        ),
        other=lambda plant, point: RobustFuzzy(**fuzzy_for_plant("robust_afc", plant, point)),
    ),
    space={
        "learning_rate_f": Range(1.0, 1e7, log=True),
        "learning_rate_g": Range(1.0, 1e8, log=True),
        "robust_gain": Range(1e-4, 100.0, log=True),
        "robust_boundary_layer": Range(1e-3, 10.0, log=True),
    },
)
"""The AFC with a robust term, ``robust_afc``: the class defaults on the arm, the paper's V-B AFC with
``robust_gain = 2`` V on the servo."""
