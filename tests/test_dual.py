"""Both actuators of the full joint: the micro torque as a second plant input, the macro + micro law ``dual``."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

import payloadctl as pc
from payloadctl import registry, scenarios
from payloadctl.controllers import PID, AdaptiveFuzzy, Dual, SlidingMode
from payloadctl.controllers.dual import SPEC, held_macro, joint_inertia, micro_pd, micro_pid
from payloadctl.schedules import Schedule
from payloadctl.simulation import simulate, simulate_batch
from payloadctl.simulation._kernels import law_inputs

FULL = pc.DelftArmFull()
SMC = scenarios.paper_va().controller("smc")
AFC = scenarios.paper_va().controller("afc")


def _kwargs(duration=2.0):
    kw = scenarios.paper_va().simulation_kwargs()
    kw["duration"] = duration
    return kw


def _eq1_transcription(plant, macro_hold, micro, x0, setpoint, payload, torque, Ts, N):
    """Plain Python: u held by ``macro_hold`` (a zero-gain PID), tau by the micro PID's formulas, clipped, and RK4
    of eq. (1) ``m L^2 phi'' + (K u r - m g L) sin phi = tau_sched + tau``, one step per sample."""
    K, L, r, grav, limit = plant.parameters()
    kp, ki, kd, tf, tt = (micro.proportional_gain, micro.integral_gain, micro.derivative_gain,
                          micro.derivative_filter, micro.tracking_time)  # fmt: skip
    u = min(max(macro_hold.initial_integral, plant.input_min), plant.input_max)
    integral, y_f, started = micro.initial_integral, 0.0, 0.0
    x = np.array(x0, dtype=float)
    xs, taus = [x.copy()], []

    def accel(z, tau):
        return (torque + tau - (K * u * r - payload * grav * L) * math.sin(z[0])) / (payload * L * L)

    for _ in range(N):
        y = x[0]
        e = setpoint - y
        yf = started * y_f + (1.0 - started) * y
        v = kp * e + integral - kd * (y - yf) / tf
        tau = min(max(v, -limit), limit)
        taus.append(tau)
        integral += Ts * (ki * e + (tau - v) / tt)
        y_f = yf + Ts / (tf + Ts) * (y - yf)
        started = 1.0
        k1 = np.array([x[1], accel(x, tau)])
        k2z = x + 0.5 * Ts * k1
        k2 = np.array([k2z[1], accel(k2z, tau)])
        k3z = x + 0.5 * Ts * k2
        k3 = np.array([k3z[1], accel(k3z, tau)])
        k4z = x + Ts * k3
        k4 = np.array([k4z[1], accel(k4z, tau)])
        x = x + (Ts / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        xs.append(x.copy())
    return np.array(xs), np.array(taus)


def test_two_input_integration_is_eq1_with_the_clipped_torque():
    plant = pc.DelftArmFull(torque_limit=0.4)
    macro = held_macro(plant, payload=1.0)
    micro = micro_pid(plant, bandwidth=15.0)
    controller = Dual(macro=macro, micro=micro)
    Ts, N = 1e-3, 300
    x0, sp, m, tq = (1.4, 0.0), 1.6, 1.0, 0.05
    run = simulate(plant, controller, duration=N * Ts, sample_time=Ts, x0=x0, payload=m, setpoint=sp, torque=tq,
                   prefilter_frequency=0.0)  # fmt: skip
    want, taus = _eq1_transcription(plant, macro, micro, x0, sp, m, tq, Ts, N)
    assert run.ok, run.message
    np.testing.assert_allclose(run.x, want, rtol=1e-12, atol=1e-13)
    assert np.abs(taus).max() == 0.4  # the limit was reached, and holds
    energy, peak = controller.torque_effort(run.controller_state)
    assert peak == 0.4
    assert energy == pytest.approx(float(np.sum(taus**2) * Ts), rel=1e-12)
    np.testing.assert_array_equal(run.u, np.full(N + 1, macro.initial_integral))


@pytest.mark.parametrize("macro", [SMC, AFC], ids=["smc", "afc"])
def test_zero_micro_gains_give_the_macro_law_alone_bitwise(macro):
    zero = PID(proportional_gain=0.0, integral_gain=0.0, derivative_gain=0.0, initial_integral=0.0)
    kw = _kwargs(3.0)
    alone = simulate(FULL, macro, **kw)
    both = simulate(FULL, Dual(macro=macro, micro=zero), **kw)
    assert both.status == alone.status
    np.testing.assert_array_equal(both.x, alone.x)
    np.testing.assert_array_equal(both.u, alone.u)
    np.testing.assert_array_equal(both.metrics.as_array(), alone.metrics.as_array())
    size = alone.controller_state.size
    np.testing.assert_array_equal(both.controller_state[:size], alone.controller_state)
    assert Dual(macro=macro, micro=zero).torque_effort(both.controller_state) == (0.0, 0.0)


def test_the_micro_torque_helps_and_respects_its_limit():
    kw = _kwargs(3.0)
    plant = dataclasses.replace(FULL, torque_limit=0.25)
    alone = simulate(plant, SMC, **kw)
    dual = Dual(macro=SMC, micro=micro_pid(plant))
    both = simulate(plant, dual, **kw)
    assert both.ok and both.metrics.iae < alone.metrics.iae
    energy, peak = dual.torque_effort(both.controller_state)
    assert peak == 0.25 and 0.0 < energy <= 0.25**2 * 3.0


def _members():
    rng = np.random.default_rng(5)
    out = []
    for i in range(7):
        t_sw = 0.2 + rng.random()
        m = dict(payload=Schedule((0.0, t_sw), (float(rng.uniform(0.35, 2.0)), float(rng.uniform(0.35, 2.0)))))
        m["plant"] = dataclasses.replace(FULL, spring_constant=float(rng.uniform(450.0, 650.0)),
                                         torque_limit=float(rng.choice([0.5, 1.5, math.inf])))  # fmt: skip
        m["controller"] = [Dual(SMC, micro_pd(FULL)), Dual(SMC, micro_pid(FULL)), SMC][i % 3]
        out.append(m)
    return out


def test_batch_equals_single_runs_bitwise_also_mixed_with_single_input_laws():
    kw = _kwargs(1.5)
    members = _members()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        batch = simulate_batch(FULL, SMC, members, **kw)
        for i, m in enumerate(members):
            m = dict(m)
            single = simulate(m.pop("plant"), m.pop("controller"), **{**kw, **m})
            assert batch.status[i] == single.status
            np.testing.assert_array_equal(batch.metrics[i], single.metrics.as_array())
            size = single.controller_state.size
            np.testing.assert_array_equal(batch.final_states[i, :size], single.controller_state)


def test_step_is_the_loop_s_first_sample():
    dual = Dual(macro=SMC, micro=micro_pid(FULL))
    run = simulate(FULL, dual, duration=1e-3, x0=(1.5, 0.0), setpoint=1.6, payload=1.0, prefilter_frequency=0.0)
    limits = (FULL.input_min, FULL.input_max)
    applied, state = dual.step(
        (1.5, 0.0), (1.6, 0.0, 0.0), dual.init_state(), sample_time=1e-3, input_limits=limits,
        torque_limit=FULL.torque_limit,
    )  # fmt: skip
    assert applied[0] == run.u[0] and abs(applied[1]) <= FULL.torque_limit
    # the loop fuses multiply-adds (payloadctl._jit.CONTRACT), a kernel called from Python does not: 1e-12
    np.testing.assert_allclose(state, run.controller_state, rtol=1e-12, atol=1e-15)


def test_bad_parameters_are_refused_by_name():
    with pytest.raises(ValueError, match=r"torque_limit=-1\.0 is not allowed; allowed: a number >= 0"):
        pc.DelftArmFull(torque_limit=-1.0)
    with pytest.raises(ValueError, match=r"torque_limit=nan is not allowed"):
        pc.DelftArmFull(torque_limit=float("nan"))
    with pytest.raises(ValueError, match=r"micro=AdaptiveFuzzy is not allowed; allowed: a PID"):
        Dual(macro=SMC, micro=AFC)
    with pytest.raises(ValueError, match=r"micro=SlidingMode is not allowed"):
        Dual(macro=SMC, micro=dataclasses.replace(SMC, nominal_plant=FULL))
    with pytest.raises(ValueError, match=r"macro=Dual\(.*is not allowed; allowed: a one-joint law of one input"):
        Dual(macro=Dual(SMC, micro_pd(FULL)), micro=micro_pd(FULL))
    with pytest.raises(ValueError, match=r"micro has order 3; allowed: the macro law's order 2"):
        Dual(macro=SMC, micro=PID(order=3))
    dual = Dual(macro=SMC, micro=micro_pd(FULL))
    for plant in (pc.DelftArm(), pc.DCServo()):
        with pytest.raises(ValueError, match=r"Dual commands 2 inputs .* takes 1; allowed: a plant with a second"):
            simulate(plant, dual, duration=0.01)
    with pytest.raises(ValueError, match=r"bandwidth=-1\.0"):
        micro_pd(FULL, bandwidth=-1.0)

    class Three:
        __name__ = "three"
        INPUTS = 3

    with pytest.raises(ValueError, match=r"law three: INPUTS=3 is not allowed; allowed: 1 or 2"):
        law_inputs(Three())


def test_the_scenario_compares_macro_only_micro_only_and_both():
    scen = registry.scenario("paper_va_dual")
    assert scen.name in scenarios.PAPER_NAMES and isinstance(scen.plant, pc.DelftArmFull)
    names = scen.controller_names
    assert {"smc", "afc", "pid", "dual", "dual_pid", "dual_afc", "micro_pd", "micro_pid"} <= set(names)
    assert scen.controller("dual") == SPEC.instance(scen.plant)
    assert scen.controller("dual_afc").macro == scen.controller("afc")
    held = scen.controller("micro_pd").macro
    assert held.initial_integral == FULL.holding_input(1.175) and held.proportional_gain == 0.0
    assert scen.actuator == scenarios.paper_va_actuated().actuator
    assert SPEC.instance(pc.DelftArm()) is None and SPEC.instance(pc.DCServo()) is None
    pd = micro_pd(FULL)
    j = joint_inertia(FULL)
    assert j == pytest.approx(1.175 * 0.4**2)
    assert pd.proportional_gain == pytest.approx(j * 400.0) and pd.derivative_gain == pytest.approx(2 * j * 20.0)
    assert isinstance(Dual(SMC, SlidingMode(nominal_drift=0.0, nominal_gain=1.0 / j)).micro, SlidingMode)
    assert not isinstance(scen.controller("smc"), AdaptiveFuzzy)
