"""Multi-objective tuning: the Pareto front of two or three metrics of one law (Optuna, NSGA-II or MOTPE).

Every trial runs the law once on the study's random scenarios and scores every metric it needs on that one batch:
objective ``j`` is ``median(metric_j over the completed feasible runs) + penalty * failed / feasible``, the
single-objective cost of that metric (:mod:`payloadctl.tuning.objective`). Constraints are Optuna's
(``Trial.set_constraint``, or ``constraints_func`` on Optuna 4): ``METRIC<=BOUND`` bounds that metric's cost,
``failed<=RATE`` the share of feasible runs that diverged; ``failed<=0`` holds unless another ``failed`` bound is
given, so a point of the front never loses a run its plant could hold. The front is Optuna's
``Study.best_trials``: the non-dominated trials that satisfy every constraint.

The study is stored, resumed and distributed as the single-objective one (:mod:`payloadctl.tuning.study`): its
own ``study.db``, the sampler re-seeded before every trial from ``(seed, trial number)``, asked in batches and
told in trial order (:mod:`payloadctl.tuning._asktell`). NSGA-II's batch is its generation, so a distributed
study is the local one; multi-objective TPE's is the cluster's worker threads.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..metrics import NAMES
from . import _asktell as asktell
from ._asktell import ORDERED
from ._store import add_finished, check_store, locked, open_store
from .objective import Problem, make_problem, run_trial, score
from .pareto_config import FAILED as FAILED
from .pareto_config import SAMPLERS as SAMPLERS
from .pareto_config import ParetoConfig as ParetoConfig
from .pareto_config import check_config as check_config
from .pareto_config import check_objectives as check_objectives
from .pareto_config import parse_bound as parse_bound
from .spaces import mirror
from .study import distributions, trial_seed


def make_sampler(config: ParetoConfig, seed: int):
    """NSGA-II or multi-objective TPE, seeded; on Optuna 4 the constraints go in as ``constraints_func``."""
    import optuna

    func = None if hasattr(optuna.trial.Trial, "set_constraint") else _constraints_of
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if config.sampler == "nsga2":
            return optuna.samplers.NSGAIISampler(population_size=config.population, seed=seed, constraints_func=func)
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constraints_func=func)


def _constraints_of(frozen) -> list[float]:
    return list(frozen.user_attrs["constraints"].values())


def batch_size(config: ParetoConfig, slots: int) -> int:
    """Trials a distributed study asks before telling the first: NSGA-II's generation, else ``slots``."""
    return config.population if config.sampler == "nsga2" else max(1, slots)


def scores(problem: Problem, config: ParetoConfig, params: dict, threads: int | None = None) -> dict[str, Any]:
    """One trial: the law with ``params`` on the problem's runs, scored for every objective and constraint.

    Returns
    -------
    dict
        ``values`` (objective -> cost, metric units; ``inf`` for gains the law refuses), ``constraints``
        (name -> cost minus bound: <= 0 is satisfied), and the run counts of
        :func:`~payloadctl.tuning.objective.score` (``feasible``, ``failed``, ...; ``invalid``).
    """
    wanted = list(dict.fromkeys([*config.objectives, *(n for n, _ in config.constraints if n != FAILED)]))
    try:
        controller = dataclasses.replace(problem.scenario.controller(problem.controller), **params)
    except ValueError:
        values = dict.fromkeys(wanted, math.inf)
        return {
            "values": values,
            "constraints": dict.fromkeys(config.bounds(), math.inf),
            "invalid": 1.0,
            "feasible": float(sum(problem.feasible)),
            "failed": math.nan,
        }
    batch = run_trial(problem, controller, threads)
    each = {name: score(dataclasses.replace(problem, objective=name), batch) for name in wanted}
    counts = next(iter(each.values()))
    rate = counts["failed"] / counts["feasible"]
    bounds = config.bounds()
    cons = {name: (rate if name == FAILED else each[name]["cost"]) - bound for name, bound in bounds.items()}
    out = {k: x for k, x in counts.items() if k not in ("cost", "median")}
    return {"values": {n: each[n]["cost"] for n in wanted}, "constraints": cons, **out, "invalid": 0.0}


