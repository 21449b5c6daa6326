"""0 kg where the plant allows it, and runs that sit at their input limit flagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.feasibility import hold_input
from payloadctl.simulation import INPUT_LIMIT_SHARE


def test_zero_payload_is_allowed_where_the_plant_does_not_divide_by_it():
    servo = pc.DCServo()
    assert hold_input(servo, 0.0, 1.0) == 0.0  # no load: nothing to hold
    servo.check_payload(0.0)
    pc.controllers.PID.for_plant(servo, state=(0.0, 0.0), payload=0.0)
    pc.SlidingMode(nominal_plant=servo, nominal_payload=0.0)


def test_zero_payload_on_the_arm_is_refused_naming_the_division():
    arm = pc.DelftArm()
    with pytest.raises(ValueError, match=r"payload=0\.0 is not allowed for DelftArm: its input gain .* divides by"):
        arm.check_payload(0.0)
    with pytest.raises(ValueError, match="divides by the payload"):
        hold_input(arm, 0.0, 1.0)
    with pytest.raises(ValueError, match="divides by the payload"):
        pc.SlidingMode(nominal_plant=arm, nominal_payload=0.0)


def test_a_run_at_its_input_limit_is_flagged():
    weak = pc.DCServo(input_min=-0.02, input_max=0.02)  # 20 mV cannot follow a step quickly
    smc = pc.SlidingMode(surface_slope=15.0, gain=10.0, boundary_layer=1.0, nominal_plant=weak, nominal_payload=0.0)
    run = pc.simulate(weak, smc, duration=2.0, setpoint=math.pi / 2, payload=0.0, prefilter_frequency=0.0)
    clipped = np.mean(run.u[:-1] != run.u_cmd[:-1])
    assert run.input_limit_share == pytest.approx(clipped) and clipped > INPUT_LIMIT_SHARE
    assert run.at_input_limit
    free = pc.simulate(pc.DCServo(), pc.SlidingMode(surface_slope=15.0, gain=10.0, boundary_layer=1.0,
                                                    nominal_plant=pc.DCServo(), nominal_payload=0.0),
                       duration=2.0, setpoint=0.2, payload=0.0)  # fmt: skip
    assert free.ok and not free.at_input_limit and free.input_limit_share < INPUT_LIMIT_SHARE


def test_the_realtime_stepper_tells_an_oracle_the_payload_of_each_sample():
    from payloadctl.realtime.stepper import Stepper

    servo = pc.DCServo()
    stepper = Stepper(pc.ComputedTorque.oracle(servo), 1e-3, (servo.input_min, servo.input_max))
    x, ref = np.array([1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    light = stepper.step(x, ref, payload=0.03)[0]
    heavy = stepper.step(x, ref, payload=0.3)[0]
    assert heavy > light  # the hold voltage grows with the payload, m g L sin(x1) R / K
    assert stepper.step(x, ref)[0] == heavy  # kept for the next samples
