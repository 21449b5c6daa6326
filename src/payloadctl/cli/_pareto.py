"""``tune --objectives`` (a multi-objective study) and ``compare --budget`` (each law at its best point in budget)."""

from __future__ import annotations

import argparse
import math
import sys
from functools import partial
from pathlib import Path

from . import UsageError
from ._common import output_dir, run_study

FRONT_ROOT = Path("results") / "tune"
"""Where ``compare --budget`` looks for fronts by default: ``payloadctl tune``'s default output folders."""


def objectives_from(text: str) -> tuple[str, ...]:
    """``--objectives M1,M2[,M3]`` as names, checked (one-line UsageError naming the value and what is allowed)."""
    from ..tuning.pareto import check_objectives

    names = tuple(n.strip() for n in text.split(","))
    if any(not n for n in names):
        raise UsageError(
            f"--objectives={text!r} is not allowed; allowed: two or three metric names, e.g. iae,total_variation"
        )
    try:
        return check_objectives(names)
    except ValueError as exc:
        raise UsageError(f"--{exc}") from None


def pareto_config(args, base_config):
    """The :class:`~payloadctl.tuning.pareto.ParetoConfig` of ``tune --objectives`` (validated)."""
    from ..tuning.pareto import ParetoConfig, check_config, parse_bound

    if args.objective is not None:
        raise UsageError(f"--objective={args.objective!r} with --objectives is not allowed; allowed: one of the two")
    objectives = objectives_from(args.objectives)
    constraints = tuple(parse_bound(text) for text in args.constraint)
    names = [n for n, _ in constraints]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise UsageError(f"--constraint names {twice!r} twice; allowed: each metric once")
    sampler = args.sampler or "nsga2"
    if sampler not in ("nsga2", "tpe"):
        raise UsageError(f"--sampler={sampler!r} with --objectives is not allowed; allowed: nsga2, tpe")
    population = 20 if args.population is None else args.population
    if population < 2:
        raise UsageError(f"--population={population!r} is not allowed; allowed: an integer >= 2")
    single = base_config(argparse.Namespace(**{**vars(args), "sampler": "tpe", "objective": "iae"}))
    config = ParetoConfig(
        single.scenario,
        single.controller,
        objectives,
        constraints,
        single.trials,
        single.runs,
        single.seed,
        single.penalty,
        sampler,
        population,
        single.space,
    )
    check_config(config)
    return config


