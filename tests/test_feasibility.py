"""Feasibility: hold inputs against closed forms, schedule pieces, the holdable limit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payloadctl.feasibility import (
    feasible,
    hold_input,
    largest_holdable_payload,
    load_ratio,
    variation_feasible,
    variation_load_ratio,
)
from payloadctl.plants import DCServo, DelftArm, DelftArmFull, InputAffinePlant
from payloadctl.scenarios import paper_va
from payloadctl.schedules import Schedule

ARM = DelftArm()
SERVO = DCServo()


def test_arm_hold_input_is_m_g_L_over_K_r_at_every_angle():
    per_kg = 9.81 * 0.4 / (568.0 * 0.075)
    assert per_kg == pytest.approx(0.0921, abs=5e-5)
    for angle in (0.3, math.pi / 3, math.pi / 2, 2.5):
        for m in (0.35, 1.0, 2.0):
            assert hold_input(ARM, m, angle) == pytest.approx(m * per_kg, rel=1e-12)
            assert hold_input(DelftArmFull(), m, angle) == pytest.approx(m * per_kg, rel=1e-12)


def test_arm_limit_is_2_17_kg_and_agrees_with_the_plant():
    limit = largest_holdable_payload(ARM, math.pi / 2)
    assert limit == pytest.approx(0.20 * 568.0 * 0.075 / (9.81 * 0.4), rel=1e-10)
    assert limit == pytest.approx(2.1713, abs=1e-4)
    assert limit == pytest.approx(ARM.max_holdable_payload(), rel=1e-10)
    assert feasible(ARM, 2.17, math.pi / 2, 10.0)
    assert not feasible(ARM, 2.18, math.pi / 2, 10.0)
    # a softer spring holds less
    assert largest_holdable_payload(DelftArm(spring_constant=0.8 * 568.0), 1.0) == pytest.approx(0.8 * limit)


def test_arm_without_authority_and_below_the_lower_limit():
    assert math.isnan(hold_input(ARM, 1.0, 0.0))
    assert not feasible(ARM, 1.0, 0.0, 1.0)
    # u_min = 2 cm: a payload under 0.217 kg would need the spring shorter than the actuator allows
    assert not feasible(ARM, 0.2, 1.0, 1.0)
    assert feasible(ARM, 0.22, 1.0, 1.0)


@pytest.mark.parametrize("angle", [math.pi / 4, math.pi / 2, 3 * math.pi / 4, -1.0])
def test_servo_closed_form(angle):
    K, R, L, g = SERVO.torque_constant, SERVO.resistance, SERVO.payload_distance, SERVO.gravity
    for m in (0.01, 0.03, 0.5):
        assert hold_input(SERVO, m, angle) == pytest.approx(m * g * L * R * math.sin(angle) / K, rel=1e-12)
    # the payload inertia changes J only, which cancels at rest
    assert hold_input(DCServo(include_payload_inertia=True), 0.03, angle) == pytest.approx(
        hold_input(SERVO, 0.03, angle), rel=1e-12
    )
    limit = largest_holdable_payload(SERVO, angle)
    assert limit == pytest.approx(10.0 * K / (g * L * R * abs(math.sin(angle))), rel=1e-10)


def test_servo_at_the_bottom_holds_anything():
    assert hold_input(SERVO, 5.0, 0.0) == 0.0
    assert largest_holdable_payload(SERVO, 0.0) == math.inf


def test_user_plant():
    # x'' = -m x - 2 x' + (1 + x^2) u with |u| <= 3: hold input m x / (1 + x^2)
    plant = InputAffinePlant(
        order=2,
        f_function=lambda x, m: -m * x[0] - 2.0 * x[1],
        g_function=lambda x, m: 1.0 + x[0] ** 2,
        input_min=-3.0,
        input_max=3.0,
    )
    assert hold_input(plant, 2.0, 1.0) == pytest.approx(1.0)
    assert hold_input(plant, 2.0, -0.5) == pytest.approx(-2.0 * 0.5 / 1.25)
    assert largest_holdable_payload(plant, 1.0) == pytest.approx(6.0, rel=1e-10)
    assert feasible(plant, 6.0, 1.0, 1.0) and not feasible(plant, 6.1, 1.0, 1.0)
    # no authority where g vanishes
    flat = InputAffinePlant(order=1, f_function=lambda x, m: -m, g_function=lambda x, m: x[0])
    assert math.isnan(hold_input(flat, 1.0, 0.0))
    assert hold_input(flat, 1.0, 2.0) == pytest.approx(0.5)


def test_schedules_whose_pieces_overlap_only_partly():
    # the heavy payload (2.1 kg) from 4 s to 8 s; the set-point pieces switch at 3 s and 6 s
    payload = Schedule((0.0, 4.0, 8.0), (0.5, 2.1, 0.5))
    setpoint = Schedule((0.0, 3.0, 6.0), (math.pi / 2, math.pi / 4, 3 * math.pi / 4))
    assert feasible(ARM, payload, setpoint, 10.0)  # the arm's hold input ignores the angle
    # a servo scaled so that 2.1 kg is holdable at pi/4 (sin = 0.707) but not at pi/2
    servo = DCServo(input_min=-10.0, input_max=2.1 * 9.81 * 0.042 * 9.5 * 0.75 / 0.0536)
    assert feasible(servo, 2.1, math.pi / 4, 10.0) and not feasible(servo, 2.1, math.pi / 2, 10.0)
    # 2.1 kg meets pi/4 (4-6 s) and 3pi/4 (6-8 s), never pi/2 (0-3 s): feasible
    assert feasible(servo, payload, setpoint, 10.0)
    # the heavy piece starting at 2.5 s overlaps pi/2 for half a second: infeasible
    early = Schedule((0.0, 2.5, 8.0), (0.5, 2.1, 0.5))
    assert not feasible(servo, early, setpoint, 10.0)
    # ... but not when the run ends before it
    assert feasible(servo, early, setpoint, 2.5)


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ValueError, match=r"payload=-1\.0 is not allowed; allowed: a finite number >= 0 \(kg\)"):
        hold_input(ARM, -1.0, 1.0)
    with pytest.raises(ValueError, match="setpoint=nan"):
        hold_input(ARM, 1.0, float("nan"))
    with pytest.raises(ValueError, match="duration=0"):
        feasible(ARM, 1.0, 1.0, 0)
    with pytest.raises(ValueError, match="payload='x'"):
        feasible(ARM, "x", 1.0, 1.0)


def test_monte_carlo_variation():
    scen = paper_va()
    heavy = {"payload": Schedule((0.0, 5.0), (1.0, 1.9)), "plant": DelftArm(spring_constant=0.8 * 568.0)}
    assert not variation_feasible(scen, heavy)  # 1.9 kg > 0.8 * 2.17 kg
    assert variation_feasible(scen, {**heavy, "plant": ARM})
    assert variation_load_ratio(scen, heavy) == pytest.approx(1.9 / (0.8 * ARM.max_holdable_payload()), rel=1e-9)
    assert variation_load_ratio(scen, {}) == pytest.approx(1.8 / ARM.max_holdable_payload(), rel=1e-9)


def test_load_ratio_is_payload_over_holdable_limit_for_the_built_in_plants():
    setpoint = Schedule((0.0, 3.0), (math.pi / 2, math.pi / 4))
    payload = Schedule((0.0, 2.0, 4.0), (0.02, 0.05, 0.03))
    pieces = [(0.02, math.pi / 2), (0.05, math.pi / 2), (0.05, math.pi / 4), (0.03, math.pi / 4)]
    expected = max(m / largest_holdable_payload(SERVO, r) for m, r in pieces)
    assert load_ratio(SERVO, payload, setpoint, 10.0) == pytest.approx(expected, rel=1e-9)
    assert load_ratio(SERVO, 0.03, -math.pi / 2, 1.0) == pytest.approx(
        0.03 / largest_holdable_payload(SERVO, -math.pi / 2)
    )
    assert load_ratio(ARM, 2.0, 1.0, 1.0) == pytest.approx(2.0 / ARM.max_holdable_payload())
    assert load_ratio(ARM, 1.0, 0.0, 1.0) == math.inf
    # feasible exactly when the ratio is at most 1 (for plants without a lower limit above zero)
    for m in (0.5, 2.0, 5.0):
        assert feasible(SERVO, m, 1.2, 1.0) == (load_ratio(SERVO, m, 1.2, 1.0) <= 1.0)


class _OnlyFG:
    """A plant seen only through ``order``, ``f``, ``g`` and its limits (the documented minimum): the slow path."""

    def __init__(self, plant):
        self._p = plant
        self.order, self.input_min, self.input_max = plant.order, plant.input_min, plant.input_max

    def f(self, x, payload=None):
        return self._p.f(x, payload)

    def g(self, x, payload=None):
        return self._p.g(x, payload)


@pytest.mark.parametrize("name", ["paper_va", "paper_vb"])
def test_built_in_plants_evaluated_once_equal_their_f_and_g(name):
    from payloadctl import registry
    from payloadctl.feasibility import variation_feasible, variation_load_ratio
    from payloadctl.montecarlo import RandomSpec
    from payloadctl.montecarlo.generate import variations

    sc = registry.scenario(name)
    for var in variations(sc, 60, 3, RandomSpec.for_scenario(sc)):
        plant = var.get("plant", sc.plant)
        slow = {**var, "plant": _OnlyFG(plant)}
        assert variation_load_ratio(sc, var) == variation_load_ratio(sc, slow)
        assert variation_feasible(sc, var) == variation_feasible(sc, slow)


def test_pieces_are_the_schedules_values_on_every_constant_interval():
    from payloadctl.feasibility import _pieces

    pay = Schedule((0.0, 2.0, 5.0, 9.0), (0.5, 1.0, 1.5, 2.0))
    ref = Schedule((0.0, 2.0, 3.0), (0.1, 0.2, 0.3))
    starts = np.unique(np.concatenate([[0.0], pay.switch_times(8.0), ref.switch_times(8.0)]))
    expected = [(float(t), float(pay(t)), float(ref(t))) for t in starts]
    assert _pieces(pay, ref, 8.0) == expected == [(0.0, 0.5, 0.1), (2.0, 1.0, 0.2), (3.0, 1.0, 0.3), (5.0, 1.5, 0.3)]


@settings(max_examples=200, deadline=None)
@given(
    pay_gaps=st.lists(st.sampled_from([0.5, 1.0, 1.5, 2.0, 3.0]), max_size=6),
    ref_gaps=st.lists(st.sampled_from([0.5, 1.0, 2.5]), max_size=4),
    duration=st.sampled_from([0.25, 1.0, 2.0, 3.5, 6.0, 20.0]),
)
def test_pieces_equal_the_union_of_switching_times_before_the_duration(pay_gaps, ref_gaps, duration):
    # coinciding switches of both schedules, a switch exactly at the duration, and none at all are all drawn
    from payloadctl.feasibility import _pieces

    def schedule(gaps, first):
        times = tuple(float(t) for t in np.cumsum([0.0, *gaps]))
        return Schedule(times, tuple(first + 0.1 * j for j in range(len(times))))

    pay, ref = schedule(pay_gaps, 0.5), schedule(ref_gaps, 1.0)
    starts = np.unique(np.concatenate([[0.0], pay.switch_times(duration), ref.switch_times(duration)]))
    assert _pieces(pay, ref, duration) == [(float(t), float(pay(t)), float(ref(t))) for t in starts]