def _problem(config: ParetoConfig, seed: int) -> Problem:
    """The study's random scenarios drawn with ``seed`` (training: the study's seed; held out: ``seed + 1``)."""
    problem = make_problem(config.scenario, config.controller, config.runs, seed, config.objectives[0], config.penalty)
    if not isinstance(problem, Problem):  # refused by check_config; kept for the type checker
        raise ValueError(f"scenario {config.scenario.name!r} draws its own runs; allowed: a one-joint scenario")
    return problem


def _evaluate(problem, config, params, threads):  # a Dask task's function (module level: picklable)
    return scores(problem, config, params, threads)


@dataclass(frozen=True)
class ParetoReport:
    """Outcome of :func:`tune_pareto`.

    Parameters
    ----------
    config : ParetoConfig
    folder : Path
        Where the study and its files are.
    trials : list of optuna FrozenTrial
        Every stored trial (``values`` in the order of ``config.objectives``; user attributes hold the scores).
    front : list of dict
        The Pareto front, by the first objective: ``trial``, the gains (field values, SI units), the training
        objectives, ``failed``, ``feasible`` and, prefixed ``heldout_``, the objectives and counts on ``runs``
        fresh scenarios (seed ``seed + 1``).
    paper : dict
        The same keys for the paper's gains (the first trial).
    computed : int
        Trials computed by this call.
    batch : int
        Trials asked before the first of them was told (1: sequential).
    """

    config: ParetoConfig
    folder: Path
    trials: list
    front: list
    paper: dict
    computed: int
    batch: int = 1


