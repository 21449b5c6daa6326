"""The baseline laws against plain numpy transcriptions of their equations and against closed-form behaviour.

The kernels run in the plain-Python closed loop of ``_law_harness`` (the loop's model rows, command, actuator
limits, update with the applied input).
"""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.controllers.adaptive_gain_smc import AdaptiveGainSMC
from payloadctl.controllers.computed_torque import ComputedTorque
from payloadctl.controllers.payload_estimation import PayloadEstimator
from payloadctl.controllers.pid import PID
from payloadctl.controllers.robust_fuzzy import RobustFuzzy
from payloadctl.controllers.super_twisting import SuperTwisting

sys.path.insert(0, str(Path(__file__).parent))
from _law_harness import closed_loop, law_step, model_rows  # noqa: E402

ARM = pc.DelftArm()
HALF_PI = math.pi / 2


def _double_integrator(**kwargs):
    return pc.InputAffinePlant(order=2, f_function=lambda x, m: 0.0, g_function=lambda x, m: 1.0, **kwargs)


def _samples(rng, count=5):
    """Random measured states near the arm's range and references (y_r, y_r', y_r'')."""
    for _ in range(count):
        x = np.array([rng.uniform(0.9, 2.2), rng.uniform(-1.0, 1.0)])
        ref = np.array([rng.uniform(0.9, 2.2), rng.uniform(-1.0, 1.0), rng.uniform(-3.0, 3.0)])
        yield x, ref


def _sat(s):
    return float(np.clip(s, -1.0, 1.0))


# ------------------------------------------------------------------------------------------------------ PID
def test_pid_samples_follow_the_equations():
    pid = PID()
    rng = np.random.default_rng(1)
    dt = 1e-3
    state = pid.init_state()
    integral, y_f = pid.initial_integral, None
    for x, ref in _samples(rng, 6):
        y = x[0]
        y_f = y if y_f is None else y_f  # the filter starts at the first measurement
        e = ref[0] - y
        v = pid.proportional_gain * e + integral - pid.derivative_gain * (y - y_f) / pid.derivative_filter
        u = float(np.clip(v, ARM.input_min, ARM.input_max))
        u_cmd, u_app, state, _ = law_step(pid, x, ref, state, 1.0, dt, (ARM.input_min, ARM.input_max))
        assert u_cmd == pytest.approx(v, rel=1e-12, abs=1e-15)
        assert u_app == u
        integral += dt * (pid.integral_gain * e + (u - v) / pid.tracking_time)
        y_f += dt / (pid.derivative_filter + dt) * (y - y_f)
        np.testing.assert_allclose(state, [integral, y_f, 1.0], rtol=1e-12, atol=1e-15)


def test_pid_for_plant_places_a_triple_pole():
    pid = PID.for_plant(ARM, bandwidth=8.0)
    g0 = ARM.g([HALF_PI, 0.0], 1.175)
    roots = np.roots([1.0, g0 * pid.derivative_gain, g0 * pid.proportional_gain, g0 * pid.integral_gain])
    np.testing.assert_allclose(roots, [-8.0] * 3, atol=1e-3)
    assert pid.initial_integral == pytest.approx(ARM.holding_input(1.175), rel=1e-12)
    defaults = PID.for_plant(ARM)
    for name in ("proportional_gain", "integral_gain", "derivative_gain", "initial_integral"):
        assert getattr(PID(), name) == pytest.approx(getattr(defaults, name), rel=1e-3)


def _windup_run(tracking_time):
    """Double integrator with |u| <= 1 and a step of 5 that saturates the actuator for seconds, then a hold."""
    plant = _double_integrator(input_min=-1.0, input_max=1.0)
    pid = PID(
        proportional_gain=4.0,
        integral_gain=2.0,
        derivative_gain=4.0,
        derivative_filter=0.02,
        tracking_time=tracking_time,
        initial_integral=0.0,
    )
    return closed_loop(plant, pid, (0.0, 0.0), lambda t: np.array([5.0, 0.0, 0.0]), lambda t: 1.0, 20.0, 1e-2)


