"""Computed torque (feedback linearisation) with the payload known (an oracle) or fixed at a nominal value.

Parameter layout ``cp``: order, oracle flag (1: the model at the true payload), nominal payload m0 (kg), then
the error gains ``k_0 .. k_(n-1)``. No controller state; ``work`` is unused (one row).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import ArmUse, LawSpec, Range, paper_plants
from ..plants import DCServo, DelftArm
from ._base import ControllerBase
from ._law_tools import (
    check_model_payload,
    check_model_plant,
    error_gains,
    hurwitz_feedback,
    pole_feedback,
    repeated_pole,
)

SCRATCH_ROWS = (0.0,)

N, ORACLE, M0, HEAD = range(4)


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """``u = (v - f(x, m)) / g(x, m)``, ``v = y_r^(n) + sum_i k_i e^(i)``, e = y_r - x (model rows 0, 1)."""
    for l in range(L):
        acc = ref[n * L + l]
        for i in range(n):
            acc += cp[(HEAD + i) * L + l] * (ref[i * L + l] - xm[i * L + l])
        u_out[l] = (acc - model[l]) / model[L + l]


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """Computed torque is static: nothing to advance."""
    return


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The true payload (oracle) or the fixed nominal one, kg."""
    return m_true if cp[ORACLE * L + l] == 1.0 else cp[M0 * L + l]


@dataclass(frozen=True)
class ComputedTorque(ControllerBase):
    """Computed torque: ``u = (v - f(x, m)) / g(x, m)`` with ``v = y_r^(n) + sum_(i<n) k_i e^(i)``, ``e = y_r - x``.

    With the exact model and no saturation the error obeys ``e^(n) + lambda_1 e^(n-1) + ... + lambda_n e = 0``
    (for n = 2: ``e'' + Kd e' + Kp e = 0``, Kd = lambda_1 in 1/s, Kp = lambda_2 in 1/s^2). The model is
    ``model`` (f, g of ``x^(n) = f(x, m) + g(x, m) u``) at the true payload m(t) when ``payload_known`` (the
    oracle: the best any model-based law can do, an upper bound for the adaptive ones), or at the fixed
    ``nominal_payload`` (no adaptation at all, the lower bound). The sign of g needs no care: u divides by it.

    Parameters
    ----------
    order : int
        Plant order n >= 1; ``feedback`` has n entries.
    feedback : tuple of float
        ``(lambda_1, ..., lambda_n)``, 1/s^k, of a Hurwitz polynomial (default (20, 100): a double pole at -10 rad/s,
        the AFC's error dynamics). Set by ``bandwidth`` when that is given.
    model : plant
        The model plant (DelftArm, DCServo or InputAffinePlant of order n); the loop evaluates its f and g.
    payload_known : bool
        True: the model at the true payload (oracle, registry name ``ct_oracle``); False: at ``nominal_payload``
        (``ct_nominal``).
    nominal_payload : float
        m0, kg, > 0 (1.175 kg, the paper's nominal payload of the arm).
    bandwidth : float or None
        w, rad/s, > 0: if given, every pole of the error dynamics at -w, ``feedback = (C(n,1) w, C(n,2) w^2, ...,
        w^n)`` (critically damped; n = 2: Kd = 2 w, Kp = w^2), Hurwitz for every w > 0. This is what ``payloadctl
        tune`` searches. The ``feedback`` given with it must have all its poles equal (the default does, as does
        the one an earlier bandwidth set: ``dataclasses.replace(c, bandwidth=w)`` works); another is refused. So
        ``dataclasses.replace`` of ``feedback`` on a controller with a bandwidth needs ``bandwidth=None`` too.

    References
    ----------
    J.-J. E. Slotine and W. Li, "Applied Nonlinear Control", Prentice Hall 1991, ch. 6.2 (input-state
    linearisation) and 9.1 (computed torque); Beyhan et al., CDC 2011, eq. (7) with f and g known.
    """

    order: int = 2
    feedback: tuple = (20.0, 100.0)
    model: Any = DelftArm()
    payload_known: bool = True
    nominal_payload: float = 1.175
    bandwidth: float | None = None

    def __post_init__(self) -> None:
        v.positive_int("order", self.order)
        feedback = hurwitz_feedback("feedback", self.feedback)
        if self.bandwidth is not None:
            w = v.positive("bandwidth", self.bandwidth, "rad/s")
            if repeated_pole(feedback) is None:
                raise ValueError(
                    f"feedback={feedback!r} with bandwidth={self.bandwidth!r} is not allowed; allowed: bandwidth=None "
                    "to keep this feedback (a bandwidth replaces only a feedback with all poles equal)"
                )
            object.__setattr__(self, "bandwidth", w)
            feedback = pole_feedback(self.order, w)
        object.__setattr__(self, "feedback", feedback)
        if len(self.feedback) != self.order:
            raise ValueError(f"feedback={self.feedback!r} is not allowed; allowed: {self.order} numbers (the order)")
        check_model_plant("model", self.model, self.order)
        check_model_payload("nominal_payload", self.nominal_payload, self.model)
        if not isinstance(self.payload_known, bool | np.bool_):
            raise ValueError(f"payload_known={self.payload_known!r} is not allowed; allowed: True or False")

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    @classmethod
    def oracle(cls, model, **kwargs) -> ComputedTorque:
        """Computed torque with the true payload known (registry name ``ct_oracle``)."""
        return cls(order=model.order, model=model, payload_known=True, **kwargs)

    @classmethod
    def fixed_payload(cls, model, nominal_payload: float, **kwargs) -> ComputedTorque:
        """Computed torque with the payload fixed at ``nominal_payload`` kg (registry name ``ct_nominal``)."""
        return cls(order=model.order, model=model, payload_known=False, nominal_payload=nominal_payload, **kwargs)

    def tunable(self) -> dict[str, float]:
        """The float fields, and ``bandwidth`` when unset but ``feedback`` has all poles at one -w (the default)."""
        out = super().tunable()
        w = repeated_pole(self.feedback) if self.bandwidth is None else None
        if w is not None:
            out["bandwidth"] = w
        return out

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, oracle, m0, k_0, ..., k_(n-1)]``."""
        head = [self.order, 1.0 if self.payload_known else 0.0, self.nominal_payload]
        return np.concatenate([head, error_gains(self.feedback)])

    def work_size(self) -> int:
        """One unused scratch row."""
        return 1

    def init_state(self) -> np.ndarray:
        """Static law: an empty state."""
        return np.zeros(0)

    def model_plant(self):
        """The plant whose f and g the loop evaluates for this law."""
        return self.model


def _arm_joint_laws(inertias, torque_limits, design) -> tuple:
    """The same law on every joint, ``v = y_r'' + 2 zeta w e' + w^2 e`` (w rad/s): the arm's inverse dynamics
    around them is the structure's."""
    return (ComputedTorque(feedback=(2 * design.damping_ratio * design.bandwidth, design.bandwidth**2)),) * len(
        inertias
    )


