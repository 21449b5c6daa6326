"""The tuning driver: an Optuna ask/tell loop over Monte Carlo trials, stored so that a killed study resumes exactly.

Storage: Optuna's RDB storage on SQLite, ``DIR/study.db``. Only *finished* trials are written there, each in one
transaction (``Study.add_trial``), so a kill at any moment leaves every trial either stored whole or not at all.
The sampler works on an in-memory copy of the stored trials; it is rebuilt on ``resume`` and re-seeded before
every trial from ``(seed, trial number)``, so a resumed study asks exactly the trials an uninterrupted one would.
The study's configuration is stored as a fingerprint in its user attributes; ``resume`` with another one is
refused. With a Dask scheduler address, trials run as Dask tasks, asked in batches (a CMA-ES generation, or one
trial per worker thread for TPE) and told in trial order, so that the study is a function of its seed and batch
(``payloadctl.tuning._asktell``), whatever order the tasks finish in.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _validate as v
from . import _asktell as asktell
from ._asktell import ORDERED, replayable
from ._store import add_finished, check_store, locked, open_store
from .objective import OwnProblem, Problem, check_objective, evaluate, make_problem
from .spaces import Range, mirror, search_space, space_dict

SAMPLERS = ("cmaes", "tpe")


@dataclass(frozen=True)
class TuneConfig:
    """What one study tunes, on what, and how it scores (everything but ``trials`` is in its fingerprint).

    Parameters
    ----------
    scenario : Scenario
        The base scenario (its controller ``controller`` holds the paper's gains: the first trial).
    controller : str
        Short name of the tuned law.
    trials : int
        Finished trials the study has in the end (a resumed study runs only the missing ones).
    runs : int
        Random scenarios per trial (common random numbers: the same ones for every trial).
    seed : int
        Root seed of the scenarios and of the sampler; the held-out scenarios use ``seed + 1``.
    objective : str
        Metric of :data:`payloadctl.metrics.NAMES`.
    penalty : float
        Cost of diverged feasible runs (see :mod:`payloadctl.tuning.objective`), metric units.
    sampler : {"cmaes", "tpe"}
        CMA-ES with learning-rate adaptation (default) or multivariate TPE.
    space : dict[str, Range] or None
        Search space replacing :data:`payloadctl.tuning.SPACES` ``[controller]``.
    """

    scenario: Any
    controller: str
    trials: int = 200
    runs: int = 64
    seed: int = 0
    objective: str = "iae"
    penalty: float = 1.0
    sampler: str = "cmaes"
    space: dict | None = field(default=None, hash=False)

    def resolved_space(self) -> dict[str, Range]:
        """The validated search space."""
        return search_space(self.controller, self.scenario.controller(self.controller), self.space)

    def fingerprint_data(self) -> dict:
        """The configuration as plain data: a scenario digest and every setting that changes the costs."""
        scen = self.scenario
        return {
            "scenario": scen.name,
            # object addresses (user functions of an InputAffinePlant) differ between processes: left out
            "scenario_digest": hashlib.sha256(re.sub(r" at 0x[0-9a-fA-F]+", "", repr(scen)).encode()).hexdigest()[:16],
            "controller": self.controller,
            "runs": self.runs,
            "seed": self.seed,
            "objective": self.objective,
            "penalty": self.penalty,
            "sampler": self.sampler,
            "space": space_dict(self.resolved_space()),
        }

    def fingerprint(self) -> str:
        return hashlib.sha256(json.dumps(self.fingerprint_data(), sort_keys=True).encode()).hexdigest()


def check_config(config: TuneConfig) -> dict[str, Range]:
    """Validate a configuration before anything runs; returns its search space."""
    v.positive_int("trials", config.trials)
    v.positive_int("runs", config.runs)
    if isinstance(config.seed, bool) or not isinstance(config.seed, int | np.integer) or not 0 <= config.seed < 2**63:
        raise ValueError(f"seed={config.seed!r} is not allowed; allowed: an integer in [0, 2**63 - 1)")
    check_objective(config.objective)
    v.positive("penalty", config.penalty)
    v.choice("sampler", config.sampler, SAMPLERS)
    space = config.resolved_space()
    if config.sampler == "cmaes" and len(space) < 2:
        raise ValueError(f"sampler='cmaes' with {len(space)} field is not allowed; allowed: 2 or more fields, or 'tpe'")
    return space


def trial_seed(seed: int, number: int) -> int:
    """Seed of the sampler before trial ``number`` of a study with root ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(number)]).generate_state(1)[0])