def test_pid_back_calculation_stops_the_integrator_under_saturation_and_recovers():
    anti = _windup_run(tracking_time=1.0)
    plain = _windup_run(tracking_time=1e9)  # back-calculation off, in effect
    for r in (anti, plain):
        assert np.all(np.abs(r["u"]) <= 1.0)
    saturated = np.abs(anti["u_cmd"]) > 1.0
    assert saturated[:150].all()  # the first 1.5 s: the actuator saturates
    integral_anti, integral_plain = anti["state"][:, 0], plain["state"][:, 0]
    # without back-calculation the integral grows all through the saturation (windup) ...
    during = slice(0, 150)
    assert np.all(np.diff(integral_plain[during]) > 0.0) and integral_plain[149] > 10.0
    # ... with it, I is pulled towards the value that puts v at the limit and stays several times smaller
    assert np.abs(integral_anti[during]).max() < 0.25 * integral_plain[149]
    # and it recovers: a fraction of the overshoot, settled at the set-point
    overshoot_anti = anti["x"][:, 0].max() - 5.0
    overshoot_plain = plain["x"][:, 0].max() - 5.0
    assert overshoot_anti < 0.2 * overshoot_plain
    assert not saturated[400:].any()
    assert abs(anti["x"][-1, 0] - 5.0) < 1e-2


# ------------------------------------------------------------------------------------------------ computed torque
def test_computed_torque_samples_follow_the_equations():
    rng = np.random.default_rng(2)
    for ct, m_true in ((ComputedTorque.oracle(ARM), 0.7), (ComputedTorque.fixed_payload(ARM, 1.175), 0.7)):
        m = m_true if ct.payload_known else 1.175
        for x, ref in _samples(rng, 3):
            e = ref[:2] - x
            v = ref[2] + 20.0 * e[1] + 100.0 * e[0]
            expected = (v - ARM.f(x, m)) / ARM.g(x, m)
            u_cmd, _, _, _ = law_step(ct, x, ref, ct.init_state(), m_true, 1e-3)
            assert u_cmd == pytest.approx(expected, rel=1e-12)


def test_computed_torque_with_the_exact_model_gives_the_designed_error_dynamics():
    """e'' + Kd e' + Kp e = 0 with Kd = 20, Kp = 100: e(t) = (e0 + (e0' + 10 e0) t) exp(-10 t)."""
    e0 = 0.05
    ref = lambda t: np.array([HALF_PI, 0.0, 0.0])  # noqa: E731
    r = closed_loop(ARM, ComputedTorque.oracle(ARM), (HALF_PI - e0, 0.0), ref, lambda t: 1.0, 1.0, 1e-4)
    assert np.all((r["u"] > ARM.input_min) & (r["u"] < ARM.input_max))  # no saturation: the theory holds
    t = r["t"]
    exact = (e0 + 10.0 * e0 * t) * np.exp(-10.0 * t)
    error = HALF_PI - r["x"][:, 0]
    assert np.max(np.abs(error - exact)) < 5e-4 * e0  # the zero-order hold's O(Ts) error at Ts = 0.1 ms
    # with a wrong payload (the nominal law) the error does not follow it
    r = closed_loop(ARM, ComputedTorque.fixed_payload(ARM, 1.175), (HALF_PI - e0, 0.0), ref, lambda t: 1.0, 1.0, 1e-4)
    assert np.max(np.abs(HALF_PI - r["x"][:, 0] - exact)) > 0.2 * e0


def test_computed_torque_generic_order_three():
    """A triple integrator with poles (-2, -3, -4): e follows the third-order closed form."""
    plant = pc.InputAffinePlant(order=3, f_function=lambda x, m: 0.0, g_function=lambda x, m: 2.0)
    lam = pc.controllers.feedback_from_poles([-2.0, -3.0, -4.0])
    ct = ComputedTorque(order=3, feedback=lam, model=plant)
    r = closed_loop(plant, ct, (1.0, 0.0, 0.0), lambda t: np.zeros(4), lambda t: 1.0, 3.0, 1e-3)
    # e = -x, e(0) = -1, e'(0) = e''(0) = 0: e(t) = -(6 e^-2t - 8 e^-3t + 3 e^-4t)
    t = r["t"]
    exact = 6 * np.exp(-2 * t) - 8 * np.exp(-3 * t) + 3 * np.exp(-4 * t)
    assert np.max(np.abs(r["x"][:, 0] - exact)) < 2e-3


