"""Model predictive control: a QP per decision on the model linearised at the measured state (linear time-varying).

Parameter layout ``cp``: the payload estimator's block (``payload_estimation``'s layout: order, adaptation rate,
m_min, m_max, then 2n gains; with no estimator a rate of 0 and m_min = m_max = the nominal payload, so the
estimate stays there), then from row ``E = 4 + 2n`` the rows of ``_mpc_qp`` (horizon, decision interval, weights,
rate limit, input limits, reference prediction, the model plant's kind and parameters). Controller state ``cs``:
the payload estimate (kg), the sample counter within a hold, the held input, whether a decision was taken.
``sums`` row 0: the estimator's e_s. ``work`` rows: the estimator's certainty-equivalence input (unused), the
decisions' first inputs.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from types import ModuleType
from typing import Any

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import LawSpec, Range, paper_plants
from ..plants import DelftArm
from . import _mpc_qp as qp
from . import payload_estimation as pe
from ._base import ControllerBase
from ._law_tools import check_model_payload, check_model_plant, nominal_point

SCRATCH_ROWS = pe.SCRATCH_ROWS  # e_s of the estimator
MODEL_SENSITIVITY = True  # the estimator reads df/dm, dg/dm

COUNT, HELD, STARTED = qp.COUNT, qp.HELD, qp.STARTED
PREDICTIONS = ("derivatives", "held")
INSTALL = 'pip install "payloadctl[mpc]"'


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """At a decision (counter 0) the first input of the lane's QP (``_mpc_qp.decide``); else the held input."""
    pe.command(cp, bp, cs, work, sums, xm, ref, model, work, L, n)  # e_s into sums (its input, work row 0, unused)
    any_decides = False
    for l in range(L):
        any_decides = any_decides or cs[COUNT * L + l] == 0.0
    if any_decides:
        qp.decide(cp, cs, xm, ref, model, work, 1, L, n)
    for l in range(L):
        u_out[l] = work[L + l] if cs[COUNT * L + l] == 0.0 else cs[HELD * L + l]


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """The estimator's step (none without one: a rate of 0); at a decision the applied input is held; the counter
    advances and restarts after ``round(Delta / dt)`` samples."""
    pe.update(cp, cs, work, sums, xm, ref, model, u, dt, L, n)
    E = 4 + 2 * n
    for l in range(L):
        if cs[COUNT * L + l] == 0.0:
            cs[HELD * L + l] = u[l]
            cs[STARTED * L + l] = 1.0
        hold = max(1.0, math.floor(cp[(E + qp.DELTA) * L + l] / dt + 0.5))
        c = cs[COUNT * L + l] + 1.0
        cs[COUNT * L + l] = 0.0 if c >= hold else c


model_payload = pe.model_payload  # the estimate (or the nominal payload it stays at), kg


