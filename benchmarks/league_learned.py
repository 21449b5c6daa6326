"""League rows of learned policies (several training seeds) beside the laws, with rliable-style statistics.

Every law and every policy file runs the same ``--runs`` Monte Carlo scenarios of ``--scenario`` (seed ``--seed``,
``RandomSpec.for_scenario``: payloads, set-points, plant parameters +-20 %, as ``payloadctl compare``). The feasible
scenarios (``feasibility.variation_feasible``: an admissible input can hold every payload) are split into
``--strata`` groups by their largest payload (``--payload-scale`` multiplies the payload range: out of the
training distribution) (the tasks of a stratified bootstrap). Per method: the median IAE of
the completed feasible runs, the failure rate of the feasible runs, the interquartile mean (IQM) of the IAE over
(seed, scenario) with a 95 % stratified-bootstrap interval (runs resampled within each stratum; a failed run
scores ``--fail-score`` rad, the error bound's order, so failures count against a method), and the probability
that a run of the method has a lower score than a run of ``--versus`` on the same stratum (averaged over strata).

Usage::

    python benchmarks/league_learned.py --policies a/policy.npz,b/policy.npz [--laws smc,afc,pid,adaptive_smc]
        [--runs 200] [--seed 2] [--strata 4]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from payloadctl import registry
from payloadctl.controllers.policy import LearnedPolicy
from payloadctl.feasibility import variation_feasible
from payloadctl.learning.stats import interquartile_mean, probability_of_improvement, stratified_bootstrap
from payloadctl.montecarlo import RandomSpec, variations
from payloadctl.montecarlo.generate import largest_payload, run_variations


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="paper_va")
    p.add_argument("--policies", required=True, help="comma-separated policy files (one per training seed)")
    p.add_argument("--label", default="policy")
    p.add_argument("--laws", default="smc,afc,pid,adaptive_smc")
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--strata", type=int, default=4)
    p.add_argument("--fail-score", type=float, default=1.0)
    p.add_argument("--versus", default="smc")
    p.add_argument("--payload-scale", type=float, default=1.0, help="payload range times this (out of distribution)")
    args = p.parse_args(argv)
    sc = registry.scenario(args.scenario)
    spec = RandomSpec.for_scenario(sc)
    k = args.payload_scale
    spec = replace(spec, payload_low=spec.payload_low * k, payload_high=spec.payload_high * k)
    runs = variations(sc, args.runs, args.seed, spec)
    feasible = np.array([variation_feasible(sc, v) for v in runs])
    load = np.array([largest_payload(v, sc) for v in runs])
    if feasible.sum() < args.strata:
        print(f"{sc.name}: {int(feasible.sum())} of {args.runs} scenarios feasible; allowed: >= --strata")
        return 1
    edges = np.quantile(load[feasible], np.linspace(0, 1, args.strata + 1)[1:-1])
    stratum = np.searchsorted(edges, load)
    methods: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    t0 = time.perf_counter()
    for law in args.laws.split(","):
        r = run_variations(sc, law, runs)
        methods[law] = [(r.column("iae"), r.ok)]
    for path in args.policies.split(","):
        pol = LearnedPolicy.from_file(path)
        r = run_variations(sc.with_controller("policy", pol), "policy", runs)
        methods.setdefault(args.label, []).append((r.column("iae"), r.ok))
    wall = time.perf_counter() - t0

    def scores(name: str) -> list[np.ndarray]:
        """Per stratum: the scores of every (seed, feasible scenario) of the stratum."""
        out = []
        for s in range(args.strata):
            mask = feasible & (stratum == s)
            out.append(np.concatenate([np.where(ok, iae, args.fail_score)[mask] for iae, ok in methods[name]]))
        return out

    print(f"{sc.name}: {args.runs} scenarios (seed {args.seed}), payloads in [{spec.payload_low:.3g}, "
          f"{spec.payload_high:.3g}] kg, {int(feasible.sum())} feasible, "
          f"{args.strata} strata by largest payload; {wall:.0f} s\n")  # fmt: skip
    print(f"| method | seeds | median IAE (rad) | failed | IQM IAE [95 % CI] (rad) | P(better than {args.versus}) |")
    print("|---|---|---|---|---|---|")
    for name, entries in methods.items():
        iae = np.concatenate([i[feasible] for i, _ in entries])
        ok = np.concatenate([o[feasible] for _, o in entries])
        point, lo, hi = stratified_bootstrap(scores(name), interquartile_mean, reps=2000, seed=0)
        pi = np.mean([probability_of_improvement(a, b) for a, b in zip(scores(name), scores(args.versus), strict=True)])
        print(f"| {name} | {len(entries)} | {np.median(iae[ok]):.4g} | {100 * np.mean(~ok):.1f} % | "
              f"{point:.4g} [{lo:.4g}, {hi:.4g}] | {pi:.2f} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