# ------------------------------------------------------------------------------------------------ super-twisting
def test_super_twisting_samples_follow_the_equations():
    st = SuperTwisting()
    rng = np.random.default_rng(3)
    dt, z = 1e-3, 0.0
    state = st.init_state()
    for x, ref in _samples(rng, 5):
        e = ref[:2] - x
        sigma = e[1] + 10.0 * e[0]
        w = st.k1 * math.sqrt(abs(sigma)) * np.sign(sigma) + z
        expected = (ref[2] + 10.0 * e[1] - 24.52 + w) / -226.59
        u_cmd, _, state, _ = law_step(st, x, ref, state, 1.0, dt)
        assert u_cmd == pytest.approx(expected, rel=1e-12)
        z += dt * st.k2 * np.sign(sigma)
        assert state[0] == pytest.approx(z, rel=1e-12)


def test_super_twisting_reaches_the_surface_in_finite_time_under_a_bounded_disturbance():
    """x'' = u + d, d = 0.5 sin 2t (|d'| <= 1): sigma = 0 is reached and kept to O(Ts^2); z estimates -d."""
    d = lambda t: 0.5 * math.sin(2 * t)  # noqa: E731
    st = SuperTwisting.from_perturbation_bound(1.0, surface_slope=1.0, nominal_drift=0.0, nominal_gain=1.0)
    r = closed_loop(
        _double_integrator(), st, (1.0, 0.0), lambda t: np.zeros(3), lambda t: 1.0, 8.0, 1e-3, disturbance=d
    )
    t, sigma, z = r["t"], r["work"][:, 0], r["state"][:, 0]
    assert abs(sigma[0]) == pytest.approx(1.0)
    late = t >= 4.0
    assert np.max(np.abs(sigma[late])) < 1e-4  # on the surface to within the sampling, not approaching it
    assert np.max(np.abs(z[late] + np.array([d(s) for s in t[late]]))) < 5e-3
    # the input is continuous: no sample-to-sample jumps of the order of the gains
    assert np.max(np.abs(np.diff(r["u"][late]))) < 1e-2


# ------------------------------------------------------------------------------------------- adaptive-gain SMC
def test_adaptive_gain_smc_samples_follow_the_equations():
    ag = AdaptiveGainSMC(threshold=0.3)
    rng = np.random.default_rng(4)
    dt, gain = 1e-3, ag.initial_gain
    state = ag.init_state()
    limits = (ARM.input_min, ARM.input_max)
    for x, ref in _samples(rng, 8):
        e = ref[:2] - x
        sigma = e[1] + 10.0 * e[0]
        v = (ref[2] + 10.0 * e[1] - 24.52) / -226.59 - gain * _sat(sigma / ag.boundary_layer)
        u_cmd, u, state, _ = law_step(ag, x, ref, state, 1.0, dt, limits)
        assert u_cmd == pytest.approx(v, rel=1e-12)
        dk = ag.adaptation_rate * abs(sigma) * np.sign(abs(sigma) - ag.threshold)
        if u != v:
            dk = min(dk, 0.0)
        gain = float(np.clip(gain + dt * dk, ag.min_gain, ag.max_gain))
        assert state[0] == pytest.approx(gain, rel=1e-12)


def test_adaptive_gain_grows_outside_the_threshold_decreases_inside_and_stays_bounded():
    d = lambda t: 0.5 * math.sin(2 * t) + 1.0  # noqa: E731
    ag = AdaptiveGainSMC(
        surface_slope=1.0,
        nominal_drift=0.0,
        nominal_gain=1.0,
        adaptation_rate=5.0,
        threshold=0.01,
        max_gain=3.0,
        initial_gain=0.1,
        boundary_layer=0.0,
    )
    r = closed_loop(
        _double_integrator(), ag, (1.0, 0.0), lambda t: np.zeros(3), lambda t: 1.0, 8.0, 1e-3, disturbance=d
    )
    sigma, gain = r["work"][:, 0], r["state"][:, 0]
    previous = np.r_[ag.initial_gain, gain[:-1]]
    outside, inside = np.abs(sigma) > ag.threshold, np.abs(sigma) < ag.threshold
    assert np.all(gain >= ag.min_gain) and np.all(gain <= ag.max_gain)
    assert np.all(gain[outside] >= previous[outside]) and np.all(gain[inside] <= previous[inside])
    assert inside.sum() > 100 and np.any(gain[inside] < previous[inside])
    assert gain.max() > 1.5  # it grew past the disturbance's bound (1.5) from 0.1
    assert np.max(np.abs(sigma[r["t"] > 4.0])) < 2 * ag.threshold


