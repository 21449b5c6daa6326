"""The drives as built: their limits from the catalogue quantities (by hand), and the actuated scenarios."""

from __future__ import annotations

import math

import pytest

import payloadctl as pc
from payloadctl import registry
from payloadctl.drives import BallScrewDrive, ServoAmplifier, ball_screw_drive


def test_the_ball_screw_drive_limits_follow_from_lead_motor_and_spring():
    a = ball_screw_drive(pc.DelftArm())
    # by hand: 5 mm lead at 6000 rpm; spring force 568 N/m * 0.20 m = 113.6 N held through the screw at 90 %
    assert a.speed_limit == pytest.approx(0.005 * 6000 / 60, rel=1e-15)
    load = 113.6 * 0.005 / (2 * math.pi * 0.9)
    assert load == pytest.approx(0.1004445, abs=1e-7)
    assert a.acceleration_limit == pytest.approx((1.0 - load) / 1.5e-5 * 0.005 / (2 * math.pi), rel=1e-12)
    assert (round(a.speed_limit, 3), round(a.acceleration_limit, 1)) == (0.5, 47.7)
    assert a.bandwidth == pytest.approx(2 * math.pi * 20)


def test_a_motor_that_cannot_hold_the_spring_is_refused():
    with pytest.raises(ValueError, match="peak_torque=0.05 N m cannot hold the spring force 113.6 N"):
        BallScrewDrive(peak_torque=0.05).actuator(pc.DelftArm())
    with pytest.raises(ValueError, match="efficiency=1.5"):
        BallScrewDrive(efficiency=1.5)
    with pytest.raises(ValueError, match="slew_rate=-1"):
        ServoAmplifier(slew_rate=-1)


def test_the_actuated_scenarios_differ_from_the_paper_ones_by_the_actuator_only():
    for base, actuated in (("paper_va", "paper_va_actuated"), ("paper_vb", "paper_vb_actuated")):
        b, a = registry.SCENARIOS[base](), registry.SCENARIOS[actuated]()
        assert b.actuator is None and a.actuator is not None and not a.actuator.ideal
        assert "actuator" not in b.simulation_kwargs()
        assert a.simulation_kwargs()["actuator"] == a.actuator
    amp = registry.SCENARIOS["paper_vb_actuated"]().actuator
    assert amp.time_constant == pytest.approx(1 / (2 * math.pi * 200)) and amp.rate_limit == 2000.0


def test_blocks_are_settable_on_any_scenario_and_bad_values_are_refused_by_name():
    base = registry.SCENARIOS["paper_va"]()
    scen = registry.resolve_sets(base, ["actuator.rate_limit=0.2", "sensor.delay=0.002"])
    assert scen.actuator == pc.Actuator(rate_limit=0.2) and scen.sensor == pc.Sensor(delay=0.002)
    driven = registry.resolve_set(registry.SCENARIOS["paper_va_actuated"](), "actuator.speed_limit=0.1")
    assert driven.actuator.speed_limit == 0.1 and driven.actuator.bandwidth == pytest.approx(2 * math.pi * 20)
    with pytest.raises(ValueError, match=r"actuator.rate_limit='-1' is not allowed; allowed: a number > 0 or inf"):
        registry.resolve_set(base, "actuator.rate_limit=-1")
    with pytest.raises(ValueError, match="sensor.velocity_cutoff='0' is not allowed"):
        registry.resolve_set(base, "sensor.velocity_cutoff=0")
