"""League rows of learned policies (several training seeds) beside the laws, with rliable-style statistics.

Every law and every policy file runs the same ``--runs`` Monte Carlo scenarios of ``--scenario`` (seed ``--seed``,
``RandomSpec.for_scenario``: payloads, set-points, plant parameters +-20 %, as ``payloadctl compare``).
``--laws all`` is every law of ``payloadctl.laws`` with a default for the scenario's plant, in the law list's order
(on the paper's scenarios: ``policy`` is the shipped policy file of the scenario). ``--payload-scale`` multiplies
both ends of the payload range: 2 and 5 take the laws, and the policies, out of the distribution they were designed
or trained on.

A scenario is infeasible when no admissible input can hold one of its payloads (``feasibility.variation_feasible``,
decided before any law runs): it is counted per scale, and what a law does on it is reported apart (the infeasible
runs it completed), never as its failure. The feasible scenarios are split into ``--strata`` groups by their largest
payload (fewer when fewer are feasible), the tasks of a stratified bootstrap. Per method: the median IAE of the
completed feasible runs, the failure rate of the feasible runs, the interquartile mean (IQM) of the IAE over (seed,
scenario) with a 95 % stratified-bootstrap interval (runs resampled within each stratum; a failed run scores
``--fail-score`` rad, the error bound's order, so failures count against a method), the probability that a run of
the method has a lower score than a run of ``--versus`` on the same stratum (averaged over strata), the infeasible
runs it completed (the servo, without state bounds, may sag under a load it cannot hold and still complete within
the error bound of pi rad; the arm leaves (0, pi) rad and is lost) with their median IAE, and the wall time of its
runs (with the kernels' compilation on a first run). With no feasible scenario these statistics are empty (``-``).

The table is printed as Markdown; ``--csv FILE`` writes it as CSV too (one row per method, numbers unrounded).

Usage::

    python benchmarks/league_learned.py --laws all [--policies a/policy.npz,b/policy.npz --label ppo]
        [--scenario paper_va] [--runs 200] [--seed 2] [--strata 4] [--payload-scale 2] [--csv league.csv]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
import warnings
from dataclasses import dataclass, replace

import numpy as np

from payloadctl import laws, registry
from payloadctl.controllers.policy import LearnedPolicy
from payloadctl.feasibility import variation_feasible
from payloadctl.learning.stats import interquartile_mean, probability_of_improvement, stratified_bootstrap
from payloadctl.montecarlo import RandomSpec, variations
from payloadctl.montecarlo.generate import largest_payload, run_variations

COLUMNS = (
    "scenario",
    "payload_scale",
    "payload_low_kg",
    "payload_high_kg",
    "seed",
    "runs",
    "feasible",
    "infeasible",
    "method",
    "source",
    "seeds",
    "completed_feasible",
    "failed_feasible",
    "failed_share",
    "median_iae_rad",
    "iqm_iae_rad",
    "iqm_low_rad",
    "iqm_high_rad",
    "versus",
    "p_better",
    "completed_infeasible",
    "median_iae_infeasible_rad",
    "wall_s",
)
"""The CSV's columns: one row per method (shares in [0, 1], NaN where no feasible scenario defines them)."""


def law_names(scenario, text: str) -> list[str]:
    """The laws a league runs: ``all`` or a comma-separated list of the scenario's controllers.

    Parameters
    ----------
    scenario : Scenario
    text : str
        ``all``: every law of :func:`payloadctl.laws.all_laws` with a default for the scenario's plant, in the
        list's order (``payloadctl.laws.controllers_for``); else distinct names of the scenario's controllers.

    Returns
    -------
    list of str

    Raises
    ------
    ValueError
        For an empty list, a repeated name or a name the scenario has no controller of.
    """
    if text.strip() == "all":
        return [name for name, _ in laws.controllers_for(scenario.plant)]
    names = [n.strip() for n in text.split(",") if n.strip()]
    allowed = f"all, or distinct names of {', '.join(scenario.controller_names)}"
    if not names or len(set(names)) != len(names):
        raise ValueError(f"--laws={text!r} is not allowed; allowed: {allowed}")
    for name in names:
        if name not in scenario.controller_names:
            raise ValueError(f"--laws contains {name!r}, not a controller of {scenario.name!r}; allowed: {allowed}")
    return names


@dataclass(frozen=True)
class Draw:
    """The scenarios of one league: the variations, their feasibility and bootstrap stratum."""

    spec: RandomSpec
    payload_scale: float
    runs: list
    feasible: np.ndarray
    stratum: np.ndarray
    strata: int


