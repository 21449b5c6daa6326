"""Certainty-equivalence computed torque that estimates the payload mass online (adaptive computed torque).

Parameter layout ``cp``: order, adaptation rate gamma, m_min, m_max (kg), then the error gains ``k_0 .. k_(n-1)``
and ``p_n`` (n entries). Controller state ``cs``: the estimate m_hat (kg). ``sums`` row 0: e_s of this sample
(the loop's scratch on the stack, which no other array can overlap; a few per cent faster than ``work``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import LawSpec, Range, paper_plants
from ..plants import DelftArm
from ._base import ControllerBase
from ._law_tools import check_model_payload, check_model_plant, error_gains, hurwitz_feedback
from .adaptive_fuzzy import lyapunov_p

SCRATCH_ROWS = (0.0,)
MODEL_SENSITIVITY = True
"""The update reads the model's df/dm and dg/dm rows (the loop computes them only for laws that say so)."""

N, GAMMA, M_MIN, M_MAX, HEAD = range(5)


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """``u = (v - f(x, m_hat)) / g(x, m_hat)``, ``v = y_r^(n) + sum_i k_i e^(i)``; e_s = e^T p_n into sums."""
    for l in range(L):
        acc = ref[n * L + l]
        e_s = 0.0
        for i in range(n):
            e_i = ref[i * L + l] - xm[i * L + l]  # e = y_r - x
            acc += cp[(HEAD + i) * L + l] * e_i
            e_s += cp[(HEAD + n + i) * L + l] * e_i
        sums[l] = e_s
        u_out[l] = (acc - model[l]) / model[L + l]


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """``m_hat' = -gamma e_s (df/dm + dg/dm u)`` with the applied u, projected onto [m_min, m_max]."""
    for l in range(L):
        regressor = model[2 * L + l] + model[3 * L + l] * u[l]  # d x^(n) / dm at m_hat
        m = cs[l] - dt * cp[GAMMA * L + l] * sums[l] * regressor
        cs[l] = min(max(m, cp[M_MIN * L + l]), cp[M_MAX * L + l])


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The current estimate m_hat, kg: the loop evaluates the model (and its sensitivities) there."""
    return cs[l]


@dataclass(frozen=True)
class PayloadEstimator(ControllerBase):
    """Computed torque at an online estimate of the payload (certainty equivalence), the alternative of ref. [12].

    ``u = (v - f(x, m_hat)) / g(x, m_hat)``, ``v = y_r^(n) + sum_i k_i e^(i)``, ``e = y_r - x``. Linearised in m at
    the estimate, ``x^(n) = f(x, m_hat) + g(x, m_hat) u + Y (m - m_hat)`` with the regressor
    ``Y = df/dm + dg/dm u`` (the model sensitivities the loop gives, at the applied input u), the error obeys
    ``e' = Lambda_c e - b Y (m - m_hat)``; with ``V = e^T P e / 2 + (m - m_hat)^2 / (2 gamma)`` the gradient law
    ``m_hat' = -gamma e_s Y``, ``e_s = e^T p_n`` (p_n the last column of P, eq. 11 of the paper) gives
    ``V' = -e^T Q e / 2``. The estimate is projected onto ``[min_payload, max_payload]`` (which keeps g away from
    zero) and converges to m under persistent excitation (Y not vanishing on average). Forward Euler at the sample
    time. The estimate is the controller state: ``simulate(..., record_weights=True).weights[:, 0]``.

    Parameters
    ----------
    order : int
        Plant order n >= 1.
    feedback : tuple of float
        ``(lambda_1, ..., lambda_n)`` of the error dynamics, 1/s^k (Hurwitz; default (20, 100)).
    lyapunov_q : tuple of float
        diag(Q) of ``Lambda_c^T P + P Lambda_c = -Q``; p_n is the last column of P (default as the AFC's,
        p_n = [10, 1]).
    adaptation_rate : float
        gamma, > 0, kg^2 per (units of e_s x units of x^(n) x s) (kg^2 s^2/rad^2 for the arm: e_s in rad/s,
        Y in rad/s^2 per kg).
    model : plant
        Model plant of order n; its f, g and their payload derivatives are evaluated at m_hat.
    initial_payload : float
        m_hat(0), kg, in [min_payload, max_payload].
    min_payload, max_payload : float
        Projection interval, kg, 0 < min <= max.

    References
    ----------
    J.-J. E. Slotine and W. Li, "Applied Nonlinear Control", Prentice Hall 1991, ch. 8.2 and 9.2 (adaptive
    computed torque, certainty equivalence); "On the adaptive control of robot manipulators", Int. J. Robotics
    Research 6(3), 1987; P. Ioannou and J. Sun, "Robust Adaptive Control", 1996, ch. 4.4 (projection);
    Beyhan et al., CDC 2011, ref. [12] and eq. (11).
    """

    order: int = 2
    feedback: tuple = (20.0, 100.0)
    lyapunov_q: tuple = (2000.0, 20.0)
    adaptation_rate: float = 0.2
    model: Any = DelftArm()
    initial_payload: float = 1.175
    min_payload: float = 0.3
    max_payload: float = 2.2

    def __post_init__(self) -> None:
        v.positive_int("order", self.order)
        object.__setattr__(self, "feedback", hurwitz_feedback("feedback", self.feedback))
        if len(self.feedback) != self.order:
            raise ValueError(f"feedback={self.feedback!r} is not allowed; allowed: {self.order} numbers (the order)")
        object.__setattr__(self, "lyapunov_q", tuple(v.finite_array("lyapunov_q", self.lyapunov_q).tolist()))
        if len(self.lyapunov_q) != self.order or min(self.lyapunov_q) <= 0:
            raise ValueError(
                f"lyapunov_q={self.lyapunov_q!r} is not allowed; allowed: {self.order} numbers > 0 (diag(Q))"
            )
        v.positive("adaptation_rate", self.adaptation_rate)
        check_model_plant("model", self.model, self.order)
        check_model_payload("min_payload", self.min_payload, self.model)
        v.nonnegative("max_payload", self.max_payload, "kg")
        if self.max_payload < self.min_payload:
            raise ValueError(f"max_payload={self.max_payload!r} is not allowed; allowed: >= {self.min_payload} kg")
        v.finite("initial_payload", self.initial_payload)
        if not self.min_payload <= self.initial_payload <= self.max_payload:
            raise ValueError(
                f"initial_payload={self.initial_payload!r} is not allowed; allowed: "
                f"in [{self.min_payload}, {self.max_payload}] kg"
            )

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    def pn(self) -> np.ndarray:
        """``p_n``, the last column of P (eq. 11), shape (n,)."""
        return lyapunov_p(self.feedback, self.lyapunov_q)[:, -1]

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, gamma, m_min, m_max, k_0, ..., k_(n-1), p_n]``."""
        head = [self.order, self.adaptation_rate, self.min_payload, self.max_payload]
        return np.concatenate([head, error_gains(self.feedback), self.pn()])

    def work_size(self) -> int:
        """Scratch rows in ``work``: none (e_s is in ``sums``)."""
        return 0

    def init_state(self) -> np.ndarray:
        """``[m_hat(0)]``, kg."""
        return np.array([float(self.initial_payload)])

    def model_plant(self):
        """The plant whose f, g and payload sensitivities the loop evaluates at m_hat."""
        return self.model


def _for_plant(plant, point) -> PayloadEstimator:
    """A plant of one's own (order 2): its own model, the estimate from its nominal payload within its stated
    payload range (the adaptation rate is the class default: not derived, tune it)."""
    point.require_order("payload_est", 2, plant.order)
    lo, hi = point.payload_range
    if not lo < hi:
        raise ValueError(
            "law 'payload_est' has no default for this plant: it estimates the payload within the plant's "
            "payload_range, and the plant states none (or a single value); allowed: payload_range=(low, high) kg"
        )
    return PayloadEstimator(model=plant, initial_payload=point.payload, min_payload=lo, max_payload=hi)


SPEC = LawSpec(
    name="payload_est",
    cls=PayloadEstimator,
    default=paper_plants(
        arm=lambda arm: PayloadEstimator(),
        servo=lambda servo: PayloadEstimator(
            model=servo, adaptation_rate=1e-3, initial_payload=0.05, min_payload=0.005, max_payload=0.2
        ),
        other=_for_plant,
    ),
    space={"adaptation_rate": Range(1e-6, 100.0, log=True)},
)
"""Payload estimation, ``payload_est``: the class defaults on the arm; on the servo its model, the estimate from
50 g in [5, 200] g."""
