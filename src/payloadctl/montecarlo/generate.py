"""Random scenario generators with per-run seeds from ``numpy.random.SeedSequence``.

Run ``i`` of a Monte Carlo with seed ``s`` is drawn from ``SeedSequence(s).spawn(runs)[i]``: it is the same
whatever the number of runs requested after it and whatever the number of threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import _validate as v
from ..schedules import Schedule
from ..simulation import BatchResult, simulate_batch


@dataclass(frozen=True)
class RandomSpec:
    """Distributions of a Monte Carlo.

    Parameters
    ----------
    payload_low, payload_high : float
        Payload masses uniform in [low, high], kg (the paper's range [0.35, 2]).
    payload_interval_low, payload_interval_high : float
        Time between payload switches uniform in [low, high], s.
    setpoint_low, setpoint_high : float
        Set-points uniform in [low, high], rad.
    setpoint_interval : float
        Time between set-point changes, s (0: keep the scenario's set-point schedule).
    parameter_spread : float
        Relative half-width of a uniform perturbation of each of ``perturbed_parameters`` (0.2 = +-20 %).
    perturbed_parameters : tuple of str
        Plant dataclass fields to perturb.
    noise_std : float
        Sensor noise on x1, rad (0: the scenario's).
    """

    payload_low: float = 0.35
    payload_high: float = 2.0
    payload_interval_low: float = 5.0
    payload_interval_high: float = 15.0
    setpoint_low: float = math.pi / 3
    setpoint_high: float = 2 * math.pi / 3
    setpoint_interval: float = 25.0
    parameter_spread: float = 0.0
    perturbed_parameters: tuple = ("spring_constant", "spring_arm")
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        for lo, hi in (
            ("payload_low", "payload_high"),
            ("payload_interval_low", "payload_interval_high"),
            ("setpoint_low", "setpoint_high"),
        ):
            a, b = v.finite(lo, getattr(self, lo)), v.finite(hi, getattr(self, hi))
            if a > b:
                raise ValueError(f"{lo}={a!r} > {hi}={b!r}; allowed: {lo} <= {hi}")
        v.positive("payload_low", self.payload_low, "kg")
        v.positive("payload_interval_low", self.payload_interval_low, "s")
        v.nonnegative("setpoint_interval", self.setpoint_interval, "s")
        if not 0.0 <= self.parameter_spread < 1.0:
            raise ValueError(f"parameter_spread={self.parameter_spread!r} is not allowed; allowed: [0, 1)")
        v.nonnegative("noise_std", self.noise_std, "rad")


def _switch_times(rng, duration: float, lo: float, hi: float) -> list[float]:
    times = [0.0]
    while True:
        t = times[-1] + rng.uniform(lo, hi)
        if t >= duration:
            return times
        times.append(t)


def variation(scenario, spec: RandomSpec, seed_sequence: np.random.SeedSequence) -> dict:
    """One random variation of ``scenario``: keyword overrides for :func:`payloadctl.simulate`."""
    rng = np.random.default_rng(seed_sequence)
    T = scenario.duration
    times = _switch_times(rng, T, spec.payload_interval_low, spec.payload_interval_high)
    masses = rng.uniform(spec.payload_low, spec.payload_high, len(times))
    out: dict = {"payload": Schedule(tuple(times), tuple(masses))}
    if spec.setpoint_interval > 0:
        k = max(1, math.ceil(T / spec.setpoint_interval))
        out["setpoint"] = Schedule.every(spec.setpoint_interval, rng.uniform(spec.setpoint_low, spec.setpoint_high, k))
    if spec.parameter_spread > 0:
        scale = rng.uniform(1 - spec.parameter_spread, 1 + spec.parameter_spread, len(spec.perturbed_parameters))
        changes = {
            name: getattr(scenario.plant, name) * s for name, s in zip(spec.perturbed_parameters, scale, strict=True)
        }
        out["plant"] = replace(scenario.plant, **changes)
    seed = int(rng.integers(0, 2**32))
    out["seed"] = seed
    if spec.noise_std > 0:
        ns = np.zeros(scenario.plant.order)
        ns[0] = spec.noise_std
        out["noise_std"] = ns
    return out


def variations(scenario, runs: int, seed: int, spec: RandomSpec = RandomSpec(), start: int = 0) -> list[dict]:
    """Variations ``start .. start+runs-1`` of the Monte Carlo with root ``seed``."""
    v.positive_int("runs", runs)
    children = np.random.SeedSequence(seed).spawn(start + runs)[start:]
    return [variation(scenario, spec, ss) for ss in children]


def run_montecarlo(
    scenario,
    controller: str,
    runs: int,
    seed: int,
    spec: RandomSpec = RandomSpec(),
    start: int = 0,
    threads: int | None = None,
) -> BatchResult:
    """Run ``runs`` random variations of ``scenario`` with its controller ``controller`` (metrics only)."""
    common = scenario.simulation_kwargs()
    return simulate_batch(
        scenario.plant,
        scenario.controller(controller),
        variations(scenario, runs, seed, spec, start),
        threads=threads,
        **common,
    )
