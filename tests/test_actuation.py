"""Actuator and sensor blocks: each against its closed form, the loop's use of them, and batches against runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.actuation import MAX_DELAY_SAMPLES, pack_blocks
from payloadctl.simulation import _blocks

TS = 1e-3


def _drive(actuator: pc.Actuator, commands, ulo=-math.inf, uhi=math.inf) -> np.ndarray:
    """The actuator's output for each command of the sequence, one lane, through the loop's own kernel."""
    blocks = pack_blocks(actuator, None, TS, 2)[None, :]
    st = np.zeros(_blocks.state_rows(2))
    return np.array([_blocks.actuate(blocks, 0, st, float(u), k, TS, ulo, uhi, 0, 1) for k, u in enumerate(commands)])


def _step(K: int = 200) -> np.ndarray:
    return np.r_[0.0, np.ones(K - 1)]  # settled at 0, then a unit step at sample 1


def test_an_ideal_actuator_passes_the_command_through():
    u = np.random.default_rng(0).normal(size=50)
    assert np.array_equal(_drive(pc.Actuator(), u), u)


def test_a_slew_limited_step_is_a_ramp_of_the_rate_limit():
    r = 20.0  # U/s: 0.02 per sample, the step takes 50 samples
    out = _drive(pc.Actuator(rate_limit=r), _step())
    k = np.arange(out.size)
    np.testing.assert_allclose(out, np.minimum(k * r * TS, 1.0), rtol=0, atol=1e-15)


def test_a_lag_gives_the_exact_step_response_of_a_first_order_system_held_over_each_sample():
    tau = 0.02
    out = _drive(pc.Actuator(time_constant=tau), _step())
    a = math.exp(-TS / tau)
    k = np.arange(out.size)
    # the lag's state at t_k is 1 - a^(k-1) (the step acts from t_1); the plant sees its mean over [t_k, t_k+1]:
    # the integral of 1 - (1 - y_k) e^(-t/tau) over the sample, divided by Ts
    y = np.where(k >= 1, 1.0 - a ** np.maximum(k - 1, 0), 0.0)
    mean = np.where(k >= 1, 1.0 - (1.0 - y) * (tau / TS) * (1.0 - a), 0.0)
    np.testing.assert_allclose(out, mean, rtol=0, atol=1e-13)
    t = np.arange(1, 2001) * TS  # the mean over the whole response approaches the continuous response's mean
    np.testing.assert_allclose(np.mean(_drive(pc.Actuator(time_constant=tau), np.r_[0.0, np.ones(2000)])[1:]),
                               np.mean(1.0 - np.exp(-(t - TS / 2) / tau)), rtol=1e-3)  # fmt: skip


@pytest.mark.parametrize("d", [1, 3, MAX_DELAY_SAMPLES])
def test_a_transport_delay_shifts_the_command_by_whole_samples(d):
    u = np.random.default_rng(d).normal(size=3 * MAX_DELAY_SAMPLES)
    out = _drive(pc.Actuator(delay=d * TS), u)
    expected = np.r_[np.full(d, u[0]), u[:-d]]  # the line starts full of the first command
    assert np.array_equal(out, expected)


def test_quantisation_rounds_to_the_step_and_the_limits_clip():
    out = _drive(pc.Actuator(quantum=0.25), [0.1, 0.13, 0.37, -0.6, 5.0], ulo=-0.5, uhi=1.0)
    assert out.tolist() == [0.0, 0.25, 0.25, -0.5, 1.0]


def test_a_position_loop_respects_its_speed_and_acceleration_limits_and_settles():
    vmax, amax = 0.5, 20.0
    out = _drive(pc.Actuator(bandwidth=200.0, damping=1.0, speed_limit=vmax, acceleration_limit=amax), _step(4000))
    speed = np.diff(out) / TS
    assert np.max(np.abs(speed)) <= vmax * (1 + 1e-12)
    assert abs(out[-1] - 1.0) < 1e-9
    # speed-limited travel: 1 U at 0.5 U/s takes at least 2 s (plus the time to reach the speed)
    assert np.argmax(out > 0.999) * TS >= 1.0 / vmax


def test_the_sensor_delays_the_measured_state_and_filters_the_velocity():
    blocks = pack_blocks(None, pc.Sensor(delay=2 * TS, velocity_cutoff=50.0), TS, 2)[None, :]
    st = np.zeros(_blocks.state_rows(2))
    a = math.exp(-2 * math.pi * 50.0 * TS)
    pos = np.sin(np.arange(40) * 0.05)
    seen, vf, raw = [], 0.3, []
    for k, p in enumerate(pos):
        xm = np.array([p, 0.3 if k == 0 else 99.0])  # the measured velocity is replaced after the first sample
        _blocks.sense(blocks, 0, st, xm, k, TS, 0, 1, 2)
        seen.append(xm.copy())
        if k > 0:
            vf = a * vf + (1 - a) * (pos[k] - pos[k - 1]) / TS
        raw.append((p, vf))
    seen, raw = np.array(seen), np.array(raw)
    np.testing.assert_allclose(seen[2:], raw[:-2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(seen[:2], np.repeat(raw[:1], 2, axis=0), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: pc.Actuator(rate_limit=-1.0), "rate_limit=-1.0"),
        (lambda: pc.Actuator(rate_limit=0.0), "rate_limit=0.0"),
        (lambda: pc.Actuator(time_constant=-0.1), "time_constant=-0.1"),
        (lambda: pc.Actuator(time_constant=0.1, bandwidth=10.0), "not both"),
        (lambda: pc.Actuator(damping=0.0), "damping=0.0"),
        (lambda: pc.Actuator(speed_limit=0.0), "speed_limit=0.0"),
        (lambda: pc.Sensor(velocity_cutoff=0.0), "velocity_cutoff=0.0"),
        (lambda: pack_blocks(pc.Actuator(delay=0.0015), None, TS, 2), r"actuator.delay=0.0015 s .* whole number"),
        (lambda: pack_blocks(None, pc.Sensor(delay=1.0), TS, 2), r"sensor.delay=1.0 s .* 0 to 64"),
        (lambda: pack_blocks(None, pc.Sensor(velocity_cutoff=10.0), TS, 1), "order 1"),
        (lambda: pack_blocks("fast", None, TS, 2), "actuator='fast'"),
    ],
)
def test_bad_block_parameters_are_refused_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def _run(**kw):
    return pc.simulate(
        pc.DelftArm(), pc.SlidingMode(), duration=2.0, x0=[np.pi / 2, 0.0], payload=1.0, setpoint=1.8, **kw
    )


def test_in_the_loop_an_ideal_actuator_and_sensor_change_no_bit_and_blocks_change_what_the_plant_sees():
    base = _run()
    same = _run(actuator=pc.Actuator(), sensor=pc.Sensor())
    for name in ("x", "u", "u_cmd", "e"):
        assert np.array_equal(getattr(same, name), getattr(base, name)), name
    slewed = _run(actuator=pc.Actuator(rate_limit=0.5))
    assert slewed.ok
    assert np.max(np.abs(np.diff(slewed.u[:-1]))) <= 0.5 * TS * (1 + 1e-9)
    assert not np.array_equal(slewed.u, slewed.u_cmd)  # the law's command and what the plant received
    late = _run(sensor=pc.Sensor(delay=3 * TS))
    np.testing.assert_array_equal(late.y_measured[3:], late.x[:-3, 0])  # no noise, disturbance or quantisation


def test_a_batch_with_mixed_blocks_equals_its_runs_alone():
    variations = [
        {"actuator": pc.Actuator(rate_limit=0.05)},
        {},
        {"actuator": pc.Actuator(time_constant=0.01, delay=2 * TS), "payload": 1.5},
        {"sensor": pc.Sensor(delay=TS, velocity_cutoff=80.0)},
        {"actuator": pc.Actuator(bandwidth=150.0, speed_limit=0.1, acceleration_limit=5.0), "setpoint": 1.7},
    ]
    common = dict(duration=2.0, x0=[np.pi / 2, 0.0], payload=1.0, setpoint=1.8)
    batch = pc.simulate_batch(pc.DelftArm(), pc.SlidingMode(), variations, threads=1, **common)
    for i, var in enumerate(variations):
        alone = pc.simulate(pc.DelftArm(), pc.SlidingMode(), **{**common, **var})
        assert np.array_equal(batch.metrics[i], alone.metrics.as_array(), equal_nan=True), i
