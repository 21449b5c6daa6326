"""Many scenarios advanced one decision at a time with actions from outside: the engine as a vectorised environment.

:class:`VectorCore` holds ``num_envs`` scenarios side by side and steps them all in one numba kernel call, each
through the simulation loop's per-sample sequence (``payloadctl.learning._kernels``, built from
``payloadctl.simulation.engine``): a policy acting through it on the same scenario sees and does what the policy
law (``payloadctl.controllers.policy``) sees and does in the loop. One step holds each action for ``spec.hold``
samples (a decision interval of ``hold * Ts`` s); the observation and the action follow
:mod:`payloadctl.learning.observation`. Gymnasium and stable-baselines3 wrappers are in
:mod:`payloadctl.learning.gym_env`.

Domain randomisation: episode ``j`` of environment ``i`` is the scenario varied by
:func:`payloadctl.montecarlo.generate.variation` with ``numpy.random.SeedSequence(seed, spawn_key=(i, j))``
(payload schedule, set-points, plant parameters, sensor noise, as the :class:`RandomSpec` says), so a rollout
depends on the seed and each environment's index and episode count only, not on ``num_envs``. Sensor noise is
drawn per environment from ``numpy.random.default_rng`` seeded by the variation's own seed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import metrics as mt
from ..controllers.pid import PID
from ..montecarlo.generate import RandomSpec, variation
from ..plants import GENERIC
from ..scenarios import Scenario
from ..schedules import PAYLOAD, SETPOINT
from ..simulation import engine
from ..simulation.setup import prepare
from . import _kernels
from .observation import ObservationSpec, features

INFO_KEYS = ("t", "u", "payload", "setpoint", "error", "x")
"""Physical quantities of every step's ``info``: time (s), applied input (m or V), payload (kg), set-point (rad),
measured tracking error (rad), plant state (rad, rad/s)."""


class VectorCore:
    """``num_envs`` randomised episodes of ``scenario`` stepped together (same-step autoreset).

    Parameters
    ----------
    scenario : Scenario
        The base experiment (plant, x0, sampling, prefilter, disturbances, noise); its controllers are unused.
    num_envs : int
        Environments, >= 1.
    spec : ObservationSpec or None
        Observation and decision interval; default ``ObservationSpec.for_plant(scenario.plant)``.
    random_spec : RandomSpec or None
        Distributions of each episode; default ``RandomSpec.for_scenario(scenario, parameter_spread=0)``.
    randomise : bool
        False: every episode is the scenario itself (no variation).
    seed : int
        Root seed of the episodes, >= 0.
    episode_duration : float or None
        Episode length, s (default the scenario's duration); a whole number of samples.
    smoothness : float
        >= 0: weight of the reward's penalty on the change of the normalised input between decisions.

    Attributes
    ----------
    obs : ndarray (num_envs, D)
        The current observations.
    """

    def __init__(
        self,
        scenario: Scenario,
        num_envs: int,
        *,
        spec: ObservationSpec | None = None,
        random_spec: RandomSpec | None = None,
        randomise: bool = True,
        seed: int = 0,
        episode_duration: float | None = None,
        smoothness: float = 0.0,
    ) -> None:
        if not isinstance(scenario, Scenario):
            raise ValueError(f"scenario={scenario!r} is not allowed; allowed: a payloadctl Scenario")
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r} is not allowed; allowed: an integer >= 1")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed={seed!r} is not allowed; allowed: an integer >= 0")
        if scenario.plant.order != 2:
            raise ValueError(f"plant order {scenario.plant.order} is not allowed; allowed: 2")
        if episode_duration is not None:
            scenario = replace(scenario, duration=float(episode_duration))
        self.scenario = scenario
        self.num_envs = int(num_envs)
        self.spec = ObservationSpec.for_plant(scenario.plant) if spec is None else spec
        if not isinstance(self.spec, ObservationSpec):
            raise ValueError(f"spec={spec!r} is not allowed; allowed: an ObservationSpec or None")
        self.random_spec = (
            RandomSpec.for_scenario(scenario, parameter_spread=0.0) if random_spec is None else random_spec
        )
        self.randomise = bool(randomise)
        self.seed = int(seed)
        if not (isinstance(smoothness, int | float) and 0.0 <= smoothness < np.inf):
            raise ValueError(f"smoothness={smoothness!r} is not allowed; allowed: a finite number >= 0")
        self.smoothness = float(smoothness)
        self.episodes = np.zeros(self.num_envs, dtype=np.int64)
        plant = scenario.plant
        self._observe, self._step = _kernels.step_kernel(engine.plant_kernels(plant), plant.kind != GENERIC)
        self._op = self.spec.packed()
        self._cases: list | None = [self._case(i) for i in range(self.num_envs)]
        c0 = self._cases[0]
        self.sample_time, self.samples = c0.Ts, c0.N
        self._channels, self._params = c0.sch_t.shape[0], c0.pp.size
        self._grid = (
            c0.Ts, c0.N, c0.substeps, c0.pf_omega > 0.0, c0.pf_omega, c0.pf_a, c0.pf_np, c0.E_Ts, c0.end_start,
            1e-9 * c0.Ts, int(c0.pkind),
        )  # fmt: skip
        self._allocate(max(c.sch_t.shape[1] for c in self._cases), max(c.ev_end.size for c in self._cases))
        self.reset_all()

    # --- packing -------------------------------------------------------------------------------------------------
    def _case(self, i: int):
        sc = self.scenario
        kw = sc.simulation_kwargs()
        if self.randomise:
            ss = np.random.SeedSequence(self.seed, spawn_key=(i, int(self.episodes[i])))
            kw.update(variation(sc, self.random_spec, ss))
        plant = kw.pop("plant", sc.plant)
        return prepare(plant, PID(order=plant.order), **kw)

    def _allocate(self, pieces: int, windows: int) -> None:
        N, n, C = self.num_envs, 2, self._channels
        P = self._params
        self._env = (
            np.zeros((N, n)), np.zeros((N, n)), np.zeros((N, P)), np.zeros((N, n)), np.zeros((N, n)), np.zeros(N),
            np.zeros(N), np.full((N, C, pieces), np.inf), np.zeros((N, C, pieces)), np.zeros((N, C), dtype=np.int64),
            np.zeros((N, C)), np.zeros((N, C)), np.zeros((N, n)), np.zeros(N), np.zeros(N),
            np.full((N, windows), np.inf), np.full((N, windows), np.inf),
        )  # fmt: skip
        self._k = np.zeros(N, dtype=np.int64)
        self._xm, self._ref = np.zeros((N, n)), np.zeros((N, n + 1))
        self._ostate = np.zeros((N, self.spec.state_size))
        self._acc = mt.accumulator(N)
        self.obs = np.zeros((N, self.spec.size))
        self._rngs: list = [None] * N
        self._zeros: np.ndarray | None = None
        self._out = (
            np.zeros(N), np.zeros(N, dtype=np.int64), np.zeros(N, dtype=np.bool_), np.zeros(N),
            np.full((N, len(mt.NAMES)), np.nan), np.zeros((N, self.spec.size)),
        )  # fmt: skip

    def _load(self, i: int, case) -> None:
        env = self._env
        if case.sch_t.shape[1] > env[7].shape[2] or case.ev_end.size > env[15].shape[1]:
            self._grow(max(case.sch_t.shape[1], env[7].shape[2]), max(case.ev_end.size, env[15].shape[1]))
            env = self._env
        x, z, pp, xlo, xhi, ulo, uhi, sch_t, sch_v, idx, cur, nxt, noise_std, quant, max_error, ev_end, ev_ws = env
        x[i], z[i], pp[i], xlo[i], xhi[i] = case.x0, case.x0, case.pp, case.xlo, case.xhi
        ulo[i], uhi[i], noise_std[i], quant[i], max_error[i] = (
            case.ulo,
            case.uhi,
            case.noise_std,
            case.quant,
            case.max_error,
        )
        p = case.sch_t.shape[1]
        sch_t[i], sch_t[i, :, :p] = np.inf, case.sch_t
        sch_v[i, :, :p], sch_v[i, :, p:] = case.sch_v, case.sch_v[:, -1:]
        idx[i] = 0
        ev_end[i], ev_ws[i] = np.inf, np.inf
        ev_end[i, : case.ev_end.size], ev_ws[i, : case.ev_ws.size] = case.ev_end, case.ev_ws
        self._k[i] = 0
        self._ostate[i] = self.spec.initial_state()
        self._acc[:, i] = 0.0
        noisy = bool(np.any(case.noise_std > 0.0))
        self._rngs[i] = np.random.default_rng(case.seed) if noisy else None
        noise = np.zeros((self.num_envs, 2))
        if noisy:
            noise[i] = self._rngs[i].standard_normal(2)
        self._observe(i, 0, self._grid, env, noise, self._xm, self._ref, self._acc)
        self._features(i)

    def _grow(self, pieces: int, windows: int) -> None:
        old = self._env
        state = (self._k, self._xm, self._ref, self._ostate, self._acc, self.obs, self._rngs)
        self._allocate(pieces, windows)
        new = list(self._env)
        for j, (a, b) in enumerate(zip(old, new, strict=True)):
            if j in (7, 8, 15, 16):
                b[..., : a.shape[-1]] = a
                if j == 8:
                    b[..., a.shape[-1] :] = a[..., -1:]
            else:
                b[...] = a
        self._env = tuple(new)  # type: ignore[assignment]
        self._k, self._xm, self._ref, self._ostate, self._acc, self.obs, self._rngs = state

    def _features(self, i: int) -> None:
        features(self._op, 0, self._ostate[i], 0, self._xm[i], self._ref[i], self.obs[i], 0, 0, 1)

    def _noise(self, hold: int) -> np.ndarray:
        if all(rng is None for rng in self._rngs):
            if self._zeros is None or self._zeros.shape[0] != hold:
                self._zeros = np.zeros((hold, self.num_envs, 2))
            return self._zeros  # noiseless: read only
        out = np.zeros((hold, self.num_envs, 2))
        for i, rng in enumerate(self._rngs):
            if rng is not None:
                out[:, i, :] = rng.standard_normal((hold, 2))
        return out

    # --- stepping ------------------------------------------------------------------------------------------------
    def reset_all(self, seed: int | None = None) -> np.ndarray:
        """Start every environment's next episode (``seed``: restart the episode counts from a new root seed).

        Parameters
        ----------
        seed : int or None

        Returns
        -------
        ndarray (num_envs, D)
            The first observations.
        """
        if seed is not None:
            self.seed = int(seed)
            self.episodes[:] = 0
        elif self._cases is None:
            self.episodes += 1
        cases = self._cases if self._cases is not None else [self._case(i) for i in range(self.num_envs)]
        self._cases = None  # packed once for the first reset (and the array sizes)
        for i in range(self.num_envs):
            self._load(i, cases[i])
        return self.obs.copy()

    def step(self, actions) -> tuple:
        """Hold ``actions`` (num_envs,) in [-1, 1] over one decision; ended episodes restart at once.

        Parameters
        ----------
        actions : array_like, shape (num_envs,) or (num_envs, 1)
            Clipped to [-1, 1].

        Returns
        -------
        obs : ndarray (num_envs, D)
            Next observations (the first of a new episode where one ended).
        reward : ndarray (num_envs,)
            Mean of ``1 / (1 + |e| / error_scale)`` over the decision's samples (in (0, 1]; e the measured error),
            less ``smoothness |a_k - a_(k-1)|`` (the normalised applied inputs).
        terminated : ndarray of bool
            The episode diverged (state out of bounds or not finite, or the error bound).
        truncated : ndarray of bool
            The episode reached its duration.
        info : dict
            :data:`INFO_KEYS` (per environment, before any reset), ``status`` (``Status`` codes), and where an
            episode ended ``final_obs`` (num_envs, D) and ``metrics`` (num_envs, len(metrics.NAMES)), NaN rows
            elsewhere and for diverged episodes.
        """
        a = np.ascontiguousarray(np.asarray(actions, dtype=float).reshape(self.num_envs))
        if not np.all(np.isfinite(a)):
            raise ValueError("actions contain a non-finite value; allowed: finite numbers in [-1, 1]")
        hold = self.spec.hold
        state = (self._k, self._xm, self._ref, self._ostate, self._acc)
        reward, status, done, u, metrics, obs = self._out
        metrics[:] = np.nan
        self._step(
            a,
            self._grid,
            self._env,
            state,
            self._out,
            self._noise(hold),
            self._op,
            self.spec.error_scale,
            self.smoothness,
        )
        terminated = done & (status != engine.OK)
        truncated = done & ~terminated
        env = self._env
        info = {
            "t": self._k * self.sample_time, "u": u.copy(), "payload": env[10][:, PAYLOAD].copy(),
            "setpoint": env[10][:, SETPOINT].copy(), "error": self._ref[:, 0] - self._xm[:, 0], "x": env[0].copy(),
            "status": status.copy(), "metrics": metrics.copy(), "final_obs": obs.copy(),
        }  # fmt: skip
        self.obs[:] = obs
        for i in np.flatnonzero(done).tolist():
            self.episodes[i] += 1
            self._load(i, self._case(i))
        return self.obs.copy(), reward.copy(), terminated, truncated, info
