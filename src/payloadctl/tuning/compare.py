"""A league table: every law of a scenario on the same random scenarios, ranked by the tuning cost.

Per law, over the ``runs`` variations of :func:`payloadctl.montecarlo.variations` (common random numbers):
the median of the objective (IAE by default) over its completed feasible runs with a percentile-bootstrap
confidence interval, the 95th percentile of max|e|, the median control effort and total variation of u
(chattering), the median share of the samples at which the input sat at its limit
(``input_limit_share``, marked ``!`` above :data:`INPUT_LIMIT_MARK`), the *failed* rate (runs that diverged
although the true plant could hold their payloads: the law's fault) and the *infeasible* rate (runs no admissible
input could hold, see :mod:`payloadctl.feasibility`: physics, decided per run before any law runs, so the same for
every law).
Laws are ranked by ``cost = median + penalty * failed / feasible``, the cost :mod:`payloadctl.tuning.objective`
minimises; ``ties`` lists the laws whose confidence intervals of the median overlap.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..feasibility import variation_load_and_feasibility
from ..montecarlo import RandomSpec, bootstrap_median_interval, largest_payload, variations
from ..montecarlo.generate import prepare_variations
from ..montecarlo.table import runs_table
from ..simulation.batch import BatchLike, submit_cases, worker_count
from .objective import check_objective

COLUMNS = (
    "rank", "controller", "gains", "cost", "median", "ci_low", "ci_high", "ties", "max_abs_error_p95",
    "control_effort_median", "total_variation_median", "input_limit_share_median", "failed_rate", "infeasible_rate",
    "completed", "feasible", "runs",
)  # fmt: skip
"""Columns of a league table (``median``, ``ci_low``, ``ci_high`` are the objective's, its unit)."""

INPUT_LIMIT_MARK = 0.2
"""Median share of the samples at the input limit (``input_limit_share_median``) above which a league table marks a
law (``!`` in its "at limit" column): 0.2. A law at its limit for a fifth of its samples in a typical run is not the law
its design describes (its linear or sliding behaviour holds only off the limit), and its result leans on the limit:
a larger load or error than the league's leaves it no authority. A single run warns only above the stricter
:data:`payloadctl.simulation.INPUT_LIMIT_SHARE` (0.5): there the law sits at the limit most of the time."""


@dataclass(frozen=True)
class League:
    """Outcome of :func:`compare`.

    Attributes
    ----------
    rows : list of dict
        One per law, best first, keys :data:`COLUMNS`.
    tables : dict[str, dict]
        Per-run columns of each law (:func:`payloadctl.montecarlo.table.runs_table` plus ``feasible`` and
        ``load_ratio``).
    objective : str
    runs, seed : int
    """

    rows: list
    tables: dict
    objective: str
    runs: int
    seed: int


def _quantile(x: np.ndarray, q: float) -> float:
    return float(np.percentile(x, q)) if x.size else math.nan


def league_rows(
    results: Mapping[str, BatchLike],
    feasible,
    objective: str = "iae",
    penalty: float = 1.0,
    gains: dict[str, str] | None = None,
    confidence: float = 0.95,
    resamples: int = 1000,
    seed: int = 0,
) -> list[dict]:
    """The ranked league table of batches run on the same scenarios.

    Parameters
    ----------
    results : dict[str, BatchResult]
        Law short name -> its batch (or anything with its ``len``, ``ok``, ``status`` and ``column``: an arm
        batch with its joints summed), run ``i`` of every batch on the same scenario ``i``.
    feasible : array of bool, shape (runs,)
        Per run: whether its true plant can hold its payloads (:func:`payloadctl.feasibility.feasible`).
    objective : str
        Metric of :data:`payloadctl.metrics.NAMES` for the median, its interval and the cost.
    penalty : float
        Cost of diverged feasible runs, metric units (see the module docstring).
    gains : dict[str, str] or None
        Law -> where its gains come from ("paper", "scenario", a file), shown in the ``gains`` column; a law
        without an entry shows "given".
    confidence, resamples, seed :
        Bootstrap of the median (:func:`payloadctl.montecarlo.bootstrap_median_interval`).

    Returns
    -------
    list of dict
        Keys :data:`COLUMNS`, sorted by cost (ties broken by name); rates are fractions of all runs:
        ``failed_rate`` the feasible runs the law lost, ``infeasible_rate`` the infeasible runs (the same in every
        row).
    """
    check_objective(objective)
    v.positive("penalty", penalty)
    feas = np.asarray(feasible, bool)
    rows: list[dict] = []
    for name, res in results.items():
        if len(res) != feas.size:
            raise ValueError(f"results[{name!r}] has {len(res)} runs; allowed: {feas.size} (one per scenario)")
        ok = res.ok
        keep = ok & feas
        x = res.column(objective)[keep]
        x = x[np.isfinite(x)]
        failed = int((~ok & feas).sum())
        median = float(np.median(x)) if x.size else math.nan
        lo, hi = bootstrap_median_interval(x, confidence, resamples, seed)
        n_feasible = int(feas.sum())
        cost = (median if x.size else penalty) + (penalty * failed / n_feasible if n_feasible else 0.0)
        rows.append(
            {
                "controller": name,
                "gains": (gains or {}).get(name, "given"),
                "cost": float(cost),
                "median": median,
                "ci_low": lo,
                "ci_high": hi,
                "max_abs_error_p95": _quantile(res.column("max_abs_error")[keep], 95),
                "control_effort_median": _quantile(res.column("control_effort")[keep], 50),
                "total_variation_median": _quantile(res.column("total_variation")[keep], 50),
                "input_limit_share_median": _quantile(res.column("input_limit_share")[keep], 50),
                "failed_rate": failed / feas.size,
                "infeasible_rate": int((~feas).sum()) / feas.size,
                "completed": int(ok.sum()),
                "feasible": n_feasible,
                "runs": int(feas.size),
            }
        )
    rows.sort(key=lambda r: (math.inf if math.isnan(r["cost"]) else r["cost"], r["controller"]))
    for i, r in enumerate(rows):
        r["rank"] = i + 1
        r["ties"] = ",".join(o["controller"] for o in rows if o is not r and _overlap(r, o))
    return [{k: r[k] for k in COLUMNS} for r in rows]


def _overlap(a: dict, b: dict) -> bool:
    vals = (a["ci_low"], a["ci_high"], b["ci_low"], b["ci_high"])
    return not any(math.isnan(x) for x in vals) and a["ci_low"] <= b["ci_high"] and b["ci_low"] <= a["ci_high"]


def compare(
    scenario,
    controllers: dict,
    runs: int,
    seed: int,
    objective: str = "iae",
    penalty: float = 1.0,
    gains: dict[str, str] | None = None,
    spec: RandomSpec | None = None,
    threads: int | None = None,
) -> League:
    """Run every law on the same ``runs`` random variations of ``scenario`` and rank them.

    Parameters
    ----------
    scenario : Scenario
    controllers : dict[str, controller]
        Law short name -> the controller to run (the scenario's own, or one with tuned gains).
    runs, seed : int
        Monte Carlo size and root seed (:func:`payloadctl.montecarlo.variations`).
    objective, penalty, gains :
        As :func:`league_rows`; without ``gains``, the column says "paper" for the paper's scenarios (their
        registered names) and "scenario" for another scenario's own gains.
    spec : RandomSpec or None
        Distributions (default :meth:`~payloadctl.montecarlo.RandomSpec.for_scenario`).
    threads : int or None
        numba threads (default: all cores).
    """
    v.positive_int("runs", runs)
    check_objective(objective)
    if not controllers:
        raise ValueError("controllers={} is not allowed; allowed: at least one law")
    spec = RandomSpec.for_scenario(scenario) if spec is None else spec
    var = variations(scenario, runs, seed, spec)
    ratio, feas = (np.array(c) for c in zip(*(variation_load_and_feasibility(scenario, x) for x in var), strict=True))
    largest = [largest_payload(x, scenario) for x in var]
    results, tables = {}, {}
    workers = worker_count(threads)
    with ThreadPoolExecutor(max_workers=workers) as pool:  # every law's batch on one pool, back to back
        pending = {
            name: submit_cases(prepare_variations(scenario.with_controller(name, c), name, var), pool, workers)
            for name, c in controllers.items()
        }
        for name, batch in pending.items():
            results[name] = batch.result()
            tables[name] = {**runs_table(name, results[name], var, largest, 0), "feasible": feas, "load_ratio": ratio}
    if gains is None:
        from ..scenarios import PAPER_NAMES

        label = "paper" if scenario.name in PAPER_NAMES else "scenario"
        gains = {name: label for name in controllers}
    rows = league_rows(results, feas, objective, penalty, gains)
    return League(rows=rows, tables=tables, objective=objective, runs=runs, seed=seed)


def _fmt(x, digits: int = 4) -> str:
    return "n/a" if isinstance(x, float) and math.isnan(x) else f"{x:.{digits}g}"


def limit_cell(share: float) -> str:
    """The "at limit" cell of a league table: the median share at the input limit in whole per cent (``<1 %`` for a
    share above 0 that rounds to 0), ``!`` after it above :data:`INPUT_LIMIT_MARK` (``n/a`` when no run completed)."""
    if math.isnan(share):
        return "n/a"
    text = "<1 %" if 0.0 < share < 0.005 else f"{100 * share:.0f} %"
    return text + (" !" if share > INPUT_LIMIT_MARK else "")


def markdown(league, title: str = "", unit: str = "rad", objective: str | None = None) -> str:
    """The league table in Markdown: one row per law, best first.

    Parameters
    ----------
    league : League or list of dict
        A :func:`compare` result, or the rows :func:`league_rows` returns.
    title : str
    unit : str
        The objective's unit.
    objective : str or None
        The objective's name in the header (default: the League's, or ``iae`` for rows).

    The "at limit" column is the median share of the samples at which the input sat at its limit,
    with ``!`` above :data:`INPUT_LIMIT_MARK` (:func:`limit_cell`).
    """
    rows = league.rows if isinstance(league, League) else list(league)
    obj = objective or (league.objective if isinstance(league, League) else "iae")
    head = (
        f"| rank | law | gains | cost | median {obj} [95 % CI] ({unit}) | CI overlaps | p95 max\\|e\\| (rad) | "
        "effort | TV of u | at limit | failed | infeasible | completed |"
    )
    lines = [f"{title}\n" if title else "", head, "|" + "---|" * 13]
    for r in rows:
        ci = f"{_fmt(r['median'])} [{_fmt(r['ci_low'])}, {_fmt(r['ci_high'])}]"
        lines.append(
            f"| {r['rank']} | {r['controller']} | {r['gains']} | {_fmt(r['cost'])} | {ci} | {r['ties'] or '-'} | "
            f"{_fmt(r['max_abs_error_p95'])} | {_fmt(r['control_effort_median'])} | "
            f"{_fmt(r['total_variation_median'])} | {limit_cell(r['input_limit_share_median'])} | "
            f"{100 * r['failed_rate']:.1f} % | "
            f"{100 * r['infeasible_rate']:.1f} % | {r['completed']}/{r['runs']} |"
        )
    return "\n".join(line for line in lines if line) + "\n"