def test_adaptive_gain_saturated_actuator_stops_the_growth():
    """With |u| <= 0.01 against a disturbance of 1, sigma stays large but the gain does not grow."""
    ag = AdaptiveGainSMC(surface_slope=1.0, nominal_drift=0.0, nominal_gain=1.0, initial_gain=0.5, threshold=0.01)
    plant = _double_integrator(input_min=-0.01, input_max=0.01)
    r = closed_loop(plant, ag, (1.0, 0.0), lambda t: np.zeros(3), lambda t: 1.0, 1.0, 1e-3, disturbance=lambda t: 1.0)
    assert np.all(np.abs(r["u_cmd"]) > 0.01)
    assert np.all(np.diff(r["state"][:, 0]) <= 0.0)


# -------------------------------------------------------------------------------------------- robust fuzzy
def test_robust_fuzzy_is_the_afc_plus_the_robust_term():
    rf = RobustFuzzy(robust_gain=0.03, robust_boundary_layer=0.2)
    afc = pc.AdaptiveFuzzy()
    rng = np.random.default_rng(5)
    dt = 1e-3
    s_rf, s_afc = rf.init_state(), afc.init_state()
    limits = (ARM.input_min, ARM.input_max)
    pn = afc.pn()
    for x, ref in _samples(rng, 5):
        # the AFC's input from its own weights: u = (-f_hat + y_r'' + lambda^T e) / g_hat, phi the normalised basis
        phi = np.exp(-0.5 * ((x[0] - np.linspace(0, math.pi, 11)) / (math.pi / 10)) ** 2)
        phi /= phi.sum()
        e = ref[:2] - x
        f_hat, g_hat = s_afc[:11] @ phi, s_afc[11:] @ phi
        u_afc = (-f_hat + ref[2] + 100.0 * e[0] + 20.0 * e[1]) / g_hat
        e_s = pn @ e
        expected = u_afc - 0.03 * _sat(e_s / 0.2)  # sign(g) = -1 for the arm
        u_cmd, u, s_rf, _ = law_step(rf, x, ref, s_rf, 1.0, dt, limits)
        assert u_cmd == pytest.approx(expected, rel=1e-10)
        # the adaptation is the AFC's, with the applied input
        w_f = s_afc[:11] - dt * 10.0 * e_s * phi
        w_g = np.minimum(s_afc[11:] - dt * 500.0 * e_s * phi * u, -10.0)
        np.testing.assert_allclose(s_rf, np.r_[w_f, w_g], rtol=1e-12)
        s_afc = s_rf.copy()


def test_robust_fuzzy_without_gain_is_the_afc():
    rf, afc = RobustFuzzy(robust_gain=0.0), pc.AdaptiveFuzzy()
    x, ref = np.array([1.2, 0.3]), np.array([1.4, 0.0, 0.5])
    a = law_step(rf, x, ref, rf.init_state(), 1.0, 1e-3, (0.02, 0.2))
    u, new_state = afc.step(x, ref, afc.init_state(), sample_time=1e-3, input_limits=(0.02, 0.2))
    assert a[1] == u
    np.testing.assert_array_equal(a[2], new_state)


