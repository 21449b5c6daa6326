"""The vectorised environment as Gymnasium environments (needs ``gymnasium >= 1.1``) and a stable-baselines3 VecEnv.

:class:`PayloadVectorEnv` is a ``gymnasium.vector.VectorEnv`` over :class:`~payloadctl.learning.vector_env.VectorCore`
(same-step autoreset: ``metadata["autoreset_mode"]`` is ``AutoresetMode.SAME_STEP``; the last observation of an
ended episode is in ``info["final_obs"]``); :class:`PayloadPolicyEnv` is one environment of it as a
``gymnasium.Env`` (no autoreset: call ``reset`` after an episode ends), which ``gymnasium.utils.env_checker`` and
stable-baselines3's ``check_env`` accept without warnings; :func:`sb3_vec_env` adapts the core to
``stable_baselines3.common.vec_env.VecEnv`` (``infos[i]["terminal_observation"]``, ``"TimeLimit.truncated"``).

Spaces: observation ``Box(-1, 1, (D,), float32)`` (the squashed entries of
:mod:`~payloadctl.learning.observation`), action ``Box(-1, 1, (1,), float32)`` mapped to the plant's input
limits; the physical quantities (s, m or V, kg, rad, rad/s) are in ``info`` (:data:`vector_env.INFO_KEYS`).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from .vector_env import INFO_KEYS, VectorCore


def _spaces(size: int) -> tuple[spaces.Box, spaces.Box]:
    obs = spaces.Box(-1.0, 1.0, shape=(size,), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    return obs, act


class PayloadVectorEnv(VectorEnv):
    """``num_envs`` randomised scenarios as one Gymnasium vector environment (keywords of :class:`VectorCore`).

    Parameters
    ----------
    scenario : Scenario
    num_envs : int
    **core
        Keyword arguments of :class:`~payloadctl.learning.vector_env.VectorCore` (``spec``, ``random_spec``,
        ``randomise``, ``seed``, ``episode_duration``).
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, scenario, num_envs: int, **core) -> None:
        self.core = VectorCore(scenario, num_envs, **core)
        self.num_envs = self.core.num_envs
        self.single_observation_space, self.single_action_space = _spaces(self.core.spec.size)
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(self.num_envs, self.core.spec.size), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.num_envs, 1), dtype=np.float32)
        self.render_mode = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start every environment's next episode; ``seed`` restarts the episodes from that root seed.

        Parameters
        ----------
        seed : int or None
        options : None

        Returns
        -------
        (ndarray, dict)
        """
        if options:
            raise ValueError(f"options={options!r} is not allowed; allowed: None")
        obs = self.core.reset_all(seed)
        return obs.astype(np.float32), {}

    def step(self, actions):
        """One decision of every environment; see :meth:`VectorCore.step`.

        Parameters
        ----------
        actions : array_like (num_envs, 1)

        Returns
        -------
        (obs, rewards, terminations, truncations, infos)
        """
        obs, reward, terminated, truncated, info = self.core.step(actions)
        done = terminated | truncated
        infos: dict[str, Any] = {}
        for key in (*INFO_KEYS, "status"):
            infos[key], infos[f"_{key}"] = info[key], np.ones(self.num_envs, dtype=np.bool_)
        for key in ("final_obs", "metrics"):
            infos[key] = np.where(done[:, None], info[key], np.nan).astype(np.float32 if key == "final_obs" else float)
            infos[f"_{key}"] = done.copy()
        return obs.astype(np.float32), reward, terminated, truncated, infos


class PayloadPolicyEnv(gymnasium.Env):
    """One randomised scenario as a ``gymnasium.Env`` with the learned policies' spaces (keywords of
    :class:`VectorCore`, ``num_envs`` 1); ``reset(seed=s)`` restarts the episodes from root seed ``s``.

    Parameters
    ----------
    scenario : Scenario or None
        :func:`~payloadctl.scenarios.paper_va` by default.
    render_mode : None
    **core
        Keyword arguments of :class:`~payloadctl.learning.vector_env.VectorCore`.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, scenario=None, *, render_mode: str | None = None, **core) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: None")
        if scenario is None:
            from ..scenarios import paper_va

            scenario = paper_va()
        self.core = VectorCore(scenario, 1, **core)
        self.observation_space, self.action_space = _spaces(self.core.spec.size)
        self.render_mode = render_mode
        self._pending = True  # the core holds a fresh episode not yet handed out by reset()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode.

        Parameters
        ----------
        seed : int or None
        options : None

        Returns
        -------
        (ndarray, dict)
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"options={options!r} is not allowed; allowed: None")
        if seed is not None or not self._pending:
            self.core.reset_all(seed)
        self._pending = False
        return self.core.obs[0].astype(np.float32), {"t": 0.0}

    def step(self, action):
        """One decision; returns ``(obs, reward, terminated, truncated, info)`` with :data:`INFO_KEYS` in info.

        Parameters
        ----------
        action : array_like (1,)

        Returns
        -------
        tuple
        """
        obs, reward, terminated, truncated, info = self.core.step(np.asarray(action, dtype=float).reshape(1))
        done = bool(terminated[0] or truncated[0])
        out = info["final_obs"][0] if done else obs[0]
        self._pending = done  # the core restarted at once: the next reset() hands that episode out
        one = {key: info[key][0] for key in (*INFO_KEYS, "status")}
        if done:
            one["metrics"] = info["metrics"][0]
        return out.astype(np.float32), float(reward[0]), bool(terminated[0]), bool(truncated[0]), one


def sb3_vec_env(scenario, num_envs: int, **core):
    """A ``stable_baselines3`` ``VecEnv`` over :class:`VectorCore` (needs stable-baselines3).

    Parameters
    ----------
    scenario : Scenario
    num_envs : int
    **core
        Keyword arguments of :class:`~payloadctl.learning.vector_env.VectorCore`.

    Returns
    -------
    stable_baselines3.common.vec_env.VecEnv
    """
    from .sb3_env import CoreVecEnv

    return CoreVecEnv(VectorCore(scenario, num_envs, **core))


ENV_IDS = ("payloadctl/DelftArmPolicy-v0", "payloadctl/DCServoPolicy-v0")
"""Ids of :func:`register_envs`: :class:`PayloadPolicyEnv` on ``paper_va`` and on ``paper_vb``."""


def _servo_env(**kwargs) -> PayloadPolicyEnv:
    from ..scenarios import paper_vb

    return PayloadPolicyEnv(paper_vb(), **kwargs)


def register_envs() -> tuple[str, ...]:
    """Register :data:`ENV_IDS` with Gymnasium (again: a no-op); keywords of ``gymnasium.make`` go to
    :class:`PayloadPolicyEnv`.

    Returns
    -------
    tuple of str
    """
    entry_points = {ENV_IDS[0]: f"{__name__}:PayloadPolicyEnv", ENV_IDS[1]: f"{__name__}:_servo_env"}
    for env_id, entry_point in entry_points.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)
    return ENV_IDS