_SPACE = {"bandwidth": Range(0.1, 1e3, log=True)}
_ARM_SPACE = {"bandwidth": Range(2.0, 100.0, log=True), "damping_ratio": Range(0.3, 3.0, log=True)}


def _nominal(plant) -> float:
    """The fixed payload of ``ct_nominal``, kg: the servo's 30 g, the arm's nominal 1.175 kg."""
    return 0.03 if isinstance(plant, DCServo) else 1.175


ORACLE_SPEC = LawSpec(
    name="ct_oracle",
    cls=ComputedTorque,
    default=paper_plants(
        arm=ComputedTorque.oracle, servo=ComputedTorque.oracle, other=lambda plant, point: ComputedTorque.oracle(plant)
    ),
    space=_SPACE,
    arm=ArmUse(_arm_joint_laws, structure="computed_torque", nominal_model=False, space=_ARM_SPACE),
)
"""Computed torque with the true payload (``payload_known=True``), ``ct_oracle``; on the arms, the centralised
computed torque with the true payload."""

NOMINAL_SPEC = LawSpec(
    name="ct_nominal",
    cls=ComputedTorque,
    default=paper_plants(
        arm=lambda arm: ComputedTorque.fixed_payload(arm, _nominal(arm)),
        servo=lambda servo: ComputedTorque.fixed_payload(servo, _nominal(servo)),
        other=lambda plant, point: ComputedTorque.fixed_payload(plant, point.payload),
    ),
    space=_SPACE,
    arm=ArmUse(_arm_joint_laws, structure="computed_torque", nominal_model=True, space=_ARM_SPACE),
)
"""Computed torque at a fixed nominal payload (``payload_known=False``), ``ct_nominal``; on the arms, the
centralised computed torque at the case's nominal payload."""
