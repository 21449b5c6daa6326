"""
Monte Carlo over random payload schedules
=========================================

The paper compares the controllers on one payload schedule. Here each run is a random version of the V-A
experiment: payload masses uniform in [0.35, 2] kg switching every 5 to 15 s, set-points uniform in
[pi/3, 2pi/3] rad every 25 s, and the spring constant K and spring arm r each perturbed by up to +-20 % (a model
error neither controller knows). Both controllers see the same runs.

To keep the documentation build short this page runs 200 random runs of 100 s per controller; the command-line
version of the same experiment with 10,000 runs is
``payloadctl montecarlo --controllers smc,afc --runs 10000 --seed 1 --out results/montecarlo``.
"""

from payloadctl.montecarlo import RandomSpec, monte_carlo
from payloadctl.plotting.montecarlo import error_against_payload, metric_distributions
from payloadctl.scenarios import paper_va

scenario = paper_va()
spec = RandomSpec.for_scenario(scenario, parameter_spread=0.2)
mc = monte_carlo(scenario, ["smc", "afc"], runs=200, seed=1, spec=spec)

# %%
# Summary
# -------
# Per controller: the median of each metric with a bootstrap 95 % interval, and the divergence rate. A run that
# diverges (with -20 % on K and r the arm may no longer hold 2 kg) is a result, flagged with its reason.
for name, summary in mc.summaries().items():
    print(
        f"{name}: median IAE {summary['iae_median']:.3e} rad "
        f"[{summary['iae_median_ci_low']:.3e}, {summary['iae_median_ci_high']:.3e}], "
        f"median max|e| {summary['max_abs_error_median']:.3f} rad, "
        f"divergence rate {summary['divergence_rate']:.3f}"
    )

# %%
# Distributions of the metrics
# ----------------------------
distributions = metric_distributions(mc.tables)

# %%
# Where each controller fails
# ---------------------------
# The largest error of each run against the heaviest payload of its schedule; diverged runs on top.
against_payload = error_against_payload(mc.tables)