@dataclass(frozen=True)
class MPC(ControllerBase):
    """Model predictive control of ``x^(n) = f(x, m) + g(x, m) u`` through a QP per decision (DAQP).

    Every ``decision_interval`` Delta the law linearises its model at the measured state x0 and the held input
    u_h, ``x' = A x + B u + c`` (the last row of A the Jacobian of ``f + g u_h`` by central differences), discretises
    it over Delta with a zero-order hold (``exp([[A, B, c], [0, 0, 0]] Delta)``), predicts N = ``horizon`` decisions
    ``x_j = Phi_j + G_j u`` and solves

    ``min_u sum_(j=1..N) q_e (r_j - x_(1,j))^2 + q_v (r'_j - x_(2,j))^2 + r_du sum_(j=0..N-1) (u_j - u_(j-1))^2``

    subject to ``u_min <= u_j <= u_max`` (the model plant's input limits) and, with a ``rate_limit`` rho,
    ``|u_j - u_(j-1)| <= rho Delta`` (``u_(-1) = u_h``; no rate row at the first decision, which has no previous
    input). ``r_j`` is the reference predicted from ``(y_r, y_r', y_r'')`` by its Taylor series
    (``reference_prediction="derivatives"``) or held at y_r with zero velocity (``"held"``). The first input u_0
    is applied and held for Delta (the loop runs at its own sample time). The payload of the model is
    ``payload`` (default: the middle of the model's payload range, else its default payload) or, adaptive MPC,
    the online estimate of ``estimator`` (a :class:`~payloadctl.controllers.payload_estimation.PayloadEstimator`,
    its kernels run beside: ``m_hat' = -gamma e_s (df/dm + dg/dm u)``, projected). The decision is built in numba
    and solved by DAQP in one object-mode call per sample that decides (``payloadctl.controllers._mpc_qp``).

    Parameters
    ----------
    order : int
        Plant order n (the model's).
    model : plant
        Model plant (its input limits are the QP's). A :class:`~payloadctl.DelftArm` or :class:`~payloadctl.DCServo`
        is linearised at the measured state; of a user's :class:`~payloadctl.InputAffinePlant` the law has only f
        and g there (the loop's model rows: the kernel cannot call the user's functions), held over the horizon.
    horizon : int
        N, decisions predicted, 1 to 200.
    decision_interval : float
        Delta, s, > 0: a whole number of the loop's samples (checked when a run starts).
    error_weight, velocity_weight : float
        q_e (1/rad^2, per unit of x1 squared) and q_v (s^2/rad^2), >= 0, not both 0.
    input_rate_weight : float
        r_du, > 0, per input unit squared (1/m^2 on the arm, 1/V^2 on the servo).
    rate_limit : float
        rho, input units/s, > 0 or inf (none). A scenario's default behind an actuator is the actuator's slew-rate
        limit, ``Actuator.rate_limit`` (``SPEC.actuated``), inf without one.
    reference_prediction : str
        ``"derivatives"`` or ``"held"``.
    payload : float or None
        The model's fixed payload, kg (None: the default above); must be None with an estimator.
    estimator : PayloadEstimator or None
        The payload estimator of adaptive MPC (its model must be ``model``), None: the fixed payload.

    References
    ----------
    J. B. Rawlings, D. Q. Mayne and M. M. Diehl, "Model Predictive Control: Theory, Computation, and Design",
    2nd ed., Nob Hill 2017, ch. 1-2 (condensed QP, linearisation, zero-order hold); D. Arnstrom, A. Bemporad and
    D. Axehill, "A dual active-set solver for embedded quadratic programming using recursive LDL^T updates",
    IEEE Trans. Automatic Control 67(8), 2022 (DAQP).
    """

    order: int = 2
    model: Any = DelftArm()
    horizon: int = 15
    decision_interval: float = 0.02
    error_weight: float = 1.0
    velocity_weight: float = 0.01
    input_rate_weight: float = 0.1
    rate_limit: float = math.inf
    reference_prediction: str = "derivatives"
    payload: float | None = None
    estimator: Any = None

    def __post_init__(self) -> None:
        v.positive_int("order", self.order)
        check_model_plant("model", self.model, self.order)
        v.positive_int("horizon", self.horizon)
        if self.horizon > 200:
            raise ValueError(f"horizon={self.horizon!r} is not allowed; allowed: an integer in [1, 200] (decisions)")
        v.positive("decision_interval", self.decision_interval, "s")
        v.nonnegative("error_weight", self.error_weight)
        v.nonnegative("velocity_weight", self.velocity_weight)
        if self.error_weight == 0.0 and (self.velocity_weight == 0.0 or self.order < 2):
            raise ValueError("error_weight=0.0 is not allowed with velocity_weight=0.0; allowed: one of them > 0")
        v.positive("input_rate_weight", self.input_rate_weight)
        if not float(self.rate_limit) > 0.0:
            raise ValueError(f"rate_limit={self.rate_limit!r} is not allowed; allowed: a number > 0 or inf (U/s)")
        v.choice("reference_prediction", self.reference_prediction, PREDICTIONS)
        if self.estimator is not None:
            if not isinstance(self.estimator, pe.PayloadEstimator):
                raise ValueError(f"estimator={self.estimator!r} is not allowed; allowed: a PayloadEstimator or None")
            if self.estimator.model != self.model:
                raise ValueError("estimator.model is not the law's model; allowed: the same plant as model")
            if self.payload is not None:
                raise ValueError(
                    f"payload={self.payload!r} with an estimator is not allowed; allowed: None (the estimate starts "
                    "at estimator.initial_payload)"
                )
        elif self.payload is not None:
            check_model_payload("payload", self.payload, self.model)
        try:
            import daqp  # noqa: F401
        except ImportError:
            raise ValueError(
                f"law 'mpc' needs the QP solver DAQP, which is not installed; allowed: {INSTALL}"
            ) from None

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    @property
    def adaptive(self) -> bool:
        """Whether the model's payload is estimated online."""
        return self.estimator is not None

    def nominal_payload(self) -> float:
        """The fixed payload of the model, kg (the estimator's initial payload for adaptive MPC)."""
        if self.estimator is not None:
            return float(self.estimator.initial_payload)
        return float(self.payload) if self.payload is not None else nominal_point(self.model)[1]

    def check_sample_time(self, sample_time: float) -> None:
        """Raise ValueError unless the decision interval is a whole number >= 1 of the loop's samples.

        Parameters
        ----------
        sample_time : float
            The loop's Ts, s.
        """
        ratio = self.decision_interval / sample_time
        if round(ratio) < 1 or abs(round(ratio) - ratio) > 1e-9 * ratio:
            raise ValueError(
                f"decision_interval={self.decision_interval!r} is not allowed with sample_time={sample_time!r}; "
                "allowed: a whole number >= 1 of samples (s)"
            )

    def parameters(self) -> np.ndarray:
        """``[estimator block (4 + 2n), N, Delta, q_e, q_v, r_du, rho, u_min, u_max, prediction, kind, model (7)]``."""
        n = self.order
        if self.estimator is not None:
            head = self.estimator.parameters()
        else:
            m0 = self.nominal_payload()
            head = np.concatenate([[n, 0.0, m0, m0], np.zeros(2 * n)])
        mp = np.zeros(qp.MODEL_PARAMETERS)
        own = self.model.parameters()
        mp[: own.size] = own
        block = [self.horizon, self.decision_interval, self.error_weight, self.velocity_weight,
                 self.input_rate_weight, float(self.rate_limit), self.model.input_min, self.model.input_max,
                 1.0 if self.reference_prediction == "derivatives" else 0.0, float(self.model.kind)]  # fmt: skip
        return np.concatenate([head, block, mp]).astype(float)

    def work_size(self) -> int:
        """Two rows: the estimator's input (unused) and the decisions' first inputs."""
        return 2

    def init_state(self) -> np.ndarray:
        """``[m_hat(0), counter 0, held input 0, no decision yet]``."""
        return np.array([self.nominal_payload(), 0.0, 0.0, 0.0])

    def model_plant(self):
        """The plant whose f, g (and payload sensitivities, for the estimator) the loop evaluates."""
        return self.model


