"""Adaptive computed torque of Slotine and Li (1987) on a serial arm whose payload is unknown: the arm's own links
known, the payload's 10 inertial parameters adapted.

With ``e = q - q_d`` (rad) and ``Lambda`` a diagonal of slopes (1/s), the reference velocity, its derivative and the
sliding variable are (Slotine and Li 1987, eq. 5; Slotine and Li 1991, ch. 9.2)::

    q_r' = q_d' - Lambda e,    q_r'' = q_d'' - Lambda e',    s = q' - q_r' = e' + Lambda e

and the torque and the adaptation law (eq. 8 and 9), ``K_D`` a diagonal of dampings (N m s/rad), ``Gamma`` a
diagonal of adaptation gains::

    tau = tau_links(q, q', q_r', q_r'') + Y_p(q, q', q_r', q_r'') pi_hat + D q' - K_D s
    pi_hat' = -Gamma Y_p(q, q', q_r', q_r'')' s

``tau_links = M a + C(q, q') v + g`` of the links alone and ``Y_p`` its payload regressor at the reference motion
(:func:`payloadctl.arms.regressor.reference_dynamics`, :func:`~payloadctl.arms.regressor.reference_payload_regressor`),
``C`` the Christoffel factorisation, ``D`` the joints' viscous friction (known, as in computed torque). With the
model exact but for the payload, ``M s' + (C + K_D) s = Y_p pi_tilde``, and ``V = s' M s / 2 + pi_tilde' Gamma^-1
pi_tilde / 2`` has ``V' = -s' K_D s <= 0`` (``dM/dt - 2 C`` skew): ``s -> 0``, so ``e -> 0``, the estimate bounded.

Two pieces: :class:`SlotineLi`, one per joint, the engine's law (``Lambda_j``, ``K_D,j``: its output is the
feedback torque ``-K_D,j s_j``, N m, and its ``work`` rows hold ``q_r'``, ``q_r''`` and ``s`` for the arm); and
:class:`PayloadAdaptation`, the arm's (``Gamma``, ``pi_hat(0)``, the projection), whose estimate is the arm
loop's controller state per arm (``payloadctl.arms.Structure.ADAPTIVE_COMPUTED_TORQUE``).

Parameter layout ``cp``: order, ``Lambda`` (1/s), ``K_D`` (N m s/rad). No controller state; ``work`` rows
``WORK_ROWS``.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import ArmUse, LawSpec, Range
from ._base import ControllerBase

SCRATCH_ROWS = (0.0,)
USES_MODEL = False  # never a model plant

N, SLOPE, DAMPING = range(3)
WORK_ROWS = ("reference_velocity", "reference_acceleration", "sliding_variable")
"""The ``work`` rows :func:`command` fills, which the arm loop reads: ``q_r'`` (rad/s), ``q_r''`` (rad/s^2), ``s``
(rad/s)."""

PARAMETERS = 10
"""The payload's inertial parameters: ``m, m c (3), I (6)`` (the order of :mod:`payloadctl.arms.regressor`)."""


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """``q_r' = q_d' - Lambda e``, ``q_r'' = q_d'' - Lambda e'``, ``s = q' - q_r'`` into ``work``; output ``-K_D s``."""
    for l in range(L):
        slope = cp[SLOPE * L + l]
        qr_dot = ref[L + l] + slope * (ref[l] - xm[l])  # q_d' - Lambda (q - q_d)
        qr_ddot = ref[2 * L + l] + slope * (ref[L + l] - xm[L + l])  # q_d'' - Lambda (q' - q_d')
        s = xm[L + l] - qr_dot
        work[l] = qr_dot
        work[L + l] = qr_ddot
        work[2 * L + l] = s
        u_out[l] = -cp[DAMPING * L + l] * s


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """The joint's part is static: the arm loop advances the payload estimate."""
    return


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The joint's part uses no payload (returns the true one)."""
    return m_true