def tune_pareto(
    config: ParetoConfig, folder, resume: bool = False, scheduler=None, threads: int | None = None, progress=None
) -> ParetoReport:
    """Run (or resume) a multi-objective study until it has ``config.trials`` trials; its front, held out.

    Parameters
    ----------
    config : ParetoConfig
    folder : str or Path
        Holds ``study.db``; :mod:`payloadctl.tuning.pareto_output` writes the rest.
    resume, scheduler, threads, progress :
        As :func:`payloadctl.tuning.tune` (``progress(finished)``, after each stored trial and once at the start).

    Returns
    -------
    ParetoReport
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = check_config(config)
    folder = Path(folder)
    own = config.scenario.controller(config.controller).tunable()
    paper = mirror(space, {k: own[k] for k in space})
    dist = distributions(space)
    directions: list = ["minimize"] * len(config.objectives)
    with locked(folder):
        check_store(folder, resume)
        problem = _problem(config, config.seed)
        study = open_store(config, folder, resume, directions)
        stored = study.get_trials(deepcopy=False)
        memory = optuna.create_study(directions=list(directions), sampler=make_sampler(config, config.seed))
        if stored and not asktell.replayable(stored):
            raise ValueError(f"--out={str(folder)!r}: its trials cannot be replayed; allowed: another --out")
        memory.enqueue_trial(paper, user_attrs={"paper": True})
        count = [len(stored)]
        if progress is not None:
            progress(count[0])

        def persist(frozen) -> None:
            add_finished(study, frozen)
            count[0] += 1
            if progress is not None:
                progress(count[0])

        def ask(ordered: bool):
            memory.sampler = make_sampler(config, trial_seed(config.seed, len(memory.get_trials(deepcopy=False))))
            told = sum(t.state.is_finished() for t in memory.get_trials(deepcopy=False))
            trial = memory.ask(dist)
            trial.set_user_attr("ask", trial.number)
            trial.set_user_attr("history", told)
            if ordered:
                trial.set_user_attr(ORDERED, True)
            return trial

        def tell(trial, result):
            return _tell(memory, config, trial, result)

        def local(trial):
            return scores(problem, config, mirror(space, trial.params), threads)

        if scheduler is None:
            batch = 1
            asktell.run(memory, stored, config.trials, 1, lambda: ask(False), tell, local, persist, _stored)
        else:
            batch = _run_dask(config, problem, memory, stored, space, scheduler, threads, ask, tell, persist)
        trials = study.get_trials(deepcopy=False)
        front = _front(study)
    return _report(config, folder, trials, front, problem, space, len(stored), threads, batch)


def _tell(memory, config: ParetoConfig, trial, result: dict):
    import optuna

    values = [result["values"][o] for o in config.objectives]
    safe = {
        k: (x if not isinstance(x, float) or math.isfinite(x) else None)
        for k, x in result.items()
        if k not in ("values", "constraints")
    }
    trial.set_user_attr("score", {**safe, **{o: _finite(result["values"][o]) for o in result["values"]}})
    trial.set_user_attr("constraints", {k: _finite(x) for k, x in result["constraints"].items()})
    if all(math.isfinite(x) for x in values):
        if hasattr(trial, "set_constraint"):
            for name, x in result["constraints"].items():
                trial.set_constraint(name, x)
        memory.tell(trial, values)
    else:
        memory.tell(trial, state=optuna.trial.TrialState.FAIL)
    return memory.get_trials(deepcopy=False)[trial.number]


def _finite(x) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _stored(frozen) -> dict:
    s = frozen.user_attrs.get("score", {})
    names = [k for k in s if k in NAMES]
    cons = frozen.user_attrs.get("constraints", {})
    out = {k: (math.nan if x is None else x) for k, x in s.items() if k not in NAMES}
    return {
        "values": {n: (math.inf if s[n] is None else s[n]) for n in names},
        "constraints": {k: (math.inf if x is None else x) for k, x in cons.items()},
        **out,
    }


def _run_dask(config, problem, memory, stored, space, scheduler, threads, ask, tell, persist) -> int:
    from distributed import Client

    own = not isinstance(scheduler, Client)
    client = Client(scheduler, set_as_default=False) if own else scheduler
    try:
        batch = batch_size(config, sum(client.nthreads().values()))
        [shared] = client.scatter([problem], broadcast=True)

        def submit(trial):
            return client.submit(_evaluate, shared, config, mirror(space, trial.params), threads or 1, pure=False)

        asktell.run(memory, stored, config.trials, batch, lambda: ask(batch > 1), tell, submit, persist, _stored)
    finally:
        if own:
            client.close()
    return batch


def _front(study) -> list:
    """Optuna's Pareto front of the stored study (feasible trials only when constrained), by trial number."""
    return sorted(study.best_trials, key=lambda t: t.number)


def _row(config: ParetoConfig, space: dict, frozen, heldout: dict | None) -> dict:
    s = frozen.user_attrs.get("score", {})
    row: dict = {"trial": frozen.number, **mirror(space, frozen.params)}
    row.update({o: _nan(s.get(o)) for o in config.objectives})
    row.update({"failed": _nan(s.get("failed")), "feasible": _nan(s.get("feasible"))})
    if heldout is not None:
        row.update({f"heldout_{o}": heldout["values"][o] for o in config.objectives})
        row.update({"heldout_failed": heldout["failed"], "heldout_feasible": heldout["feasible"]})
    return row


def _nan(x) -> float:
    return math.nan if x is None else float(x)


def _report(config, folder, trials, front, problem, space, done0, threads, batch) -> ParetoReport:
    heldout = _problem(config, config.seed + 1)
    rows = [_row(config, space, t, scores(heldout, config, mirror(space, t.params), threads)) for t in front]
    rows.sort(key=lambda r: (r[config.objectives[0]], r["trial"]))
    first = next(t for t in trials if t.user_attrs.get("paper"))
    paper = _row(config, space, first, scores(heldout, config, mirror(space, first.params), threads))
    return ParetoReport(config, folder, list(trials), rows, paper, len(trials) - done0, batch)
