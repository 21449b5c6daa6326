"""Schedule's plain-float path and the packing helpers equal their numpy definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payloadctl import metrics as mt
from payloadctl.schedules import Schedule

finite = st.floats(-1e6, 1e6, allow_nan=False)
times = st.lists(st.floats(0.0, 1e3, allow_nan=False), min_size=0, max_size=12)


def _numpy_windows(event_times, duration, fraction=0.1):
    """The definition of ``metrics.windows``: numpy's unique, diff and arithmetic."""
    ev = np.unique(np.asarray([t for t in event_times if 0.0 < t < duration], dtype=float))
    edges = np.concatenate([[0.0], ev, [duration]])
    ends = edges[1:]
    return ends, ends - fraction * np.diff(edges)


@settings(max_examples=200, deadline=None)
@given(times, st.floats(1e-3, 2e3, allow_nan=False))
def test_windows_equal_numpys_bitwise(events, duration):
    ends, starts = mt.windows(events, duration)
    ref_ends, ref_starts = _numpy_windows(events, duration)
    assert ends.dtype == ref_ends.dtype and np.array_equal(ends, ref_ends)
    assert np.array_equal(starts, ref_starts)


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=1, max_size=8), st.lists(st.floats(1e-6, 10.0), min_size=0, max_size=7))
def test_plain_floats_and_numpy_scalars_give_the_same_schedule(values, steps):
    t = [0.0]
    for d in steps[: len(values) - 1]:
        t.append(t[-1] + d)
    values = values[: len(t)]
    if len(set(t)) != len(t):  # steps too small to change the sum
        return
    plain = Schedule(tuple(t), tuple(values))
    other = Schedule(tuple(np.asarray(t)), tuple(np.asarray(values)))  # numpy scalars: the numpy path
    assert plain == other
    assert all(type(x) is float for x in plain.times + plain.values + other.times + other.values)


@pytest.mark.parametrize(
    "t, y, word",
    [
        ((0.0, 1.0, 1.0), (1.0, 2.0, 3.0), "strictly increasing"),
        ((0.5,), (1.0,), "starting at 0"),
        ((0.0, math.inf), (1.0, 2.0), "strictly increasing"),
        ((0.0, 1.0), (1.0, math.nan), "finite numbers"),
        ((0.0, 1.0), (1.0,), "equally long"),
        ((), (), "equally long"),
    ],
)
def test_bad_schedules_are_refused_on_both_paths(t, y, word):
    with pytest.raises(ValueError, match=word):
        Schedule(t, y)
    with pytest.raises(ValueError, match=word):
        Schedule(tuple(np.asarray(t, dtype=float)), tuple(np.asarray(y, dtype=float)))


def test_a_zero_constant_is_shared_and_a_negative_zero_is_kept():
    assert Schedule.constant(0.0) is Schedule.constant(0)
    neg = Schedule.constant(-0.0)
    assert math.copysign(1.0, neg.values[0]) < 0
