import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

import payloadctl as pc
from payloadctl.simulation import integrate_open_loop


def test_arm_input_affine_parts_match_eq2():
    arm = pc.DelftArm()
    x = np.array([1.1, 0.3])
    m = 0.9
    assert arm.f(x, m) == pytest.approx(9.81 / 0.4 * math.sin(1.1), rel=1e-15)
    assert arm.g(x, m) == pytest.approx(-568 * 0.075 / (0.4**2 * m) * math.sin(1.1), rel=1e-15)
    dx = arm.derivative(x, 0.1, m)
    assert dx[0] == 0.3
    assert dx[1] == pytest.approx(arm.f(x, m) + arm.g(x, m) * 0.1, rel=1e-14)


@settings(max_examples=50, deadline=None)
@given(angle=st.floats(0.05, math.pi - 0.05), payload=st.floats(0.35, 2.0))
def test_holding_input_is_an_equilibrium_at_any_angle(angle, payload):
    arm = pc.DelftArm()
    u = arm.holding_input(payload)
    assert arm.derivative([angle, 0.0], u, payload)[1] == pytest.approx(0.0, abs=1e-12)


def test_holding_input_per_kg_and_max_payload():
    arm = pc.DelftArm()
    assert arm.holding_input(1.0) == pytest.approx(0.0921, abs=1e-4)
    assert arm.max_holdable_payload() == pytest.approx(2.17, abs=5e-3)


@settings(max_examples=40, deadline=None)
@given(angle=st.floats(0.05, 3.0), velocity=st.floats(-3, 3), u=st.floats(0.02, 0.2), payload=st.floats(0.35, 2))
def test_full_joint_with_zero_torque_matches_macro_joint(angle, velocity, u, payload):
    x = [angle, velocity]
    a = pc.DelftArm().derivative(x, u, payload)
    b = pc.DelftArmFull().derivative(x, u, payload, torque=0.0)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_full_joint_torque_enters_through_inertia():
    full = pc.DelftArmFull()
    x = [1.0, 0.0]
    d = full.derivative(x, 0.1, 1.2, torque=0.5)[1] - full.derivative(x, 0.1, 1.2, torque=0.0)[1]
    assert d == pytest.approx(0.5 / (1.2 * 0.4**2), rel=1e-12)


def test_full_joint_simulation_zero_torque_equals_macro_joint():
    sc_kw = dict(
        duration=5.0, x0=[math.pi / 2, 0.0], payload=pc.Schedule.every(1.0, [0.35, 1.6, 0.9, 1.2, 0.7]), setpoint=2.0
    )
    smc = pc.SlidingMode()
    a = pc.simulate(pc.DelftArm(), smc, **sc_kw)
    b = pc.simulate(pc.DelftArmFull(), smc, **sc_kw)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
    c = pc.simulate(pc.DelftArmFull(), smc, torque=pc.Schedule.pulse(1.0, 1.5, 0.3), **sc_kw)
    assert np.max(np.abs(c.x - a.x)) > 1e-4


def test_servo_defaults_and_inertia_option():
    s = pc.DCServo()
    K, b, R, J, L, m = 0.0536, 3e-6, 9.5, 1.91e-4, 0.042, 0.03
    x = np.array([0.7, 2.0])
    f = -((K * K + b * R) / (R * J)) * 2.0 - (m * 9.81 * L / J) * math.sin(0.7)
    assert s.f(x, m) == pytest.approx(f, rel=1e-14)
    assert s.g(x, m) == pytest.approx(K / (R * J), rel=1e-14)
    si = pc.DCServo(include_payload_inertia=True)
    assert si.g(x, m) == pytest.approx(K / (R * (J + m * L * L)), rel=1e-14)
    assert (s.input_min, s.input_max) == (-10.0, 10.0)


def _linear_plant():
    def f(x, m):
        return -4.0 * x[0] - 0.6 * x[1]

    def g(x, m):
        return 2.0

    return pc.InputAffinePlant(order=2, f_function=f, g_function=g)


def test_rk4_convergence_order_against_expm():
    plant = _linear_plant()
    A = np.array([[0.0, 1.0], [-4.0, -0.6]])
    B = np.array([0.0, 2.0])
    x0, u, T = np.array([1.0, -0.5]), 0.3, 2.0
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2] = A, B
    exact = (scipy.linalg.expm(M * T) @ np.r_[x0, u])[:2]
    steps = np.array([8, 16, 32, 64, 128])
    errors = [np.linalg.norm(integrate_open_loop(plant, x0, u, T, s) - exact) for s in steps]
    order = np.polyfit(np.log(T / steps), np.log(errors), 1)[0]
    assert order == pytest.approx(4.0, abs=0.5)
    assert errors[-1] < 1e-7


def test_generic_plant_rejects_bad_arguments():
    with pytest.raises(ValueError, match="f_function"):
        pc.InputAffinePlant(order=2, f_function=None, g_function=None)
    with pytest.raises(ValueError, match="order"):
        pc.InputAffinePlant(order=0, f_function=abs, g_function=abs)


def test_plant_parameters_are_checked():
    with pytest.raises(ValueError, match="spring_constant=-1"):
        pc.DelftArm(spring_constant=-1)
    with pytest.raises(ValueError, match="input_min"):
        pc.DelftArm(input_min=0.3, input_max=0.2)