def draw(scenario, runs: int, seed: int, payload_scale: float, strata: int) -> Draw:
    """``runs`` variations of ``scenario`` (seed ``seed``) with the payload range times ``payload_scale``.

    The feasible ones fall in ``min(strata, feasible)`` groups of about equal size by their largest payload (kg).
    """
    spec = RandomSpec.for_scenario(scenario)
    spec = replace(spec, payload_low=spec.payload_low * payload_scale, payload_high=spec.payload_high * payload_scale)
    varied = variations(scenario, runs, seed, spec)
    feasible = np.array([variation_feasible(scenario, v) for v in varied], dtype=bool)
    load = np.array([largest_payload(v, scenario) for v in varied])
    used = min(strata, int(feasible.sum()))
    edges = np.quantile(load[feasible], np.linspace(0, 1, used + 1)[1:-1]) if used else np.empty(0)
    return Draw(spec, payload_scale, varied, feasible, np.searchsorted(edges, load), used)


@dataclass
class Method:
    """One row of the league: a law, or the policy files of a label (one entry per training seed)."""

    name: str
    source: str
    entries: list  # (iae per run, ok per run) per seed
    wall: float = 0.0


def run_methods(scenario, names, policies, label: str, runs: list, threads: int | None) -> list[Method]:
    """Every law of ``names`` and every policy file of ``policies`` on ``runs``, each timed (wall, s)."""
    out = []
    for name in names:
        controller = scenario.controller(name)
        t0 = time.perf_counter()
        r = run_variations(scenario, name, runs, threads)
        source = controller.source if isinstance(controller, LearnedPolicy) else "law default"
        out.append(Method(name, source, [(r.column("iae"), r.ok)], time.perf_counter() - t0))
    if policies:
        method = Method(label, ";".join(policies), [])
        for path in policies:
            t0 = time.perf_counter()
            pol = LearnedPolicy.from_file(path)
            r = run_variations(scenario.with_controller(label, pol), label, runs, threads)
            method.entries.append((r.column("iae"), r.ok))
            method.wall += time.perf_counter() - t0
        out.append(method)
    return out


def league_rows(scenario, d: Draw, methods: list[Method], versus: str, fail_score: float, seed: int) -> list[dict]:
    """The league's rows (:data:`COLUMNS`), one per method, in the order of ``methods``."""
    by_name = {m.name: m for m in methods}

    def scores(m: Method) -> list[np.ndarray]:
        """Per stratum: the scores of every (seed, feasible scenario) of the stratum."""
        return [
            np.concatenate([np.where(ok, iae, fail_score)[d.feasible & (d.stratum == s)] for iae, ok in m.entries])
            for s in range(d.strata)
        ]

    n_feasible = int(d.feasible.sum())
    rows = []
    for m in methods:
        iae = np.concatenate([i[d.feasible] for i, _ in m.entries])
        ok = np.concatenate([o[d.feasible] for _, o in m.entries])
        held_rest = np.concatenate([o[~d.feasible] for _, o in m.entries])
        iae_rest = np.concatenate([i[~d.feasible] for i, _ in m.entries])[held_rest]
        point = lo = hi = p_better = math.nan
        if d.strata:
            point, lo, hi = stratified_bootstrap(scores(m), interquartile_mean, reps=2000, seed=0)
            pairs = zip(scores(m), scores(by_name[versus]), strict=True)
            p_better = float(np.mean([probability_of_improvement(a, b) for a, b in pairs]))
        rows.append(
            {
                "scenario": scenario.name,
                "payload_scale": d.payload_scale,
                "payload_low_kg": d.spec.payload_low,
                "payload_high_kg": d.spec.payload_high,
                "seed": seed,
                "runs": len(d.runs),
                "feasible": n_feasible,
                "infeasible": len(d.runs) - n_feasible,
                "method": m.name,
                "source": m.source,
                "seeds": len(m.entries),
                "completed_feasible": int(ok.sum()),
                "failed_feasible": int((~ok).sum()),
                "failed_share": float(np.mean(~ok)) if ok.size else math.nan,
                "median_iae_rad": float(np.median(iae[ok])) if ok.any() else math.nan,
                "iqm_iae_rad": point,
                "iqm_low_rad": lo,
                "iqm_high_rad": hi,
                "versus": versus,
                "p_better": p_better,
                "completed_infeasible": int(held_rest.sum()),
                "median_iae_infeasible_rad": float(np.median(iae_rest)) if iae_rest.size else math.nan,
                "wall_s": m.wall,
            }
        )
    return rows


