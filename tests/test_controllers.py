import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import payloadctl as pc
from payloadctl.controllers import feedback_from_poles, lyapunov_p
from payloadctl.controllers.sliding_mode import SATURATION, SIGN, TANH, switching


def test_lyapunov_p_for_the_papers_q():
    P = lyapunov_p((20.0, 100.0), (2000.0, 20.0))
    np.testing.assert_allclose(P, [[300.0, 10.0], [10.0, 1.0]], rtol=1e-12)
    np.testing.assert_allclose(pc.AdaptiveFuzzy().pn(), [10.0, 1.0], rtol=1e-12)
    # Q = I gives a very different p_n (see docs/paper.rst)
    assert not np.allclose(lyapunov_p((20.0, 100.0), (1.0, 1.0))[:, -1], [10.0, 1.0], rtol=0.5)


def test_importing_the_package_leaves_scipy_linalg_to_the_first_lyapunov_solve():
    """``import payloadctl`` does not import ``scipy.linalg`` (0.25 s of every command that compiles nothing, such as
    ``--version`` or a refused option); ``lyapunov_p`` imports it when it solves eq. (11)."""
    import subprocess
    import sys

    code = (
        "import sys, payloadctl\n"
        "assert 'scipy.linalg' not in sys.modules\n"
        "payloadctl.controllers.lyapunov_p((20.0, 100.0), (2000.0, 20.0))\n"
        "assert 'scipy.linalg' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_p_n_can_be_given_directly_and_poles_give_coefficients():
    assert tuple(pc.AdaptiveFuzzy(p_n=(3.0, 2.0)).pn()) == (3.0, 2.0)
    assert feedback_from_poles([-10, -10]) == pytest.approx((20.0, 100.0))
    afc = pc.AdaptiveFuzzy.from_poles([-0.3, -49.7])
    assert afc.feedback == pytest.approx((50.0, 14.91))
    with pytest.raises(ValueError, match="poles"):
        feedback_from_poles([1.0, -2.0])


def test_design_reproduces_the_papers_numbers():
    d = pc.design_sliding_mode(pc.DelftArm(), decimals=2)
    assert (d.f0, d.g0) == (24.52, -226.59)
    assert (d.f_min, d.f_max) == (21.23, 24.52)
    assert (d.g_abs_min, d.g_abs_max) == (115.28, 760.71)
    assert d.beta == 2.56
    assert d.gain_bound_intercept == pytest.approx(8.59, abs=5e-3)
    assert d.gain_bound_slope == 2.56
    assert d.gain_bound(1.0) == pytest.approx(8.59 + 2.56, abs=5e-3)


def test_design_without_truncation_matches_paper_md():
    d = pc.design_sliding_mode(pc.DelftArm())
    assert d.f0 == pytest.approx(24.525, abs=1e-12)
    assert d.g0 == pytest.approx(-226.596, abs=1e-3)
    assert d.beta == pytest.approx(2.5687, abs=1e-4)
    assert d.u_eq == pytest.approx(0.1082, abs=1e-4)
    with pytest.raises(ValueError, match="angle_range"):
        pc.design_sliding_mode(pc.DelftArm(), angle_range=(0.0, math.pi))


@settings(deadline=None)
@given(s=st.floats(-1e6, 1e6))
def test_switching_functions_are_odd_and_bounded(s):
    for code in (SATURATION, TANH):
        assert abs(switching(code, s)) <= 1.0
        assert switching(code, -s) == -switching(code, s)
    assert switching(SIGN, s) == (1.0 if s >= 0 else -1.0)


def test_sgn_of_zero_is_plus_one():
    assert switching(SIGN, 0.0) == 1.0


def test_smc_law_sign_for_negative_and_positive_gain():
    ref = np.array([1.0, 0.0, 0.0])
    x = np.array([0.9, 0.0])  # e > 0, sigma > 0
    neg = pc.SlidingMode(gain=0.1, boundary_layer=1e-9, nominal_drift=0.0, nominal_gain=-100.0)
    u_neg, _ = neg.step(x, ref, neg.init_state(), sample_time=1e-3)
    assert u_neg == pytest.approx(-0.1)  # u_eq = 0, switching term -k sgn(sigma) for g0 < 0
    pos = pc.SlidingMode(gain=0.1, boundary_layer=1e-9, nominal_drift=0.0, nominal_gain=100.0)
    u_pos, _ = pos.step(x, ref, pos.init_state(), sample_time=1e-3)
    assert u_pos == pytest.approx(0.1)


def test_afc_step_returns_new_state_and_leaves_input_untouched():
    afc = pc.AdaptiveFuzzy()
    s0 = afc.init_state()
    s0_copy = s0.copy()
    u, s1 = afc.step([1.0, 0.0], [1.2, 0.0, 0.0], s0, sample_time=1e-3, input_limits=(0.02, 0.2))
    np.testing.assert_array_equal(s0, s0_copy)
    assert 0.02 <= u <= 0.2
    wf, wg = afc.split_state(s1)
    # e = 0.2 > 0, e_s = 10 e > 0: w_f decreases (eq. 13), w_g decreases with u > 0 (eq. 14)
    assert np.all(wf <= 0) and np.any(wf < 0)
    assert np.all(wg <= -226.59)
    phi = afc.basis([1.0, 0.0])
    np.testing.assert_allclose(wf, -10.0 * 2.0 * phi * 1e-3, rtol=1e-12)
    np.testing.assert_allclose(wg, -226.59 - 500.0 * 2.0 * phi * u * 1e-3, rtol=1e-12)


def test_projection_keeps_g_weights_beyond_the_bound():
    afc = pc.AdaptiveFuzzy(initial_g_weights=-10.0)
    _, s1 = afc.step([1.0, 0.0], [0.8, 0.0, 0.0], afc.init_state(), sample_time=1e-3, input_limits=(0.02, 0.2))
    _, wg = afc.split_state(s1)
    assert np.all(wg <= -10.0)
    pos = pc.AdaptiveFuzzy(gain_sign=1, gain_bound=1.0, initial_g_weights=1.0)
    _, s2 = pos.step([1.0, 0.0], [1.2, 0.0, 0.0], pos.init_state(), sample_time=1.0, input_limits=(-10, 10))
    assert np.all(pos.split_state(s2)[1] >= 1.0)


def test_leakage_pulls_weights_back():
    afc = pc.AdaptiveFuzzy(leakage=2.0, learning_rate_f=0.0, learning_rate_g=0.0, initial_f_weights=1.0)
    s = afc.init_state()
    s[:11] = 3.0
    _, s1 = afc.step([1.0, 0.0], [1.0, 0.0, 0.0], s, sample_time=0.1)
    np.testing.assert_allclose(s1[:11], 3.0 - 0.1 * 2.0 * 2.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(feedback=(-1.0, 2.0)), "feedback"),
        (dict(learning_rate_f=-1.0), "learning_rate_f"),
        (dict(gain_sign=0), "gain_sign"),
        (dict(initial_g_weights=5.0), "initial_g_weights"),
        (dict(p_n=(1.0,)), "p_n"),
    ],
)
def test_afc_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        pc.AdaptiveFuzzy(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(switching="bang"), "switching='bang'"),
        (dict(switching=7), "switching=7"),
        (dict(boundary_layer=0.0), "boundary_layer"),
        (dict(nominal_gain=0.0), "nominal_gain"),
        (dict(gain=-1.0), "gain"),
    ],
)
def test_smc_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        pc.SlidingMode(**kwargs)
