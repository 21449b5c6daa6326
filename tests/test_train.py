"""Training: a short PPO and SAC run write a policy that the loop kernel evaluates as torch does (to 1e-12)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from payloadctl.cli import main

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

import payloadctl as pc  # noqa: E402
from payloadctl import scenarios  # noqa: E402
from payloadctl.controllers.policy import LearnedPolicy  # noqa: E402
from payloadctl.learning import network as nw  # noqa: E402
from payloadctl.learning.observation import action_input  # noqa: E402
from payloadctl.learning.train import TrainConfig, torch_actions, train  # noqa: E402
from payloadctl.learning.vector_env import VectorCore  # noqa: E402


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_short_training_writes_a_policy_the_kernel_evaluates_as_torch_does(tmp_path, algo):
    va = scenarios.paper_va()
    config = TrainConfig(algo=algo, steps=2048 if algo == "ppo" else 300, num_envs=16 if algo == "ppo" else 2,
                         hidden=(8, 8), episode_duration=0.5, seed=1)  # fmt: skip
    model, net, record = train(va, config, tmp_path)
    assert json.loads((tmp_path / "train.json").read_text())["wall_time_s"] == record["wall_time_s"]
    loaded = LearnedPolicy.from_file(tmp_path / "policy.npz")
    assert loaded.network.widths == (loaded.spec.size, 8, 8, 1)
    assert loaded.network.output == ("clip" if algo == "ppo" else "tanh")
    # observations the policy meets, and the edges of the box
    core = VectorCore(va, 8, spec=loaded.spec, seed=3, episode_duration=0.5)
    obs = [core.obs.copy()]
    for _ in range(20):
        core.step(nw.actions(loaded.network, core.obs))
        obs.append(core.obs.copy())
    o = np.vstack([*obs, np.random.default_rng(0).uniform(-1, 1, (64, loaded.spec.size))])
    np.testing.assert_allclose(nw.actions(loaded.network, o), torch_actions(model, o), rtol=1e-12, atol=1e-12)
    # and the law in the loop commands exactly that action at its first decision
    kw = va.simulation_kwargs()
    kw["duration"] = 0.02
    r = pc.simulate(va.plant, loaded, **kw)
    first = action_input(loaded.spec.packed(), 0, float(torch_actions(model, _first_obs(va, loaded))[0]), 0, 1)
    assert r.u[0] == pytest.approx(first, rel=1e-12)


def _first_obs(va, policy):
    core = VectorCore(va, 1, spec=policy.spec, randomise=False, episode_duration=0.02)
    return core.obs


def test_train_command_line_errors_are_one_line_with_exit_code_2(tmp_path, capsys):
    assert main(["train", "--algo", "ppo", "--scenario", "paper_va", "--steps", "0", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "steps=0 is not allowed" in err
    assert main(["train", "--algo", "ppo", "--scenario", "paper_va", "--hidden", "a", "--out", str(tmp_path)]) == 2
    assert "--hidden='a' is not allowed" in capsys.readouterr().err
    assert not (tmp_path / "policy.npz").exists()
