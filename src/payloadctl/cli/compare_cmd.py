"""``payloadctl compare``: a league table of the laws of a scenario on the same random scenarios.

Writes into ``--out`` (default ``results/compare/<scenario>_<gains>``): ``league.csv`` and ``league.md`` (one row
per law, best first), ``runs.parquet`` (or ``runs.csv``; one row per run and law, with ``feasible`` and
``load_ratio``), and the figures ``distributions.png`` and ``error_vs_load.png``.
"""

from __future__ import annotations

import math
from functools import partial
from pathlib import Path

from . import UsageError
from ._common import output_dir
from ._league import league_csv, with_tuned_gains


def add_parser(subparsers) -> None:
    """Register ``compare``."""
    p = subparsers.add_parser("compare", help="league table of the laws on the same random payload schedules")
    p.add_argument("--scenario", required=True, help="base scenario (see `payloadctl list`)")
    p.add_argument("--controllers", default="all", help="all, or comma-separated short names (all)")
    p.add_argument("--gains", default="paper",
                   help="paper (the scenario's), tuned (results/tune/<scenario>_<law>/best.toml) or a folder of "
                        "tune outputs")  # fmt: skip
    p.add_argument("--runs", type=int, default=1000, help="random scenarios, the same for every law (1000)")
    p.add_argument("--seed", type=int, default=2, help="root seed (2: unseen by tune's default seeds 0 and 1)")
    p.add_argument("--objective", default="iae", help="metric of the median, its CI and the cost (iae)")
    p.add_argument("--budget", action="append", default=[], metavar="METRIC=X",
                   help="rank each law at its best Pareto point with METRIC <= X (repeatable)")  # fmt: skip
    p.add_argument("--fronts", default=None, metavar="DIR",
                   help="with --budget: folder of tune --objectives outputs (results/tune)")  # fmt: skip
    p.add_argument("--penalty", type=float, default=1.0, help="cost of an all-failed batch, metric units (1.0)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override as in `payloadctl simulate --set` (repeatable)")  # fmt: skip
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores)")
    p.add_argument("--out", default=None, help="output folder (results/compare/<scenario>_<gains>)")
    p.add_argument("--format", choices=("parquet", "csv"), default=None, help="run table format (parquet)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.set_defaults(func=run)


def _names(text: str, scenario) -> list[str]:
    if text.strip() == "all":
        return list(scenario.controller_names)
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names or len(set(names)) != len(names):
        raise UsageError(f"--controllers={text!r} is not allowed; allowed: all, or distinct names, e.g. smc,afc")
    for c in names:
        if c not in scenario.controller_names:
            raise UsageError(
                f"--controllers contains {c!r}, not a controller of {scenario.name!r}; allowed: all, "
                f"{', '.join(scenario.controller_names)}"
            )
    return names


def resolve(args, scenario, names: list[str]) -> tuple[dict, dict[str, str]]:
    """Controllers to run and where their gains come from."""
    if args.gains == "paper":  # the scenario's own gains: the paper's for the paper's scenarios
        from ..registry import SCENARIOS

        label = "paper" if args.scenario in SCENARIOS else "scenario"
        return {n: scenario.controller(n) for n in names}, {n: label for n in names}
    return with_tuned_gains(args.gains, scenario.name, names, scenario.controller)


def _check(args) -> None:
    if args.runs < 1:
        raise UsageError(f"--runs={args.runs!r} is not allowed; allowed: an integer >= 1")
    if not 0 <= args.seed < 2**63:
        raise UsageError(f"--seed={args.seed!r} is not allowed; allowed: an integer in [0, 2**63)")
    if not (math.isfinite(args.penalty) and args.penalty > 0):
        raise UsageError(f"--penalty={args.penalty!r} is not allowed; allowed: a number > 0 (metric units)")
    if args.threads is not None and args.threads < 1:
        raise UsageError(f"--threads={args.threads!r} is not allowed; allowed: an integer >= 1")


def run(args) -> int:
    """Run every law on the same scenarios, print the Markdown league table, write the tables and figures."""
    from .. import registry
    from .._io import write_text, write_with
    from ..experiments import effort_unit
    from ..montecarlo.table import concatenate_tables, write_table
    from ..tuning.compare import compare, markdown
    from ..tuning.objective import check_objective
    from . import arm_cmds

    if arm_cmds.is_arm(args.scenario):
        if args.budget:
            raise UsageError(f"--budget is not allowed for the arm scenario {args.scenario!r}; allowed: none")
        _check(args)
        return arm_cmds.compare(args)
    scenario = registry.resolve_sets(registry.scenario(args.scenario), args.overrides)
    _check(args)
    check_objective(args.objective)
    budget = None
    if args.budget:
        from . import _pareto

        budgets = _pareto.budgets_from(args.budget)
        if args.controllers.strip() != "all":
            _names(args.controllers, scenario)
        controllers, sources, fronts, picked = _pareto.budget_controllers(args, scenario, budgets)
        names = list(controllers)
        budget = (budgets, fronts, picked)
        label = "budget_" + "_".join(f"{m}{x:g}" for m, x in budgets.items())
    else:
        if args.fronts is not None:
            raise UsageError(f"--fronts={args.fronts!r} without --budget is not allowed; allowed: none")
        names = _names(args.controllers, scenario)
        controllers, sources = resolve(args, scenario, names)
        label = args.gains if args.gains in ("paper", "tuned") else Path(args.gains).name
    out = output_dir(args.out or str(Path("results") / "compare" / f"{scenario.name}_{label}"))
    from ..simulation.warmup import batch, precompile

    precompile([[batch(scenario, n, args.runs)] for n in names])  # a cold cache: one process per law, both cores
    league = compare(scenario, controllers, args.runs, args.seed, args.objective, args.penalty, sources,
                     threads=args.threads)  # fmt: skip
    kind = f"Pareto points within {', '.join(args.budget)}" if budget else f"{args.gains} gains"
    title = (
        f"{scenario.name}, {kind}: {args.runs} random scenarios (seed {args.seed}), "
        f"effort in {effort_unit(scenario)}, total variation (TV) of u in {effort_unit(scenario).split('^')[0]}"
    )
    text = markdown(league, title)
    if budget:
        from ._pareto import budget_text

        text += budget_text(league, budget[0], budget[2], budget[1])
    print(text, end="")
    try:
        write_text(out / "league.md", text)
        if budget:
            from ._pareto import budget_columns

            rows, extra = budget_columns(league, budget[0], budget[2])
            write_text(out / "league.csv", league_csv(rows, extra))
        else:
            write_text(out / "league.csv", league_csv(league.rows))
        written = [out / "league.md", out / "league.csv"]
        written.append(write_table(out / "runs", concatenate_tables(league.tables.values()), args.format))
        if not args.no_figures:
            import matplotlib

            matplotlib.use("Agg")
            from ..plotting.compare import error_against_load, feasible_distributions

            for stem, fig in (
                ("distributions", feasible_distributions(league.tables)),
                ("error_vs_load", error_against_load(league.tables, args.objective)),
            ):
                write_with(out / f"{stem}.png", partial(fig.savefig, format="png", dpi=120))
                written.append(out / f"{stem}.png")
            if budget:
                from ._pareto import fronts_figure

                written.append(fronts_figure(out / "fronts.png", scenario.name, args.objective, *budget))
    except OSError as exc:
        raise UsageError(f"--out={str(out)!r} cannot be written: {exc.strerror or exc}") from None
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