# -------------------------------------------------------------------------------------- payload estimation
def test_payload_estimator_samples_follow_the_equations():
    pe = PayloadEstimator()
    rng = np.random.default_rng(6)
    dt, m_hat = 1e-3, pe.initial_payload
    state = pe.init_state()
    limits = (ARM.input_min, ARM.input_max)
    for x, ref in _samples(rng, 5):
        e = ref[:2] - x
        v = ref[2] + 20.0 * e[1] + 100.0 * e[0]
        expected = (v - ARM.f(x, m_hat)) / ARM.g(x, m_hat)
        u_cmd, u, state, _ = law_step(pe, x, ref, state, 0.5, dt, limits)
        assert u_cmd == pytest.approx(expected, rel=1e-12)
        # dg/dm of g = -K r sin(x1) / (L^2 m) is K r sin(x1) / (L^2 m^2); f does not depend on m
        dg_dm = ARM.spring_constant * ARM.spring_arm * math.sin(x[0]) / (ARM.link_length**2 * m_hat**2)
        e_s = 10.0 * e[0] + 1.0 * e[1]
        step = -dt * pe.adaptation_rate * e_s * dg_dm * u
        assert pe.min_payload < m_hat + step < pe.max_payload
        assert state[0] - m_hat == pytest.approx(step, rel=1e-5)  # the loop's dg/dm is a forward difference
        m_hat = state[0]


def test_payload_estimate_converges_under_persistent_excitation():
    pe = PayloadEstimator(adaptation_rate=0.05, initial_payload=1.175)
    ref = lambda t: np.array(  # noqa: E731
        [HALF_PI + 0.3 * math.sin(2 * t), 0.6 * math.cos(2 * t), -1.2 * math.sin(2 * t)]
    )
    r = closed_loop(ARM, pe, (HALF_PI, 0.6), ref, lambda t: 0.9, 5.0, 1e-3)
    m_hat = r["state"][:, 0]
    assert abs(m_hat[0] - 1.175) < 0.01
    assert np.max(np.abs(m_hat[r["t"] > 3.0] - 0.9)) < 5e-3
    assert np.all((m_hat >= pe.min_payload) & (m_hat <= pe.max_payload))


def test_payload_estimate_is_projected():
    pe = PayloadEstimator(adaptation_rate=5.0, min_payload=1.0, max_payload=1.3, initial_payload=1.175)
    ref = lambda t: np.array([HALF_PI + 0.3 * math.sin(2 * t), 0.6 * math.cos(2 * t), -1.2 * math.sin(2 * t)])  # noqa: E731
    r = closed_loop(ARM, pe, (HALF_PI, 0.6), ref, lambda t: 0.5, 1.0, 1e-3)
    m_hat = r["state"][:, 0]
    assert m_hat.min() == 1.0 and m_hat.max() <= 1.3


# --------------------------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("factory", "field", "match"),
    [
        (lambda: PID(derivative_filter=0.0), "derivative_filter", "> 0"),
        (lambda: PID(tracking_time=-1.0), "tracking_time", "> 0"),
        (lambda: PID(proportional_gain=math.nan), "proportional_gain", "finite"),
        (lambda: ComputedTorque(feedback=(-1.0, 2.0)), "feedback", "Hurwitz"),
        (lambda: ComputedTorque(feedback=(3.0,)), "feedback", "2 numbers"),
        (lambda: ComputedTorque(model=None), "model", "a plant"),
        (lambda: ComputedTorque(nominal_payload=0.0), "nominal_payload", "> 0"),
        (lambda: SuperTwisting(k1=0.0), "k1", "> 0"),
        (lambda: SuperTwisting(nominal_gain=0.0), "nominal_gain", "!= 0"),
        (lambda: SuperTwisting(integral_limit=0.0), "integral_limit", "> 0"),
        (lambda: AdaptiveGainSMC(max_gain=1.0, min_gain=2.0, initial_gain=1.5), "max_gain", ">= min_gain"),
        (lambda: AdaptiveGainSMC(initial_gain=20.0), "initial_gain", r"in \[0.0, 10.0\]"),
        (lambda: RobustFuzzy(robust_boundary_layer=0.0), "robust_boundary_layer", "> 0"),
        (lambda: RobustFuzzy(robust_gain=-1.0), "robust_gain", ">= 0"),
        (lambda: PayloadEstimator(initial_payload=3.0), "initial_payload", r"in \[0.3, 2.2\]"),
        (lambda: PayloadEstimator(min_payload=0.0), "min_payload", "> 0"),
        (
            lambda: PayloadEstimator(model=pc.InputAffinePlant(order=3, f_function=abs, g_function=abs)),
            "model",
            "order",
        ),
    ],
)
def test_bad_parameters_raise_naming_the_field(factory, field, match):
    with pytest.raises(ValueError, match=field) as info:
        factory()
    assert "allowed" in str(info.value) or "order" in str(info.value)
    assert info.match(match)


