"""The vectorised environment as a stable-baselines3 ``VecEnv`` (imports stable-baselines3)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from .vector_env import INFO_KEYS, VectorCore


class CoreVecEnv(VecEnv):
    """:class:`~payloadctl.learning.vector_env.VectorCore` behind stable-baselines3's ``VecEnv`` API.

    An ended episode restarts at once (as SB3 expects); its last observation is ``infos[i]["terminal_observation"]``
    and ``infos[i]["TimeLimit.truncated"]`` says whether it reached its duration; ``infos[i]["metrics"]`` holds its
    metrics (``payloadctl.metrics.NAMES``).

    Parameters
    ----------
    core : VectorCore
    """

    def __init__(self, core: VectorCore) -> None:
        self.core = core
        D = core.spec.size
        obs = spaces.Box(-1.0, 1.0, shape=(D,), dtype=np.float32)
        act = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        super().__init__(core.num_envs, obs, act)
        self._actions = np.zeros(core.num_envs)
        self._seed: int | None = None

    def reset(self):
        """Start every environment's next episode (from the seed given to :meth:`seed`, if any).

        Returns
        -------
        ndarray (num_envs, D)
        """
        obs = self.core.reset_all(self._seed)
        self._seed = None
        return obs.astype(np.float32)

    def step_async(self, actions) -> None:
        """Keep the actions for :meth:`step_wait`.

        Parameters
        ----------
        actions : ndarray (num_envs, 1)
        """
        self._actions = np.asarray(actions, dtype=float).reshape(self.num_envs)

    def step_wait(self):
        """Step every environment with the kept actions.

        Returns
        -------
        (obs, rewards, dones, infos)
        """
        obs, reward, terminated, truncated, info = self.core.step(self._actions)
        done = terminated | truncated
        infos = []
        for i in range(self.num_envs):
            one = {key: info[key][i] for key in INFO_KEYS}
            if done[i]:
                one["terminal_observation"] = info["final_obs"][i].astype(np.float32)
                one["TimeLimit.truncated"] = bool(truncated[i])
                one["metrics"] = info["metrics"][i]
            infos.append(one)
        return obs.astype(np.float32), reward.astype(np.float32), done, infos

    def close(self) -> None:
        """Nothing to release."""

    def seed(self, seed: int | None = None):
        """Root seed of the next :meth:`reset`.

        Parameters
        ----------
        seed : int or None

        Returns
        -------
        list
        """
        self._seed = seed
        return [seed] * self.num_envs

    def get_attr(self, attr_name, indices=None):
        """The core's attribute ``attr_name`` for each environment of ``indices``.

        Parameters
        ----------
        attr_name : str
        indices : None, int or sequence of int

        Returns
        -------
        list
        """
        value = None if attr_name == "render_mode" else getattr(self.core, attr_name)  # no rendering
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None) -> None:
        """Refused: the environments share one core.

        Parameters
        ----------
        attr_name : str
        value : object
        indices : None, int or sequence of int
        """
        raise ValueError(f"set_attr({attr_name!r}) is not allowed; allowed: none (the environments share a core)")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        """Refused: the environments are not separate objects.

        Parameters
        ----------
        method_name : str
        *method_args
        indices : None, int or sequence of int
        **method_kwargs

        Returns
        -------
        list
        """
        raise ValueError(f"env_method({method_name!r}) is not allowed; allowed: none (one vectorised core)")

    def env_is_wrapped(self, wrapper_class, indices=None):
        """No environment is wrapped.

        Parameters
        ----------
        wrapper_class : type
        indices : None, int or sequence of int

        Returns
        -------
        list of bool
        """
        return [False for _ in self._get_indices(indices)]
