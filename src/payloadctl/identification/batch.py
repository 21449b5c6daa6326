"""Batch identification of a payload from a log: ordinary and weighted least squares on the stacked regressor.

The torque the load adds, ``tau_p = tau - ID(q, dq, ddq) - D dq`` (the measured torque less the known arm's
inverse dynamics and friction), is ``Y pi + e`` with ``Y`` the payload regressor
(:meth:`~payloadctl.arms.SerialArm.payload_regressor`) and ``pi`` the load's 10 parameters at the tool frame.
Stacking ``T`` samples of ``n`` joints gives an overdetermined system ``A pi = b`` of ``T n`` rows.

Only the identifiable columns are estimated (:func:`identifiable`: a column-pivoted QR decomposition of the unit
-column stacked regressor, rank by a relative tolerance; Gautier's numerical base parameters). A planar arm
identifies 4 of the 10 (mass, the two in-plane first moments and the inertia about the joint axes); the others
are reported as 0 with zero variance. Weighted least squares (Gautier and Khalil) weights each joint's rows by
``1 / sigma_j`` with ``sigma_j`` the joint's residual standard deviation from the ordinary fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class PayloadEstimate:
    """Estimated load parameters with their uncertainty.

    Parameters
    ----------
    parameters : numpy.ndarray, shape (10,)
        ``(m, m c (3), Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` at the tool frame: kg, kg m, kg m^2 (inertia about the tool
        point); 0 where not identifiable.
    covariance : numpy.ndarray, shape (10, 10)
        Covariance of ``parameters`` (units squared), ``(A' W A)^-1`` scaled by the residual variance; zero rows
        and columns where not identifiable.
    columns : tuple of int
        The identified entries of ``parameters``.
    residuals : numpy.ndarray, shape (T, n)
        ``tau_p - Y pi`` at the samples, N m.
    sigma : numpy.ndarray, shape (n,)
        Standard deviation of each joint's residuals, N m.
    method : str
        ``"ls"``, ``"wls"`` or ``"consistent"``.
    """

    parameters: np.ndarray
    covariance: np.ndarray
    columns: tuple[int, ...]
    residuals: np.ndarray
    sigma: np.ndarray
    method: str

    @property
    def mass(self) -> float:
        """Estimated mass, kg."""
        return float(self.parameters[0])

    @property
    def com(self) -> np.ndarray:
        """Estimated centre of mass, m, in the tool frame (``m c / m``; components not identified are 0)."""
        return self.parameters[1:4] / self.mass if self.mass != 0.0 else np.zeros(3)

    @property
    def std(self) -> np.ndarray:
        """Standard deviations of ``parameters`` (10,), from the diagonal of ``covariance``."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))


def identifiable(y, tol: float = 1e-8) -> tuple[int, ...]:
    """The identifiable columns of a stacked regressor, in increasing order.

    Column-pivoted QR of ``y`` with unit-norm columns (zero columns dropped first); a column is kept while
    ``|R_kk| > tol |R_00|``.

    Parameters
    ----------
    y : array_like, shape (rows, 10)
        The stacked regressor.
    tol : float
        Relative tolerance of the rank.

    Returns
    -------
    tuple of int
    """
    from scipy.linalg import qr

    a = np.asarray(y, dtype=float)
    norms = np.linalg.norm(a, axis=0)
    nonzero = np.flatnonzero(norms > tol * max(float(norms.max()), 1e-300))
    if nonzero.size == 0:
        return ()
    _, r, piv = qr(a[:, nonzero] / norms[nonzero], mode="economic", pivoting=True)
    d = np.abs(np.diag(r))
    rank = int(np.sum(d > tol * d[0]))
    return tuple(sorted(int(nonzero[p]) for p in piv[:rank]))


def payload_torque(arm, q, dq, ddq, tau) -> np.ndarray:
    """The load's torque: the measured torque less the known arm's, ``tau - ID(q, dq, ddq) - D dq``.

    Parameters
    ----------
    arm : SerialArm
        The arm without the load.
    q, dq, ddq : array_like, shape (T, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2).
    tau : array_like, shape (T, n)
        Measured joint torques, N m.

    Returns
    -------
    numpy.ndarray, shape (T, n)
        N m.
    """
    from ..arms.regressor import batch_inverse_dynamics

    q, dq, ddq, tau = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (q, dq, ddq, tau))
    if tau.shape != q.shape:
        raise ValueError(f"tau has shape {tau.shape}; allowed: the shape of q, {q.shape}")
    return tau - batch_inverse_dynamics(arm, q, dq, ddq) - arm.damping * dq


def _solve(y, b, columns, weights, method) -> PayloadEstimate:
    """Least squares on the rows of ``y`` (T, n, 10), ``b`` (T, n), joint weights ``weights`` (n,)."""
    cols = list(columns)
    if not cols:
        raise ValueError("columns=() is not allowed; allowed: at least one identifiable column (an excited arm)")
    t, n, _ = y.shape
    a = (y[:, :, cols] * weights[None, :, None]).reshape(t * n, len(cols))
    rhs = (b * weights[None, :]).reshape(-1)
    theta, *_ = np.linalg.lstsq(a, rhs, rcond=None)
    pi = np.zeros(10)
    pi[cols] = theta
    residuals = b - y @ pi
    dof = max(t * n - len(cols), 1)
    scale = float(np.sum((residuals * weights) ** 2)) / dof  # 1 for well-chosen weights
    cov = np.zeros((10, 10))
    cov[np.ix_(cols, cols)] = scale * np.linalg.pinv(a.T @ a)
    return PayloadEstimate(pi, cov, tuple(cols), residuals, residuals.std(axis=0), method)


def _check(y, b) -> tuple[np.ndarray, np.ndarray]:
    y, b = np.asarray(y, dtype=float), np.asarray(b, dtype=float)
    if y.ndim != 3 or y.shape[2] != 10 or b.shape != y.shape[:2]:
        raise ValueError(f"y, tau_p have shapes {y.shape}, {b.shape}; allowed: (T, n, 10) and (T, n)")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(b))):
        raise ValueError("y, tau_p are not allowed with non-finite entries; allowed: finite numbers")
    return y, b


def least_squares(y, tau_p, columns=None) -> PayloadEstimate:
    """Ordinary least squares: ``pi`` minimising ``|A pi - b|^2`` over the identifiable columns.

    Parameters
    ----------
    y : array_like, shape (T, n, 10)
        Payload regressor at the samples (:meth:`~payloadctl.arms.SerialArm.payload_regressor`).
    tau_p : array_like, shape (T, n)
        Torque of the load, N m (:func:`payload_torque`).
    columns : sequence of int, optional
        Columns to estimate; default :func:`identifiable` of the stacked ``y``.

    Returns
    -------
    PayloadEstimate
        Covariance ``s^2 (A' A)^-1``, ``s^2`` the residuals' variance pooled over joints.
    """
    y, b = _check(y, tau_p)
    cols = identifiable(y.reshape(-1, 10)) if columns is None else tuple(columns)
    return _solve(y, b, cols, np.ones(y.shape[1]), "ls")


def weighted_least_squares(y, tau_p, columns=None, sigma=None) -> PayloadEstimate:
    """Weighted least squares: each joint's rows weighted by ``1 / sigma_j``.

    Parameters
    ----------
    y : array_like, shape (T, n, 10)
        Payload regressor at the samples.
    tau_p : array_like, shape (T, n)
        Torque of the load, N m.
    columns : sequence of int, optional
        Columns to estimate; default :func:`identifiable` of the stacked ``y``.
    sigma : array_like, shape (n,), optional
        Joint noise standard deviations, N m (> 0); default the ordinary fit's residual standard deviations.

    Returns
    -------
    PayloadEstimate
        Covariance ``(A' W A)^-1`` scaled by the weighted residuals' variance (about 1).
    """
    y, b = _check(y, tau_p)
    cols = identifiable(y.reshape(-1, 10)) if columns is None else tuple(columns)
    if sigma is None:
        sigma = _solve(y, b, cols, np.ones(y.shape[1]), "ls").sigma
    s = np.asarray(sigma, dtype=float).reshape(y.shape[1])
    if not np.all(s > 0.0):
        raise ValueError(f"sigma={s.tolist()!r} is not allowed; allowed: numbers > 0 N m")
    return _solve(y, b, cols, 1.0 / s, "wls")