def _number(x: float, fmt: str = ".4g") -> str:
    return "-" if math.isnan(x) else format(x, fmt)


def markdown(rows: list[dict], strata: int) -> str:
    """The rows as a header line and a Markdown table."""
    r0 = rows[0]
    head = (
        f"{r0['scenario']}: {r0['runs']} scenarios (seed {r0['seed']}), payloads in [{r0['payload_low_kg']:.3g}, "
        f"{r0['payload_high_kg']:.3g}] kg (x{r0['payload_scale']:.3g}); {r0['feasible']} feasible, "
        f"{r0['infeasible']} infeasible (no admissible input holds every payload: no law's failure); "
        f"{strata} strata by largest payload; {sum(r['wall_s'] for r in rows):.0f} s"
    )
    lines = [
        head,
        "",
        f"| method | seeds | median IAE (rad) | failed (of {r0['feasible']} feasible) | IQM IAE [95 % CI] (rad) | "
        f"P(better than {r0['versus']}) | infeasible runs completed | their median IAE (rad) | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        failed = "-" if math.isnan(r["failed_share"]) else f"{100 * r['failed_share']:.1f} %"
        iqm = "-" if math.isnan(r["iqm_iae_rad"]) else (
            f"{r['iqm_iae_rad']:.4g} [{r['iqm_low_rad']:.4g}, {r['iqm_high_rad']:.4g}]"
        )  # fmt: skip
        lines.append(
            f"| {r['method']} | {r['seeds']} | {_number(r['median_iae_rad'])} | {failed} | {iqm} | "
            f"{_number(r['p_better'], '.2f')} | {r['completed_infeasible']} of {r['infeasible'] * r['seeds']} | "
            f"{_number(r['median_iae_infeasible_rad'])} | {r['wall_s']:.1f} |"
        )
    return "\n".join(lines)


def write_csv(rows: list[dict], path: str) -> None:
    """The rows as CSV (:data:`COLUMNS`, numbers unrounded) at ``path``."""
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def _check(args) -> None:
    for name, value, low in (("--runs", args.runs, 1), ("--strata", args.strata, 1)):
        if value < low:
            raise ValueError(f"{name}={value!r} is not allowed; allowed: an integer >= {low}")
    for name, value in (("--payload-scale", args.payload_scale), ("--fail-score", args.fail_score)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number > 0")
    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads={args.threads!r} is not allowed; allowed: an integer >= 1")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper_va")
    p.add_argument("--policies", default="", help="comma-separated policy files (one per training seed)")
    p.add_argument("--label", default="learned", help="the policy files' row (not a law's name)")
    p.add_argument("--laws", default="smc,afc,pid,adaptive_smc", help="all, or comma-separated law names")
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--strata", type=int, default=4)
    p.add_argument("--fail-score", type=float, default=1.0)
    p.add_argument("--versus", default="smc")
    p.add_argument("--payload-scale", type=float, default=1.0, help="payload range times this (out of distribution)")
    p.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores)")
    p.add_argument("--csv", default=None, help="also write the table to this CSV file")
    args = p.parse_args(argv)
    try:
        _check(args)
        sc = registry.scenario(args.scenario)
        names = law_names(sc, args.laws)
        policies = [s.strip() for s in args.policies.split(",") if s.strip()]
        if policies and args.label in sc.controller_names:
            raise ValueError(f"--label={args.label!r} is a law's name; allowed: another name for the policy files")
        if args.versus not in names + ([args.label] if policies else []):
            raise ValueError(f"--versus={args.versus!r} is not allowed; allowed: one of the league's methods")
    except ValueError as exc:
        print(f"league_learned.py: error: {exc}", file=sys.stderr)
        return 2
    refused = laws.refused(sc.plant)
    if args.laws.strip() == "all" and refused:
        print(f"{sc.name}: laws without a default for {type(sc.plant).__name__}: {', '.join(refused)}")
    with warnings.catch_warnings():  # payloads outside the design range are the point of --payload-scale
        warnings.filterwarnings("ignore", message=r"payload=\S+ kg is outside", category=UserWarning)
        d = draw(sc, args.runs, args.seed, args.payload_scale, args.strata)
        methods = run_methods(sc, names, policies, args.label, d.runs, args.threads)
    rows = league_rows(sc, d, methods, args.versus, args.fail_score, args.seed)
    print(markdown(rows, d.strata))
    if args.csv:
        write_csv(rows, args.csv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
