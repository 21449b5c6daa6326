"""Random scenario generators with per-run seeds from ``numpy.random.SeedSequence``.

Run ``i`` of a Monte Carlo with seed ``s`` is drawn from ``SeedSequence(s).spawn(runs)[i]``: it is the same
whatever the number of runs requested after it and whatever the number of threads.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, replace

import numpy as np

from .. import _validate as v
from ..schedules import Schedule
from ..simulation import BatchResult
from ..simulation.batch import prepare_batch, run_cases


@dataclass(frozen=True)
class RandomSpec:
    """Distributions of a Monte Carlo.

    :meth:`for_scenario` takes them from a scenario's declared ranges, which is what every command does; the
    defaults of a bare ``RandomSpec()`` are the Delft arm's (Section V-A), for that plant only.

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
        v.nonnegative("payload_low", self.payload_low, "kg")
        v.positive("payload_interval_low", self.payload_interval_low, "s")
        v.nonnegative("setpoint_interval", self.setpoint_interval, "s")
        if not 0.0 <= self.parameter_spread < 1.0:
            raise ValueError(f"parameter_spread={self.parameter_spread!r} is not allowed; allowed: [0, 1)")
        v.nonnegative("noise_std", self.noise_std, "rad")
        object.__setattr__(self, "perturbed_parameters", tuple(self.perturbed_parameters))

    @classmethod
    def for_scenario(cls, scenario, parameter_spread: float = 0.2, noise_std: float = 0.0) -> RandomSpec:
        """The distributions ``scenario`` declares (its ``ranges``), with a parameter spread and sensor noise.

        Parameters
        ----------
        scenario : Scenario
            Its ``ranges`` (:class:`payloadctl.scenarios.MonteCarloRanges`) give the payload and set-point ranges,
            the switching intervals and the perturbed plant fields (the paper scenarios declare theirs:
            ``payloadctl.scenarios.ARM_RANGES``, ``SERVO_RANGES``).
        parameter_spread : float
            Relative half-width of the perturbation of each perturbed field (0.2 = +-20 %); no effect on a scenario
            that perturbs no field.
        noise_std : float
            Sensor noise on x1, rad (0: the scenario's).

        Raises
        ------
        ValueError
            For a scenario without ``ranges``: nothing is borrowed from another plant; the message says what to
            declare.
        """
        ranges = scenario.check_ranges(perturbed=parameter_spread > 0)
        return cls(
            payload_low=ranges.payload[0],
            payload_high=ranges.payload[1],
            payload_interval_low=ranges.payload_interval[0],
            payload_interval_high=ranges.payload_interval[1],
            setpoint_low=ranges.setpoint[0],
            setpoint_high=ranges.setpoint[1],
            setpoint_interval=ranges.setpoint_interval,
            parameter_spread=parameter_spread if ranges.perturbed_parameters else 0.0,
            perturbed_parameters=ranges.perturbed_parameters,
            noise_std=noise_std,
        )


def _switch_times(rng, duration: float, lo: float, hi: float) -> list[float]:
    """``[0, t1, t2, ...]``: cumulative sums of gaps uniform in [lo, hi] (s) while below ``duration``.

    The same numbers, and the same generator state after it, as one ``rng.uniform(lo, hi)`` per gap up to the
    first sum at or past ``duration``: the gaps are drawn in blocks (one call), and the stream is moved back over
    the gaps a block drew beyond that one (PCG64 draws one state step per double; ``advance`` is modulo 2**128).
    A generator of another kind draws gap by gap.
    """
    times = [0.0]
    t = 0.0
    if not isinstance(rng.bit_generator, np.random.PCG64):
        while True:
            t = t + rng.uniform(lo, hi)
            if t >= duration:
                return times
            times.append(t)
    ratio = duration / lo  # every gap is >= lo: ceil(ratio) + 1 gaps are enough (inf for a subnormal lo)
    block = math.ceil(ratio) + 1 if ratio < 63.0 else 64
    while True:
        gaps = rng.uniform(lo, hi, block).tolist()
        for j, g in enumerate(gaps):
            t = t + g
            if t >= duration:
                unused = block - j - 1
                if unused:
                    rng.bit_generator.advance(2**128 - unused)  # back over the gaps drawn beyond this one
                return times
            times.append(t)


