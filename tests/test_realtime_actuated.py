"""A device with an actuator of its own: servo-sim serves an actuated scenario (the amplifier's bandwidth and slew
rate of ``paper_vb_actuated``) through the simulation's actuator block, and the offline replay accounts for it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from payloadctl import Actuator, registry
from payloadctl.realtime import LoopConfig, Outcome, ServoConfig, SimulatedServo, run
from payloadctl.realtime import protocol as pr
from payloadctl.realtime.amplifier import ActuatorStage
from payloadctl.realtime.offline import replay
from payloadctl.realtime.servo_sim import ServoEngine


def _command(seq: int, u: float) -> pr.Frame:
    return pr.decode(pr.encode(pr.COMMAND, seq, 0, u))


def test_a_slew_limited_device_ramps_its_input_at_the_rate_limit():
    """A command step from 0 to 10 V through a 2000 V/s slew limit at 1 kHz: the plant's input rises 2 V per
    command (a closed form), after the first command has settled the block at 0 V."""
    sc = registry.scenario("paper_vb")
    cfg = ServoConfig(plant=sc.plant, payload=0.03, actuator=Actuator(rate_limit=2000.0), sample_time=1e-3)
    dev = ServoEngine(cfg, 0.0)
    dev.handle(_command(1, 0.0), 0.0)
    applied = []
    for k in range(2, 9):
        dev.handle(_command(k, 10.0), (k - 1) * 1e-3)
        applied.append(dev.u)
    np.testing.assert_allclose(applied, [2.0, 4.0, 6.0, 8.0, 10.0, 10.0, 10.0], rtol=0, atol=1e-12)


def test_the_amplifiers_lag_is_the_closed_form_mean_over_a_sample():
    """paper_vb_actuated's amplifier (slew 2000 V/s, lag tau = 1 / (2 pi 200 Hz)): a 1 V step after settling at 0
    gives the lag's mean over each sample, 1 - (tau / Ts)(1 - a) a^j with a = exp(-Ts / tau) (the slew limit of 2 V
    per sample is not reached)."""
    act = registry.scenario("paper_vb_actuated").actuator
    tau, Ts = act.time_constant, 1e-3
    stage = ActuatorStage(act, Ts, 2, (-10.0, 10.0))
    assert stage.step(0.0) == 0.0
    out = [stage.step(1.0) for _ in range(6)]
    a = math.exp(-Ts / tau)
    expected = [1.0 - (tau / Ts) * (1.0 - a) * a**j for j in range(6)]
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-14)
    stage.reset()
    assert stage.step(-3.0) == -3.0  # settled again at the next command


def test_a_stop_settles_the_actuator_again():
    sc = registry.scenario("paper_vb")
    cfg = ServoConfig(plant=sc.plant, payload=0.03, actuator=Actuator(rate_limit=1000.0))
    dev = ServoEngine(cfg, 0.0)
    dev.handle(_command(1, 5.0), 0.0)
    assert dev.u == 5.0  # the first command settles the block
    dev.handle(pr.decode(pr.encode(pr.STOP, 2, 0)), 1e-3)
    assert dev.u == 0.0
    dev.handle(_command(3, -4.0), 2e-3)
    assert dev.u == -4.0


@pytest.mark.parametrize(("name", "value"), [("actuator", "fast"), ("sample_time", 0.0)])
def test_bad_device_actuator_settings_are_refused_by_name(name, value):
    sc = registry.scenario("paper_vb")
    with pytest.raises(ValueError, match=name):
        ServoConfig(plant=sc.plant, payload=0.03, **{name: value})


def test_an_actuated_device_run_is_its_offline_replay_through_the_same_block():
    """1 s at 1 kHz against a device with paper_vb_actuated's amplifier: the replay, stepping the same block once
    per applied input, gives bitwise the run's log; without the block it does not."""
    sc = registry.scenario("paper_vb_actuated")
    cfg = ServoConfig(plant=sc.plant, payload=0.03, x0=tuple(sc.x0), actuator=sc.actuator, sample_time=1e-3)
    loop = LoopConfig(rate=1000.0, duration=1.0, device_timeout=2.0, max_consecutive_overruns=10**6)
    with SimulatedServo(cfg) as servo:
        result = run(servo.device(), sc, "smc", loop)
    assert result.outcome is Outcome.COMPLETED, result.message
    rows = result.log.size
    rep = replay(result.log, sc, "smc", result.sample_time, actuator=sc.actuator)
    np.testing.assert_array_equal(rep.y, result.log.y[:rows])
    np.testing.assert_array_equal(rep.u, result.log.u[:rows])
    assert rep.metrics == result.metrics
    ideal = replay(result.log, sc, "smc", result.sample_time)
    assert not np.array_equal(ideal.y, result.log.y[:rows])