def test_model_rows_of_the_harness():
    rows = model_rows(ARM, np.array([1.0, 0.0]), 0.8)
    assert rows[0] == pytest.approx(ARM.f([1.0, 0.0], 0.8))
    assert rows[2] == pytest.approx(0.0)
    assert rows[3] == pytest.approx(-ARM.g([1.0, 0.0], 0.8) / 0.8, rel=1e-5)


# ------------------------------------------------------------------------------------- lanes of the kernels
def _interleave(vectors):
    """Flat lane layout of equal-length vectors: entry j of lane l at [j * L + l]."""
    return np.ascontiguousarray(np.stack(vectors, axis=1).reshape(-1))


def _laws():
    servo = pc.DCServo()
    return [
        ("pid", [PID(), PID(proportional_gain=-2.0), PID.for_plant(ARM, 6.0)]),
        ("ct", [ComputedTorque.oracle(ARM), ComputedTorque.fixed_payload(ARM, 0.9), ComputedTorque(feedback=(8, 16))]),
        ("st", [SuperTwisting(), SuperTwisting(k1=5.0), SuperTwisting(nominal_plant=ARM, integral_limit=3.0)]),
        ("ag", [AdaptiveGainSMC(), AdaptiveGainSMC(boundary_layer=0.0), AdaptiveGainSMC(nominal_plant=ARM)]),
        ("rf", [RobustFuzzy(), RobustFuzzy(robust_gain=0.1), RobustFuzzy(learning_rate_f=3.0)]),
        ("pe", [PayloadEstimator(), PayloadEstimator(initial_payload=0.5), PayloadEstimator(model=servo)]),
    ]


@pytest.mark.parametrize(("name", "controllers"), _laws(), ids=[name for name, _ in _laws()])
def test_kernels_on_lanes_equal_the_single_lane_kernels(name, controllers):
    """Three lanes side by side in the flat layout give each lane's single-lane result, over a few samples."""
    L, n, dt = len(controllers), 2, 1e-3
    k = controllers[0].kernels
    rng = np.random.default_rng(7)
    singles = [c.init_state() for c in controllers]
    cs = _interleave(singles) if singles[0].size else np.zeros(0)
    cp = _interleave([c.parameters() for c in controllers])
    bp = _interleave([c.basis_parameters() for c in controllers])
    for _ in range(4):
        xs, refs = zip(*_samples(rng, L), strict=True)
        m_true = rng.uniform(0.35, 2.0, L)
        models, u_single, new = [], [], []
        for c, x, ref, s, m in zip(controllers, xs, refs, singles, m_true, strict=True):
            m_model = float(k.model_payload(c.parameters(), s, m, 0, 1))
            models.append(model_rows(c.model_plant(), x, m_model))
            u_cmd, u, s_new, _ = law_step(c, x, ref, s, m, dt, (ARM.input_min, ARM.input_max))
            u_single.append((u_cmd, u))
            new.append(s_new)
        for l in range(L):
            assert k.model_payload(cp, cs, m_true[l], l, L) == k.model_payload(
                controllers[l].parameters(), singles[l], m_true[l], 0, 1
            )
        work = np.zeros(controllers[0].work_size() * L)
        sums = np.zeros(len(k.SCRATCH_ROWS) * L)
        xm, r, model = _interleave(xs), _interleave(refs), _interleave(models)
        u_out = np.empty(L)
        k.command(cp, bp, cs, work, sums, xm, r, model, u_out, L, n)
        np.testing.assert_allclose(u_out, [u for u, _ in u_single], rtol=1e-13, atol=1e-15)
        applied = np.clip(u_out, ARM.input_min, ARM.input_max)
        k.update(cp, cs, work, sums, xm, r, model, applied, dt, L, n)
        if cs.size:
            np.testing.assert_allclose(cs, _interleave(new), rtol=1e-13, atol=1e-15)
        singles = new
