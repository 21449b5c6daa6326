"""Indirect adaptive fuzzy control, Section III of Beyhan et al. (2011)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from .. import _validate as v
from ..fuzzy import GaussianBasis
from . import _kernels as k
from ._base import ControllerBase


def companion(feedback) -> np.ndarray:
    """Companion matrix Lambda_c of ``h(s) = s^n + lambda_1 s^(n-1) + ... + lambda_n`` (eq. 8)."""
    lam = np.asarray(feedback, dtype=float)
    n = lam.size
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -lam[::-1]
    return A


def feedback_from_poles(poles) -> tuple[float, ...]:
    """Coefficients ``(lambda_1, ..., lambda_n)`` of the monic polynomial with the given roots (1/s)."""
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if p.size == 0 or np.any(p.real >= 0):
        raise ValueError(f"poles={poles!r} is not allowed; allowed: roots in the open left half-plane")
    c = np.poly(p)
    if np.max(np.abs(c.imag)) > 1e-9 * np.max(np.abs(c)):
        raise ValueError(f"poles={poles!r} is not allowed; allowed: real poles or complex-conjugate pairs")
    return tuple(float(x) for x in c.real[1:])


def lyapunov_p(feedback, q) -> np.ndarray:
    """P solving ``Lambda_c^T P + P Lambda_c = -Q`` (eq. 11); ``q`` is diag(Q) or Q itself."""
    A = companion(feedback)
    Q = np.diag(np.asarray(q, float)) if np.ndim(q) == 1 else np.asarray(q, float)
    if Q.shape != A.shape:
        raise ValueError(f"lyapunov_q={q!r} is not allowed; allowed: {A.shape[0]} diagonal entries or a matrix")
    P = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)
    return 0.5 * (P + P.T)


@dataclass(frozen=True)
class AdaptiveFuzzy(ControllerBase):
    """Indirect adaptive fuzzy controller: feedback linearisation with adaptive ``f_hat``, ``g_hat``.

    ``u = (-f_hat(x) + y_r^(n) + lambda^T e) / g_hat(x)`` (eq. 7), ``f_hat = w_f . phi``, ``g_hat = w_g . phi``
    (eq. 6), ``w_f' = -gamma_f e_s phi``, ``w_g' = -gamma_g e_s phi u`` (eqs. 13-14) with ``e = y_r - y``,
    ``e_s = e^T p_n``, integrated at the sample time with the applied (saturated) input. A projection keeps every
    ``w_g,i`` of the plant's sign with ``|w_g,i| >= gain_bound`` (Assumption 1).

    Parameters
    ----------
    feedback : tuple of float
        ``(lambda_1, ..., lambda_n)`` of ``e^(n) + lambda_1 e^(n-1) + ... + lambda_n e = 0`` (eq. 5), 1/s^k.
        Its length is the order n. See :meth:`from_poles`.
    lyapunov_q : tuple of float or array
        Q of eq. (11), diagonal or full; ``p_n`` is the last column of P.
    p_n : tuple of float or None
        Set ``p_n`` directly (overrides ``lyapunov_q``).
    learning_rate_f, learning_rate_g : float
        gamma_f, gamma_g (>= 0).
    basis : GaussianBasis
        Fuzzy basis phi(x), the same for f_hat and g_hat.
    gain_sign : int
        Sign of the plant's input gain g(x): -1 for the arm, +1 for the servo.
    gain_bound : float
        Projection bound on ``|w_g,i|`` (units of g), > 0.
    initial_f_weights, initial_g_weights : float or tuple
        ``w_f(0)``, ``w_g(0)``: one value for all rules or one per rule.
    leakage : float
        sigma-modification rate (1/s) pulling the weights towards their initial values; 0 (off) by default.

    References
    ----------
    Beyhan et al., CDC 2011, eqs. (6)-(7), (10)-(14); Wang, "Stable adaptive fuzzy control of nonlinear systems".
    """

    feedback: tuple = (20.0, 100.0)
    lyapunov_q: tuple = (2000.0, 20.0)
    p_n: tuple | None = None
    learning_rate_f: float = 10.0
    learning_rate_g: float = 500.0
    basis: GaussianBasis = field(default_factory=GaussianBasis.paper)
    gain_sign: int = -1
    gain_bound: float = 10.0
    initial_f_weights: float | tuple = 0.0
    initial_g_weights: float | tuple = -226.59
    leakage: float = 0.0
    kind: int = field(default=k.ADAPTIVE_FUZZY, init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "feedback", tuple(v.finite_array("feedback", self.feedback).tolist()))
        if np.any(np.real(np.roots(np.r_[1.0, self.feedback])) >= 0):
            raise ValueError(f"feedback={self.feedback!r} is not allowed; allowed: a Hurwitz polynomial")
        v.nonnegative("learning_rate_f", self.learning_rate_f)
        v.nonnegative("learning_rate_g", self.learning_rate_g)
        v.positive("gain_bound", self.gain_bound)
        v.nonnegative("leakage", self.leakage, "1/s")
        if self.gain_sign not in (-1, 1):
            raise ValueError(f"gain_sign={self.gain_sign!r} is not allowed; allowed: -1 or 1")
        if self.p_n is not None and len(self.p_n) != self.order:
            raise ValueError(f"p_n={self.p_n!r} is not allowed; allowed: {self.order} numbers (the order)")
        for name in ("initial_f_weights", "initial_g_weights"):
            w = np.atleast_1d(np.asarray(getattr(self, name), float))
            if w.size not in (1, self.basis.size) or not np.all(np.isfinite(w)):
                raise ValueError(
                    f"{name}={getattr(self, name)!r} is not allowed; allowed: one finite value "
                    f"or {self.basis.size} (one per rule)"
                )
        wg = self._weights(self.initial_g_weights)
        if np.any(self.gain_sign * wg < self.gain_bound):
            raise ValueError(
                f"initial_g_weights={self.initial_g_weights!r} violate the projection; allowed: "
                f"gain_sign * w >= gain_bound = {self.gain_bound}"
            )

    @classmethod
    def from_poles(cls, poles, **kwargs) -> AdaptiveFuzzy:
        """Controller whose error dynamics (eq. 5) have the given poles (1/s)."""
        return cls(feedback=feedback_from_poles(poles), **kwargs)

    @property
    def order(self) -> int:
        """The plant order n this controller is built for."""
        return len(self.feedback)

    def p_matrix(self) -> np.ndarray:
        """P of the Lyapunov equation (11) for ``lyapunov_q``."""
        return lyapunov_p(self.feedback, self.lyapunov_q)

    def pn(self) -> np.ndarray:
        """``p_n``: the given one, or the last column of P."""
        return np.asarray(self.p_n, float) if self.p_n is not None else self.p_matrix()[:, -1]

    def _weights(self, w) -> np.ndarray:
        return np.broadcast_to(np.asarray(w, float), (self.basis.size,)).copy()

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector (a copy of the one computed once per controller)."""
        return self._parameters.copy()

    @cached_property
    def _parameters(self) -> np.ndarray:
        # computed once: a Monte Carlo batch prepares every run with the same controller
        head = [
            self.order,
            self.learning_rate_f,
            self.learning_rate_g,
            self.leakage,
            float(self.gain_sign),
            self.gain_bound,
            self.basis.size,
        ]
        return np.concatenate([head, self.feedback, self.pn(), self._init_state])

    def basis_parameters(self) -> np.ndarray:
        """Kernel parameter vector of the fuzzy basis."""
        return self.basis.parameters()

    def work_size(self) -> int:
        """Scratch length: e_s, phi, memberships."""
        return 1 + self.basis.size + self.basis.scratch_size()

    def init_state(self) -> np.ndarray:
        """Initial controller state ``[w_f, w_g]``, shape (2 * rules,) (a copy of the one computed once)."""
        return self._init_state.copy()

    @cached_property
    def _init_state(self) -> np.ndarray:
        return np.concatenate([self._weights(self.initial_f_weights), self._weights(self.initial_g_weights)])

    def split_state(self, state) -> tuple[np.ndarray, np.ndarray]:
        """``(w_f, w_g)`` from a state vector (or an array of them along the last axis)."""
        s = np.asarray(state)
        R = self.basis.size
        return s[..., :R], s[..., R:]
