"""MPC behind an actuator: its default rate limit is the actuator's slew rate, an explicit one wins, and in a run
the law's commands keep it; without an actuator nothing changes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("daqp")

from payloadctl import registry, scenarios  # noqa: E402
from payloadctl.drives import BallScrewDrive, ServoAmplifier  # noqa: E402
from payloadctl.laws import behind_actuator, law  # noqa: E402


def test_the_actuated_scenarios_give_mpc_the_actuators_slew_rate_and_change_nothing_else():
    pairs = [
        (scenarios.paper_vb(), scenarios.paper_vb_actuated(), ServoAmplifier().slew_rate),  # 2000 V/s
        (scenarios.paper_va(), scenarios.paper_va_actuated(), math.inf),  # the ball-screw drive: no slew limit
    ]
    for ideal, actuated, rate in pairs:
        assert ideal.controller("mpc").rate_limit == math.inf  # the ideal scenario's default is unchanged
        assert ideal.controller("mpc") == law("mpc").instance(ideal.plant)
        mpc = actuated.controller("mpc")
        assert mpc.rate_limit == rate == actuated.actuator.rate_limit
        assert dataclasses.replace(mpc, rate_limit=math.inf) == ideal.controller("mpc")
        for name in ideal.controller_names:
            if name != "mpc":
                assert actuated.controller(name) == ideal.controller(name)
    assert scenarios.paper_va_dual().controller("mpc").rate_limit == math.inf


def test_a_position_loops_speed_limit_is_not_taken_its_slew_limit_is():
    va = scenarios.paper_va_actuated()
    assert va.actuator.bandwidth > 0.0 and va.actuator.speed_limit == BallScrewDrive().speed_limit()  # 0.5 m/s
    slewed = registry.resolve_sets(va, ["actuator.rate_limit=0.3"])
    assert slewed.controller("mpc").rate_limit == 0.3
    assert registry.resolve_sets(va, ["actuator.speed_limit=0.2"]).controller("mpc").rate_limit == math.inf


def test_an_explicit_rate_limit_wins_in_either_order_and_a_set_actuator_is_followed():
    vb, vb_act = scenarios.paper_vb(), scenarios.paper_vb_actuated()
    follows = registry.resolve_sets(vb, ["actuator.rate_limit=500"])  # the ideal scenario given an actuator
    assert follows.controller("mpc").rate_limit == 500.0
    assert registry.resolve_sets(vb_act, ["actuator.rate_limit=500"]).controller("mpc").rate_limit == 500.0
    assert registry.resolve_sets(vb_act, ["actuator.time_constant=0.01"]).controller("mpc").rate_limit == 2000.0
    for sets in (["mpc.rate_limit=100", "actuator.rate_limit=500"], ["actuator.rate_limit=500", "mpc.rate_limit=100"]):
        assert registry.resolve_sets(vb_act, sets).controller("mpc").rate_limit == 100.0
    # back to the ideal actuator: the default again (inf), and the other laws never change
    assert behind_actuator(vb_act.controllers, None, vb_act.actuator) == vb.controllers


def test_behind_actuator_leaves_other_laws_and_foreign_controllers_alone():
    vb = scenarios.paper_vb()
    amp = ServoAmplifier().actuator()
    mine = ("mpc_mine", vb.controller("mpc"))  # a name that is no law's: left as it is
    out = dict(behind_actuator((*vb.controllers, mine), amp))
    assert out["mpc_mine"].rate_limit == math.inf and out["mpc"].rate_limit == amp.rate_limit
    assert behind_actuator(vb.controllers, None) == vb.controllers


def test_in_a_run_the_law_commands_never_change_faster_than_the_actuators_limit():
    """The servo behind an amplifier of 1 V/s: 0.02 V per 20 ms decision. MPC of the known payload (the adaptive
    default loses the servo at so low a rate: its estimate runs to a bound) keeps it and completes; the same law
    without the limit steps faster than the amplifier follows and loses the servo."""
    rho, delta = 1.0, 0.02
    scen = registry.resolve_sets(scenarios.paper_vb(), [f"actuator.rate_limit={rho}", "duration=6"])
    known = dataclasses.replace(scen.controller("mpc"), estimator=None, payload=0.03)
    assert known.rate_limit == rho
    every = round(delta / scen.sample_time)
    runs = {limit: scen.with_controller("mpc", dataclasses.replace(known, rate_limit=limit)).simulate("mpc")
            for limit in (rho, math.inf)}  # fmt: skip
    r = runs[rho]
    assert r.ok, r.message
    held = r.u_cmd[:-1:every]  # one decision every 20 samples, held in between
    np.testing.assert_array_equal(r.u_cmd[:-1].reshape(-1, every), np.repeat(held[:, None], every, axis=1))
    steps = np.abs(np.diff(held))
    assert steps.max() <= rho * delta * (1 + 1e-9)  # honoured (to DAQP's rounding)
    assert steps.max() >= rho * delta * (1 - 1e-9)  # and active
    free = runs[math.inf]
    assert not free.ok and free.status.name == "ERROR_BOUND"  # |e| beyond pi rad
    assert np.nanmax(np.abs(np.diff(free.u_cmd[:-1:every]))) > 2 * rho * delta
