"""The project's own sin and exp: accurate to an ulp or two, NaN in, NaN out, and the same in plain Python."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from payloadctl._elementary import exp, sin
from payloadctl._jit import python_function


@numba.njit
def _table(x, which):
    out = np.empty_like(x)
    for i in range(x.size):
        out[i] = sin(x[i]) if which == 0 else exp(x[i])
    return out


def _ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.abs(ref))


@pytest.mark.parametrize(("low", "high", "bound"), [(0.0, math.pi, 1.0), (-1e4, 1e4, 2.0)])
def test_sin_is_within_its_ulp_bound(low, high, bound):
    x = np.random.default_rng(0).uniform(low, high, 200_000)
    assert _ulps(_table(x, 0), np.sin(x)).max() <= bound


def test_sin_near_pi_keeps_its_relative_accuracy():
    x = math.pi - np.logspace(-12, -1, 20_000)  # sin small: the reduction must be exact
    assert _ulps(_table(x, 0), np.sin(x)).max() <= 1.0


def test_exp_is_within_two_ulp_and_clamped():
    x = np.concatenate([np.random.default_rng(1).uniform(-708.0, 709.0, 200_000), np.linspace(-60.0, 0.0, 10_001)])
    assert _ulps(_table(x, 1), np.exp(x)).max() <= 2.0
    assert _table(np.array([-800.0]), 1)[0] == pytest.approx(math.exp(-708.0))


@pytest.mark.parametrize("which", [0, 1])
def test_nan_gives_nan(which):
    assert np.isnan(_table(np.array([np.nan]), which)[0])
    f = python_function(sin) if which == 0 else python_function(exp)
    assert math.isnan(f(math.nan))


def test_plain_python_gives_the_compiled_values_within_an_ulp():
    x = np.random.default_rng(2).uniform(-20.0, 20.0, 2_000)
    for which, f in ((0, python_function(sin)), (1, python_function(exp))):
        py = np.array([f(float(v)) for v in x])
        assert _ulps(py, _table(x, which)).max() <= 1.0