def make_sampler(name: str, seed: int):
    """A fresh Optuna sampler: CMA-ES with learning-rate adaptation, or multivariate TPE."""
    import optuna

    with warnings.catch_warnings():  # lr_adapt and multivariate are flagged experimental by Optuna
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if name == "cmaes":
            return optuna.samplers.CmaEsSampler(
                lr_adapt=True, seed=seed, warn_independent_sampling=False,
                independent_sampler=optuna.samplers.RandomSampler(seed=seed),
            )  # fmt: skip
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)


def distributions(space: dict[str, Range]) -> dict:
    """Optuna distributions of a search space."""
    from optuna.distributions import FloatDistribution

    return {
        k: FloatDistribution(-r.high, -r.low, log=True) if r.mirrored else FloatDistribution(r.low, r.high, log=r.log)
        for k, r in space.items()
    }


@dataclass(frozen=True)
class TuneReport:
    """Outcome of :func:`tune`.

    Parameters
    ----------
    config : TuneConfig
        The study's settings.
    folder : Path
        Where the study, ``best.toml`` and the trials table are.
    trials : list of optuna FrozenTrial
        Every stored trial, in storage order (user attributes hold the score of each; ``params`` are the
        sampler's, :func:`~payloadctl.tuning.spaces.mirror` gives the field values).
    best_params : dict[str, float]
        Field -> value of the best trial (SI units of the fields).
    best_cost, paper_cost : float
        Training cost of the best trial and of the paper's gains (the first trial).
    heldout_best, heldout_paper : dict[str, float]
        :func:`~payloadctl.tuning.objective.score` of both on ``runs`` fresh scenarios (seed ``seed + 1``).
    computed : int
        Trials computed by this call (the rest were already stored).
    batch : int
        Trials asked before the first of them was told (1: sequential; a distributed study's batch, see
        ``batch_size``): with the seed it determines the study.
    """

    config: TuneConfig
    folder: Path
    trials: list
    best_params: dict
    best_cost: float
    paper_cost: float
    heldout_best: dict
    heldout_paper: dict
    computed: int
    batch: int = 1


def _ask(memory, config: TuneConfig, dist: dict, ordered: bool = False):
    """Ask the in-memory study for its next trial with a sampler seeded from ``(seed, trial number)``."""
    memory.sampler = make_sampler(config.sampler, trial_seed(config.seed, len(memory.get_trials(deepcopy=False))))
    finished = sum(t.state.is_finished() for t in memory.get_trials(deepcopy=False))
    trial = memory.ask(dist)
    trial.set_user_attr("ask", trial.number)
    trial.set_user_attr("history", finished)  # trials the sampler had seen: the trial number when sequential
    if ordered:
        trial.set_user_attr(ORDERED, True)  # asked in a batch, told in trial order (payloadctl.tuning._asktell)
    return trial


def _tell(memory, trial, result: dict):
    """Tell the in-memory study one trial's score (user attributes too); the finished trial."""
    import optuna

    trial.set_user_attr("score", {k: (x if math.isfinite(x) else None) for k, x in result.items()})
    if math.isfinite(result["cost"]):
        memory.tell(trial, result["cost"])
    else:
        memory.tell(trial, state=optuna.trial.TrialState.FAIL)
    return memory.get_trials(deepcopy=False)[trial.number]


def _stored_result(frozen) -> dict:
    score = {k: (math.nan if x is None else float(x)) for k, x in frozen.user_attrs.get("score", {}).items()}
    return {**score, "cost": frozen.value if frozen.value is not None else math.inf}


def _memory_study(config: TuneConfig, stored: list, paper: dict) -> tuple[Any, list]:
    """The sampler's in-memory study, and the stored trials it is to replay.

    A study whose trials were told in trial order (run here, each trial asked after the previous one was told, or
    in ordered batches on Dask: :mod:`payloadctl.tuning._asktell`) is *replayed*: each stored trial is asked again
    with its seed and told its stored score in the recorded pattern, so the sampler's state is the one it had; the
    parameters asked must be the stored ones. A study whose trials were told as they came (an older distributed
    study) gets its trials as history instead, and its sampler starts afresh from them.
    """
    import optuna

    memory = optuna.create_study(direction="minimize", sampler=make_sampler(config.sampler, config.seed))
    if stored and not replayable(stored):
        memory.add_trials(stored)
        if not any(t.user_attrs.get("paper") for t in stored):
            memory.enqueue_trial(paper, user_attrs={"paper": True})
        return memory, []
    # the paper's gains are the first trial: the study can only improve on them
    memory.enqueue_trial(paper, user_attrs={"paper": True})
    return memory, list(stored)


def batch_size(config: TuneConfig, space: dict, slots: int) -> int:
    """Trials a distributed study asks before telling the first: CMA-ES's generation (``4 + floor(3 ln n)`` for n
    fields, its default population), else the cluster's worker threads ``slots`` (TPE)."""
    return 4 + int(3 * math.log(len(space))) if config.sampler == "cmaes" else max(1, slots)


