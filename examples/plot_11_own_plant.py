"""
Your own plant through every command
====================================

A plant of one's own, written in a file of its own: ``examples/dc_motor_joint.py``, a geared DC-motor joint that
lifts 0 to 1.5 kg on a 0.3 m arm through a current amplifier limited to +-4 A, with a 4096-count encoder. The file
holds two numba functions ``f(x, m)`` and ``g(x, m)``, the :class:`~payloadctl.InputAffinePlant` (with its state
box, payload range and input limits) and a scenario factory with its Monte Carlo ranges. Every law's default for
the plant is derived from it (:func:`payloadctl.lawspec.plant_point`).

On the command line the same file goes wherever a scenario name goes::

    payloadctl simulate   --scenario examples/dc_motor_joint.py:scenario --controller smc
    payloadctl compare    --scenario examples/dc_motor_joint.py:scenario --runs 1000
    payloadctl tune       --scenario examples/dc_motor_joint.py:scenario --controller smc
    payloadctl montecarlo --scenario examples/dc_motor_joint.py:scenario --controllers smc,pid

To keep the documentation build short, this page runs two laws, 32 random scenarios and a study of 6 trials (13 s
once the loops are compiled; the first run compiles them, about 50 s on two cores).
"""

from pathlib import Path

import payloadctl as pc
from payloadctl import registry
from payloadctl.montecarlo import monte_carlo
from payloadctl.plotting.compare import error_against_load
from payloadctl.plotting.paper import run_figure
from payloadctl.tuning.compare import compare, markdown

here = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
scenario = registry.scenario(f"{here / 'dc_motor_joint.py'}:scenario")
print(scenario.description)
print("laws with a default for this plant:", ", ".join(scenario.controller_names))

# %%
# The laws' defaults come from the plant
# --------------------------------------
# The sign of g, the nominal model and the fuzzy basis are the plant's: g0 = 62.5 rad/s^2 per A at the empty
# nominal point, the basis over the stated angle range [-pi, pi] rad.
afc = scenario.controller("afc")
print(f"afc: gain_sign={afc.gain_sign}, initial g weights {afc.initial_g_weights:.4g}, "
      f"basis centres {afc.basis.centres[0][0]:.3f} .. {afc.basis.centres[0][-1]:.3f} rad")  # fmt: skip
design = pc.design_sliding_mode(scenario.plant, payload_range=(0.0, 1.5), angle_range=(-1.5708, 1.5708))
print(
    f"sliding-mode gain bound: {design.consistent_gain_bound():.3f} A (unit-consistent), "
    f"{design.gain_bound(0.0):.1f} as eq. (25) prints it (mixed units); input limit {design.input_limit} A"
)

# %%
# One run
# -------
result = scenario.simulate("smc")
print(f"smc: {result.message}, IAE {result.metrics.iae:.3e} rad, at its input limit "
      f"{100 * result.input_limit_share:.1f} % of the samples")  # fmt: skip
figure = run_figure(scenario, "smc", result)

# %%
# A league table on the scenario's own random payloads
# ----------------------------------------------------
# Payloads uniform in the scenario's declared [0, 1.5] kg, set-points in [-pi/2, pi/2] rad: the ranges belong to
# the scenario, nothing is borrowed from the paper's arm.
names = ("smc", "pid")
league = compare(scenario, {n: scenario.controller(n) for n in names}, runs=32, seed=2)
print(markdown(league, "dc_motor_joint, the scenario's own gains"))
load = error_against_load(league)

# %%
# Monte Carlo and tuning
# ----------------------
mc = monte_carlo(scenario, list(names), runs=32, seed=1)
for name, summary in mc.summaries().items():
    print(f"{name}: median IAE {summary['iae_median']:.3e} rad, failure rate {summary['failure_rate']:.3f}")

import tempfile  # noqa: E402

from payloadctl.tuning import TuneConfig, tune  # noqa: E402

with tempfile.TemporaryDirectory() as folder:
    report = tune(TuneConfig(scenario, "smc", trials=6, runs=16, seed=0), folder)
best = ", ".join(f"{k} = {x:.4g}" for k, x in report.best_params.items())
print(f"smc, best of 6 trials: {best}, cost {report.best_cost:.4g} rad (the scenario's start: {report.paper_cost:.4g})")
