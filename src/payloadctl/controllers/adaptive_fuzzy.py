"""Indirect adaptive fuzzy control, Section III of Beyhan et al. (2011)."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import _validate as v
from .._jit import jit_inline, jit_loop_leaf, row_count
from ..fuzzy import GaussianBasis, basis_lanes, basis_structure, divisor
from ..lawspec import ArmUse, LawSpec, Range, paper_plants
from ._base import ControllerBase
from ._law_tools import fuzzy_for_plant

# parameter layout of parameters(): a head, then lambda = [lambda_n ... lambda_1], p_n, the initial weights
AFC_N, AFC_GAMMA_F, AFC_GAMMA_G, AFC_LEAK, AFC_SIGN, AFC_BOUND, AFC_RULES, AFC_HEAD = range(8)
_SUM_ROWS = 6
SCRATCH_ROWS = (0.0,) * _SUM_ROWS
USES_MODEL = False  # never a model plant: the loop drops its model rows (simulation/_loop.py)
"""Rows of lane values in the loop's ``sums`` scratch: even and odd chains of F, G and S (see :func:`command`)."""


def companion(feedback) -> np.ndarray:
    """Companion matrix Lambda_c of ``h(s) = s^n + lambda_1 s^(n-1) + ... + lambda_n`` (eq. 8)."""
    lam = np.asarray(feedback, dtype=float)
    n = lam.size
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -lam[::-1]
    return A


def feedback_from_poles(poles) -> tuple[float, ...]:
    """Coefficients ``(lambda_1, ..., lambda_n)`` of the monic polynomial with the given roots.

    Parameters
    ----------
    poles : array of float or complex, shape (n,)
        Roots in the open left half-plane, 1/s (complex ones in conjugate pairs).

    Returns
    -------
    tuple of float
        ``lambda_k`` in 1/s^k: ``s^n + lambda_1 s^(n-1) + ... + lambda_n`` has the given roots.
    """
    p = np.atleast_1d(np.asarray(poles, dtype=complex))
    if p.size == 0 or np.any(p.real >= 0):
        raise ValueError(f"poles={poles!r} is not allowed; allowed: roots in the open left half-plane")
    c = np.poly(p)
    if np.max(np.abs(c.imag)) > 1e-9 * np.max(np.abs(c)):
        raise ValueError(f"poles={poles!r} is not allowed; allowed: real poles or complex-conjugate pairs")
    return tuple(float(x) for x in c.real[1:])


def lyapunov_p(feedback, q) -> np.ndarray:
    """P solving ``Lambda_c^T P + P Lambda_c = -Q`` (eq. 11).

    Parameters
    ----------
    feedback : sequence of float, shape (n,)
        ``(lambda_1, ..., lambda_n)`` of the error dynamics (eq. 5), 1/s^k.
    q : array, shape (n,) or (n, n)
        diag(Q) or Q itself (symmetric positive definite).

    Returns
    -------
    ndarray, shape (n, n)
        The symmetric P; its last column is ``p_n`` of eq. (12).
    """
    A = companion(feedback)
    Q = np.diag(np.asarray(q, float)) if np.ndim(q) == 1 else np.asarray(q, float)
    if Q.shape != A.shape:
        raise ValueError(f"lyapunov_q={q!r} is not allowed; allowed: {A.shape[0]} diagonal entries or a matrix")
    import scipy.linalg  # here, not at the top: it takes 0.25 s to import, and a command without an AFC never needs it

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
        if max(self.basis.components) >= self.order:
            raise ValueError(
                f"basis.components={self.basis.components!r} is not allowed for an order-{self.order} controller; "
                f"allowed: state components 0 .. {self.order - 1}"
            )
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

    @property
    def kernels(self):
        """The module holding this law's loop kernels (``command``, ``update``, ``model_payload``)."""
        return sys.modules[__name__]

    def model_plant(self):
        """The AFC uses no model of the plant: None."""
        return None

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

    def layout(self) -> tuple:
        """The fuzzy basis layout (inputs, rules, normalisation, blocks): runs of one kernel call share it."""
        return basis_structure(self.basis.parameters())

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


