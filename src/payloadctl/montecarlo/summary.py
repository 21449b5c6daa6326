"""Summary statistics of a Monte Carlo batch: percentiles, divergence rate, bootstrap intervals for the medians."""

from __future__ import annotations

import numpy as np

from ..metrics import NAMES
from ..simulation import BatchResult, Status

STATISTICS = ("median", "p5", "p95", "median_ci_low", "median_ci_high")
"""Per-metric statistics in :func:`summarize`, keys ``<metric>_<statistic>``."""


def bootstrap_median_interval(
    values, confidence: float = 0.95, resamples: int = 1000, seed: int = 0
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval for the median of ``values``.

    Parameters
    ----------
    values : array, shape (n,)
        Finite samples (units of the metric).
    confidence : float
        Coverage of the interval, in (0, 1).
    resamples : int
        Bootstrap resamples (drawn in blocks, so memory stays O(n)).
    seed : int
        Seed of the resampling; the same seed gives the same interval.

    Returns
    -------
    (low, high) : float
        NaN, NaN for no samples; the value itself twice for one sample or identical samples.
    """
    x = np.asarray(values, dtype=float).reshape(-1)
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r} is not allowed; allowed: a number in (0, 1)")
    if int(resamples) < 1:
        raise ValueError(f"resamples={resamples!r} is not allowed; allowed: an integer >= 1")
    if x.size == 0:
        return float("nan"), float("nan")
    if np.all(x == x[0]):
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    medians = np.empty(int(resamples))
    block = max(1, 2_000_000 // x.size)  # at most ~16 MB of indices at a time
    for lo in range(0, medians.size, block):
        hi = min(lo + block, medians.size)
        idx = rng.integers(0, x.size, size=(hi - lo, x.size))
        medians[lo:hi] = np.median(x[idx], axis=1)
    alpha = 0.5 * (1.0 - confidence)
    low, high = np.quantile(medians, [alpha, 1.0 - alpha])
    return float(low), float(high)


def summarize(
    result: BatchResult, confidence: float = 0.95, resamples: int = 1000, seed: int = 0, feasible=None
) -> dict[str, float]:
    """Flat summary of a Monte Carlo batch, one float per key.

    For every metric ``m`` of :data:`payloadctl.metrics.NAMES` (units: max|e|, IAE, |e|ss and |e|end in rad,
    control effort in m^2 s or V^2 s, total variation in m or V), over the runs that did **not** diverge:

    - ``m_median``, ``m_p5``, ``m_p95``: median and 5th / 95th percentiles (linear interpolation, numpy's
      default);
    - ``m_median_ci_low``, ``m_median_ci_high``: percentile-bootstrap ``confidence`` interval of the median
      (``resamples`` resamples, fixed ``seed``: deterministic).

    All of them are NaN when every run diverged. Plus ``divergence_rate`` (fraction of runs flagged as diverged,
    0..1), ``runs`` (number of runs) and ``diverged`` (number of diverged runs), split by the runs' feasibility:
    ``failure_rate`` / ``failed`` (diverged although the true plant could hold its payloads: the law failed) and
    ``infeasible_rate`` / ``infeasible`` (diverged where no admissible input could hold them: physics).

    Parameters
    ----------
    result : BatchResult
        From :func:`payloadctl.montecarlo.run_montecarlo` (or any batch).
    confidence, resamples, seed :
        Bootstrap settings, see :func:`bootstrap_median_interval`.
    feasible : array of bool, shape (runs,), or None
        Per run, whether its plant can hold its payloads (``payloadctl.feasibility.feasible``); None counts
        every run as feasible.

    Returns
    -------
    dict[str, float]
        Keys as above, e.g. ``iae_median``, ``max_abs_error_p95``, ``divergence_rate``.
    """
    ok = np.asarray(result.status) == Status.OK
    out: dict[str, float] = {}
    for name in NAMES:
        x = result.column(name)[ok]
        x = x[np.isfinite(x)]
        if x.size:
            med, p5, p95 = (float(q) for q in np.percentile(x, [50, 5, 95]))
        else:
            med = p5 = p95 = float("nan")
        lo, hi = bootstrap_median_interval(x, confidence, resamples, seed)
        out.update(
            {
                f"{name}_median": med,
                f"{name}_p5": p5,
                f"{name}_p95": p95,
                f"{name}_median_ci_low": lo,
                f"{name}_median_ci_high": hi,
            }
        )
    n = len(result)
    out["runs"] = float(n)
    out["diverged"] = float(n - int(ok.sum()))
    out["divergence_rate"] = float(1.0 - ok.mean()) if n else float("nan")
    feas = np.ones(n, dtype=bool) if feasible is None else np.asarray(feasible, dtype=bool)
    if feas.shape != ok.shape:
        raise ValueError(f"feasible has {feas.size} entries; allowed: one per run ({n})")
    out["failed"] = float(np.sum(~ok & feas))
    out["infeasible"] = float(np.sum(~ok & ~feas))
    out["failure_rate"] = out["failed"] / n if n else float("nan")
    out["infeasible_rate"] = out["infeasible"] / n if n else float("nan")
    return out


def concatenate(results) -> BatchResult:
    """One :class:`BatchResult` from batches run in chunks (in order).

    Parameters
    ----------
    results : sequence of BatchResult
        The chunks, in run order.

    Returns
    -------
    BatchResult
        Their rows, concatenated; final states padded with zeros to the widest.
    """
    results = list(results)
    if not results:
        raise ValueError("results=[] is not allowed; allowed: at least one batch")
    width = max(r.final_states.shape[1] for r in results)
    states = [np.pad(r.final_states, ((0, 0), (0, width - r.final_states.shape[1]))) for r in results]
    return BatchResult(
        metrics=np.concatenate([r.metrics for r in results]),
        status=np.concatenate([r.status for r in results]),
        diverged_at=np.concatenate([r.diverged_at for r in results]),
        final_states=np.concatenate(states),
    )
