"""A scenario as a Gymnasium environment (needs ``gymnasium >= 1.0``): the agent is the controller.

:func:`register_envs` registers ``payloadctl/DelftArm-v0`` (:func:`~payloadctl.scenarios.paper_va`) and
``payloadctl/DCServo-v0`` (:func:`~payloadctl.scenarios.paper_vb`); importing payloadctl registers nothing.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ..montecarlo.generate import RandomSpec, variation
from ..scenarios import Scenario, paper_va, paper_vb
from ..schedules import Schedule
from ..simulation import engine
from ..simulation.setup import prefilter_matrices
from . import _hold

ENV_IDS = ("payloadctl/DelftArm-v0", "payloadctl/DCServo-v0")
"""Ids registered by :func:`register_envs`."""

_OPTIONS = ("randomise",)


class _Prefilter:
    """The simulation's critically damped prefilter ``(s + omega)^n``, exact for piecewise-constant set-points.

    The same kernels as :func:`payloadctl.simulate` (``setup.prefilter_matrices`` and the loop's transition,
    update and reference functions). Its state ``z = (y_r, .., y_r^(n-1))`` starts at the plant's x(0);
    ``omega = 0`` passes the set-point through unfiltered (derivatives zero).
    """

    def __init__(self, order: int, omega: float, sample_time: float) -> None:
        self.order, self.omega = order, omega
        self.a, self._powers = prefilter_matrices(order, omega)
        self.E_Ts = self.transition(sample_time)

    def transition(self, tau: float) -> np.ndarray:
        """``exp(A tau)`` over ``tau`` s."""
        E = np.empty((self.order, self.order))
        engine.prefilter_transition(self._powers, self.omega, float(tau), E)
        return E

    def advance(self, z: np.ndarray, r: float, E: np.ndarray) -> np.ndarray:
        """State after the transition ``E`` under the constant set-point ``r`` (rad)."""
        if self.omega == 0.0:
            return np.r_[r, np.zeros(self.order - 1)]
        out = np.array(z, dtype=float)
        engine.prefilter_apply(E, out, float(r), np.empty(self.order), 0, 1, self.order)  # lane 0 of 1
        return out

    def reference(self, z: np.ndarray, r: float) -> np.ndarray:
        """``(y_r, y_r', .., y_r^(n))`` from the state ``z`` and set-point ``r``."""
        ref = np.empty(self.order + 1)
        zc = np.array(z, dtype=float)
        engine.reference(self.omega > 0.0, self.a, zc, float(r), ref, 0, 1, self.order)  # lane 0 of 1
        return ref


class PayloadEnv(gymnasium.Env):
    """One closed-loop scenario as an episode: the agent sets the plant input every sample.

    An episode lasts ``scenario.duration`` s in steps of ``Ts = scenario.sample_time``; each step holds the action
    over one sample and integrates the plant with the simulation loop's own
    plant step (``scenario.substeps`` RK4 steps, split at payload switches), so that a controller closing
    the loop through this environment reproduces :func:`payloadctl.simulate`. ``reset(seed=s)`` draws the payload
    schedule of the episode by :func:`~payloadctl.montecarlo.generate.variation` with
    ``numpy.random.SeedSequence(s)`` (and the set-points and plant parameters too if ``random_spec`` varies them);
    ``reset(options={"randomise": False})`` or ``randomise=False`` runs the scenario's own schedules.

    For an order-n plant (n = 2 for the arm and the servo):

    ===================  ==========================================  ========================================
    entry                meaning                                     unit (arm / servo)
    ===================  ==========================================  ========================================
    action[0]            plant input u, clipped to the Box           m (arm), V (servo)
    obs[0 : n]           plant state x                               rad, rad/s
    obs[n : 2n+1]        reference y_r, y_r', .., y_r^(n)            rad, rad/s, rad/s^2
    obs[2n+1]            tracking error e = y_r - x1                 rad
    ===================  ==========================================  ========================================

    The action space is ``Box(plant.input_min, plant.input_max, (1,), float64)`` (the arm's [0.02, 0.20] m,
    the servo's [-10, 10] V); the observation space is an unbounded ``Box((2n + 2,), float64)``, since the last
    observation of a terminated episode lies outside the admissible states. The reference comes from the
    scenario's critically damped prefilter ``(s + omega)^n`` (``omega = scenario.prefilter_frequency``, rad/s),
    started at x(0) and exact for the piecewise-constant set-point, as in :func:`payloadctl.simulate`.

    Reward: ``-e(t_k+1)^2 Ts`` (rad^2 s) for the step from t_k to t_k+1, so the return is minus the integral
    of e^2 (right rectangles). ``terminated``: the state left ``plant.state_bounds()`` (the arm: x1 outside
    (0, pi) rad) or is not finite; the reward of such a step is computed as usual when finite, and ``-inf``
    otherwise. ``truncated``: ``t`` reached ``scenario.duration``. ``info``: ``t`` (s), ``payload`` (kg) and
    ``setpoint`` (rad) at the start of the step, and ``u``, the applied input.

    The scenario's measurement effects (``noise_std``, ``quantization``, ``output_disturbance``) are not applied:
    the agent observes the true state (so ``paper_va``'s +0.2 rad at 53 s is absent). A scenario with a
    ``state_disturbance`` is refused, as is a plant torque. Only ``render_mode=None`` exists (no rendering).

    Parameters
    ----------
    scenario : Scenario or None
        The experiment; :func:`~payloadctl.scenarios.paper_va` by default. Its controllers are not used.
    random_spec : RandomSpec or None
        Distributions of :func:`~payloadctl.montecarlo.generate.variation`; default
        ``RandomSpec.for_scenario(scenario, parameter_spread=0)`` without set-point changes (payload only).
        Its ``payload``, ``setpoint`` and ``plant`` overrides are applied, its noise and seed are not.
    randomise : bool
        Default of the ``"randomise"`` reset option.
    render_mode : None
        The only mode.

    Attributes
    ----------
    plant, payload_schedule, setpoint_schedule :
        The current episode's plant and schedules (kg, rad), set by :meth:`reset`.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scenario: Scenario | None = None,
        *,
        random_spec: RandomSpec | None = None,
        randomise: bool = True,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r} is not allowed; allowed: None")
        self.render_mode = render_mode
        self.scenario = paper_va() if scenario is None else scenario
        if not isinstance(self.scenario, Scenario):
            raise ValueError(f"scenario={scenario!r} is not allowed; allowed: a payloadctl Scenario or None")
        sc = self.scenario
        if sc.state_disturbance.values != (0.0,):
            raise ValueError(
                f"scenario {sc.name!r} has state_disturbance={sc.state_disturbance!r}; allowed: none (a constant 0)"
            )
        if not isinstance(randomise, bool):
            raise ValueError(f"randomise={randomise!r} is not allowed; allowed: True or False")
        if random_spec is None:
            random_spec = replace(RandomSpec.for_scenario(sc, parameter_spread=0.0), setpoint_interval=0.0)
        elif not isinstance(random_spec, RandomSpec):
            raise ValueError(f"random_spec={random_spec!r} is not allowed; allowed: a RandomSpec or None")
        self.random_spec = random_spec
        self.randomise = randomise
        self.sample_time = float(sc.sample_time)
        self.steps = int(round(sc.duration / self.sample_time))
        n = sc.plant.order
        self._prefilter = _Prefilter(n, float(sc.prefilter_frequency), self.sample_time)
        self.action_space = spaces.Box(sc.plant.input_min, sc.plant.input_max, shape=(1,), dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2 * n + 2,), dtype=np.float64)
        self.plant = sc.plant
        self.payload_schedule: Schedule = sc.payload
        self.setpoint_schedule: Schedule = sc.setpoint
        self._k = -1  # sample index; -1 before the first reset
        self._done = True

    # --- signals at the current sample -------------------------------------------------------------------------
    def _time(self) -> float:
        return self._k * self.sample_time

    def _at(self, schedule: Schedule, t: float) -> float:
        return float(schedule(t + 1e-9 * self.sample_time))

    def _observation(self) -> np.ndarray:
        ref = self._prefilter.reference(self._z, self._at(self.setpoint_schedule, self._time()))
        return np.concatenate([self._x, ref, [ref[0] - self._x[0]]])

    def _info(self) -> dict[str, Any]:
        t = self._time()
        return {"t": t, "payload": self._at(self.payload_schedule, t), "setpoint": self._at(self.setpoint_schedule, t)}

    # --- Gymnasium API ------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode; see the class docstring for ``seed`` and ``options``."""
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        for key in options:
            if key not in _OPTIONS:
                raise ValueError(f"options key {key!r} is not allowed; allowed: {', '.join(map(repr, _OPTIONS))}")
        randomise = options.get("randomise", self.randomise)
        if not isinstance(randomise, bool):
            raise ValueError(f"options['randomise']={randomise!r} is not allowed; allowed: True or False")
        sc = self.scenario
        self.plant, self.payload_schedule, self.setpoint_schedule = sc.plant, sc.payload, sc.setpoint
        if randomise:
            if seed is None:  # the next episode of the generator seeded by the last reset(seed=...)
                seed = int(self.np_random.integers(0, 2**63))
            overrides = variation(sc, self.random_spec, np.random.SeedSequence(seed))
            self.plant = overrides.get("plant", self.plant)
            self.payload_schedule = overrides.get("payload", self.payload_schedule)
            self.setpoint_schedule = overrides.get("setpoint", self.setpoint_schedule)
        for m in self.payload_schedule.values:
            self.plant.check_payload(m)
        self._k = 0
        self._done = False
        self._x = np.array(sc.x0, dtype=float)
        self._z = self._x.copy()  # the prefilter starts at x(0)
        return self._observation(), self._info()

    def step(self, action):
        """Hold ``action`` (plant units) over one sample; returns ``(obs, reward, terminated, truncated, info)``."""
        if self._done:
            raise RuntimeError("step() called before reset() or after the episode ended; call reset() first")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.size != 1 or not np.isfinite(a[0]):
            raise ValueError(f"action={action!r} is not allowed; allowed: one finite number (plant input units)")
        plant, Ts = self.plant, self.sample_time
        u = min(max(float(a[0]), plant.input_min), plant.input_max)
        t0, t1 = self._time(), (self._k + 1) * Ts
        info = {**self._info(), "u": u}
        self._x = _hold(plant, self._x, u, t0, Ts, self.scenario.substeps, self.payload_schedule)
        self._z = self._advance_prefilter(t0, t1)
        self._k += 1
        obs = self._observation()
        e = float(obs[-1])
        lo, hi = plant.state_bounds()
        finite = bool(np.all(np.isfinite(self._x)))
        terminated = not finite or bool(np.any(self._x <= lo) or np.any(self._x >= hi))
        truncated = not terminated and self._k >= self.steps
        self._done = terminated or truncated
        reward = -(e * e) * Ts if math.isfinite(e) else -math.inf
        return obs, reward, terminated, truncated, info

    def _advance_prefilter(self, t0: float, t1: float) -> np.ndarray:
        """Prefilter state at ``t1``, split exactly at set-point switches inside ``(t0, t1)``."""
        pf, sp = self._prefilter, self.setpoint_schedule
        tol = 1e-9 * self.sample_time
        z, t = self._z, t0
        for t_sw in sp.times[1:]:
            if t0 + tol < t_sw < t1 - tol:
                z = pf.advance(z, self._at(sp, t), pf.transition(t_sw - t))
                t = t_sw
        E = pf.E_Ts if t == t0 else pf.transition(t1 - t)
        return pf.advance(z, self._at(sp, t), E)


def _dc_servo_env(**kwargs) -> PayloadEnv:
    """``payloadctl/DCServo-v0``: :func:`~payloadctl.scenarios.paper_vb` as an environment."""
    return PayloadEnv(paper_vb(), **kwargs)


def register_envs() -> tuple[str, ...]:
    """Register payloadctl's environments with Gymnasium (registering again is a no-op).

    ``payloadctl/DelftArm-v0`` is ``PayloadEnv(paper_va())`` (100 s, Ts = 1 ms, payloads in [0.35, 2] kg),
    ``payloadctl/DCServo-v0`` is ``PayloadEnv(paper_vb())`` (100 s, Ts = 1 ms, payloads in [0.01, 0.06] kg).
    Keyword arguments of ``gymnasium.make`` go to :class:`PayloadEnv`.

    Returns
    -------
    tuple of str
        The registered ids, ``("payloadctl/DelftArm-v0", "payloadctl/DCServo-v0")`` (``ENV_IDS``).
    """
    entry_points = {ENV_IDS[0]: f"{__name__}:PayloadEnv", ENV_IDS[1]: f"{__name__}:_dc_servo_env"}
    for env_id, entry_point in entry_points.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)
    return ENV_IDS
