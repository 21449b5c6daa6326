import math
from dataclasses import replace

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.montecarlo.generate import RandomSpec, variation
from payloadctl.scenarios import paper_va, paper_vb

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

from payloadctl.interop import PayloadEnv, register_envs  # noqa: E402

PI = math.pi


def _closed_loop(env, controller, steps, seed=None, options=None):
    """Run ``controller.step`` through the environment; returns states (steps + 1, n), rewards, last flags."""
    obs, _ = env.reset(seed=seed, options=options)
    n = env.plant.order
    limits = (env.plant.input_min, env.plant.input_max)
    state, xs, rewards = controller.init_state(), [obs[:n]], []
    for _ in range(steps):
        u, state = controller.step(obs[:n], obs[n : 2 * n + 1], state, sample_time=env.sample_time, input_limits=limits)
        obs, reward, terminated, truncated, _ = env.step(np.array([u]))
        xs.append(obs[:n])
        rewards.append(reward)
        assert not terminated
    return np.array(xs), np.array(rewards), truncated


# Benign check_env warnings, both about the space design the brief fixes: the action is in plant units
# ([0.02, 0.20] m, not [-1, 1]) and the observation (velocities, reference derivatives, error) is unbounded.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space:UserWarning")
@pytest.mark.filterwarnings("ignore:.*A Box observation space m..imum value is .?infinity:UserWarning")
@pytest.mark.parametrize("env_id", ["payloadctl/DelftArm-v0", "payloadctl/DCServo-v0"])
def test_check_env_passes(env_id):
    assert env_id in register_envs()
    env = gymnasium.make(env_id)
    check_env(env.unwrapped)  # unwrapped with its spec: the render check finds no modes to test


def test_register_envs_is_idempotent_and_make_builds_the_scenario():
    assert register_envs() == register_envs()
    env = gymnasium.make("payloadctl/DCServo-v0").unwrapped
    assert isinstance(env, PayloadEnv) and env.scenario.name == "paper_vb"
    assert env.action_space.low[0] == -10.0 and env.action_space.high[0] == 10.0
    assert env.observation_space.shape == (6,) and env.action_space.dtype == np.float64


def test_spaces_and_reset_observation():
    env = PayloadEnv()
    assert env.scenario.name == "paper_va"
    assert env.action_space.low[0] == 0.02 and env.action_space.high[0] == 0.20
    obs, info = env.reset(seed=0)
    sp = env.setpoint_schedule(0.0)
    # x = x0, the prefilter starts at x0: y_r = pi/2, y_r' = 0, y_r'' = omega^2 (r - pi/2), e = 0
    np.testing.assert_allclose(obs, [PI / 2, 0.0, PI / 2, 0.0, 4.0 * (sp - PI / 2), 0.0], rtol=1e-15)
    assert obs.dtype == np.float64 and info["t"] == 0.0


def test_the_same_seed_gives_the_same_episode():
    a, b = PayloadEnv(), PayloadEnv()
    b.reset(seed=99)  # a previous episode does not matter
    obs_a, _ = a.reset(seed=7)
    obs_b, _ = b.reset(seed=7)
    assert a.payload_schedule == b.payload_schedule
    expected = variation(a.scenario, a.random_spec, np.random.SeedSequence(7))["payload"]
    assert a.payload_schedule == expected
    a.action_space.seed(3)
    for _ in range(100):
        action = a.action_space.sample()
        step_a, step_b = a.step(action), b.step(action)
        np.testing.assert_array_equal(step_a[0], step_b[0])
        assert step_a[1:4] == step_b[1:4]
    a.reset(seed=8)
    assert a.payload_schedule != b.payload_schedule
    # unseeded resets continue the generator of the last seeded one, reproducibly
    a.reset(seed=5)
    b.reset(seed=5)
    a.reset()
    b.reset()
    assert a.payload_schedule == b.payload_schedule


