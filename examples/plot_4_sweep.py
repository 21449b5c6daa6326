"""
A parameter sweep
=================

A sweep runs a Monte Carlo batch at every point of a grid over controller gains, plant parameters or scenario
settings, and stores each point's summary in a resumable SQLite file. This one crosses the sliding-mode
controller's boundary layer phi (rad/s) with its switching gain k (m) on the V-A scenario.

The packaged example ``smc_boundary_layer_vs_gain`` runs a 7 x 7 grid with 16 runs of 100 s per point
(``payloadctl sweep smc_boundary_layer_vs_gain --out results/sweeps/smc``); to keep the documentation build
short this page runs a 5 x 5 grid with 8 runs of 30 s per point.
"""

import tempfile

import numpy as np

from payloadctl.plotting.sweep import sweep_heatmap
from payloadctl.sweep import SweepStore, load_sweep_text, run_sweep

TOML = """
[sweep]
name = "smc_boundary_layer_vs_gain_short"
scenario = "paper_va"
controller = "smc"
runs = 8
seed = 2011
chunk_size = 5
sampling = "grid"
common_random_numbers = true

[scenario]
duration = 30.0

[controller]
switching = "sat"

[axes.controller.boundary_layer]
low = 0.5
high = 50.0
num = 5
scale = "log"

[axes.controller.gain]
low = 0.01
high = 30.0
num = 5
scale = "log"
"""

sweep = load_sweep_text(TOML)  # validated before anything runs: unknown keys or bad values raise ValueError
print(f"{sweep.points} points in {sweep.chunks} chunks, {sweep.runs} runs each")

with tempfile.TemporaryDirectory() as out:
    report = run_sweep(sweep, out)
    with SweepStore(out) as store:
        table = store.table()
print(f"computed {report.computed} chunks")

# %%
# The best point
# --------------
# Columns are the flat summary of :func:`payloadctl.montecarlo.summarize` beside the axis values.
ok = table["divergence_rate"] == 0
best = np.flatnonzero(ok)[np.argmin(table["iae_median"][ok])]
phi, k = table["controller.boundary_layer"][best], table["controller.gain"][best]
iae = table["iae_median"][best]
print(f"lowest median IAE without divergence: {iae:.2e} rad at phi = {phi:.3g} rad/s, k = {k:.3g} m")

# %%
# Heat maps
# ---------
# Median IAE (logarithmic colours) and the fraction of runs that diverged.
heatmap = sweep_heatmap(table, sweep)
