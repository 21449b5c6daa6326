"""From a sweep to its points: values, seeds and the scenario and Monte Carlo distributions of each point.

Point ``i`` is fully determined by the sweep and ``i``: its grid position (last axis fastest), or its random values
drawn from ``SeedSequence(seed, spawn_key=(1, i))``, and its Monte Carlo seed from
``SeedSequence(seed, spawn_key=(0, i))`` (``(0, 0)`` for every point with common random numbers). Neither depends
on the chunking, the order of execution or the machine.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import replace

import numpy as np

from .. import registry
from ..montecarlo import RandomSpec, variations
from ..simulation.setup import prepare
from . import _fields as fl


def scenario_names() -> tuple[str, ...]:
    """Names of the scenarios a sweep can start from (:data:`payloadctl.registry.SCENARIOS` and the arm
    scenarios of :data:`payloadctl.arms.CASES`)."""
    from ..arms.scenarios import CASES

    return (*registry.SCENARIOS, *CASES)


@functools.cache
def base_scenario(name: str):
    """The named scenario (frozen, so one shared copy); an arm scenario as a :class:`payloadctl.arms.ArmFamily`."""
    from ..arms.scenarios import is_arm as is_arm_name
    from ..arms.tuning import ArmFamily

    return ArmFamily(name) if is_arm_name(name) else registry.scenario(name)


def is_arm(sweep) -> bool:
    """Whether the sweep starts from an arm scenario (its axes are the controller's design knobs)."""
    from ..arms.scenarios import is_arm as is_arm_name

    return is_arm_name(sweep.scenario)


def arm_design(sweep, values: tuple):
    """The design of an arm sweep's point: the shipped one with the fixed settings and ``values`` set."""
    base = base_scenario(sweep.scenario).controller(sweep.controller)
    changes = {key.split(".", 1)[1]: float(x) for key, x in sweep.settings + tuple(values)}
    return replace(base, **changes)


def derived_seed(seed: int, stream: int, index: int) -> int:
    """A 63-bit seed from the sweep's root ``seed``, a ``stream`` number and a point ``index``."""
    state = np.random.SeedSequence(seed, spawn_key=(stream, index)).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


def point_values(sweep, i: int) -> tuple:
    """The swept values of point ``i``.

    Parameters
    ----------
    sweep : Sweep
    i : int
        Point index, ``0 .. sweep.points - 1``: on a grid the last axis varies fastest; with random sampling
        point ``i`` is drawn from ``SeedSequence(sweep.seed, spawn_key=(1, i))``.

    Returns
    -------
    tuple of (str, value)
        ``(("<section>.<field>", value), ...)`` in axis order, values in the field's units.
    """
    if not 0 <= i < sweep.points:
        raise ValueError(f"point={i!r} is not allowed; allowed: 0 .. {sweep.points - 1}")
    if sweep.sampling == "random":
        rng = np.random.default_rng(np.random.SeedSequence(sweep.seed, spawn_key=(1, i)))
        return tuple((a.key, a.sample(rng)) for a in sweep.axes)
    out = []
    for a in reversed(sweep.axes):
        ticks = a.ticks()
        i, j = divmod(i, len(ticks))
        out.append((a.key, ticks[j]))
    return tuple(reversed(out))


def point_seed(sweep, i: int) -> int:
    """Monte Carlo seed of point ``i``.

    Parameters
    ----------
    sweep : Sweep
    i : int
        Point index.

    Returns
    -------
    int
        Drawn from ``SeedSequence(sweep.seed, spawn_key=(0, j))`` with ``j = 0`` under common random numbers
        (every point sees the same runs) and ``j = i`` otherwise.
    """
    return derived_seed(sweep.seed, 0, 0 if sweep.common_random_numbers else i)


def build(sweep, values: tuple):
    """The scenario and Monte Carlo distributions of a point.

    Parameters
    ----------
    sweep : Sweep
    values : tuple of (str, value)
        The point's swept values, as :func:`point_values` gives them.

    Returns
    -------
    scenario : payloadctl.scenarios.Scenario
        The base scenario with the sweep's fixed settings, then ``values``, applied (plant and controller keys
        through :func:`payloadctl.registry.apply`).
    spec : payloadctl.montecarlo.RandomSpec
        The ``[random]`` settings.
    """
    base = base_scenario(sweep.scenario)
    by: dict = {s: {} for s in fl.SECTIONS}
    for key, x in sweep.settings + tuple(values):
        section, field = key.split(".", 1)
        by[section][field] = x
    scenario = base
    for section in ("plant", "controller"):  # the registry's own setters, one key at a time
        for field, x in by[section].items():
            scenario = registry.apply(scenario, fl.registry_key(section, field, sweep.controller), x)
    # scenario settings together: duration and sample_time are only checked against each other
    scenario = replace(scenario, **by["scenario"])
    # the scenario's own ranges (refused when it declares none), then the sweep's [random] settings
    spec = replace(RandomSpec.for_scenario(scenario, parameter_spread=0.0), **by["random"])
    plant_fields = [f for f, kind in fl.section_kinds(base, sweep.controller)["plant"].items() if kind == "float"]
    for name in spec.perturbed_parameters:
        if name not in plant_fields:
            allowed = ", ".join(plant_fields)
            raise ValueError(f"random.perturbed_parameters has {name!r}; allowed: {allowed}")
    return scenario, spec


def _describe(values: tuple) -> str:
    return ", ".join(f"{k}={fl.to_json(x)!r}" for k, x in values)


MAX_STEPS = 10**10  #: most samples one run may have (duration / sample_time)
MAX_SWITCHES = 10**6  #: most random payload or set-point switches one run may have


def _check_sizes(scenario, spec) -> None:
    """Refuse runs whose sample count or random schedules would not fit in memory or time."""
    steps = scenario.duration / scenario.sample_time
    if not steps <= MAX_STEPS:
        raise ValueError(f"duration / sample_time = {steps:.3g} samples; allowed: at most {MAX_STEPS:.0e}")
    for name in ("payload_interval_low", "setpoint_interval"):
        interval = getattr(spec, name)
        if interval > 0 and not scenario.duration / interval <= MAX_SWITCHES:
            raise ValueError(
                f"duration / random.{name} = {scenario.duration / interval:.3g} switches; "
                f"allowed: at most {MAX_SWITCHES:.0e}"
            )


def check_points(sweep) -> None:
    """Build every point and pack one run of each distinct plant/scenario/distribution (ValueError if any fails)."""
    probed: set = set()
    for i in range(sweep.points):
        values = point_values(sweep, i)
        if is_arm(sweep):
            from ..arms.scenarios import arm_case, arm_controller

            try:
                case = arm_case(sweep.scenario)
                arm_controller(sweep.controller, case.arm(), case, arm_design(sweep, values))
            except (ValueError, TypeError, ArithmeticError) as exc:
                msg = " ".join(str(exc).split()) or type(exc).__name__
                raise ValueError(f"sweep point {i} ({_describe(values)}): {msg}") from None
            continue
        try:
            scenario, spec = build(sweep, values)
            _check_sizes(scenario, spec)
            key = tuple((k, x) for k, x in values if not k.startswith("controller."))
            if key not in probed:
                probed.add(key)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # payload-range notices: the sweep may go outside on purpose
                    var = variations(scenario, 1, 0, spec)[0]
                    kw = scenario.simulation_kwargs()
                    kw.update(var)
                    prepare(kw.pop("plant", scenario.plant), scenario.controller(sweep.controller), **kw)
        except (ValueError, TypeError, ArithmeticError) as exc:
            msg = " ".join(str(exc).split()) or type(exc).__name__
            raise ValueError(f"sweep point {i} ({_describe(values)}): {msg}") from None