# ------------------------------------------------------------------------------------------- loop kernels
# command and update are leaves (jit_loop_leaf: the loop's options, inlined by LLVM): numba types them once, not
# again inside every law's loop that runs them (the AFC's and the robust AFC's); same bits, as fast
@jit_loop_leaf
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """Commanded inputs ``u_out[l]`` of all ``L`` lanes from their measured states and references (eqs. 6-7).

    Every array is flat, entry ``j`` of lane ``l`` at ``[j * L + l]`` (with one lane: the plain vectors):
    parameters ``cp``, basis ``bp``, controller state ``cs``, scratch ``work`` (e_s, the unnormalised phi,
    memberships) and ``sums`` (:data:`SCRATCH_ROWS` rows of ``L``: it ends with the weighted sums F and G, then
    the divisor S of phi, which :func:`update` reads); ``xm`` is the measured state and ``ref``
    ``(y_r, ..., y_r^(n))``; ``model`` is unused (the AFC learns f and g instead). ``L`` and the order ``n`` are
    compile-time constants in the simulation loop: the memberships and the weighted sums are computed by
    vectorised loops (over lanes; with one lane, the memberships over rules).
    """
    R = row_count(cp[AFC_RULES * L])  # the same in every lane; bounded, so the loops over lanes vectorise
    lam = AFC_HEAD  # lambda = [lambda_n ... lambda_1] from here, then p_n
    pn = AFC_HEAD + n
    # the activations a of all lanes into work rows 1 .. R, in vectorised loops (sums, zeroed below, as scratch)
    basis_lanes(bp, xm, L, work, 1 + R, work, 1, sums)
    normalised = bp[0] == 1.0
    # eq. (6): F = w_f^T a, G = w_g^T a and S = sum(a) (phi = a / S) for every lane, even and odd rules in
    # two chains each (half the latency of one), accumulated in rows of sums: 0, 1 for F, 2, 3 for G, 4, 5 for
    # S. The loops over lanes vectorise; with one lane (a single run) sums is in registers (see run_lanes)
    for j in range(_SUM_ROWS * L):
        sums[j] = 0.0
    for q in range(R // 2):  # not range(0, R - 1, 2): LLVM bounds this counter, so no index can be negative
        i = 2 * q
        for l in range(L):
            p0, p1 = work[(1 + i) * L + l], work[(2 + i) * L + l]
            sums[l] += cs[i * L + l] * p0
            sums[L + l] += cs[(i + 1) * L + l] * p1
            sums[2 * L + l] += cs[(R + i) * L + l] * p0
            sums[3 * L + l] += cs[(R + i + 1) * L + l] * p1
            sums[4 * L + l] += p0
            sums[5 * L + l] += p1
    if R % 2 == 1:
        for l in range(L):
            p0 = work[R * L + l]
            sums[l] += cs[(R - 1) * L + l] * p0
            sums[2 * L + l] += cs[(2 * R - 1) * L + l] * p0
            sums[4 * L + l] += p0
    for l in range(L):
        f, g, total = sums[l] + sums[L + l], sums[2 * L + l] + sums[3 * L + l], sums[4 * L + l] + sums[5 * L + l]
        sums[l] = f
        sums[L + l] = g
        sums[2 * L + l] = divisor(total, normalised)  # the order of fuzzy._pair_sum
    for l in range(L):
        lam_e = 0.0
        e_s = 0.0
        for i in range(n):
            e_i = ref[i * L + l] - xm[i * L + l]  # e = y_r - y and its derivatives
            lam_e += cp[(lam + n - 1 - i) * L + l] * e_i  # lambda^T e, lambda = [lambda_n ... lambda_1]
            e_s += e_i * cp[(pn + i) * L + l]  # e_s = e^T p_n (eq. 12)
        work[l] = e_s
        # eq. (7), y_r^(n) for the paper's y_r: u = (-f_hat + v) / g_hat with f_hat = F / S, g_hat = G / S for
        # the weighted sums F, G and the activations' sum S; as (v S - F) / G it waits for one division, not two
        u_out[l] = ((ref[n * L + l] + lam_e) * sums[2 * L + l] - sums[l]) / sums[L + l]


@jit_inline
def _weight_step(w, w_init, dw, leak, dt):
    """One explicit Euler step of a weight: ``dw`` (eqs. 13-14) plus the sigma-modification towards ``w_init``."""
    if leak > 0.0:
        dw -= leak * (w - w_init)
    return w + dt * dw


@jit_inline
def _project(w, sign, bound):
    """Projection (Assumption 1): a g-weight keeps the plant's sign and ``|w| >= bound``."""
    return min(w, -bound) if sign < 0.0 else max(w, bound)


@jit_loop_leaf
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """Advance the controller states ``cs`` of all ``L`` lanes over one sample ``dt`` (s), applied inputs ``u``.

    ``work`` holds e_s and the unnormalised phi of :func:`command`, ``sums[2L:3L]`` their divisors (applied here,
    to one coefficient per lane, not to every phi). The loops over lanes (with one lane: over rules) have no
    branch (the projection is a select) and are vectorised.
    """
    R = row_count(cp[AFC_RULES * L])
    w0 = AFC_HEAD + 2 * n
    for l in range(L):
        c = work[l] / sums[2 * L + l]  # e_s over the activations' sum (phi = activations / sum)
        sums[l] = -cp[AFC_GAMMA_F * L + l] * c  # eq. (13): dw_f,i = -gamma_f e_s phi_i
        sums[L + l] = -cp[AFC_GAMMA_G * L + l] * c * u[l]  # eq. (14), with the applied (saturated) input
    if L == 1:
        # one lane (a single run): the lane's parameters in registers, then one loop over the rules for both
        # weights, which LLVM vectorises; the same arithmetic as the loops over lanes below
        leak, sign, bound = cp[AFC_LEAK], cp[AFC_SIGN], cp[AFC_BOUND]
        cf, cg = sums[0], sums[1]
        for i in range(R):
            p = work[1 + i]
            cs[i] = _weight_step(cs[i], cp[w0 + i], cf * p, leak, dt)
            cs[R + i] = _project(_weight_step(cs[R + i], cp[w0 + R + i], cg * p, leak, dt), sign, bound)
        return
    for i in range(R):
        # the f- and g-weights in loops of their own: each writes one row of cs, so the lanes vectorise; every
        # load comes before the branch (a load under a condition stops LLVM from vectorising)
        for l in range(L):
            leak, w, w_init = cp[AFC_LEAK * L + l], cs[i * L + l], cp[(w0 + i) * L + l]
            cs[i * L + l] = _weight_step(w, w_init, sums[l] * work[(1 + i) * L + l], leak, dt)
        for l in range(L):
            leak, w, w_init = cp[AFC_LEAK * L + l], cs[(R + i) * L + l], cp[(w0 + R + i) * L + l]
            sign, bound = cp[AFC_SIGN * L + l], cp[AFC_BOUND * L + l]
            wg = _weight_step(w, w_init, sums[L + l] * work[(1 + i) * L + l], leak, dt)
            cs[(R + i) * L + l] = _project(wg, sign, bound)


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The AFC evaluates no model: the true payload (unused), kg."""
    return m_true


def _arm_joint_laws(inertias, torque_limits, design) -> tuple:
    """The paper's law per joint: 13 memberships over the joint angle, error poles at ``-w`` (rad/s), ``g``
    initialised at ``1 / J_i`` and bounded below by ``0.2 / J_i`` (1/(kg m^2))."""
    w = design.bandwidth
    basis = GaussianBasis.evenly_spaced(-math.pi, math.pi, 13, math.pi / 6, 0, True)
    return tuple(
        AdaptiveFuzzy(feedback=(2 * w, w * w), lyapunov_q=(100.0, 1.0), learning_rate_f=design.learning_rate_f,
                      learning_rate_g=design.learning_rate_g, basis=basis, gain_sign=1, gain_bound=0.2 / j,
                      initial_f_weights=0.0, initial_g_weights=1.0 / j)
        for j in inertias
    )  # fmt: skip


SPEC = LawSpec(
    name="afc",
    cls=AdaptiveFuzzy,
    default=paper_plants(
        arm=lambda arm: AdaptiveFuzzy(),
        servo=lambda servo: AdaptiveFuzzy(
            feedback=(50.0, 15.0),
            p_n=(10.0, 1.0),  # the paper's stated p_n (Section V-A; "other parameters the same")
            learning_rate_f=100.0,
            learning_rate_g=500.0,
            gain_sign=1,
            gain_bound=1.0,
            initial_g_weights=20.0,
        ),
        other=lambda plant, point: AdaptiveFuzzy(**fuzzy_for_plant("afc", plant, point)),
    ),
    space={
        "learning_rate_f": Range(1.0, 1e7, log=True),
        "learning_rate_g": Range(1.0, 1e8, log=True),
    },
    arm=ArmUse(
        _arm_joint_laws,
        space={
            "bandwidth": Range(2.0, 60.0, log=True),
            "learning_rate_f": Range(1e2, 1e7, log=True),
            "learning_rate_g": Range(1e-4, 10.0, log=True),
        },
    ),
)
"""The paper's adaptive fuzzy law (Section III), ``afc``: Section V-A's and V-B's parameters, the arms'
per-joint AFC."""
