"""Excitation trajectories: finite Fourier series, optimised for the condition number of the stacked regressor.

Each joint follows ``q_i(t) = q0_i + sum_k (a_ik / (w k)) sin(w k t) - (b_ik / (w k)) cos(w k t)``, ``k = 1..H``,
``w = 2 pi / period`` (Swevers, Ganseman, Tukel, De Schutter and Van Brussel, IEEE Trans. Robot. Autom. 1997):
periodic, with closed-form velocities and accelerations, band-limited to ``H`` harmonics.

:func:`design_excitation` chooses the coefficients ``a, b`` (``q0`` fixed, the arm's mid-range pose by default)
with ``scipy.optimize.minimize`` (SLSQP) to minimise ``log cond(Y_s)``, ``Y_s`` the payload regressor stacked
over ``samples`` instants of one period, restricted to the identifiable columns
(:func:`~payloadctl.identification.identifiable`) and each column scaled to unit norm (so the number is free of
the parameters' units), under inequality constraints
at the same instants: joint positions inside the arm's limits and within ``amplitude`` of ``q0``, speeds below
``max_speed``, accelerations below ``max_acceleration``, and the torques of the arm carrying ``nominal`` (kg, at
the tool) below 90 % of its torque limits (between the instants a bound may be exceeded slightly: sample
densely enough). The start is a random draw (``seed``) scaled into the constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arms.regressor import batch_inverse_dynamics
from .batch import identifiable


@dataclass(frozen=True, eq=False)
class FourierTrajectory:
    """A finite Fourier series per joint (see the module's docstring).

    Parameters
    ----------
    q0 : numpy.ndarray, shape (n,)
        Offset, rad.
    a, b : numpy.ndarray, shape (n, H)
        Coefficients of the velocity's sines and cosines, rad/s.
    period : float
        s (> 0); the base frequency is ``2 pi / period``.
    """

    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    period: float

    def __post_init__(self) -> None:
        q0 = np.array(self.q0, dtype=float).reshape(-1)
        a, b = np.array(self.a, dtype=float), np.array(self.b, dtype=float)
        n = q0.shape[0]
        if a.ndim != 2 or a.shape[0] != n or b.shape != a.shape or a.shape[1] < 1:
            raise ValueError(f"a, b have shapes {a.shape}, {b.shape}; allowed: both ({n}, H) with H >= 1")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(q0))):
            raise ValueError("q0, a, b are not allowed with non-finite entries; allowed: finite numbers")
        if not (np.isfinite(self.period) and self.period > 0.0):
            raise ValueError(f"period={self.period!r} is not allowed; allowed: a number > 0 s")
        for name, v in (("q0", q0), ("a", a), ("b", b)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "period", float(self.period))

    @property
    def harmonics(self) -> int:
        """Number of harmonics ``H``."""
        return int(self.a.shape[1])

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (rad), velocities (rad/s) and accelerations (rad/s^2) at times ``t`` (s), each (T, n)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2.0 * np.pi / self.period
        k = np.arange(1, self.harmonics + 1)
        s, c = np.sin(w * np.outer(t, k)), np.cos(w * np.outer(t, k))  # (T, H)
        wk = w * k
        q = self.q0 + s @ (self.a / wk).T - c @ (self.b / wk).T
        dq = c @ self.a.T + s @ self.b.T
        ddq = -s @ (self.a * wk).T + c @ (self.b * wk).T
        return q, dq, ddq


@dataclass(frozen=True)
class ExcitationDesign:
    """An optimised excitation and how it was found.

    Parameters
    ----------
    trajectory : FourierTrajectory
    condition : float
        Condition number of the unit-column stacked payload regressor (identifiable columns) at the design's
        instants.
    start_condition : float
        The same number for the random start.
    columns : tuple of int
        The identifiable columns of the payload regressor (order of :mod:`payloadctl.arms.regressor`).
    message : str
        scipy's report.
    """

    trajectory: FourierTrajectory
    condition: float
    start_condition: float
    columns: tuple[int, ...]
    message: str


def _unpack(z, q0, n, harmonics, period):
    a, b = z[: n * harmonics].reshape(n, harmonics), z[n * harmonics :].reshape(n, harmonics)
    return FourierTrajectory(q0, a, b, period)


def condition_number(arm, trajectory: FourierTrajectory, times, columns=None) -> float:
    """Condition number of the payload regressor stacked along a trajectory, each column scaled to unit norm.

    Parameters
    ----------
    arm : SerialArm
        The arm.
    trajectory : FourierTrajectory
        The motion.
    times : array_like, shape (T,)
        Instants, s.
    columns : sequence of int, optional
        Columns of the regressor to keep (default all 10).

    Returns
    -------
    float
        The ratio of the largest to the smallest singular value; inf for a rank-deficient matrix.
    """
    y = arm.payload_regressor(*trajectory.evaluate(times)).reshape(-1, 10)
    y = y[:, list(columns)] if columns is not None else y
    norms = np.linalg.norm(y, axis=0)
    if not np.all(norms > 0.0):
        return float("inf")
    s = np.linalg.svd(y / norms, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0.0 else float("inf")


def design_excitation(
    arm,
    period: float = 10.0,
    harmonics: int = 5,
    q0=None,
    amplitude: float = 1.0,
    max_speed: float = 2.0,
    max_acceleration: float = 10.0,
    nominal: float = 1.0,
    samples: int = 200,
    seed: int = 0,
    maxiter: int = 60,
) -> ExcitationDesign:
    """An excitation for payload identification on ``arm`` (method in the module's docstring).

    Parameters
    ----------
    arm : SerialArm
        The arm, its payload point at the tool.
    period : float
        Period of the series, s (the base frequency ``1 / period`` Hz).
    harmonics : int
        Harmonics per joint (>= 1).
    q0 : array_like, shape (n,), optional
        Centre of the motion, rad; default: mid-range of finite limits, else 0.
    amplitude : float
        Largest excursion from ``q0``, rad (> 0).
    max_speed, max_acceleration : float
        Bounds on every joint's speed (rad/s) and acceleration (rad/s^2), > 0.
    nominal : float
        Payload (kg, point mass at the tool) for the torque-limit constraint.
    samples : int
        Instants of the period at which the objective and the constraints are evaluated (>= 20).
    seed : int
        Seed of the random start.
    maxiter : int
        SLSQP iterations.

    Returns
    -------
    ExcitationDesign
    """
    from scipy.optimize import minimize

    n = arm.dof
    for name, value in (("period", period), ("amplitude", amplitude), ("max_speed", max_speed)):
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"{name}={value!r} is not allowed; allowed: a number > 0")
    if not (np.isfinite(max_acceleration) and max_acceleration > 0.0):
        raise ValueError(f"max_acceleration={max_acceleration!r} is not allowed; allowed: a number > 0 rad/s^2")
    if int(harmonics) != harmonics or harmonics < 1:
        raise ValueError(f"harmonics={harmonics!r} is not allowed; allowed: an integer >= 1")
    if int(samples) != samples or samples < 20:
        raise ValueError(f"samples={samples!r} is not allowed; allowed: an integer >= 20")
    lo, hi = arm.position_lower, arm.position_upper
    if q0 is None:
        q0 = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    q0 = np.asarray(q0, dtype=float).reshape(n)
    lower = np.maximum(lo, q0 - amplitude)
    upper = np.minimum(hi, q0 + amplitude)
    times = np.arange(samples) * (period / samples)
    rng = np.random.default_rng(seed)
    columns = identifiable(arm.payload_regressor(*_random_states(rng, arm, q0, amplitude)).reshape(-1, 10))
    limit = np.where(np.isfinite(arm.torque_limit), arm.torque_limit, np.inf)

    def constraints(z):
        q, dq, ddq = _unpack(z, q0, n, harmonics, period).evaluate(times)
        parts = [(q - lower).ravel(), (upper - q).ravel(), (max_speed - np.abs(dq)).ravel()]
        parts.append((max_acceleration - np.abs(ddq)).ravel())
        finite = np.isfinite(limit)
        if finite.any():
            tau = batch_inverse_dynamics(arm, q, dq, ddq, nominal)
            parts.append((0.9 * limit[finite] - np.abs(tau[:, finite])).ravel() / limit[finite].max())
        return np.concatenate(parts)

    def objective(z):
        c = condition_number(arm, _unpack(z, q0, n, harmonics, period), times, columns)
        return float(np.log(c)) if np.isfinite(c) else 1e3

    z = rng.normal(size=2 * n * harmonics) / np.tile(np.arange(1.0, harmonics + 1), 2 * n)  # decaying harmonics
    for _ in range(60):  # scale the start into the constraints
        if np.all(constraints(z) >= 0.0):
            break
        z *= 0.8
    start = objective(z)
    res = minimize(objective, z, method="SLSQP", constraints=[{"type": "ineq", "fun": constraints}],
                   options={"maxiter": maxiter, "ftol": 1e-6})  # fmt: skip
    best = res.x if res.fun <= start and np.all(constraints(res.x) >= -1e-6) else z
    trajectory = _unpack(best, q0, n, harmonics, period)
    return ExcitationDesign(
        trajectory, float(np.exp(objective(best))), float(np.exp(start)), tuple(int(c) for c in columns), res.message
    )


def _random_states(rng, arm, q0, amplitude, count=200):
    """Random states near ``q0`` for finding the identifiable columns."""
    n = arm.dof
    return q0 + rng.uniform(-amplitude, amplitude, (count, n)), rng.normal(size=(count, n)), rng.normal(size=(count, n))