def test_randomise_option_keeps_the_scenarios_own_schedules():
    env = PayloadEnv()
    env.reset(seed=1, options={"randomise": False})
    assert env.payload_schedule == paper_va().payload and env.setpoint_schedule == paper_va().setpoint
    env.reset(seed=1)
    assert env.payload_schedule != paper_va().payload
    assert env.setpoint_schedule == paper_va().setpoint  # the default spec draws payloads only
    fixed = PayloadEnv(randomise=False)
    fixed.reset(seed=1)
    assert fixed.payload_schedule == paper_va().payload
    spec = RandomSpec(setpoint_interval=25.0, parameter_spread=0.1)
    varied = PayloadEnv(random_spec=spec)
    varied.reset(seed=1)
    assert varied.setpoint_schedule != paper_va().setpoint and varied.plant != paper_va().plant


def test_sliding_mode_through_the_env_reproduces_simulate_over_2_s():
    env = PayloadEnv()
    smc = env.scenario.controller("smc")
    xs, rewards, truncated = _closed_loop(env, smc, steps=2000, seed=3)
    sc = env.scenario
    kwargs = {**sc.simulation_kwargs(), "duration": 2.0, "payload": env.payload_schedule}
    ref = pc.simulate(sc.plant, smc, **kwargs)
    assert ref.ok and not truncated
    np.testing.assert_allclose(xs, ref.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rewards, -(ref.e[1:] ** 2) * sc.sample_time, rtol=1e-6, atol=1e-18)
    assert np.max(np.abs(ref.e)) < 0.01  # rad: SMC follows the prefiltered set-point change closely


def test_switches_inside_a_sample_are_exact_as_in_simulate():
    sc = replace(
        paper_va(),
        duration=0.5,
        substeps=2,
        payload=pc.Schedule((0.0, 0.2503), (0.35, 1.6)),
        setpoint=pc.Schedule((0.0, 0.1007), (PI / 2, 2 * PI / 3)),
    )
    env = PayloadEnv(sc, randomise=False)
    afc = sc.controller("afc")
    xs, _, truncated = _closed_loop(env, afc, steps=500)
    assert truncated  # 0.5 s = 500 samples
    ref = pc.simulate(sc.plant, afc, **sc.simulation_kwargs())
    np.testing.assert_allclose(xs, ref.x, rtol=0, atol=1e-9)


def test_falling_arm_terminates_and_the_episode_must_be_reset():
    env = PayloadEnv()
    env.reset(seed=0, options={"randomise": False})
    for _ in range(5000):
        obs, reward, terminated, truncated, info = env.step(np.array([10.0]))  # clipped to 0.20 m
        assert info["u"] == 0.20
        if terminated:
            break
    assert terminated and not truncated and info["t"] < 1.0  # s
    assert obs[0] <= 0.0 and math.isfinite(reward) and reward == pytest.approx(-(obs[-1] ** 2) * 1e-3)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.1]))


def test_truncated_at_the_scenario_duration():
    env = PayloadEnv(replace(paper_vb(), duration=0.005))
    env.reset(seed=0)
    flags = [env.step(np.array([0.0]))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_unfiltered_reference_when_the_prefilter_is_off():
    env = PayloadEnv(replace(paper_va(), prefilter_frequency=0.0), randomise=False)
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs[2:5], [2 * PI / 3, 0.0, 0.0])
    assert obs[5] == pytest.approx(2 * PI / 3 - PI / 2)


def test_bad_arguments_name_the_argument():
    with pytest.raises(ValueError, match="render_mode="):
        PayloadEnv(render_mode="human")
    with pytest.raises(ValueError, match="scenario="):
        PayloadEnv("paper_va")
    with pytest.raises(ValueError, match="state_disturbance="):
        PayloadEnv(replace(paper_va(), state_disturbance=pc.Schedule.constant(1.0)))
    with pytest.raises(ValueError, match="random_spec="):
        PayloadEnv(random_spec={"payload_low": 1.0})
    with pytest.raises(ValueError, match="randomise="):
        PayloadEnv(randomise=1)
    env = PayloadEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.1]))
    with pytest.raises(ValueError, match="options key 'randomize'"):
        env.reset(options={"randomize": False})
    with pytest.raises(ValueError, match="randomise"):
        env.reset(options={"randomise": "no"})
    env.reset(seed=0)
    for bad in (np.array([math.nan]), np.array([0.1, 0.1])):
        with pytest.raises(ValueError, match="action="):
            env.step(bad)
