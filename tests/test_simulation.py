import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import payloadctl as pc

ARM = pc.DelftArm()
PI = math.pi


@pytest.mark.parametrize("payload", [0.35, 2.0])
def test_smc_offset_equals_the_boundary_layer_prediction(payload):
    # Inside the layer at rest: u = u_eq - k sigma / phi must equal u_hold, sigma = lambda e
    # => e = -phi (u_hold - u_eq) / (k lambda), with u_eq = f0 / |g0| (e' = 0, y_r'' = 0).
    smc = pc.SlidingMode(surface_slope=10.0, gain=10.0, boundary_layer=10.0)
    r = pc.simulate(ARM, smc, duration=20.0, x0=[PI / 2, 0.0], payload=payload, setpoint=2.0)
    assert r.ok
    u_eq = smc.nominal_drift / abs(smc.nominal_gain)
    predicted = -smc.boundary_layer * (ARM.holding_input(payload) - u_eq) / (smc.gain * smc.surface_slope)
    assert abs(predicted) > 5e-3  # the offset is real, not numerical noise
    assert r.e[-1] == pytest.approx(predicted, rel=1e-6)
    assert r.metrics.end_error == pytest.approx(abs(predicted), rel=1e-6)


@pytest.mark.parametrize("payload", [0.35, 1.0, 2.0])
def test_afc_holds_a_setpoint_and_projection_holds(payload):
    r = pc.simulate(
        ARM, pc.AdaptiveFuzzy(), duration=30.0, x0=[PI / 2, 0.0], payload=payload, setpoint=2.0, record_weights=True
    )
    assert r.ok
    assert np.max(np.abs(r.e[-1000:])) < 1e-3
    w_g = r.weights[:, 11:]
    assert np.all(w_g <= -10.0)


def test_servo_holds_a_setpoint_with_both_controllers():
    from payloadctl.scenarios import paper_vb

    vb = paper_vb()
    for name in ("smc", "afc"):
        r = pc.simulate(vb.plant, vb.controller(name), duration=20.0, setpoint=1.0, payload=0.03, record_weights=True)
        assert r.ok
        # the servo's SMC uses the exact model, so the layer implies no offset
        assert np.max(np.abs(r.e[-1000:])) < 1e-6
        if name == "afc":
            assert np.all(r.weights[:, 11:] >= 1.0)


def test_gain_read_in_acceleration_units_lets_the_arm_fall():
    from payloadctl.scenarios import paper_va

    sc = paper_va()
    smc = pc.SlidingMode(gain=10.0 / 226.59)  # the paper's k = 10 read in acceleration units
    r = pc.simulate(sc.plant, smc, **sc.simulation_kwargs())
    assert not r.ok
    assert r.status is pc.Status.OUT_OF_BOUNDS
    assert "x1" in r.message and "admissible range" in r.message
    assert 0 < r.diverged_at < 100
    assert math.isnan(r.metrics.iae)


def _finite_then_nan(a, first_nan):
    return bool(np.all(np.isfinite(a[:first_nan])) and np.all(np.isnan(a[first_nan:])))


def test_recorded_signals_are_nan_exactly_where_a_diverged_run_did_not_reach():
    from payloadctl.scenarios import paper_va

    sc = paper_va()
    fell = pc.simulate(sc.plant, pc.SlidingMode(gain=10.0 / 226.59), **sc.simulation_kwargs())
    k = int(round(fell.diverged_at / sc.sample_time))  # the state left its box at sample k
    assert fell.status is pc.Status.OUT_OF_BOUNDS
    assert _finite_then_nan(fell.x[:, 0], k + 1)
    for signal in (fell.e, fell.y_ref, fell.payload, fell.u, fell.u_cmd, fell.y_measured):
        assert _finite_then_nan(signal, k)
    kw = dict(sc.simulation_kwargs(), max_error=0.05)
    bounded = pc.simulate(sc.plant, sc.controller("afc"), record_weights=True, **kw)
    k = int(round(bounded.diverged_at / sc.sample_time))  # |e| exceeded the bound at sample k
    assert bounded.status is pc.Status.ERROR_BOUND
    # the measurement at sample k came before the bound was checked: y_measured is recorded there, u is not
    for signal in (
        bounded.x[:, 0],
        bounded.e,
        bounded.y_ref,
        bounded.payload,
        bounded.weights[:, 0],
        bounded.y_measured,
    ):
        assert _finite_then_nan(signal, k + 1)
    for signal in (bounded.u, bounded.u_cmd):
        assert _finite_then_nan(signal, k)


def _third_order_plant():
    def f(x, m):
        return -x[0] - 0.5 * x[1] - 0.2 * x[2] + 0.3 * math.sin(x[0])

    def g(x, m):
        return 2.0 + 0.5 * math.cos(x[0])

    return pc.InputAffinePlant(order=3, f_function=f, g_function=g)


