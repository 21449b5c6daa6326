"""Online payload estimation: recursive least squares with forgetting, and a CUSUM detector of payload changes.

At each sample ``k`` (rows ``Y_k`` (n x p), torque ``tau_k`` (n,)), with ``S = diag(sigma^2)`` the noise:

- prediction error ``e = tau_k - Y_k theta`` and its normalised size ``r = e' S^-1 e / n`` (about 1 while the
  load is the estimated one);
- CUSUM ``g = max(0, g + r - 1 - drift)`` (Page 1954); ``g > threshold`` is a detection: the covariance is reset
  to ``P0`` and ``g`` to 0, so that the estimate forgets the old load at once instead of at the rate of the
  forgetting factor; no new detection for ``holdoff`` samples;
- the update with forgetting ``lambda``: ``K = P Y' (lambda S + Y P Y')^-1``, ``theta += K e``,
  ``P = (P - K Y P) / lambda``.

The update is a numba kernel (:func:`rls_cusum_run`), one sample at a time, so that an arm law can call it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._jit import jit


@jit
def rls_cusum_run(data, state, settings, out):
    """Run the estimator over ``T`` samples in place.

    ``data = (y, tau)``: ``y`` (T, n, q), ``tau`` (T, n) N m; ``state = (theta, p)``: ``theta`` (q,) and ``p``
    (q, q), updated; ``settings = (p0, sigma, lam, threshold, drift, holdoff)``: ``p0`` (q, q) the covariance after
    a detection, ``sigma`` (n,) N m, ``lam`` the forgetting factor, ``threshold``, ``drift`` (dimensionless),
    ``holdoff`` samples; ``out = (thetas, stats, flags)``: ``thetas`` (T, q), ``stats`` (T,) the CUSUM, ``flags``
    (T,) 1 at a detection. Returns the CUSUM after the last sample.
    """
    y, tau = data
    theta, p = state
    p0, sigma, lam, threshold, drift, holdoff = settings
    thetas, stats, flags = out
    t_count, n, q = y.shape
    g, quiet = 0.0, 0
    for k in range(t_count):
        yk = y[k]
        e = tau[k] - yk @ theta
        r = 0.0
        for i in range(n):
            r += (e[i] / sigma[i]) ** 2
        g = max(0.0, g + r / n - 1.0 - drift)
        flags[k] = 0
        if quiet > 0:
            quiet -= 1
            g = 0.0
        elif g > threshold:
            flags[k] = 1
            p[:, :] = p0
            g, quiet = 0.0, holdoff
        py = p @ yk.T  # (q, n)
        s = yk @ py
        for i in range(n):
            s[i, i] += lam * sigma[i] ** 2
        gain = np.linalg.solve(s, py.T).T  # (q, n): P Y' S^-1, S symmetric
        theta += gain @ e
        p[:, :] = (p - gain @ py.T) / lam
        p[:, :] = 0.5 * (p + p.T)
        thetas[k] = theta
        stats[k] = g
    return g


@dataclass(frozen=True, eq=False)
class OnlineResult:
    """The online estimates over a log.

    Parameters
    ----------
    parameters : numpy.ndarray, shape (T, 10)
        Estimate after each sample (order of :mod:`payloadctl.arms.regressor`; 0 outside ``columns``).
    statistic : numpy.ndarray, shape (T,)
        CUSUM statistic.
    detections : numpy.ndarray of int
        Samples at which a payload change was detected.
    columns : tuple of int
        The estimated entries.
    """

    parameters: np.ndarray
    statistic: np.ndarray
    detections: np.ndarray
    columns: tuple[int, ...]


def online_estimate(
    y,
    tau_p,
    sigma,
    columns=None,
    forgetting: float = 0.999,
    threshold: float = 50.0,
    drift: float = 0.5,
    holdoff: int = 100,
    initial=None,
    initial_std=None,
) -> OnlineResult:
    """Recursive least squares with forgetting and change detection over a log (the module's method).

    Parameters
    ----------
    y : array_like, shape (T, n, 10)
        Payload regressor at the samples.
    tau_p : array_like, shape (T, n)
        Torque of the load, N m.
    sigma : array_like, shape (n,)
        Noise standard deviation of each joint's torque, N m (> 0).
    columns : sequence of int, optional
        Entries to estimate; default those :func:`~payloadctl.identification.identifiable` from the whole log.
    forgetting : float
        Forgetting factor ``lambda`` in (0, 1].
    threshold, drift : float
        CUSUM threshold (> 0) and drift (>= 0), in units of the normalised squared residual.
    holdoff : int
        Samples without a new detection after one (>= 0).
    initial : array_like, shape (10,), optional
        Starting estimate; default zero.
    initial_std : array_like, shape (10,), optional
        Standard deviations of the start, giving ``P0 = diag(std^2)`` (also after a detection); default 10 kg,
        1 kg m, 0.1 kg m^2.

    Returns
    -------
    OnlineResult
    """
    from .batch import _check, identifiable

    yy, b = _check(y, tau_p)
    n = yy.shape[1]
    s = np.asarray(sigma, dtype=float).reshape(n)
    if not np.all(s > 0.0):
        raise ValueError(f"sigma={s.tolist()!r} is not allowed; allowed: numbers > 0 N m")
    if not 0.0 < forgetting <= 1.0:
        raise ValueError(f"forgetting={forgetting!r} is not allowed; allowed: a number in (0, 1]")
    if not (threshold > 0.0 and drift >= 0.0 and int(holdoff) == holdoff and holdoff >= 0):
        raise ValueError(
            f"threshold={threshold!r}, drift={drift!r}, holdoff={holdoff!r} are not allowed; "
            "allowed: threshold > 0, drift >= 0, holdoff an integer >= 0"
        )
    cols = list(identifiable(yy.reshape(-1, 10)) if columns is None else columns)
    std = np.array([10.0, 1.0, 1.0, 1.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]) if initial_std is None else initial_std
    p0 = np.diag(np.asarray(std, dtype=float)[cols] ** 2)
    theta = np.zeros(10) if initial is None else np.array(initial, dtype=float).reshape(10)
    th = np.ascontiguousarray(theta[cols])
    count = yy.shape[0]
    thetas, stats, flags = np.empty((count, len(cols))), np.empty(count), np.zeros(count, dtype=np.int64)
    rls_cusum_run(
        (np.ascontiguousarray(yy[:, :, cols]), np.ascontiguousarray(b)), (th, p0.copy()),
        (p0, s, float(forgetting), float(threshold), float(drift), int(holdoff)), (thetas, stats, flags),
    )  # fmt: skip
    out = np.zeros((count, 10))
    out[:, cols] = thetas
    return OnlineResult(out, stats, np.flatnonzero(flags), tuple(cols))
