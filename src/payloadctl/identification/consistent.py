"""Physically consistent payload estimate: weighted least squares under a positive semidefinite pseudo-inertia.

A body's parameters ``pi = (m, h = m c, I)`` (inertia ``I`` about the frame's origin) are those of some mass
distribution only if its pseudo-inertia ``J = [[Sigma, h], [h', m]]``, ``Sigma = tr(I) / 2 * 1 - I``, is positive
semidefinite (Wensing, Kim and Slotine, "Linear matrix inequalities for physically consistent inertial parameter
identification", IEEE RA-L 2017). :func:`consistent_estimate` solves the semidefinite program

``minimise |W (A pi - b)|^2 + rho |D (pi - prior)|^2  subject to  J(pi) >= 0 (PSD)``

with cvxpy (optional dependency, ``pip install payloadctl[identify]``) and an open solver, Clarabel by default
(SCS also works). The small ``rho`` pins the directions the data do not determine (a planar arm's out-of-plane
parameters) to the nearest consistent values to ``prior``.
"""

from __future__ import annotations

import numpy as np

from .batch import PayloadEstimate, _check, identifiable, weighted_least_squares

SOLVERS = ("CLARABEL", "SCS")


def pseudo_inertia(pi) -> np.ndarray:
    """The pseudo-inertia of a body.

    Parameters
    ----------
    pi : array_like, shape (10,)
        The body's parameters (order of :mod:`payloadctl.arms.regressor`).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        ``J`` (kg m^2, kg m, kg); positive semidefinite for a physical body.
    """
    m, hx, hy, hz, xx, xy, yy, xz, yz, zz = np.asarray(pi, dtype=float).reshape(10)
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    out = np.zeros((4, 4))
    out[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out[:3, 3] = out[3, :3] = hx, hy, hz
    out[3, 3] = m
    return out


def _basis() -> list[np.ndarray]:
    """``J(e_k)`` for the unit vectors: ``J(pi) = sum_k pi_k J(e_k)`` (J is linear)."""
    return [pseudo_inertia(np.eye(10)[k]) for k in range(10)]


def consistent_estimate(
    y, tau_p, sigma=None, prior=None, rho: float = 1e-6, solver: str = "CLARABEL"
) -> PayloadEstimate:
    """The physically consistent estimate (the module's semidefinite program).

    Parameters
    ----------
    y : array_like, shape (T, n, 10)
        Payload regressor at the samples.
    tau_p : array_like, shape (T, n)
        Torque of the load, N m.
    sigma : array_like, shape (n,), optional
        Joint noise standard deviations, N m, for the weights; default the ordinary fit's residuals'.
    prior : array_like, shape (10,), optional
        Parameters the regularisation pulls the undetermined directions towards; default zero.
    rho : float
        Weight of the regularisation (>= 0): ``rho |D (pi - prior)|^2``, ``D^2`` the diagonal of ``A' W A``
        (floored at 1e-3 of its mean), so relative to each parameter's own information.
    solver : str
        ``"CLARABEL"`` or ``"SCS"``.

    Returns
    -------
    PayloadEstimate
        ``method="consistent"``; all 10 entries set (those outside ``columns``, which the data do not
        determine, by the constraint and ``prior``); the covariance is the weighted fit's (exact while no
        constraint is active).

    Raises
    ------
    ValueError
        For a solver not allowed, or when the solver fails.
    ImportError
        Without cvxpy.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver={solver!r} is not allowed; allowed: {', '.join(SOLVERS)}")
    if not (np.isfinite(rho) and rho >= 0.0):
        raise ValueError(f"rho={rho!r} is not allowed; allowed: a number >= 0")
    import cvxpy as cp

    y, b = _check(y, tau_p)
    cols = identifiable(y.reshape(-1, 10))
    s = _solve_sigma(y, b, cols) if sigma is None else np.asarray(sigma, dtype=float).reshape(y.shape[1])
    wls = weighted_least_squares(y, b, cols, s)
    w = 1.0 / s
    a = (y * w[None, :, None]).reshape(-1, 10)
    rhs = (b * w[None, :]).reshape(-1)
    g, c = a.T @ a, a.T @ rhs
    scale = float(np.trace(g)) / 10.0
    evals, evecs = np.linalg.eigh(g / scale)
    keep = evals > 1e-12 * evals.max()
    root = np.sqrt(evals[keep])[:, None] * evecs[:, keep].T  # root' root = g / scale on the range
    target = (evecs[:, keep].T @ (c / scale)) / np.sqrt(evals[keep])
    p0 = np.zeros(10) if prior is None else np.asarray(prior, dtype=float).reshape(10)
    pi = cp.Variable(10)
    j = cp.Variable((4, 4), PSD=True)
    basis = _basis()
    constraints = [j == sum(pi[k] * basis[k] for k in range(10))]
    d = np.sqrt(np.maximum(np.diag(g) / scale, 1e-3))  # each parameter's own scale (floored: undetermined ones)
    objective = cp.Minimize(cp.sum_squares(root @ pi - target) + rho * cp.sum_squares(cp.multiply(d, pi - p0)))
    problem = cp.Problem(objective, constraints)
    try:
        problem.solve(solver=solver)
    except cp.error.SolverError as exc:
        raise ValueError(
            f"solver={solver!r} failed ({exc}); allowed: an installed solver, e.g. pip install clarabel"
        ) from None
    if problem.status not in ("optimal", "optimal_inaccurate") or pi.value is None:
        raise ValueError(f"the semidefinite program ended {problem.status!r}; allowed: a solved problem")
    est = np.asarray(pi.value, dtype=float)
    residuals = b - y @ est
    return PayloadEstimate(est, wls.covariance, cols, residuals, residuals.std(axis=0), "consistent")


def _solve_sigma(y, b, cols) -> np.ndarray:
    """The ordinary fit's residual standard deviation per joint (N m), floored to stay positive."""
    from .batch import least_squares

    s = least_squares(y, b, cols).sigma
    return np.maximum(s, 1e-12 * max(float(s.max()), 1e-300))
