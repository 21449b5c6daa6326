"""The league's statistics for learned methods against hand computations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from payloadctl.learning.stats import interquartile_mean, probability_of_improvement, stratified_bootstrap


def test_interquartile_mean_by_hand_and_as_scipy():
    assert interquartile_mean([8, 1, 2, 7, 3, 6, 4, 5]) == 4.5  # cut 2 each end: mean of 3, 4, 5, 6
    assert interquartile_mean([1, 2, 3, 100]) == 2.5  # cut 1 each end
    x = np.random.default_rng(0).lognormal(size=37)
    assert interquartile_mean(x) == pytest.approx(stats.trim_mean(x, 0.25), rel=1e-14)
    with pytest.raises(ValueError, match="non-finite"):
        interquartile_mean([1.0, np.nan])


def test_the_bootstrap_is_stratified():
    """Two strata of constant scores 0 and 100, three each: every stratified replicate keeps three of each, so the
    mean is 50 in every replicate; an unstratified draw would move it."""
    point, lo, hi = stratified_bootstrap([[0.0] * 3, [100.0] * 3], statistic=np.mean, reps=200)
    assert point == lo == hi == 50.0
    point, lo, hi = stratified_bootstrap([[0.0, 0.0, 0.0, 100.0, 100.0, 100.0]], statistic=np.mean, reps=200)
    assert point == 50.0 and lo < 50.0 < hi


def test_the_bootstrap_interval_by_hand():
    """One stratum of two scores: each replicate is one of (a, a), (a, b), (b, a), (b, b) with the generator's
    draws, here recomputed by hand from the same generator."""
    scores = np.array([1.0, 3.0])
    point, lo, hi = stratified_bootstrap([scores], statistic=np.mean, reps=50, confidence=0.5, seed=7)
    rng = np.random.default_rng(7)
    means = [scores[rng.integers(0, 2, 2)].mean() for _ in range(50)]
    assert point == 2.0
    assert (lo, hi) == tuple(np.quantile(means, [0.25, 0.75]))
    assert set(means) <= {1.0, 2.0, 3.0}


def test_probability_of_improvement_by_hand():
    assert probability_of_improvement([1, 2], [3, 4]) == 1.0
    assert probability_of_improvement([1, 3], [2, 4]) == 0.75  # 1<2, 1<4, 3<4 of four pairs
    assert probability_of_improvement([1, 3], [3, 4]) == 0.875  # the tie 3 = 3 counts one half
    assert probability_of_improvement([1, 3], [2, 4], lower_is_better=False) == 0.25