def _estimator(plant) -> pe.PayloadEstimator:
    """payload_est's default for the plant, on the plant as its model (the MPC's): adaptive MPC's estimator."""
    return replace(pe.SPEC.instance(plant), model=plant)


def rate_weight(g0: float, decision_interval: float, error_weight: float = 1.0) -> float:
    """The default ``input_rate_weight``, ``r_du = 10 q_e (g0 Delta^2)^2``: a step of the input costs ten times the
    squared error it makes in one decision (``g0 Delta^2`` rad per input unit), per input unit squared.

    Parameters
    ----------
    g0 : float
        The model's input gain at its nominal point, units of x^(n) per input unit.
    decision_interval : float
        Delta, s.
    error_weight : float
        q_e.

    Returns
    -------
    float
    """
    return 10.0 * error_weight * (g0 * decision_interval**2) ** 2


def _for_plant(plant, point) -> MPC:
    """A plant of one's own: its own model at its nominal payload (no estimator: its adaptation rate is not derived
    from the plant, so adaptive MPC is an instance of one's own), r_du from :func:`rate_weight` at g0."""
    r_du = rate_weight(point.g0, 0.02)
    return MPC(order=plant.order, model=plant, payload=point.payload, input_rate_weight=r_du)


def _servo(servo) -> MPC:
    """On the servo: payload_est's estimator at a tenth of its rate (at its own, 1e-3, the estimate wanders to
    its bounds under MPC on paper_vb), weights for inputs in V."""
    est = replace(_estimator(servo), adaptation_rate=1e-4)
    return MPC(model=servo, estimator=est, input_rate_weight=1e-3, velocity_weight=1e-3)


SPEC = LawSpec(
    name="mpc",
    cls=MPC,
    default=paper_plants(arm=lambda arm: MPC(model=arm, estimator=_estimator(arm)), servo=_servo, other=_for_plant),
    space={"velocity_weight": Range(1e-4, 10.0, log=True), "input_rate_weight": Range(1e-5, 1e4, log=True)},
    actuated=lambda actuator: {"rate_limit": float(actuator.rate_limit)},
)
"""Model predictive control, ``mpc``: adaptive, with payload_est's estimator, on the arm (the class defaults) and
on the servo (:func:`_servo`); on a plant of one's own :func:`_for_plant`. Behind a scenario's actuator its
``rate_limit`` is the actuator's slew-rate limit (inf, none, without one; a position loop's speed limit is not taken:
behind the ball-screw drive it cost MPC feasible runs, see docs/guide/mpc.rst)."""
