"""``payloadctl montecarlo``: controllers over thousands of random payload schedules, set-points and model errors.

Writes into ``--out``: ``runs.parquet`` (or ``runs.csv`` without pyarrow; one row per run and controller),
``summary.json`` and ``summary.csv`` (per controller: median, 5th/95th percentile and bootstrap interval of the
median of each metric, divergence rate), and the figures ``distributions.png`` and ``error_vs_payload.png``.
"""

from __future__ import annotations

import math
from functools import partial

from . import UsageError
from ._common import json_number, output_dir

_SHOWN = ("max_abs_error", "iae", "steady_state_error", "control_effort", "input_limit_share")


def add_parser(subparsers) -> None:
    """Register ``montecarlo``."""
    p = subparsers.add_parser("montecarlo", help="compare controllers over random payloads, set-points, model errors")
    p.add_argument("--controllers", default="smc,afc", help="comma-separated controller short names (smc,afc)")
    p.add_argument("--runs", type=int, default=1000, help="random scenarios per controller (>= 1)")
    p.add_argument("--seed", type=int, default=1, help="root seed; run i is the same for any --runs >= i + 1")
    p.add_argument("--scenario", default="paper_va", help="base scenario (see `payloadctl list`)")
    p.add_argument("--parameter-spread", type=float, default=None,
                   help="+- relative plant perturbation (0.2; not for arm scenarios)")  # fmt: skip
    p.add_argument("--noise-std", type=float, default=0.0, help="sensor noise on x1, rad (0)")
    p.add_argument("--chunk", type=int, default=2000, help="runs per batch between progress updates (2000)")
    p.add_argument("--threads", type=int, default=None, help="worker threads (default: all cores)")
    p.add_argument("--out", default="results/montecarlo", help="output folder (results/montecarlo)")
    p.add_argument("--format", choices=("parquet", "csv"), default=None, help="run table format (default: parquet)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _scenario(name: str):
    try:
        from .. import registry
    except ImportError:  # pragma: no cover - the registry is part of the package
        from .. import scenarios

        table = {"paper_va": scenarios.paper_va, "paper_vb": scenarios.paper_vb}
        if name not in table:
            raise UsageError(f"--scenario={name!r} is not known; allowed: {', '.join(table)}") from None
        return table[name]()
    return registry.scenario(name)


DEFAULT_SPREAD = 0.2
"""``--parameter-spread`` when not given."""

MAX_RUNS = 1_000_000
"""Largest ``--runs`` per controller: a V-A run costs about 1e5 scenario-steps, so a million runs is about half an
hour of both cores; the same kind of cap as a sweep's ``MAX_POINTS``."""


def _check(args, scenario) -> list[str]:
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not names or len(set(names)) != len(names):
        raise UsageError(f"--controllers={args.controllers!r} is not allowed; allowed: distinct names, e.g. smc,afc")
    for c in names:
        if c not in scenario.controller_names:
            raise UsageError(
                f"--controllers contains {c!r}, not a controller of {scenario.name!r}; allowed: "
                f"{', '.join(scenario.controller_names)}"
            )
    _check_common(args)
    if args.parameter_spread is None:
        args.parameter_spread = DEFAULT_SPREAD
    if not (math.isfinite(args.parameter_spread) and 0 <= args.parameter_spread < 1):
        raise UsageError(f"--parameter-spread={args.parameter_spread!r} is not allowed; allowed: a number in [0, 1)")
    if not (math.isfinite(args.noise_std) and args.noise_std >= 0):
        raise UsageError(f"--noise-std={args.noise_std!r} is not allowed; allowed: a number >= 0 (rad)")
    return names


def _check_common(args) -> None:
    """The options every scenario checks the same way: runs, chunk, seed, threads."""
    if not 1 <= args.runs <= MAX_RUNS:
        raise UsageError(
            f"--runs={args.runs!r} is not allowed; allowed: an integer in [1, {MAX_RUNS}] (split a bigger study "
            "into several, with --seed and the same spec)"
        )
    if args.chunk < 1:
        raise UsageError(f"--chunk={args.chunk!r} is not allowed; allowed: an integer >= 1")
    if not 0 <= args.seed < 2**63:
        raise UsageError(f"--seed={args.seed!r} is not allowed; allowed: an integer in [0, 2**63)")
    if args.threads is not None and args.threads < 1:
        raise UsageError(f"--threads={args.threads!r} is not allowed; allowed: an integer >= 1")


def summary_lines(summaries: dict[str, dict[str, float]]) -> list[str]:
    """The printed summary table: one row per controller and metric; ``!`` after the ``input_limit_share`` row of a
    law whose median share at the input limit is above :data:`payloadctl.tuning.compare.INPUT_LIMIT_MARK`."""
    from ..tuning.compare import INPUT_LIMIT_MARK

    lines = [f"{'controller':<10} {'metric':<20} {'median [95% CI]':>34} {'p5':>11} {'p95':>11}"]
    for name, s in summaries.items():
        for m in _SHOWN:
            ci = f"{s[m + '_median']:.4g} [{s[m + '_median_ci_low']:.4g}, {s[m + '_median_ci_high']:.4g}]"
            mark = " !" if m == "input_limit_share" and s[m + "_median"] > INPUT_LIMIT_MARK else ""
            lines.append(f"{name:<10} {m:<20} {ci:>34} {s[m + '_p5']:>11.4g} {s[m + '_p95']:>11.4g}{mark}")
        lines.append(f"{name:<10} {'divergence_rate':<20} {s['divergence_rate']:>34.4f}  ({int(s['diverged'])} runs)")
        failed, infeasible = int(s["failed"]), int(s["infeasible"])
        feasible = int(s["runs"]) - infeasible
        lines.append(
            f"{name:<10} {'  failure_rate':<20} {s['failure_rate']:>34.4f}  ({failed} of {feasible} feasible runs lost)"
        )
        lines.append(
            f"{name:<10} {'  infeasible_rate':<20} {s['infeasible_rate']:>34.4f}  ({infeasible} of {int(s['runs'])} "
            "runs no admissible input could hold)"
        )
    return lines


def _write_summary(out, summaries, meta) -> list:
    import csv
    import io

    from .._io import write_json, write_text

    write_json(
        out / "summary.json",
        {**meta, "summary": {c: {k: json_number(v) for k, v in s.items()} for c, s in summaries.items()}},
    )
    keys = list(next(iter(summaries.values())))
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["controller", *keys])
    for c, s in summaries.items():
        w.writerow([c, *(repr(s[k]) for k in keys)])
    write_text(out / "summary.csv", buf.getvalue())
    return [out / "summary.json", out / "summary.csv"]


