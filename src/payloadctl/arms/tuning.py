"""Tuning the arm scenarios' controllers: their design knobs, searched by ``payloadctl tune`` as a law's gains.

An arm controller has one law per joint, whose gains follow from the joint inertias and a few design knobs
(:class:`ArmDesign`, see :mod:`payloadctl.arms.scenarios`). ``tune`` searches the knobs: :class:`ArmFamily` stands
for an arm scenario where the tuning package expects a scenario (``name``, ``controller(name)``), and
:func:`make_arm_problem` / :func:`evaluate_arm` are its objective, scored as the one-joint objective (the median
of the metric summed over the joints plus the penalty per failed feasible cycle).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..laws import arm_laws
from ..lawspec import Range
from .control import run_arm_batch, with_controller
from .design import ArmDesign
from .scenarios import ARM_CONTROLLERS, JointSum, arm_case, arm_controller, feasible, random_arm_scenarios

ARM_SPACES: dict[str, dict[str, Range]] = {spec.name: dict(spec.arm.space) for spec in arm_laws() if spec.arm}
"""Default search space of each arm controller (design knob -> Range): its ``LawSpec.arm.space``."""


@dataclass(frozen=True)
class ArmFamily:
    """An arm scenario as the tuning package sees a scenario: a name and a "controller" per law, its design.

    Parameters
    ----------
    name : str
        ``two_link_payload`` or ``six_joint_payload``.
    """

    name: str

    def __post_init__(self) -> None:
        arm_case(self.name)  # raises for a name that is not an arm scenario

    @property
    def controller_names(self) -> tuple:
        return ARM_CONTROLLERS

    def controller(self, name: str) -> ArmDesign:
        """The shipped design of controller ``name`` (its knobs at their defaults)."""
        if name not in ARM_CONTROLLERS:
            raise ValueError(f"controller={name!r} is not known for arms; allowed: {', '.join(ARM_CONTROLLERS)}")
        return arm_case(self.name).default_design()

    def space(self, name: str) -> dict[str, Range]:
        """The default search space of controller ``name``."""
        self.controller(name)
        return dict(ARM_SPACES[name])

    def tuning_problem(self, controller: str, runs: int, seed: int, objective: str, penalty: float) -> ArmProblem:
        """The problem ``payloadctl.tuning.make_problem`` gives for this scenario: ``make_arm_problem``.

        Parameters
        ----------
        controller : str
            Name of :data:`~payloadctl.arms.ARM_CONTROLLERS`.
        runs : int
            Random cycles, >= 1.
        seed : int
            Seed of the draws.
        objective : str
            Metric summed over the joints.
        penalty : float
            Cost of a failed feasible cycle, metric units.

        Returns
        -------
        ArmProblem
        """
        return make_arm_problem(self, controller, runs, seed, objective, penalty)


@dataclass(frozen=True, eq=False)
class ArmProblem:
    """Fixed random cycles of an arm scenario and how a trial is scored on them (picklable)."""

    scenario: ArmFamily
    controller: str
    runs: tuple
    feasible: tuple
    objective: str = "iae"
    penalty: float = 1.0

    def evaluate(self, params: dict, threads: int | None = None) -> dict[str, float]:
        """One trial, as ``payloadctl.tuning.evaluate`` scores it: ``evaluate_arm``.

        Parameters
        ----------
        params : dict[str, float]
            Design knob -> value.
        threads : int or None
            Worker threads.

        Returns
        -------
        dict[str, float]
            ``cost``, ``median``, ``feasible``, ``failed``, ``infeasible``, ``infeasible_diverged``, ``invalid``.
        """
        return evaluate_arm(self, params, threads)


def make_arm_problem(family: ArmFamily, controller: str, runs: int, seed: int, objective: str, penalty: float):
    """``runs`` random cycles (seed ``seed``) of ``family`` and their feasibility; see ``tuning.make_problem``."""
    family.controller(controller)
    scen = tuple(random_arm_scenarios(family.name, controller, v.positive_int("runs", runs), seed))
    feas = tuple(feasible(s) for s in scen)
    if not any(feas):
        raise ValueError(f"runs={runs}, seed={seed}: no random cycle is feasible; allowed: loads the arm can hold")
    return ArmProblem(family, controller, scen, feas, objective, float(penalty))


def evaluate_arm(problem: ArmProblem, params: dict, threads: int | None = None) -> dict[str, float]:
    """One trial: the controller built from the design with ``params`` on every cycle; the score (as
    ``payloadctl.tuning.evaluate``: ``cost``, ``median``, ``feasible``, ``failed``, ``infeasible``,
    ``infeasible_diverged``, ``invalid``)."""
    feas = np.asarray(problem.feasible, bool)
    try:
        design = dataclasses.replace(problem.scenario.controller(problem.controller), **params)
        s0 = problem.runs[0]
        case = arm_case(problem.scenario.name)
        ctrl = arm_controller(problem.controller, s0.arm, case, design)
    except ValueError:
        return {"cost": math.inf, "median": math.nan, "feasible": float(feas.sum()), "failed": math.nan,
                "infeasible": float((~feas).sum()), "infeasible_diverged": math.nan, "invalid": 1.0}  # fmt: skip
    result, _ = run_arm_batch([with_controller(s, ctrl) for s in problem.runs], threads=threads)
    view = JointSum(result)
    ok = view.ok
    x = view.column(problem.objective)[ok & feas]
    x = x[np.isfinite(x)]
    n_feasible, failed = int(feas.sum()), int((~ok & feas).sum())
    median = float(np.median(x)) if x.size else math.nan
    cost = (median if x.size else problem.penalty) + problem.penalty * failed / n_feasible
    return {
        "cost": float(cost), "median": median, "feasible": float(n_feasible), "failed": float(failed),
        "infeasible": float((~feas).sum()), "infeasible_diverged": float((~ok & ~feas).sum()), "invalid": 0.0,
    }  # fmt: skip


def design_summary(family: ArmFamily, controller: str, design: ArmDesign, runs: int, seed: int, threads=None) -> dict:
    """One sweep point: ``runs`` random cycles (seed ``seed``) under the controller built from ``design``; the
    one-joint summary (:func:`payloadctl.montecarlo.summarize`) of the metrics summed over the joints (``iae_median``
    in rad, ``divergence_rate``, ...) plus the tool's errors (``tool_mean_error_median``, ``tool_max_error_p95``, m)."""
    from ..montecarlo import summarize

    scen = random_arm_scenarios(family.name, controller, runs, seed)
    ctrl = arm_controller(controller, scen[0].arm, arm_case(family.name), design)
    result, _ = run_arm_batch([with_controller(s, ctrl) for s in scen], threads=threads)
    feas = np.array([feasible(s) for s in scen])
    out = summarize(JointSum(result), feasible=feas)
    ok = result.ok
    out["tool_mean_error_median"] = float(np.median(result.tool_mean_error[ok])) if ok.any() else math.nan
    out["tool_max_error_p95"] = float(np.percentile(result.tool_max_error[ok], 95)) if ok.any() else math.nan
    return out