@dataclass(frozen=True)
class SlotineLi(ControllerBase):
    """One joint of the adaptive computed torque: the sliding variable ``s = e' + Lambda e`` and the feedback torque
    ``-K_D s`` (N m); the arm's structure adds the model torque at the reference motion and adapts the payload.

    Parameters
    ----------
    order : int
        2 (q, q').
    slope : float
        Lambda, 1/s, > 0: the error's pole on the surface ``s = 0``.
    damping : float
        K_D, N m s/rad, > 0: the damping of the sliding variable.

    References
    ----------
    J.-J. E. Slotine and W. Li, "On the adaptive control of robot manipulators", Int. J. Robotics Research 6(3),
    1987, pp. 49-59; "Applied Nonlinear Control", Prentice Hall 1991, ch. 9.2.
    """

    order: int = 2
    slope: float = 10.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        if self.order != 2:
            raise ValueError(f"order={self.order!r} is not allowed; allowed: 2 (a joint of an arm: q, q')")
        v.positive("slope", self.slope, "1/s")
        v.positive("damping", self.damping, "N m s/rad")

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector ``[n, Lambda, K_D]``."""
        return np.array([self.order, self.slope, self.damping], dtype=float)

    def work_size(self) -> int:
        """The rows of ``WORK_ROWS``."""
        return len(WORK_ROWS)

    def init_state(self) -> np.ndarray:
        """Static: an empty state (the payload estimate is the arm's)."""
        return np.zeros(0)


@dataclass(frozen=True)
class PayloadAdaptation:
    """The arm's part of the adaptive computed torque: ``pi_hat' = -Gamma Y_p' s`` from ``pi_hat(0)``.

    Integrated by forward Euler at the sample time, with ``Y_p`` and ``s`` of the sample (as every law's state).

    Parameters
    ----------
    gains : tuple of 10 float
        The diagonal of ``Gamma``, >= 0 (0: that parameter fixed), in the parameter's unit squared per N m s
        (kg^2 / (N m s) for the mass).
    initial : tuple of 10 float
        ``pi_hat(0)``: mass (kg), first moment (kg m), inertia about the tool frame's origin (kg m^2), the order of
        :mod:`payloadctl.arms.regressor`; default zeros (the empty gripper).
    projection : bool
        Keep ``m_hat >= 0``: after each step a negative mass estimate is set to 0 (the projection onto ``m >= 0``
        in the metric of ``Gamma``, which for a diagonal ``Gamma`` moves the mass alone; it never increases the
        distance to a true payload, so the Lyapunov function keeps its bound). ``initial[0]`` must then be >= 0.
    """

    gains: tuple
    initial: tuple = (0.0,) * PARAMETERS
    projection: bool = True

    def __post_init__(self) -> None:
        for name in ("gains", "initial"):
            values = getattr(self, name)
            try:
                a = np.asarray(values, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ValueError(f"{name}={values!r} is not allowed; allowed: {PARAMETERS} numbers") from None
            if a.size != PARAMETERS or not np.all(np.isfinite(a)):
                raise ValueError(f"{name}={values!r} is not allowed; allowed: {PARAMETERS} finite numbers")
            object.__setattr__(self, name, tuple(float(x) for x in a))
        if min(self.gains) < 0:
            raise ValueError(f"gains={self.gains!r} is not allowed; allowed: numbers >= 0 (the diagonal of Gamma)")
        if not isinstance(self.projection, bool | np.bool_):
            raise ValueError(f"projection={self.projection!r} is not allowed; allowed: True or False")
        if self.projection and self.initial[0] < 0:
            raise ValueError(
                f"initial[0]={self.initial[0]!r} (mass) is not allowed with projection; allowed: a mass >= 0 kg"
            )

    @classmethod
    def scaled(cls, mass_gain: float, length: float, **kwargs) -> PayloadAdaptation:
        """``Gamma = mass_gain diag(1, l^2 (3), l^4 (6))``: the parameters in units of the length ``l`` (m) adapt
        alike.

        Parameters
        ----------
        mass_gain : float
            ``Gamma`` of the mass, kg^2 / (N m s), >= 0.
        length : float
            l, m, > 0: the payload's size (its first moment ~ m l, inertia ~ m l^2).
        **kwargs
            ``initial``, ``projection``.
        """
        g = v.nonnegative("mass_gain", mass_gain)
        ell = v.positive("length", length, "m")
        return cls(gains=(g, *(g * ell**2,) * 3, *(g * ell**4,) * 6), **kwargs)

    def floor(self) -> float:
        """The lowest mass estimate the adaptation keeps, kg: 0 with the projection, else -inf."""
        return 0.0 if self.projection else -math.inf


def _arm_joint_laws(inertias, torque_limits, design) -> tuple:
    """``Lambda_j = w`` and ``K_D,j = sliding_gain J_j w`` (w the bandwidth, rad/s): with the model exact the error
    of joint ``j`` then has its poles at ``-w`` and about ``-sliding_gain w``."""
    w, k = design.bandwidth, design.sliding_gain
    return tuple(SlotineLi(slope=w, damping=k * float(j) * w) for j in inertias)


LENGTH_FRACTION = 0.1
"""The payload size ``l`` of the default ``Gamma`` as a fraction of the arm's reach (0.07 m for the planar arm)."""


def _arm_adaptation(arm, home, inertias, design) -> PayloadAdaptation:
    """``Gamma_m = adaptation_rate / (y' K_D^-1 y)``, ``y`` the gravity torque of a unit load at the tool at the home
    pose (N m/kg, the payload regressor's mass column at rest): with the estimate ``Delta m`` off, the sliding
    variable settles at ``s = K_D^-1 y Delta m`` and the estimate then moves at ``adaptation_rate`` (1/s). Where the
    home pose has no gravity torque, ``y_i = |g| reach`` for every joint. First moment and inertia at the length
    :data:`LENGTH_FRACTION` ``reach``; the estimate starts at zero (the empty gripper)."""
    damping = np.array([p.damping for p in _arm_joint_laws(inertias, None, design)])
    q = np.asarray(home, dtype=float)
    y = arm.payload_regressor(q, np.zeros_like(q), np.zeros_like(q))[:, 0]
    weight = float(np.sum(y * y / damping))
    if not weight > 1e-12 * float(np.sum(1.0 / damping)):  # no gravity torque at home: the largest there could be
        weight = (float(np.linalg.norm(arm.gravity)) * float(arm.reach)) ** 2 * float(np.sum(1.0 / damping))
    if not weight > 0.0:
        raise ValueError(f"arm.gravity={tuple(arm.gravity)!r}: no gravity torque to scale Gamma by; allowed: g != 0")
    return PayloadAdaptation.scaled(design.adaptation_rate / weight, LENGTH_FRACTION * float(arm.reach))


SPEC = LawSpec(
    name="adaptive_ct",
    cls=SlotineLi,
    default=None,  # an arm structure only: the model of the arm's links and the adapted payload
    arm=ArmUse(
        _arm_joint_laws,
        structure="adaptive_computed_torque",
        adaptation=_arm_adaptation,
        space={
            "bandwidth": Range(2.0, 60.0, log=True),
            "sliding_gain": Range(0.1, 10.0, log=True),
            "adaptation_rate": Range(0.1, 100.0, log=True),
        },
    ),
)
"""Adaptive computed torque of Slotine and Li, ``adaptive_ct``: an arm controller only."""