def run(args) -> int:
    """Run the Monte Carlo, print the summary table, write the tables and figures."""
    from ..montecarlo import RandomSpec, monte_carlo
    from ..montecarlo.table import concatenate_tables, write_table
    from . import arm_cmds

    if arm_cmds.is_arm(args.scenario):
        _check_common(args)
        return arm_cmds.montecarlo(args)
    scenario = _scenario(args.scenario)
    names = _check(args, scenario)
    out = output_dir(args.out)
    spec = RandomSpec.for_scenario(scenario, args.parameter_spread, args.noise_std)
    from ..simulation.warmup import batch, precompile

    precompile([[batch(scenario, n, min(args.chunk, args.runs), spec)] for n in names])  # one process per law
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=args.runs * len(names), unit="run", desc=f"montecarlo {scenario.name}")
        progress = bar.update
    else:
        bar, progress = None, None
    try:
        result = monte_carlo(scenario, names, args.runs, args.seed, spec, args.chunk, args.threads, progress)
    finally:
        if bar is not None:
            bar.close()
    summaries = result.summaries()
    print(f"{scenario.name}: {args.runs} runs per controller, seed {args.seed}")
    print("\n".join(summary_lines(summaries)))
    meta = {
        "scenario": scenario.name,
        "controllers": names,
        "runs": args.runs,
        "seed": args.seed,
        "spec": {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(spec).items()},
    }
    written = [write_table(out / "runs", concatenate_tables(result.tables.values()), args.format)]
    written += _write_summary(out, summaries, meta)
    if not args.no_figures:
        import matplotlib

        matplotlib.use("Agg")
        from .._io import write_with
        from ..plotting.montecarlo import error_against_payload, metric_distributions

        for stem, fig in (
            ("distributions", metric_distributions(result.tables)),
            ("error_vs_payload", error_against_payload(result.tables)),
        ):
            path = out / f"{stem}.png"
            write_with(path, partial(fig.savefig, format="png", dpi=120))
            written.append(path)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
