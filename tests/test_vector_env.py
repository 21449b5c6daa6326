"""The vectorised environment: seeded and deterministic, the loop's own numbers, normalised spaces, autoreset."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from payloadctl import scenarios  # noqa: E402
from payloadctl.controllers.policy import LearnedPolicy  # noqa: E402
from payloadctl.learning.network import Network, actions  # noqa: E402
from payloadctl.learning.observation import ObservationSpec  # noqa: E402
from payloadctl.learning.vector_env import VectorCore  # noqa: E402
from payloadctl.montecarlo import RandomSpec  # noqa: E402
from payloadctl.montecarlo.generate import variation  # noqa: E402
from payloadctl.simulation import simulate, simulate_batch  # noqa: E402

VA = scenarios.paper_va()
SPEC = ObservationSpec.for_plant(VA.plant, hold=10)


def pd_network(spec: ObservationSpec = SPEC) -> Network:
    """A hand-made PD-plus-integral policy through one ReLU pair (relu(z) - relu(-z) = z): it holds the arm."""
    w = np.zeros(spec.size)
    w[0], w[1], w[4] = -0.74, -0.74, -0.49
    return Network((np.vstack([w, -w]), np.array([[1.0, -1.0]])), (np.array([-0.02, 0.02]), np.zeros(1)), "clip")


def rollout(core: VectorCore, steps: int, policy=None):
    """Observations, rewards and applied inputs of ``steps`` decisions (actions from ``policy`` or a fixed sine)."""
    obs, rew, us = [core.obs.copy()], [], []
    for k in range(steps):
        a = actions(policy, core.obs) if policy is not None else 0.1 * np.sin(0.3 * k + np.arange(core.num_envs))
        o, r, _, _, info = core.step(a)
        obs.append(o)
        rew.append(r)
        us.append(info["u"])
    return np.array(obs), np.array(rew), np.array(us)


def test_same_seed_same_rollout_other_seed_other_and_per_env_streams():
    spec = replace(RandomSpec.for_scenario(VA, parameter_spread=0.2, noise_std=1e-3), setpoint_interval=0.3)
    kw = dict(spec=SPEC, random_spec=spec, episode_duration=0.5)
    a = rollout(VectorCore(VA, 3, seed=5, **kw), 120, pd_network())
    b = rollout(VectorCore(VA, 3, seed=5, **kw), 120, pd_network())
    c = rollout(VectorCore(VA, 3, seed=6, **kw), 120, pd_network())
    two = rollout(VectorCore(VA, 2, seed=5, **kw), 120, pd_network())
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    for x, y in zip(a, two, strict=True):  # env i depends on the seed and i only, not on num_envs
        np.testing.assert_array_equal(x[:, :2], y)


def test_a_policy_through_the_environment_is_the_policy_law_in_the_batch_engine():
    """Same plant step (the loop's RK4 over each sample), same schedules, prefilter, measurement and metrics: the
    inputs agree to the last bit here, the metrics to 1e-12 (the loop contracts multiply-adds where LLVM chooses,
    which may round the last bit otherwise)."""
    rspec = replace(RandomSpec.for_scenario(VA, parameter_spread=0.1), setpoint_interval=1.0)
    T, envs = 3.0, 33  # 33 runs: the batch runs them 32 lanes side by side, and one more group
    core = VectorCore(VA, envs, spec=SPEC, random_spec=rspec, seed=2, episode_duration=T)
    net = pd_network()
    steps = int(round(T / (SPEC.hold * VA.sample_time)))
    metrics, us = None, []
    for _ in range(steps):
        _, _, term, trunc, info = core.step(actions(net, core.obs))
        us.append(info["u"])
        assert not term.any()
        if trunc.all():
            metrics = info["metrics"]
    assert metrics is not None
    sc = replace(VA, duration=T)
    runs = [variation(sc, rspec, np.random.SeedSequence(2, spawn_key=(i, 0))) for i in range(envs)]
    kw = sc.simulation_kwargs()
    out = simulate_batch(VA.plant, LearnedPolicy(network=net, spec=SPEC), runs, threads=2, **kw)
    assert out.ok.all()
    np.testing.assert_allclose(metrics, out.metrics, rtol=1e-12, atol=1e-15)
    one = {**kw, **runs[1]}
    r = simulate(one.pop("plant"), LearnedPolicy(network=net, spec=SPEC), **one)
    np.testing.assert_allclose(np.array(us)[:, 1], r.u[: steps * SPEC.hold : SPEC.hold], rtol=0, atol=1e-15)


def test_spaces_are_normalised_and_info_carries_the_physical_units():
    core = VectorCore(VA, 4, spec=SPEC, seed=1, episode_duration=1.0)
    obs, rew, us = rollout(core, 30)
    assert obs.shape == (31, 4, SPEC.size) and np.all(np.abs(obs) < 1.0)
    assert np.all((rew > 0.0) & (rew <= 1.0))
    assert np.all((us >= VA.plant.input_min) & (us <= VA.plant.input_max))
    a = np.array([-1.0, 0.0, 1.0, 5.0])  # 5 is clipped to 1
    _, _, _, _, info = core.step(a)
    np.testing.assert_allclose(info["u"], [0.02, 0.11, 0.20, 0.20], rtol=1e-12)
    assert np.all((info["payload"] >= 0.35) & (info["payload"] <= 2.0))
    np.testing.assert_allclose(info["t"], 31 * SPEC.hold * VA.sample_time)


def test_an_ended_episode_restarts_in_the_same_step_with_its_last_observation_and_metrics():
    core = VectorCore(VA, 2, spec=SPEC, seed=3, episode_duration=0.05)  # 5 decisions of 10 ms
    first = core.obs.copy()
    for k in range(5):
        obs, _, term, trunc, info = core.step(np.zeros(2))
        assert not term.any()
        assert trunc.all() == (k == 4)
    assert np.all(np.isfinite(info["metrics"])) and not np.array_equal(info["final_obs"], obs)
    assert list(core.episodes) == [1, 1] and not np.array_equal(obs, first)
    fresh = VectorCore(VA, 2, spec=SPEC, seed=3, episode_duration=0.05)
    np.testing.assert_array_equal(fresh.reset_all(), obs)  # the next episode (1) of each env, as the autoreset's
    assert list(fresh.episodes) == [1, 1]


def test_a_diverged_episode_is_terminated_with_nan_metrics():
    core = VectorCore(VA, 1, spec=SPEC, randomise=False, episode_duration=5.0)
    for _ in range(500):
        _, _, term, trunc, info = core.step(np.ones(1))  # full preload: the arm falls
        if term[0]:
            break
    assert term[0] and not trunc[0] and info["status"][0] != 0 and np.all(np.isnan(info["metrics"][0]))


def test_gymnasium_and_sb3_checkers_pass_without_warnings():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    from payloadctl.learning.gym_env import PayloadVectorEnv, register_envs

    register_envs()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gymnasium.make("payloadctl/DelftArmPolicy-v0", episode_duration=0.5).unwrapped)
        sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
        sb3.check_env(gymnasium.make("payloadctl/DCServoPolicy-v0", episode_duration=0.5).unwrapped)
    venv = PayloadVectorEnv(VA, 3, spec=SPEC, episode_duration=0.02)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, SPEC.size) and venv.observation_space.contains(obs)
    _, _, _, trunc, infos = venv.step(np.zeros((3, 1)))
    _, _, _, trunc, infos = venv.step(np.zeros((3, 1)))
    assert trunc.all() and infos["_final_obs"].all() and infos["final_obs"].shape == (3, SPEC.size)


def test_sb3_vec_env_reports_terminal_observations():
    pytest.importorskip("stable_baselines3")
    from payloadctl.learning.gym_env import sb3_vec_env

    venv = sb3_vec_env(VA, 2, spec=SPEC, episode_duration=0.02)
    venv.seed(4)
    venv.reset()
    venv.step(np.zeros((2, 1)))
    obs, rew, done, infos = venv.step(np.zeros((2, 1)))
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert infos[0]["terminal_observation"].shape == (SPEC.size,) and rew.dtype == np.float32


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(num_envs=0), "num_envs=0 is not allowed"),
        (dict(num_envs=2, seed=-1), "seed=-1 is not allowed"),
        (dict(num_envs=2, spec="x"), "spec='x' is not allowed"),
    ],
)
def test_bad_arguments_name_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        VectorCore(VA, **kwargs)


def test_bad_actions_and_specs_are_refused():
    core = VectorCore(VA, 2, spec=SPEC, episode_duration=0.05)
    with pytest.raises(ValueError, match="non-finite"):
        core.step(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="hold=0 is not allowed"):
        ObservationSpec(hold=0)
    with pytest.raises(ValueError, match="input_min=0.2, input_max=0.1"):
        ObservationSpec(input_min=0.2, input_max=0.1)


_NOJIT = r"""
import json, sys
from payloadctl import scenarios
from payloadctl.learning.network import actions
from payloadctl.learning.vector_env import VectorCore
from payloadctl.learning.observation import ObservationSpec
sys.path.insert(0, sys.argv[1])
from test_vector_env import pd_network, SPEC
core = VectorCore(scenarios.paper_va(), 2, spec=SPEC, seed=1, episode_duration=0.05)
out = []
for _ in range(5):
    o, r, te, tr, info = core.step(actions(pd_network(), core.obs))
    out.append(o.ravel().tolist() + r.tolist())
json.dump({"steps": out, "metrics": info["metrics"].tolist()}, sys.stdout)
"""


def test_the_environment_runs_as_plain_python_and_agrees_with_the_compiled_one():
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = str(Path(__file__).resolve().parent)
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", _NOJIT, here], capture_output=True, text=True, check=True,
                env={**os.environ, "NUMBA_DISABLE_JIT": flag},
            ).stdout
        )
        for flag in ("1", "0")
    ]  # fmt: skip
    np.testing.assert_allclose(runs[0]["steps"], runs[1]["steps"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(runs[0]["metrics"], runs[1]["metrics"], rtol=1e-12)