def tune(
    config: TuneConfig,
    folder,
    resume: bool = False,
    scheduler=None,
    threads: int | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> TuneReport:
    """Run (or resume) a study until it has ``config.trials`` finished trials, then check its best on fresh runs.

    Parameters
    ----------
    config : TuneConfig
    folder : str or Path
        Output folder: holds ``study.db`` (the store); :mod:`payloadctl.tuning.output` writes the rest.
    resume : bool
        Continue the study stored in ``folder`` (refused if its configuration differs; a ``study.db`` that is not
        a study of ``payloadctl tune``, e.g. a text file, truncated or empty, is refused before any work and left
        unchanged); without it a folder that already holds a study is refused.
    scheduler : str, distributed.Client or None
        None: trials run here one after the other. A Dask scheduler address or client: trials run as tasks there.
    threads : int or None
        numba threads per batch (default: all cores).
    progress : callable or None
        ``progress(finished_trials, best_cost)`` after each stored trial (and once at the start).

    Returns
    -------
    TuneReport
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = check_config(config)
    folder = Path(folder)
    base = config.scenario.controller(config.controller)
    own = base.tunable()
    paper = mirror(space, {k: own[k] for k in space})  # the sampler's parameters of the scenario's gains
    c = config
    dist = distributions(space)
    with locked(folder):
        check_store(folder, resume)  # before any work: a study.db that cannot be continued is refused, unchanged
        problem = make_problem(c.scenario, c.controller, c.runs, c.seed, c.objective, c.penalty)
        study = open_store(config, folder, resume)
        stored = study.get_trials(deepcopy=False)
        memory, replay = _memory_study(config, stored, paper)
        done0 = len(stored)
        count, best = [done0], [_best(stored)]
        if progress is not None:
            progress(done0, best[0])

        def persist(frozen) -> None:
            add_finished(study, frozen)
            count[0] += 1
            if frozen.value is not None and not frozen.value >= best[0]:
                best[0] = frozen.value
            if progress is not None:
                progress(count[0], best[0])

        def tell(trial, result):
            return _tell(memory, trial, result)

        if scheduler is None:
            asktell.run(memory, replay, config.trials, 1, lambda: _ask(memory, config, dist), tell,
                        lambda trial: evaluate(problem, mirror(space, trial.params), threads), persist,
                        _stored_result)  # fmt: skip
            batch = 1
        else:
            batch = _run_dask(config, problem, memory, replay, space, scheduler, threads, tell, persist)
        trials = study.get_trials(deepcopy=False)
    return _report(config, folder, trials, space, done0, threads, batch)


def _best(trials) -> float:
    costs = [t.value for t in trials if t.value is not None]
    return float(min(costs)) if costs else math.nan


def _run_dask(config, problem: Problem | OwnProblem, memory, replay, space, scheduler, threads, tell, persist) -> int:
    """Ask/tell over a Dask client in ordered batches (:mod:`payloadctl.tuning._asktell`); the batch size.

    A batch is :func:`batch_size` trials, submitted together as tasks and told in trial order as the tasks
    finish: the study is the same for every run with the same seed and batch size, however the tasks were
    scheduled.
    """
    from distributed import Client

    dist = distributions(space)
    own = not isinstance(scheduler, Client)
    client = Client(scheduler, set_as_default=False) if own else scheduler
    try:
        batch = batch_size(config, space, sum(client.nthreads().values()))
        [shared] = client.scatter([problem], broadcast=True)

        def submit(trial):
            return client.submit(evaluate, shared, mirror(space, trial.params), threads or 1, pure=False)

        asktell.run(memory, replay, config.trials, batch, lambda: _ask(memory, config, dist, ordered=batch > 1),
                    tell, submit, persist, _stored_result)  # fmt: skip
    finally:
        if own:
            client.close()
    return batch


def _report(
    config: TuneConfig, folder: Path, trials: list, space: dict, done0: int, threads, batch: int = 1
) -> TuneReport:
    done = [t for t in trials if t.value is not None]
    if not done:
        raise ValueError("every trial was refused by the controller; allowed: a search space of valid gains")
    best = min(done, key=lambda t: (t.value, t.number))
    heldout = make_problem(
        config.scenario, config.controller, config.runs, config.seed + 1, config.objective, config.penalty
    )
    first = next(t for t in trials if t.user_attrs.get("paper"))
    best_params = mirror(space, best.params)
    return TuneReport(
        config=config,
        folder=folder,
        trials=list(trials),
        best_params=best_params,
        best_cost=float(best.value),
        paper_cost=float(first.value) if first.value is not None else math.inf,
        heldout_best=evaluate(heldout, best_params, threads),
        heldout_paper=evaluate(heldout, mirror(space, first.params), threads),
        computed=len(trials) - done0,
        batch=batch,
    )
