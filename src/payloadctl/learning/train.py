"""Training a policy with stable-baselines3 on the vectorised environment, and its export as plain arrays.

Needs the ``train`` extra (``pip install payloadctl[train]``: stable-baselines3, torch, gymnasium). The actor is
an MLP of ReLU hidden layers (``--hidden``, 16x16 by default) whose deterministic action is what the policy law
evaluates: PPO's mean action clipped to [-1, 1], SAC's ``tanh`` of its mean. :func:`export` copies the actor's
weights into a :class:`~payloadctl.learning.network.Network`; :func:`torch_actions` is the actor's own forward
pass (the test of the export compares the two to 1e-12). The critic is larger (64x64) and is not exported.

Training distribution (:func:`training_spec`): episodes of ``episode_duration`` s (10 by default) of the scenario,
payloads over the scenario's range switching every 2-5 s, set-points in the Monte Carlo range every 3 s, the
plant parameters spread by +-``parameter_spread`` (10 % by default), and the output disturbance of the scenario, if
it has one, as two pulses per episode (:func:`training_scenario`).
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..montecarlo.generate import RandomSpec
from ..schedules import Schedule
from .network import Network, save
from .observation import ObservationSpec

ALGOS = ("ppo", "sac")


@dataclass(frozen=True)
class TrainConfig:
    """What a training run does.

    Parameters
    ----------
    algo : str
        One of :data:`ALGOS`.
    steps : int
        Environment decisions in total (over every environment), >= 1.
    seed : int
        Seed of the environments and of the algorithm, >= 0.
    num_envs : int
        Environments stepped together (PPO: 64, SAC: 8 by default).
    hidden : tuple of int
        Widths of the actor's hidden layers.
    hold : int
        Samples per decision.
    history : int
        H of the observation.
    episode_duration : float
        s.
    gamma : float
        Discount per decision.
    smoothness : float
        Reward penalty on input changes (``VectorCore``'s), >= 0.
    parameter_spread : float
        Relative half-width of the plant parameters' spread in training, in [0, 1).
    """

    algo: str = "ppo"
    steps: int = 200_000
    seed: int = 0
    num_envs: int = 0
    hidden: tuple = (16, 16)
    hold: int = 10
    history: int = 4
    episode_duration: float = 10.0
    gamma: float = 0.98
    smoothness: float = 0.0
    parameter_spread: float = 0.1

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo={self.algo!r} is not allowed; allowed: {', '.join(ALGOS)}")
        for name in ("steps", "hold"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r} is not allowed; allowed: an integer >= 1")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed={self.seed!r} is not allowed; allowed: an integer >= 0")
        if not self.hidden or any(not isinstance(h, int) or h < 1 for h in self.hidden):
            raise ValueError(f"hidden={self.hidden!r} is not allowed; allowed: one or more integers >= 1")
        if not 0.0 < self.gamma < 1.0:
            raise ValueError(f"gamma={self.gamma!r} is not allowed; allowed: 0 < gamma < 1")

    @property
    def envs(self) -> int:
        """The environments used: ``num_envs``, or the algorithm's default for 0."""
        return self.num_envs or (64 if self.algo == "ppo" else 8)


def training_spec(scenario, parameter_spread: float = 0.1) -> RandomSpec:
    """The training distribution of ``scenario`` (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
    parameter_spread : float
        Relative half-width of the plant parameters' spread, in [0, 1).

    Returns
    -------
    RandomSpec
    """
    base = RandomSpec.for_scenario(scenario, parameter_spread=parameter_spread)
    return replace(base, payload_interval_low=2.0, payload_interval_high=5.0, setpoint_interval=3.0)


def training_scenario(scenario, episode_duration: float):
    """``scenario`` as trained on: its output disturbance, if it has one, replaced by pulses of its largest magnitude
    (0.1 s long, + at 30 % and - at 70 % of the episode), so that a policy meets the measurement pulses it will
    meet in evaluation (the paper's +0.2 rad at 53 s on V-A) inside the short training episodes.

    Parameters
    ----------
    scenario : Scenario
    episode_duration : float
        s.

    Returns
    -------
    Scenario
    """
    size = max(abs(v) for v in scenario.output_disturbance.values)
    if size == 0.0:
        return scenario
    a, b = round(0.3 * episode_duration, 3), round(0.7 * episode_duration, 3)
    pulses = Schedule((0.0, a, a + 0.1, b, b + 0.1), (0.0, size, 0.0, -size, 0.0))
    return replace(scenario, output_disturbance=pulses)


def _model(config: TrainConfig, venv):
    import torch
    from stable_baselines3 import PPO, SAC

    torch.set_num_threads(1)
    hidden = list(config.hidden)
    if config.algo == "ppo":
        kwargs = dict(net_arch=dict(pi=hidden, vf=[64, 64]), activation_fn=torch.nn.ReLU)
        return PPO("MlpPolicy", venv, n_steps=128, batch_size=1024, n_epochs=5, gamma=config.gamma, learning_rate=1e-3,
                   ent_coef=0.0, policy_kwargs=kwargs, seed=config.seed, device="cpu", verbose=0)  # fmt: skip
    kwargs = dict(net_arch=dict(pi=hidden, qf=[64, 64]), activation_fn=torch.nn.ReLU)
    return SAC("MlpPolicy", venv, gamma=config.gamma, learning_starts=2000, batch_size=256, train_freq=1,
               gradient_steps=1, policy_kwargs=kwargs, seed=config.seed, device="cpu", verbose=0)  # fmt: skip


def _actor_layers(model) -> tuple[list, str]:
    """The actor's linear layers in order and its output kind."""
    import torch

    if type(model).__name__ == "PPO":
        hidden = [m for m in model.policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
        return [*hidden, model.policy.action_net], "clip"
    actor = model.policy.actor
    hidden = [m for m in actor.latent_pi if isinstance(m, torch.nn.Linear)]
    return [*hidden, actor.mu], "tanh"


def export(model) -> Network:
    """The deterministic actor of a trained PPO or SAC model as a :class:`Network`.

    Parameters
    ----------
    model : stable_baselines3.PPO or stable_baselines3.SAC
        Trained with the ReLU actor of :func:`train`.

    Returns
    -------
    Network
    """
    layers, output = _actor_layers(model)
    ws = tuple(m.weight.detach().cpu().double().numpy().copy() for m in layers)
    bs = tuple(m.bias.detach().cpu().double().numpy().copy() for m in layers)
    return Network(ws, bs, output)


def torch_actions(model, obs) -> np.ndarray:
    """The actor's deterministic actions for ``obs`` (envs, D) by torch in float64 (the export's reference).

    Parameters
    ----------
    model : stable_baselines3.PPO or stable_baselines3.SAC
    obs : array_like

    Returns
    -------
    ndarray (envs,)
    """
    import torch

    layers, output = _actor_layers(model)
    h = torch.as_tensor(np.asarray(obs, dtype=np.float64))
    with torch.no_grad():
        for k, m in enumerate(layers):
            h = torch.nn.functional.linear(h, m.weight.double(), m.bias.double())
            if k < len(layers) - 1:
                h = torch.relu(h)
        y = torch.tanh(h) if output == "tanh" else torch.clamp(h, -1.0, 1.0)
    return y[:, 0].numpy()


def train(scenario, config: TrainConfig, out_dir, command: str = ""):
    """Train a policy on ``scenario`` and write ``out_dir/policy.npz`` (atomically) and ``out_dir/train.json``.

    Parameters
    ----------
    scenario : Scenario
    config : TrainConfig
    out_dir : str or Path
    command : str
        The command line that ran this (kept in the files).

    Returns
    -------
    (model, Network, dict)
        The SB3 model, the exported network and the record written to ``train.json`` (wall time in s).
    """
    from .gym_env import sb3_vec_env

    out = Path(out_dir)
    scenario = training_scenario(scenario, config.episode_duration)
    spec = ObservationSpec.for_plant(scenario.plant, hold=config.hold, history=config.history)
    randomised = training_spec(scenario, config.parameter_spread)
    venv = sb3_vec_env(
        scenario, config.envs, spec=spec, random_spec=randomised, seed=config.seed,
        episode_duration=config.episode_duration, smoothness=config.smoothness,
    )  # fmt: skip
    t0 = time.perf_counter()
    model = _model(config, venv)
    model.learn(total_timesteps=config.steps)
    wall = time.perf_counter() - t0
    net = export(model)
    record = {
        "scenario": scenario.name, "config": {**config.__dict__, "hidden": list(config.hidden)},
        "num_envs": config.envs, "wall_time_s": wall, "command": command, "python": platform.python_version(),
    }  # fmt: skip
    save(out / "policy.npz", net, spec, meta=record)
    tmp = out / ".train.json.tmp"
    tmp.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    tmp.replace(out / "train.json")
    return model, net, record