def variation(scenario, spec: RandomSpec, seed_sequence: np.random.SeedSequence) -> dict:
    """One random variation of ``scenario``: keyword overrides for :func:`payloadctl.simulate`."""
    rng = np.random.default_rng(seed_sequence)
    T = scenario.duration
    times = _switch_times(rng, T, spec.payload_interval_low, spec.payload_interval_high)
    masses = rng.uniform(spec.payload_low, spec.payload_high, len(times)).tolist()  # plain floats: Schedule's fast path
    out: dict = {"payload": Schedule(tuple(times), tuple(masses))}
    if spec.setpoint_interval > 0:
        k = max(1, math.ceil(T / spec.setpoint_interval))
        out["setpoint"] = Schedule.every(spec.setpoint_interval, rng.uniform(spec.setpoint_low, spec.setpoint_high, k))
    if spec.parameter_spread > 0:
        fields = {f.name for f in dataclasses.fields(scenario.plant) if f.init}
        for name in spec.perturbed_parameters:
            if name not in fields:
                raise ValueError(
                    f"perturbed_parameters contains {name!r}, not a field of {type(scenario.plant).__name__}; "
                    f"allowed: {', '.join(sorted(fields))}"
                )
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


def variations(scenario, runs: int, seed: int, spec: RandomSpec | None = None, start: int = 0) -> list[dict]:
    """Variations ``start .. start+runs-1`` of the Monte Carlo with root ``seed``.

    Parameters
    ----------
    scenario : Scenario
        The base experiment.
    runs : int
        Number of variations, >= 1.
    seed : int
        Root seed: variation ``i`` depends on ``seed`` and ``i`` only (``SeedSequence(seed).spawn``).
    spec : RandomSpec or None
        The distributions; None: the scenario's own (:meth:`RandomSpec.for_scenario` without parameter spread).
    start : int
        Index of the first variation.

    Returns
    -------
    list of dict
        Keyword overrides of :func:`payloadctl.simulate`, one per run (payload, setpoint, plant, seed, ...).
    """
    v.positive_int("runs", runs)
    spec = RandomSpec.for_scenario(scenario, parameter_spread=0.0) if spec is None else spec
    # child i of SeedSequence(seed).spawn(...), built directly: O(runs), not O(start + runs), per call
    children = (np.random.SeedSequence(seed, spawn_key=(i,)) for i in range(start, start + runs))
    return [variation(scenario, spec, ss) for ss in children]


def largest_payload(variation_kwargs: dict, scenario) -> float:
    """Largest payload of one variation's schedule (the scenario's when it has none).

    Parameters
    ----------
    variation_kwargs : dict
        One variation (:func:`variations`).
    scenario : Scenario
        Its base scenario.

    Returns
    -------
    float
        The payload, kg.
    """
    sched = variation_kwargs.get("payload", scenario.payload)
    return float(max(sched.values)) if isinstance(sched, Schedule) else float(sched)


def run_variations(scenario, controller: str, runs: list[dict], threads: int | None = None) -> BatchResult:
    """Run given variations of ``scenario`` with its controller named ``controller`` (metrics only).

    Parameters
    ----------
    scenario : Scenario
        The base experiment.
    controller : str
        Short name of one of the scenario's controllers.
    runs : list of dict
        Variations (:func:`variations`).
    threads : int or None
        Worker threads (default: all cores); the results do not depend on it.

    Returns
    -------
    BatchResult
        One row per run, in order.
    """
    return run_cases(prepare_variations(scenario, controller, runs), threads)


def prepare_variations(scenario, controller: str, runs: list[dict]) -> list:
    """The packed cases of :func:`run_variations` (for ``simulation.batch.run_cases`` or ``submit_cases``)."""
    common = scenario.simulation_kwargs()
    return prepare_batch(scenario.plant, scenario.controller(controller), runs, **common)


def run_montecarlo(
    scenario,
    controller: str,
    runs: int,
    seed: int,
    spec: RandomSpec | None = None,
    start: int = 0,
    threads: int | None = None,
) -> BatchResult:
    """Run random variations ``start .. start+runs-1`` of ``scenario`` with its controller ``controller``.

    Parameters
    ----------
    scenario : Scenario
        The base experiment (duration, sample time, prefilter, disturbances are kept).
    controller : str
        Short name of one of the scenario's controllers ("smc", "afc").
    runs, seed, spec, start :
        As :func:`variations`: run ``i`` depends on ``seed`` and ``i`` only.
    threads : int or None
        Worker threads (default: all cores); the results do not depend on it.

    Returns
    -------
    BatchResult
        Metrics only, O(runs) memory; diverged runs are flagged, not raised.
    """
    return run_variations(scenario, controller, variations(scenario, runs, seed, spec, start), threads)
