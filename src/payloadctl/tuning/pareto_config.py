"""The configuration of a multi-objective study and the checks of its objectives, constraints and budgets.

See :mod:`payloadctl.tuning.pareto` for what a study does with it.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any

from .. import _validate as v
from ..metrics import NAMES
from .spaces import Range, search_space, space_dict

SAMPLERS = ("nsga2", "tpe")
FAILED = "failed"
"""Constraint name of the share of feasible runs that diverged."""
MAX_OBJECTIVES = 3


def check_objectives(objectives) -> tuple[str, ...]:
    """Two or three distinct metric names, else a one-line ValueError naming the value and what is allowed."""
    names = tuple(objectives)
    unknown = [o for o in names if o not in NAMES]
    if unknown:
        raise ValueError(f"objectives: {unknown[0]!r} is not a metric; allowed: {', '.join(NAMES)}")
    twice = sorted({o for o in names if names.count(o) > 1})
    if twice:
        raise ValueError(f"objectives={','.join(names)!r} repeats {twice[0]!r}; allowed: each metric once")
    if not 2 <= len(names) <= MAX_OBJECTIVES:
        raise ValueError(f"objectives={','.join(names)!r} has {len(names)} metrics; allowed: 2 or 3 (one: --objective)")
    return names


def parse_bound(text: str, option: str = "--constraint") -> tuple[str, float]:
    """``METRIC<=BOUND`` (``--constraint``) or ``METRIC=BOUND`` (``--budget``) as ``(metric, bound)``.

    The metric is one of :data:`payloadctl.metrics.NAMES` (``--constraint`` also takes ``failed``, a share of
    runs in [0, 1]); the bound is a finite number >= 0 in the metric's unit. One-line ValueError otherwise.
    """
    sep = "<=" if option == "--constraint" else "="
    name, found, rest = text.partition(sep)
    name = name.strip()
    if not found or not name:
        raise ValueError(f"{option} {text!r} is not allowed; allowed: METRIC{sep}BOUND, e.g. total_variation{sep}50")
    allowed = (*NAMES, FAILED) if option == "--constraint" else NAMES
    if name not in allowed:
        raise ValueError(f"{option} {text!r}: {name!r} is not a metric; allowed: {', '.join(allowed)}")
    try:
        bound = float(rest)
    except ValueError:
        raise ValueError(f"{option} {text!r}: {rest.strip()!r} is not a number; allowed: a number >= 0") from None
    high = 1.0 if name == FAILED else math.inf
    if not (math.isfinite(bound) and 0.0 <= bound <= high):
        where = "[0, 1] (a share of the feasible runs)" if name == FAILED else "a finite number >= 0 (metric units)"
        raise ValueError(f"{option} {name}{sep}{rest.strip()} is not allowed; allowed: {where}")
    return name, bound


@dataclass(frozen=True)
class ParetoConfig:
    """What one multi-objective study tunes (everything but ``trials`` is in its fingerprint).

    Parameters
    ----------
    scenario : Scenario
        The base scenario (its controller ``controller`` holds the paper's gains: the first trial).
    controller : str
        Short name of the tuned law.
    objectives : tuple of str
        Two or three metrics of :data:`payloadctl.metrics.NAMES`, all minimised.
    constraints : tuple of (str, float)
        ``(metric, bound)``: the metric's cost must be <= bound (metric units); ``("failed", rate)`` bounds the
        share of feasible runs that diverged (default ``failed <= 0``).
    trials, runs, seed, penalty, space :
        As :class:`~payloadctl.tuning.study.TuneConfig` (held-out scenarios: seed ``seed + 1``).
    sampler : {"nsga2", "tpe"}
        NSGA-II (default) or multi-objective TPE.
    population : int
        NSGA-II's population (a generation), >= 2.
    """

    scenario: Any
    controller: str
    objectives: tuple = ("iae", "total_variation")
    constraints: tuple = ()
    trials: int = 200
    runs: int = 64
    seed: int = 0
    penalty: float = 1.0
    sampler: str = "nsga2"
    population: int = 20
    space: dict | None = field(default=None, hash=False)

    def resolved_space(self) -> dict[str, Range]:
        """The validated search space."""
        return search_space(self.controller, self.scenario.controller(self.controller), self.space)

    def bounds(self) -> dict[str, float]:
        """Constraint name -> bound, ``failed`` included (0 unless given)."""
        return {FAILED: 0.0, **dict(self.constraints)}

    def fingerprint_data(self) -> dict:
        """The configuration as plain data (see :meth:`payloadctl.tuning.TuneConfig.fingerprint_data`)."""
        from .study import TuneConfig

        base = TuneConfig(
            self.scenario,
            self.controller,
            runs=self.runs,
            seed=self.seed,
            objective=self.objectives[0],
            penalty=self.penalty,
            sampler="tpe",
            space=self.space,
        ).fingerprint_data()
        base.pop("objective")
        return {
            **base,
            "objectives": list(self.objectives),
            "constraints": self.bounds(),
            "sampler": self.sampler,
            "population": self.population,
            "space": space_dict(self.resolved_space()),
        }

    def fingerprint(self) -> str:
        return hashlib.sha256(json.dumps(self.fingerprint_data(), sort_keys=True).encode()).hexdigest()


def check_config(config: ParetoConfig) -> dict[str, Range]:
    """Validate a configuration before anything runs; returns its search space."""
    check_objectives(config.objectives)
    names = [name for name, _ in config.constraints]
    if len(set(names)) != len(names):
        raise ValueError(f"constraints name a metric twice ({', '.join(names)}); allowed: each metric once")
    for name, bound in config.constraints:
        parse_bound(f"{name}<={bound!r}")
    v.positive_int("trials", config.trials)
    v.positive_int("runs", config.runs)
    if isinstance(config.seed, bool) or not isinstance(config.seed, int) or not 0 <= config.seed < 2**63 - 1:
        raise ValueError(f"seed={config.seed!r} is not allowed; allowed: an integer in [0, 2**63 - 1)")
    v.positive("penalty", config.penalty)
    v.choice("sampler", config.sampler, SAMPLERS)
    if isinstance(config.population, bool) or not isinstance(config.population, int) or config.population < 2:
        raise ValueError(f"population={config.population!r} is not allowed; allowed: an integer >= 2")
    if getattr(config.scenario, "tuning_problem", None) is not None:
        raise ValueError(f"objectives on the arm scenario {config.scenario.name!r} are not allowed; allowed: none")
    return config.resolved_space()
