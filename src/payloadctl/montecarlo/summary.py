"""Summary statistics of a Monte Carlo batch: percentiles, divergence rate, bootstrap intervals for the medians."""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ..metrics import NAMES
from ..simulation import BatchResult, Status
from ..simulation.batch import BatchLike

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
    return bootstrap_median_intervals([values], confidence, resamples, seed)[0]


def bootstrap_median_intervals(
    samples, confidence: float = 0.95, resamples: int = 1000, seed: int = 0
) -> list[tuple[float, float]]:
    """:func:`bootstrap_median_interval` of each array of ``samples``, each with the same ``seed``.

    Sample sets of one size share their resampling draws (the same seed draws the same indices), so a summary of
    many metrics draws once. Each resample's median is found from the counts of the drawn indices, walking the
    sorted samples up to the middle, the same number ``numpy.median`` gives for the drawn values.

    Parameters
    ----------
    samples : sequence of arrays, each of shape (n_i,)
        Finite samples (each in the units of its metric).
    confidence, resamples, seed :
        As :func:`bootstrap_median_interval`.

    Returns
    -------
    list of (low, high)
        One interval per array, in order.
    """
    xs = [np.asarray(v, dtype=float).reshape(-1) for v in samples]
    for x in xs:
        if not np.all(np.isfinite(x)):
            raise ValueError(
                f"values={x[~np.isfinite(x)][:3]!r}... are not allowed; allowed: finite samples (drop NaN, inf first)"
            )
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r} is not allowed; allowed: a number in (0, 1)")
    if int(resamples) < 1:
        raise ValueError(f"resamples={resamples!r} is not allowed; allowed: an integer >= 1")
    out: list[tuple[float, float]] = [(float("nan"), float("nan"))] * len(xs)
    by_size: dict[int, list[int]] = {}
    for i, x in enumerate(xs):
        if x.size and np.all(x == x[0]):
            out[i] = (float(x[0]), float(x[0]))
        elif x.size:
            by_size.setdefault(x.size, []).append(i)
    alpha = 0.5 * (1.0 - confidence)
    for n, members in by_size.items():
        orders = np.stack([np.argsort(xs[i], kind="stable") for i in members])
        ordered = np.stack([xs[i][o] for i, o in zip(members, orders, strict=True)])
        medians = np.empty((len(members), int(resamples)))
        rng = np.random.default_rng(seed)
        block = max(1, 2_000_000 // n)  # at most ~16 MB of indices at a time
        for lo in range(0, int(resamples), block):
            hi = min(lo + block, int(resamples))
            _resample_medians(rng.integers(0, n, size=(hi - lo, n)), orders, ordered, medians, lo)
        for i, row in zip(members, medians, strict=True):
            low, high = np.quantile(row, [alpha, 1.0 - alpha])
            out[i] = (float(low), float(high))
    return out


@jit
def _resample_medians(idx, orders, ordered, medians, first):
    """``medians[m, first + r]``: the median of sample set ``m`` drawn at the indices ``idx[r]``.

    ``orders[m]`` sorts set ``m`` into ``ordered[m]``. With ``c_j`` how often the j-th smallest value was drawn,
    the k-th smallest drawn value (from 0) is the first ``ordered[m, j]`` whose running count exceeds k; the
    median is that for k = n // 2, averaged with k - 1 for even n (numpy's median of the drawn values).
    """
    n = idx.shape[1]
    k = n // 2
    counts = np.zeros(n, dtype=np.int64)
    for r in range(idx.shape[0]):
        counts[:] = 0
        for j in range(n):
            counts[idx[r, j]] += 1
        for m in range(orders.shape[0]):
            c = 0
            j = 0
            while c <= k - 1:  # the (k-1)-th smallest drawn value
                c += counts[orders[m, j]]
                j += 1
            below = ordered[m, j - 1]
            while c <= k:  # the k-th
                c += counts[orders[m, j]]
                j += 1
            mid = ordered[m, j - 1]
            medians[m, first + r] = mid if n % 2 == 1 else (below + mid) / 2.0


def summarize(
    result: BatchLike, confidence: float = 0.95, resamples: int = 1000, seed: int = 0, feasible=None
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
        From :func:`payloadctl.montecarlo.run_montecarlo` (or any batch: anything with its ``status`` and
        ``column``).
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
    columns = [result.column(name)[ok] for name in NAMES]
    columns = [x[np.isfinite(x)] for x in columns]
    intervals = bootstrap_median_intervals(columns, confidence, resamples, seed)
    for name, x, (lo, hi) in zip(NAMES, columns, intervals, strict=True):
        if x.size:
            med, p5, p95 = (float(q) for q in np.percentile(x, [50, 5, 95]))
        else:
            med = p5 = p95 = float("nan")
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
