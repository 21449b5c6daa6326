import numpy as np
import pytest

from payloadctl.metrics import NAMES, evaluate, windows


def test_metrics_of_a_hand_computed_signal():
    Ts, N = 0.1, 20  # T = 2 s
    t = np.arange(N + 1) * Ts
    e = -t  # a ramp (sign must not matter)
    u = np.array([(-1.0) ** k for k in range(N)])
    m = evaluate(e, u, Ts, event_times=[1.0])
    assert m.max_abs_error == pytest.approx(2.0)
    assert m.iae == pytest.approx(1.0, rel=1e-12)  # (1/T) int_0^2 t dt, trapezoid is exact on a ramp
    # last 10 % of [0, 1) and [1, 2): the samples at 0.9 s and 1.9 s
    assert m.steady_state_error == pytest.approx((0.9 + 1.9) / 2, rel=1e-12)
    # last 1 s: samples at 1.0, ..., 1.9 s
    assert m.end_error == pytest.approx(np.mean(t[10:20]), rel=1e-12)
    assert m.control_effort == pytest.approx(N * Ts, rel=1e-12)  # u^2 = 1 held for 2 s
    assert m.total_variation == pytest.approx(2.0 * (N - 1))


def test_effort_is_exact_for_zero_order_hold():
    Ts = 1e-3
    u = np.linspace(0.02, 0.2, 1000)
    m = evaluate(np.zeros(1001), u, Ts)
    assert m.control_effort == pytest.approx(np.sum(u**2) * Ts, rel=1e-13)
    assert m.iae == 0.0 and m.max_abs_error == 0.0


def test_windows_between_events():
    ends, starts = windows([10.0, 25.0, 53.0, 53.1, 150.0], 100.0)
    np.testing.assert_allclose(ends, [10.0, 25.0, 53.0, 53.1, 100.0])
    np.testing.assert_allclose(starts, [9.0, 23.5, 50.2, 53.09, 95.31])


def test_names_and_bad_lengths():
    assert NAMES[0] == "max_abs_error" and len(NAMES) == 11
    assert NAMES[6:] == (
        "max_abs_state_error", "iae_state", "steady_state_error_state", "end_error_state", "input_limit_share"
    )  # fmt: skip
    with pytest.raises(ValueError, match="u has"):
        evaluate(np.zeros(5), np.zeros(5), 0.1)
