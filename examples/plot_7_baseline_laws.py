"""
Every control law on one payload schedule
=========================================

The paper's two laws and the seven baselines of ``payloadctl.controllers`` (PID, computed torque with the true
and with a fixed payload, super-twisting and adaptive-gain sliding mode, the AFC with a robust term, payload
estimation) on the first 30 s of the paper's V-A experiment, each at the gains the scenario ships with. The
payload estimator's controller state is its estimate m_hat, recorded with ``record_weights=True`` and plotted
against the true payload. (30 s instead of the paper's 100 s, to keep the documentation build short.)
"""

import matplotlib.pyplot as plt

import payloadctl as pc
from payloadctl import registry

scenario = registry.scenario("paper_va")
kwargs = {**scenario.simulation_kwargs(), "duration": 30.0}  # the scenario's schedules, cut to 30 s
results = {
    name: pc.simulate(scenario.plant, scenario.controller(name), record_weights=True, **kwargs)
    for name in scenario.controller_names
}
for name, r in results.items():
    m = r.metrics
    print(f"{name:13s} {r.status.name:9s} max|e| = {m.max_abs_error:.4f} rad, IAE = {m.iae:.2e} rad")

# %%
# Tracking error of every law
# ---------------------------
rows = -(-len(results) // 3)  # three laws a row
fig, axes = plt.subplots(rows, 3, sharex=True, sharey=True, figsize=(9, 2 * rows), layout="constrained")
for ax in axes.flat[len(results) :]:
    ax.set_visible(False)
for ax, (name, r) in zip(axes.flat, results.items(), strict=False):
    ax.plot(r.t, r.e, lw=0.8)
    ax.set_title(name, fontsize="small")
    ax.set_ylim(-0.3, 0.3)
for ax in axes.flat[len(results) - 3 : len(results)]:  # the lowest plot of each column
    ax.set_xlabel("t (s)")
    ax.xaxis.set_tick_params(labelbottom=True)
for ax in axes[:, 0]:
    ax.set_ylabel("e (rad)")

# %%
# The payload estimate against the true payload
# ---------------------------------------------
est = results["payload_est"]
fig, ax = plt.subplots(figsize=(8, 3), layout="constrained")
ax.plot(est.t, est.payload, "k-", lw=1.0, label="true payload m(t)")
ax.plot(est.t, est.weights[:, 0], "tab:red", lw=1.0, label="estimate m_hat(t)")
ax.set_xlabel("t (s)")
ax.set_ylabel("kg")
ax.legend(loc="best", fontsize="small")
plt.show()