def test_third_order_generic_plant_is_tracked_by_both_controllers():
    plant = _third_order_plant()
    afc = pc.AdaptiveFuzzy.from_poles(
        [-4.0, -4.0, -4.0],
        lyapunov_q=(100.0, 10.0, 1.0),
        gain_sign=1,
        gain_bound=0.5,
        initial_g_weights=1.0,
        learning_rate_f=50.0,
        learning_rate_g=10.0,
        basis=pc.GaussianBasis.evenly_spaced(-0.5, 2.0, 11),
    )
    smc = pc.SlidingMode(order=3, surface_slope=4.0, gain=2.0, boundary_layer=1.0, nominal_drift=0.0, nominal_gain=2.0)
    sp = pc.Schedule.every(15.0, [1.0, 0.3])
    for c in (afc, smc):
        r = pc.simulate(plant, c, duration=30.0, setpoint=sp, x0=[0.0, 0.0, 0.0])
        assert r.ok, r.message
        assert r.metrics.end_error < 2e-2
        assert r.metrics.max_abs_error < 0.5


def test_prefilter_is_the_exact_critically_damped_response():
    r = pc.simulate(ARM, pc.SlidingMode(), duration=5.0, x0=[1.0, 0.0], payload=1.0, setpoint=2.0)
    t = r.t
    exact = 2.0 + (1.0 - 2.0) * (1 + 2.0 * t) * np.exp(-2.0 * t)
    np.testing.assert_allclose(r.y_ref, exact, rtol=0, atol=1e-12)


def test_setpoint_switch_inside_a_sample_is_exact():
    sp = pc.Schedule((0.0, 0.0105), (1.0, 1.5))
    r = pc.simulate(ARM, pc.SlidingMode(), duration=1.0, x0=[1.0, 0.0], payload=1.0, setpoint=sp)
    t = r.t
    tau = np.clip(t - 0.0105, 0.0, None)
    exact = 1.5 - 0.5 * (1 + 2.0 * tau) * np.exp(-2.0 * tau)
    np.testing.assert_allclose(r.y_ref, exact, rtol=0, atol=1e-12)


def test_payload_switch_inside_a_sample_splits_the_step():
    # a switch at 10.5 ms inside a 1 ms sample: 1 RK4 step split at the switch equals many fine substeps
    pay = pc.Schedule((0.0, 0.0105), (0.5, 1.8))
    kw = dict(duration=0.5, x0=[1.2, 0.0], payload=pay, setpoint=1.2)
    coarse = pc.simulate(ARM, pc.SlidingMode(), substeps=1, **kw)
    fine = pc.simulate(ARM, pc.SlidingMode(), substeps=50, **kw)
    assert np.max(np.abs(coarse.x - fine.x)) < 1e-10
    assert coarse.payload[10] == 0.5 and coarse.payload[11] == 1.8


def test_saturation_is_applied_and_commanded_input_kept():
    r = pc.simulate(
        ARM, pc.SlidingMode(gain=1.0, boundary_layer=0.1), duration=2.0, x0=[1.0, 0.0], payload=1.0, setpoint=2.0
    )
    assert np.nanmax(r.u) <= ARM.input_max and np.nanmin(r.u) >= ARM.input_min
    assert np.nanmax(r.u_cmd) > ARM.input_max
    np.testing.assert_array_equal(r.u[:-1], np.clip(r.u_cmd[:-1], ARM.input_min, ARM.input_max))
    assert r.metrics.control_effort == pytest.approx(np.sum(r.u[:-1] ** 2) * 1e-3, rel=1e-12)


def test_output_disturbance_reaches_the_measurement_only():
    od = pc.Schedule.pulse(1.0, 1.1, 0.2)
    r = pc.simulate(
        ARM, pc.SlidingMode(), duration=2.0, x0=[1.0, 0.0], payload=1.0, setpoint=1.0, output_disturbance=od
    )
    k = 1050
    assert r.y_measured[k] == pytest.approx(r.y[k] + 0.2, abs=1e-12)
    assert r.y_measured[900] == pytest.approx(r.y[900], abs=1e-12)


def test_same_seed_same_run_other_seed_other_run():
    kw = dict(
        duration=3.0, x0=[1.0, 0.0], payload=1.0, setpoint=1.5, noise_std=(1e-3, 1e-2), quantization=2 * PI / 4096
    )
    a = pc.simulate(ARM, pc.AdaptiveFuzzy(), seed=7, **kw)
    b = pc.simulate(ARM, pc.AdaptiveFuzzy(), seed=7, **kw)
    c = pc.simulate(ARM, pc.AdaptiveFuzzy(), seed=8, **kw)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)
    assert np.max(np.abs(a.x - c.x)) > 0
    # the encoder grid shows in the measured output (without disturbance)
    q = 2 * PI / 4096
    np.testing.assert_allclose(np.round(a.y_measured[:-1] / q) * q, a.y_measured[:-1], atol=1e-12)