def tune(args, base_config, make_client) -> int:
    """Run the multi-objective study; print and write its front (pareto.csv, pareto.toml, pareto.png).

    ``base_config(args)`` validates the options a single-objective study shares; ``make_client(address)`` gives
    the Dask client of ``--scheduler`` (or None).
    """
    from ..tuning.pareto import tune_pareto
    from ..tuning.pareto_output import write_front

    config = pareto_config(args, base_config)
    c = config
    out = output_dir(args.out or str(FRONT_ROOT / f"{c.scenario.name}_{c.controller}_pareto"))
    bars: list = []

    def progress(done: int) -> None:
        if not bars:
            from tqdm import tqdm

            bars.append(tqdm(total=c.trials, unit="trial", desc=f"tune {c.controller} (pareto)", file=sys.stderr))
        bars[0].n = done
        bars[0].refresh()

    client = make_client(args.scheduler)
    report = run_study(tune_pareto, c, out, args, client, bars, progress)
    bounds = ", ".join(f"{k}<={x:g}" for k, x in c.bounds().items())
    print(
        f"tune {c.controller} on {c.scenario.name}: {len(report.trials)} trials ({report.computed} computed now) of "
        f"{c.runs} runs, seed {c.seed}, objectives {','.join(c.objectives)}, constraints {bounds}, "
        f"sampler {c.sampler}"
    )
    print(front_text(report.front, c.objectives, list(c.resolved_space())))
    if not report.front:
        print("no trial satisfies every constraint: the front is empty (loosen --constraint)")
    try:
        written = write_front(out, report)
        if not args.no_figure and report.front:
            written.append(
                _figure(
                    out / "pareto.png",
                    {c.controller: report.front},
                    c.objectives,
                    papers={c.controller: report.paper},
                    title=f"{c.controller} on {c.scenario.name}: Pareto front, {c.runs} runs",
                )
            )
    except OSError as exc:
        raise UsageError(f"--out={str(out)!r} cannot be written: {exc.strerror or exc}") from None
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def front_text(rows: list[dict], objectives, gains: list[str]) -> str:
    """The front as a Markdown table: gains, training and held-out objectives."""
    head = ["trial", *gains, *objectives, *(f"held-out {o}" for o in objectives), "failed"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [
            str(r["trial"]),
            *(f"{r[g]:.4g}" for g in gains),
            *(f"{r[o]:.4g}" for o in objectives),
            *(f"{r.get('heldout_' + o, math.nan):.4g}" for o in objectives),
            f"{r['failed']:.0f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _figure(path: Path, fronts: dict, objectives, **kw) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    from .._io import write_with
    from ..plotting.pareto import pareto_fronts

    fig = pareto_fronts(fronts, objectives[1], objectives[0], **kw)
    write_with(path, partial(fig.savefig, format="png", dpi=120))
    return path


def budgets_from(texts: list[str]) -> dict[str, float]:
    """``--budget METRIC=X`` (repeatable) as metric -> budget; one-line UsageError for a bad one."""
    from ..tuning.pareto import parse_bound

    out: dict[str, float] = {}
    for text in texts:
        name, bound = parse_bound(text, "--budget")
        if name in out:
            raise UsageError(f"--budget names {name!r} twice; allowed: each metric once")
        out[name] = bound
    return out


def budget_controllers(args, scenario, budgets: dict[str, float]) -> tuple[dict, dict, dict, dict]:
    """Each law at the best point of its front within ``budgets``.

    The fronts are the ``pareto.toml`` files of ``tune --objectives`` in ``--fronts`` (default
    :data:`FRONT_ROOT`) and its sub-folders tuned on the scenario whose objectives hold ``--objective`` and every
    budget metric. Returns ``(controllers, gains column, fronts, picked rows)``; laws without a point within the
    budgets are left out (named on stdout).
    """
    import dataclasses

    from ..tuning.pareto_output import find_fronts, within_budget

    if args.gains != "paper":
        raise UsageError(f"--gains={args.gains!r} with --budget is not allowed; allowed: --fronts DIR (the fronts)")
    folder = Path(args.fronts) if args.fronts else FRONT_ROOT
    if not folder.is_dir():
        raise UsageError(f"--fronts={str(folder)!r} is not a folder; allowed: a folder of tune --objectives outputs")
    wanted = {args.objective, *budgets}
    found = {}
    for law, studies in find_fronts(folder, scenario.name).items():
        fits = [f for f in studies if wanted <= set(f[0]["objectives"])]
        if len(fits) > 1:
            raise UsageError(
                f"--fronts: {fits[0][2]} and {fits[1][2]} both hold {law!r} on {scenario.name!r} with "
                f"{', '.join(sorted(wanted))}; allowed: one"
            )
        if fits:
            found[law] = fits[0]
    if args.controllers.strip() == "all":
        names = [n for n in scenario.controller_names if n in found]
    else:
        names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    missing = [n for n in names if n not in found]
    if missing or not names:
        raise UsageError(
            f"--budget: no front of {', '.join(map(repr, missing)) or 'any law'} on {scenario.name!r} "
            f"with objectives {', '.join(sorted(wanted))} in {str(folder)!r}; allowed: run `payloadctl "
            f"tune --scenario {scenario.name} --controller {(missing or ['smc'])[0]} --objectives "
            f"{','.join(sorted(wanted))}` first (found: {', '.join(found) or 'none'})"
        )
    controllers: dict = {}
    sources: dict[str, str] = {}
    fronts: dict[str, list] = {}
    picked: dict[str, dict] = {}
    for n in names:
        meta, rows, path = found[n]
        fronts[n] = rows
        pick = within_budget(rows, args.objective, budgets)
        if pick is None:
            least = {m: min((r[m] for r in rows), default=math.nan) for m in budgets}
            spent = ", ".join(f"{m} {x:.4g}" for m, x in least.items())
            print(f"{n}: no point of {path} within the budget (least {spent}): left out")
            continue
        own = scenario.controller(n).tunable()
        gains = {k: float(x) for k, x in pick.items() if k in own}
        try:
            controllers[n] = dataclasses.replace(scenario.controller(n), **gains)
        except (TypeError, ValueError) as exc:
            raise UsageError(f"--fronts file {str(path)!r} does not fit {n!r}: {exc}") from None
        picked[n] = pick
        spent = ", ".join(f"{m}={pick[m]:.4g}" for m in budgets)
        sources[n] = f"pareto trial {pick['trial']} ({spent}): " + ", ".join(f"{k}={x:.4g}" for k, x in gains.items())
    if not controllers:
        raise UsageError(
            f"--budget {', '.join(f'{m}={x:g}' for m, x in budgets.items())}: no law has a point of its "
            "front within it; allowed: a larger budget"
        )
    return controllers, sources, fronts, picked


def budget_columns(league, budgets: dict[str, float], picked: dict[str, dict]) -> tuple[list[dict], tuple]:
    """The league's rows with, per budget metric, the picked point's training value (``training_<metric>``) and
    the median over this league's completed feasible runs (``league_<metric>``), and the extra column names."""
    import numpy as np

    extra: list[str] = []
    for m in budgets:
        extra += [f"training_{m}", f"league_{m}"]
    rows = []
    for r in league.rows:
        t = league.tables[r["controller"]]
        keep = (np.asarray(t["status"]) == "OK") & np.asarray(t["feasible"], bool)
        row = dict(r)
        for m in budgets:
            x = np.asarray(t[m], float)[keep]
            x = x[np.isfinite(x)]
            row[f"training_{m}"] = float(picked[r["controller"]][m])
            row[f"league_{m}"] = float(np.median(x)) if x.size else math.nan
        rows.append(row)
    return rows, tuple(extra)


def budget_text(league, budgets: dict[str, float], picked: dict[str, dict], fronts: dict) -> str:
    """Markdown lines: per law, each budget metric on the training runs and on this league's runs; the laws
    left out."""
    rows, _ = budget_columns(league, budgets, picked)
    lines = [""]
    left = [n for n in fronts if n not in picked]
    if left:
        lines.append(f"Left out (no point of the front within the budget): {', '.join(left)}.")
    for m, bound in budgets.items():
        cells = ", ".join(
            f"{r['controller']} {r[f'training_{m}']:.4g} (league median {r[f'league_{m}']:.4g})" for r in rows
        )
        lines.append(f"Budget {m} <= {bound:g} (training values of the picked points): {cells}.")
    return "\n".join(lines) + "\n"


def fronts_figure(path: Path, scenario: str, objective: str, budgets: dict, fronts: dict, picked: dict) -> Path:
    """``fronts.png``: every law's front, ``objective`` against the first budget metric, on the same axes."""
    x = next(iter(budgets))
    title = f"{scenario}: Pareto fronts (ring: the point picked within the budget)"
    return _figure(path, fronts, (objective, x), budgets=budgets, chosen=picked, title=title)
