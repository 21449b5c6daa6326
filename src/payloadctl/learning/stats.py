"""Aggregates fit for learned methods, as the rliable authors recommend: IQM, stratified bootstrap, P(improvement).

R. Agarwal, M. Schwarzer, P. S. Castro, A. Courville and M. G. Bellemare, "Deep reinforcement learning at the
edge of the statistical precipice", NeurIPS 2021. Scores here are costs (IAE, rad: lower is better); the
statistics themselves do not care, :func:`probability_of_improvement` takes the direction.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


def interquartile_mean(scores) -> float:
    """Mean of the middle 50 % of ``scores`` (all entries, flattened): ``scipy.stats.trim_mean(x, 0.25)``.

    Of ``n`` scores, ``floor(n / 4)`` are cut from each end (as scipy and rliable do).

    Parameters
    ----------
    scores : array_like
        Finite numbers (NaN is refused: count failed runs separately).

    Returns
    -------
    float
    """
    x = np.sort(np.asarray(scores, dtype=float).reshape(-1))
    if x.size == 0 or not np.all(np.isfinite(x)):
        raise ValueError(f"scores of size {x.size} with non-finite entries is not allowed; allowed: finite, >= 1")
    cut = int(0.25 * x.size)
    return float(np.mean(x[cut : x.size - cut]))


def stratified_bootstrap(
    strata: Sequence,
    statistic: Callable = interquartile_mean,
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """The statistic of the pooled scores and its percentile interval from a bootstrap stratified by ``strata``.

    Each replicate draws, in every stratum (a task: here, a group of scenarios), as many scores as it has, with
    replacement, and applies ``statistic`` to the pooled draw; the interval is the ``(1 - confidence) / 2`` and
    ``(1 + confidence) / 2`` quantiles of the replicates.

    Parameters
    ----------
    strata : sequence of array_like
        The scores of each stratum (training seeds x scenarios of a group, flattened).
    statistic : callable
        ``statistic(pooled scores) -> float``; the interquartile mean by default.
    reps : int
        Bootstrap replicates, >= 1.
    confidence : float
        In (0, 1).
    seed : int
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    (float, float, float)
        The statistic of all scores, the interval's low and high ends.
    """
    groups = [np.asarray(s, dtype=float).reshape(-1) for s in strata]
    if not groups or any(g.size == 0 for g in groups):
        raise ValueError("strata with an empty stratum (or none) is not allowed; allowed: every stratum >= 1 score")
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise ValueError(f"reps={reps!r} is not allowed; allowed: an integer >= 1")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence={confidence!r} is not allowed; allowed: 0 < confidence < 1")
    rng = np.random.default_rng(seed)
    point = statistic(np.concatenate(groups))
    reps_out = np.empty(reps)
    for r in range(reps):
        draw = [g[rng.integers(0, g.size, g.size)] for g in groups]
        reps_out[r] = statistic(np.concatenate(draw))
    lo, hi = np.quantile(reps_out, [(1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0])
    return float(point), float(lo), float(hi)


def probability_of_improvement(x, y, lower_is_better: bool = True) -> float:
    """``P(X better than Y)`` of one score of ``x`` against one of ``y``, ties counting one half.

    The Mann-Whitney U statistic over ``len(x) len(y)`` pairs (rliable's, for one task).

    Parameters
    ----------
    x, y : array_like
        Scores of two methods.
    lower_is_better : bool
        True for costs (IAE).

    Returns
    -------
    float
        In [0, 1].
    """
    a = np.asarray(x, dtype=float).reshape(-1, 1)
    b = np.asarray(y, dtype=float).reshape(1, -1)
    if a.size == 0 or b.size == 0:
        raise ValueError("x or y is empty; allowed: at least one score each")
    better = (a < b) if lower_is_better else (a > b)
    return float(np.mean(better + 0.5 * (a == b)))
