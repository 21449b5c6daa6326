"""The real-time compute step is the simulation's: same law, same prefilter, same plant step (no second copy)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from payloadctl import registry
from payloadctl.plants import DCServo
from payloadctl.realtime import LoopConfig, RunLog, Stepper
from payloadctl.realtime.offline import replay, simulate_delayed
from payloadctl.schedules import Schedule

DURATION = 3.0


@pytest.fixture(scope="module")
def scenario():
    return registry.scenario("paper_vb")


LAWS = [name for name, _ in registry.scenario("paper_vb").controllers]  # every law of the list with a V-B default


@pytest.mark.parametrize("controller", LAWS)
def test_delay_free_offline_loop_is_simulate(scenario, controller):
    """Stepper + Reference + the loop's plant step, sampled at k Ts with no delay, reproduce ``simulate``: every
    law the scenario has runs in the real-time loop's compute step (the paper's two for 3 s, the others 1 s)."""
    duration = DURATION if controller in ("smc", "afc") else 1.0
    ideal = replace(scenario, duration=duration).simulate(controller)
    run = simulate_delayed(scenario, controller, duration=duration)
    # the MPC linearises its model by central differences, which amplify the last-bit differences between the
    # loop's compilation of a law and the stepper's (as in tests/test_laws_loop.py's LOOSE laws)
    loose = 100.0 if controller == "mpc" else 1.0
    np.testing.assert_allclose(run.x, ideal.x, rtol=0, atol=1e-11 * loose)
    np.testing.assert_allclose(run.u, ideal.u, rtol=0, atol=1e-10 * loose)
    np.testing.assert_allclose(run.y_ref, ideal.y_ref, rtol=0, atol=1e-12)
    for name, value in ideal.metrics.as_dict().items():
        assert getattr(run.metrics, name) == pytest.approx(value, rel=1e-8, abs=1e-15), name


def test_reference_is_split_exactly_at_a_setpoint_switch_inside_a_sample(scenario):
    sc = replace(scenario, setpoint=Schedule((0.0, 0.0105, 0.02), (0.5, 1.0, 0.2)), duration=0.05)
    ideal = sc.simulate("afc")
    run = simulate_delayed(sc, "afc", duration=0.05)
    np.testing.assert_allclose(run.y_ref, ideal.y_ref, rtol=0, atol=1e-13)


def test_a_delay_changes_the_run(scenario):
    a = simulate_delayed(scenario, "smc", duration=0.5)
    b = simulate_delayed(scenario, "smc", duration=0.5, delay=5e-4)
    assert b.metrics.max_abs_error > a.metrics.max_abs_error
    with pytest.raises(ValueError, match="delay="):
        simulate_delayed(scenario, "smc", duration=0.5, delay=1e-3)


@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_stepper_is_the_controller_step(scenario, controller):
    law = scenario.controller(controller)
    plant = scenario.plant
    stepper = Stepper(law, 1e-3, (plant.input_min, plant.input_max))
    state = law.init_state()
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, ref = rng.normal(size=2), rng.normal(size=3)
        u_ref, state = law.step(x, ref, state, sample_time=1e-3, input_limits=(plant.input_min, plant.input_max))
        _, u = stepper.step(x, ref)
        assert u == pytest.approx(u_ref, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(stepper.state, state, rtol=1e-12, atol=1e-12)


def _ideal_log(scenario, controller, N, Ts):
    """The log a perfect device would give: every reading at k Ts, every input applied at once."""
    run = simulate_delayed(scenario, controller, duration=N * Ts, sample_time=Ts)
    log = RunLog(N + 1)
    log.size = N + 1
    log.t[:] = log.t_device[:] = log.t_applied[:] = np.arange(N + 1) * Ts
    log.t_applied[N] = np.nan
    log.y[:], log.velocity[:], log.y_ref[:], log.u[:] = run.x[:, 0], run.x[:, 1], run.y_ref, run.u
    log.compute_latency[:N] = 0.0
    return log, run


@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_replay_of_a_perfectly_timed_log_is_simulate(scenario, controller):
    log, run = _ideal_log(scenario, controller, 1000, 1e-3)
    rep = replay(log, scenario, controller, 1e-3)
    np.testing.assert_allclose(rep.y, run.x[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rep.u, run.u, rtol=0, atol=1e-10)
    assert rep.metrics.iae == pytest.approx(run.metrics.iae, rel=1e-9)


def test_replay_follows_the_reported_instants(scenario):
    """Every input applied 0.4 ms late in the log: the replay is the offline run with a 0.4 ms delay."""
    log, _ = _ideal_log(scenario, "smc", 500, 1e-3)
    late = simulate_delayed(scenario, "smc", duration=0.5, delay=4e-4)
    log.t_applied[:500] += 4e-4
    rep = replay(log, scenario, "smc", 1e-3, max_step=4e-4)
    np.testing.assert_allclose(rep.y, late.x[:, 0], rtol=0, atol=1e-9)
    assert rep.metrics.max_abs_error == pytest.approx(late.metrics.max_abs_error, rel=1e-4)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"rate": -1.0}, "rate"), ({"device_timeout": 0.0}, "device_timeout"), ({"velocity": "guess"}, "velocity"),
     ({"max_angle": -1.0}, "max_angle"), ({"max_consecutive_overruns": 0}, "max_consecutive_overruns")],
)  # fmt: skip
def test_loop_config_refuses_bad_values(kwargs, name):
    with pytest.raises(ValueError, match=name):
        LoopConfig(**kwargs)


def test_stepper_clamps_to_the_input_limits():
    sc = registry.scenario("paper_vb")
    stepper = Stepper(sc.controller("smc"), 1e-3, (DCServo().input_min, DCServo().input_max))
    u_cmd, u = stepper.step(np.array([0.0, 0.0]), np.array([math.pi, 10.0, 0.0]))
    assert u_cmd > 10.0 and u == 10.0


def test_replay_refuses_a_watchdog_it_cannot_explain(scenario):
    """A log that reports a watchdog trip where no input was late by the watchdog time, and one with a 0.2 s gap
    between inputs that reports none: both are refused, not replayed wrongly."""
    from payloadctl.realtime.runlog import DEVICE_WATCHDOG, MISSED

    log, _ = _ideal_log(scenario, "afc", 500, 1e-3)
    log.flags[300] |= DEVICE_WATCHDOG
    with pytest.raises(ValueError, match="did not fire but the device reported a watchdog trip"):
        replay(log, scenario, "afc", 1e-3)
    log, _ = _ideal_log(scenario, "afc", 500, 1e-3)
    log.flags[100:300] = MISSED  # a 0.2 s stall of the host: no reading, no input
    log.t_applied[100:300] = np.nan
    with pytest.raises(ValueError, match="fired but the device reported no watchdog trip"):
        replay(log, scenario, "afc", 1e-3)
    log.flags[300] |= DEVICE_WATCHDOG  # as the device would report it
    assert np.isfinite(replay(log, scenario, "afc", 1e-3).metrics.iae)