def test_controller_state_can_be_carried_over():
    afc = pc.AdaptiveFuzzy()
    kw = dict(x0=[1.0, 0.0], payload=1.0, setpoint=1.5)
    first = pc.simulate(ARM, afc, duration=5.0, **kw)
    again = pc.simulate(ARM, afc, duration=5.0, controller_state=first.controller_state, **kw)
    assert not np.array_equal(first.controller_state, afc.init_state())
    assert again.metrics.iae < first.metrics.iae  # learnt weights start closer


_JIT_SCRIPT = r"""
import json, math, sys
import numpy as np
import payloadctl as pc
pay = pc.Schedule((0.0, 1.5, 2.5), (0.35, 1.6, 0.9))
sp = pc.Schedule((0.0, 2.0), (2.0, 1.2))
out = {}
for name, c in [("smc", pc.SlidingMode()), ("afc", pc.AdaptiveFuzzy())]:
    r = pc.simulate(pc.DelftArm(), c, duration=4.0, x0=[math.pi / 2, 0.0], payload=pay, setpoint=sp,
                    output_disturbance=pc.Schedule.pulse(3.0, 3.1, 0.2))
    out[name] = {"x": r.x.tolist(), "u": r.u.tolist(), "m": list(r.metrics.as_dict().values())}
json.dump(out, sys.stdout)
"""


def _run(env_extra):
    env = dict(os.environ, **env_extra)
    p = subprocess.run([sys.executable, "-c", _JIT_SCRIPT], capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout)


def test_compiled_path_equals_plain_python_path():
    jit = _run({})
    py = _run({"NUMBA_DISABLE_JIT": "1"})
    for name in ("smc", "afc"):
        for key in ("x", "u", "m"):
            np.testing.assert_allclose(np.array(jit[name][key]), np.array(py[name][key]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(payload=0.0), "payload=0.0"),
        (dict(payload=float("nan")), "payload=nan"),
        (dict(payload=pc.Schedule((0.0, 1.0), (1.0, -1.0))), "payload=-1.0"),
        (dict(sample_time=0.0), "sample_time=0.0"),
        (dict(sample_time=-1e-3), "sample_time=-0.001"),
        (dict(sample_time=0.003), "does not divide"),
        (dict(substeps=0), "substeps=0"),
        (dict(substeps=1.5), "substeps=1.5"),
        (dict(duration=float("nan")), "duration=nan"),
        (dict(x0=[1.0]), "x0"),
        (dict(noise_std=-1.0), "noise_std"),
        (dict(seed=-1), "seed=-1"),
        (dict(torque=1.0), "torque"),
    ],
)
def test_bad_arguments_raise_naming_the_parameter(kwargs, match):
    base = dict(duration=1.0, x0=[1.0, 0.0], payload=1.0)
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        pc.simulate(ARM, pc.SlidingMode(), **base)


def test_schedule_times_must_increase():
    with pytest.raises(ValueError, match="times="):
        pc.Schedule((0.0, 2.0, 1.0), (1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="times="):
        pc.Schedule((0.5, 1.0), (1.0, 2.0))


def test_payload_outside_the_papers_range_warns_once():
    import payloadctl._validate as v

    v._warned.discard("payload-range-DelftArm")
    with pytest.warns(UserWarning, match="outside the paper's range"):
        pc.simulate(ARM, pc.SlidingMode(), duration=0.1, x0=[1.0, 0.0], payload=2.1)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pc.simulate(ARM, pc.SlidingMode(), duration=0.1, x0=[1.0, 0.0], payload=2.1)


def test_controller_and_plant_order_must_match():
    with pytest.raises(ValueError, match="order"):
        pc.simulate(ARM, pc.SlidingMode(order=3), duration=1.0, x0=[1.0, 0.0])


def test_recorded_signals_share_one_block_but_keep_their_values():
    from payloadctl.scenarios import paper_va

    sc = paper_va()
    kw = dict(sc.simulation_kwargs(), duration=2.0)
    r = pc.simulate(sc.plant, sc.controller("afc"), record_weights=True, **kw)
    N = r.t.size - 1
    assert np.array_equal(r.t, np.arange(N + 1) * sc.sample_time)  # t_k = k Ts exactly
    assert r.weights.shape == (N + 1, 22) and np.array_equal(r.weights[-1], r.controller_state)
    assert r.x.shape == (N + 1, 2) and np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.u))
    np.testing.assert_allclose(r.e, r.y_ref - r.x[:, 0], rtol=0, atol=0)
