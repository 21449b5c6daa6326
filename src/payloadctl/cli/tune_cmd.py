"""``payloadctl tune``: tune one law's gains on Monte Carlo batches of a scenario (Optuna), resumably.

Writes into ``--out`` (default ``results/tune/<scenario>_<controller>``): ``study.db`` (the Optuna store),
``best.toml`` (the best gains as ``--set`` keys and a sweep ``[controller]`` table), ``trials.parquet`` (or
``trials.csv`` without pyarrow) and ``history.png``.
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
from pathlib import Path

from . import UsageError
from ._common import output_dir, run_study

_ADDRESS = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s/:]+(:\d{1,5})?$")


def add_parser(subparsers) -> None:
    """Register ``tune``."""
    p = subparsers.add_parser("tune", help="tune a controller's gains on random payload schedules (Optuna)")
    p.add_argument("--scenario", required=True, help="base scenario (see `payloadctl list`)")
    p.add_argument("--controller", required=True, help="controller short name of the scenario (smc, afc, ...)")
    p.add_argument("--trials", type=int, default=200, help="finished trials the study ends with (200)")
    p.add_argument("--runs", type=int, default=64, help="random scenarios per trial, the same for all trials (64)")
    p.add_argument("--seed", type=int, default=0, help="seed of the scenarios and the sampler; held-out: seed + 1")
    p.add_argument("--objective", default=None, help="metric whose median is minimised (iae)")
    p.add_argument("--objectives", default=None, metavar="M1,M2[,M3]",
                   help="two or three metrics: a multi-objective study, its Pareto front in pareto.csv")  # fmt: skip
    p.add_argument("--constraint", action="append", default=[], metavar="METRIC<=BOUND",
                   help="with --objectives: a bound on a metric's cost, or failed<=RATE (repeatable)")  # fmt: skip
    p.add_argument("--population", type=int, default=None, help="with --objectives: NSGA-II's population (20)")
    p.add_argument("--penalty", type=float, default=1.0, help="cost of an all-diverged batch, metric units (1.0)")
    p.add_argument("--sampler", default=None,
                   help="cmaes (CMA-ES, lr_adapt) or tpe (cmaes; tpe for a space of one field); with --objectives: "
                        "nsga2 or tpe (nsga2)")  # fmt: skip
    p.add_argument("--space", action="append", default=[], metavar="FIELD=LOW,HIGH[,log]",
                   help="search space entry replacing the law's default space (repeatable)")  # fmt: skip
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override as in `payloadctl simulate --set` (repeatable)")  # fmt: skip
    p.add_argument("--out", default=None, help="output folder (results/tune/<scenario>_<controller>)")
    p.add_argument("--resume", action="store_true", help="continue the study stored in --out")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--threads", type=int, default=None, help="numba threads per batch (default: all cores)")
    p.add_argument("--format", choices=("parquet", "csv"), default=None, help="trials table format (parquet)")
    p.add_argument("--no-figure", action="store_true", help="skip history.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def config_from_args(args):
    """The :class:`~payloadctl.tuning.TuneConfig` of the command line (validated: one-line errors)."""
    from .. import registry
    from ..tuning import TuneConfig
    from ..tuning.spaces import parse_range
    from ..tuning.study import check_config
    from . import arm_cmds

    if arm_cmds.is_arm(args.scenario):  # the design knobs of an arm controller (payloadctl.arms.tuning)
        from ..arms.tuning import ArmFamily

        if args.objectives is not None:
            raise UsageError(f"--objectives is not allowed for the arm scenario {args.scenario!r}; allowed: none")
        if args.overrides:
            raise UsageError(f"--set is not allowed for the arm scenario {args.scenario!r}; allowed: none")
        scenario = ArmFamily(args.scenario)
    else:
        scenario = registry.resolve_sets(registry.scenario(args.scenario), args.overrides)
    if args.controller not in scenario.controller_names:
        raise UsageError(
            f"--controller={args.controller!r} is not a controller of {scenario.name!r}; allowed: "
            f"{', '.join(scenario.controller_names)}"
        )
    for name, value in (("--trials", args.trials), ("--runs", args.runs)):
        if value < 1:
            raise UsageError(f"{name}={value!r} is not allowed; allowed: an integer >= 1")
    if not 0 <= args.seed < 2**63 - 1:
        raise UsageError(f"--seed={args.seed!r} is not allowed; allowed: an integer in [0, 2**63 - 1)")
    if not (math.isfinite(args.penalty) and args.penalty > 0):
        raise UsageError(f"--penalty={args.penalty!r} is not allowed; allowed: a number > 0 (metric units)")
    if args.threads is not None and args.threads < 1:
        raise UsageError(f"--threads={args.threads!r} is not allowed; allowed: an integer >= 1")
    if args.scheduler is not None and not _ADDRESS.match(args.scheduler):
        raise UsageError(f"--scheduler={args.scheduler!r} is not allowed; allowed: an address like tcp://host:8786")
    space = None
    if args.space:
        space = dict(parse_range(text) for text in args.space)
        if len(space) != len(args.space):
            raise UsageError(f"--space names a field twice in {args.space!r}; allowed: each field once")
    if space is None and arm_cmds.is_arm(args.scenario):
        space = scenario.space(args.controller)
    config = TuneConfig(
        scenario=scenario,
        controller=args.controller,
        trials=args.trials,
        runs=args.runs,
        seed=args.seed,
        objective=args.objective or "iae",
        penalty=args.penalty,
        sampler=args.sampler or "cmaes",
        space=space,
    )
    if args.sampler is None and len(config.resolved_space()) < 2:  # CMA-ES needs two fields: the default is TPE
        config = dataclasses.replace(config, sampler="tpe")
    check_config(config)
    return config


def _client(address: str | None):
    if address is None:
        return None
    try:
        from distributed import Client
    except ImportError:
        raise UsageError("--scheduler needs dask.distributed; allowed: pip install 'payloadctl[dask]'") from None
    try:
        return Client(address, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UsageError(f"cannot reach the Dask scheduler {address}: {exc}") from None


def _score(s: dict) -> str:
    failed = "n/a" if s.get("failed") is None or math.isnan(s["failed"]) else int(s["failed"])
    return f"cost {s['cost']:.5g} (median {s['median']:.5g}, {failed} failed of {int(s['feasible'])} feasible)"


def run(args) -> int:
    """Tune, print the best gains and both costs, write best.toml, the trials table and the figure."""
    from ..tuning import tune
    from ..tuning.output import trials_table, write_best, write_trials

    if args.objectives is not None:
        from . import _pareto

        return _pareto.tune(args, config_from_args, _client)
    if args.constraint:
        raise UsageError(f"--constraint {args.constraint[0]!r} is not allowed without --objectives; allowed: none")
    if args.population is not None:
        raise UsageError(f"--population={args.population!r} is not allowed without --objectives; allowed: none")
    config = config_from_args(args)
    out = output_dir(args.out or str(Path("results") / "tune" / f"{config.scenario.name}_{config.controller}"))
    bars: list = []  # the bar appears once the study is open (after every check)

    def progress(done: int, best: float) -> None:
        if not bars:
            from tqdm import tqdm

            bars.append(tqdm(total=config.trials, unit="trial", desc=f"tune {config.controller}", file=sys.stderr))
        bars[0].n = done
        bars[0].set_postfix_str(f"best {best:.4g}", refresh=False)
        bars[0].refresh()

    client = _client(args.scheduler)
    report = run_study(tune, config, out, args, client, bars, progress)
    c = config
    print(
        f"tune {c.controller} on {c.scenario.name}: {len(report.trials)} trials ({report.computed} computed now) of "
        f"{c.runs} runs, seed {c.seed}, objective {c.objective}, sampler {c.sampler}"
    )
    gains = ", ".join(f"{k} = {x:.6g}" for k, x in report.best_params.items())
    print(f"best gains: {gains}")
    print(f"  best,  training: {_score(_training(report))}")
    print(f"  best,  held-out (seed {c.seed + 1}): {_score(report.heldout_best)}")
    from ..arms.scenarios import CASES
    from ..scenarios import PAPER_NAMES

    shipped = getattr(c.scenario, "name", None) in PAPER_NAMES or args.scenario in CASES
    start = "paper" if shipped else "start"
    print(f"  {start}, training: cost {report.paper_cost:.5g}")  # the scenario's own gains: the first trial
    print(f"  {start}, held-out (seed {c.seed + 1}): {_score(report.heldout_paper)}")
    try:
        written = [write_best(out, report), write_trials(out, report, args.format)]
        if not args.no_figure:
            import matplotlib

            matplotlib.use("Agg")
            from .._io import write_with
            from ..plotting.tuning import tuning_history

            title = f"tune {c.controller} on {c.scenario.name}: {c.runs} runs per trial"
            fig = tuning_history(trials_table(report), title, c.objective)
            write_with(out / "history.png", lambda tmp: fig.savefig(tmp, format="png", dpi=120))
            written.append(out / "history.png")
    except OSError as exc:
        raise UsageError(f"--out={str(out)!r} cannot be written: {exc.strerror or exc}") from None
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _training(report) -> dict:
    best = min((t for t in report.trials if t.value is not None), key=lambda t: (t.value, t.number))
    score = {k: (math.nan if x is None else x) for k, x in best.user_attrs.get("score", {}).items()}
    return {**score, "cost": best.value}
