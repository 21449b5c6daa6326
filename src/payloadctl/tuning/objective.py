"""The tuning objective: one Monte Carlo batch per trial, on the same random scenarios for every trial.

``cost = median(metric over the completed feasible runs) + penalty * failed / feasible``: every diverged run
whose true plant could hold its payloads (:func:`payloadctl.feasibility.feasible`) adds ``penalty / feasible``
(metric units); runs that are infeasible are left out of the cost altogether. With no completed feasible run the
median term is ``penalty`` as well, so the cost is ``2 * penalty``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from .. import _validate as v
from ..feasibility import variation_feasible
from ..metrics import NAMES
from ..montecarlo import RandomSpec, variations
from ..simulation import BatchResult
from ..simulation.batch import run_cases
from ..simulation.setup import PackMemo, prepare, with_controller


@dataclass(frozen=True)
class Problem:
    """A fixed set of random scenarios and how a trial is scored on them (picklable: a Dask task's argument).

    Parameters
    ----------
    scenario : Scenario
        The base scenario.
    controller : str
        Short name of the tuned law in ``scenario``.
    runs : tuple of dict
        Monte Carlo variations (:func:`payloadctl.montecarlo.variations`), shared by every trial.
    feasible : tuple of bool
        Per run: whether its true plant can hold every piece of its schedules.
    objective : str
        Metric of :data:`payloadctl.metrics.NAMES` (``iae``, rad, by default).
    penalty : float
        Cost of a diverged feasible run, metric units, spread over the feasible runs (see the module docstring).
    """

    scenario: Any
    controller: str
    runs: tuple
    feasible: tuple
    objective: str = "iae"
    penalty: float = 1.0


class OwnProblem(Protocol):
    """A problem that scores its own trials: what :func:`make_problem` gives for a scenario with a
    ``tuning_problem(controller, runs, seed, objective, penalty)`` method (an arm scenario,
    ``payloadctl.arms.tuning.ArmFamily``, whose problem is an ``ArmProblem``)."""

    def evaluate(self, params: dict, threads: int | None = None) -> dict[str, float]:
        """The trial's score with ``params``: the keys :func:`evaluate` returns."""
        ...


def check_objective(objective: str) -> str:
    """``objective`` if it is a metric name, else a one-line ValueError listing them."""
    if objective not in NAMES:
        raise ValueError(f"objective={objective!r} is not known; allowed: {', '.join(NAMES)}")
    return objective


def make_problem(
    scenario, controller: str, runs: int, seed: int, objective: str = "iae", penalty: float = 1.0, spec=None
) -> Problem | OwnProblem:
    """Draw ``runs`` variations of ``scenario`` with root ``seed`` and mark the feasible ones.

    Parameters
    ----------
    scenario : Scenario
        The base scenario.
    controller : str
        Short name of the tuned law in ``scenario`` (``scenario.controller(controller)`` must know it).
    runs : int
        Number of random scenarios, >= 1.
    seed : int
        Root seed of the variations.
    objective : str
        Metric of :data:`payloadctl.metrics.NAMES` to minimise (``iae``, rad, by default).
    penalty : float
        Cost of a diverged feasible run, metric units, > 0.
    spec : RandomSpec or None
        What is drawn; default :meth:`payloadctl.montecarlo.RandomSpec.for_scenario` (the scenario's declared
        ranges, +-20 % on its perturbed plant fields; refused for a scenario without ranges).

    Returns
    -------
    Problem or OwnProblem
        The variations, which of them are feasible, and how a trial is scored; for a scenario with a
        ``tuning_problem`` method, the problem that method gives.

    Raises
    ------
    ValueError
        For a bad objective, penalty, run count or controller name, and when no run is feasible.
    """
    check_objective(objective)
    v.positive("penalty", penalty)
    v.positive_int("runs", runs)
    own = getattr(scenario, "tuning_problem", None)
    if own is not None:  # a scenario that draws its own runs (an arm's pick-and-place cycles: payloadctl.arms.tuning)
        return own(controller, runs, seed, objective, float(penalty))
    scenario.controller(controller)
    spec = RandomSpec.for_scenario(scenario) if spec is None else spec
    var = variations(scenario, runs, seed, spec)
    ok = tuple(variation_feasible(scenario, x) for x in var)
    if not any(ok):
        raise ValueError(
            f"runs={runs}, seed={seed}: none of the random scenarios is feasible (no input within the actuator limits "
            "holds their payloads); allowed: a payload range the plant can hold"
        )
    return Problem(scenario, controller, tuple(var), ok, objective, float(penalty))


def score(problem: Problem, result: BatchResult) -> dict[str, float]:
    """Cost and counts of one batch on ``problem``'s runs (see the module docstring)."""
    feasible = np.asarray(problem.feasible, bool)
    ok = result.ok
    x = result.column(problem.objective)
    done = x[ok & feasible]
    done = done[np.isfinite(done)]
    n_feasible = int(feasible.sum())
    failed = int((~ok & feasible).sum())
    median = float(np.median(done)) if done.size else math.nan
    cost = (median if done.size else problem.penalty) + problem.penalty * failed / n_feasible
    return {
        "cost": float(cost),
        "median": median,
        "feasible": float(n_feasible),
        "failed": float(failed),
        "infeasible": float(feasible.size - n_feasible),
        "infeasible_diverged": float((~ok & ~feasible).sum()),
    }


def controller_with(problem: Problem, params: dict):
    """The scenario's controller with ``params`` (field -> value) set by ``dataclasses.replace``."""
    return dataclasses.replace(problem.scenario.controller(problem.controller), **params)


def evaluate(problem: Problem | OwnProblem, params: dict, threads: int | None = None) -> dict[str, float]:
    """Run one trial: the scenario's law with ``params`` on every run of ``problem``; its score.

    A parameter combination the law refuses (its constructor raises ValueError) is scored ``inf`` with
    ``invalid = 1``: failure is data, the study goes on.

    Parameters
    ----------
    problem : Problem or OwnProblem
        The runs and the objective (:func:`make_problem`; for a scenario that draws its own runs, the problem it
        gives, which scores its own trials).
    params : dict[str, float]
        Field of the law -> value (SI units of the field), set by ``dataclasses.replace``.
    threads : int or None
        Worker threads of the batch (None: numba's default).

    Returns
    -------
    dict[str, float]
        ``cost`` (the objective's median over the feasible runs that finished, ``penalty`` when none did, plus
        ``penalty`` times the share of feasible runs that diverged), ``median``, and the counts ``feasible``,
        ``failed``, ``infeasible``, ``infeasible_diverged`` and ``invalid`` (1.0 when the law refused ``params``).
    """
    if not isinstance(problem, Problem):  # a scenario's own (an arm's: payloadctl.arms.tuning.ArmProblem)
        return problem.evaluate(params, threads)
    try:
        controller = controller_with(problem, params)
    except ValueError:
        return {"cost": math.inf, "median": math.nan, "feasible": float(sum(problem.feasible)), "failed": math.nan,
                "infeasible": float(len(problem.runs) - sum(problem.feasible)), "infeasible_diverged": math.nan,
                "invalid": 1.0}  # fmt: skip
    return {**score(problem, run_trial(problem, controller, threads)), "invalid": 0.0}


def run_trial(problem: Problem, controller, threads: int | None = None) -> BatchResult:
    """The batch of ``problem``'s runs with ``controller`` (a variant of the scenario's law by ``replace``).

    The runs are packed once per problem (``payloadctl.simulation.setup.prepare``, about 0.6 ms a run); a
    trial swaps in its controller's kernel parameters and initial state only, which are all that a variant made by
    ``dataclasses.replace`` of numeric fields changes. Bitwise equal to ``run_variations`` (tested).
    """
    cases = _packed(problem)
    return run_cases([with_controller(c, controller) for c in cases], threads)


_PACKED: dict[int, tuple[Problem, list]] = {}


def _packed(problem: Problem) -> list:
    """The runs of ``problem`` packed with the scenario's law (cached per problem object, at most 4 kept)."""
    hit = _PACKED.get(id(problem))
    if hit is not None and hit[0] is problem:
        return hit[1]
    scen = problem.scenario
    base = scen.controller(problem.controller)
    common = scen.simulation_kwargs()
    cases: list = []
    memo = PackMemo()
    for var in problem.runs:
        kw = {**common, **var}
        plant = kw.pop("plant", scen.plant)
        cases.append(prepare(plant, kw.pop("controller", base), memo=memo, **kw))
    while len(_PACKED) >= 4:
        _PACKED.pop(next(iter(_PACKED)))
    _PACKED[id(problem)] = (problem, cases)
    return cases
