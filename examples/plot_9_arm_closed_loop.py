"""
An arm picks up a load: decentralised AFC and SMC against computed torque
=========================================================================

The planar 2-link arm of the previous example in closed loop (``two_link_payload``): it moves to a pick pose, a
2 kg load is attached at its tool at 2 s, it carries the load to a place pose and lets it go at 5 s. Each joint
runs as one lane of the simulation engine under its own law (decentralised AFC and SMC, the paper's laws per
joint); computed torque with the true payload (an oracle) and with a fixed 1 kg are the model-based baselines.
The plot shows the distance of the tool to where its reference angles put it, in mm.
"""

import matplotlib.pyplot as plt

from payloadctl.arms import arm_scenario, simulate_arm

runs = {c: simulate_arm(arm_scenario("two_link_payload", c)) for c in ("afc", "smc", "ct_oracle", "ct_nominal")}
for c, run in runs.items():
    print(f"{c:>10}: mean tool error {1e3 * run.result.tool_mean_error[0]:.3f} mm, IAE per joint "
          f"{run.result.metrics[0, :, 1].round(5)} rad")  # fmt: skip

# %%
# The tool's error and the payload
# --------------------------------
fig, (ax, axm) = plt.subplots(2, 1, figsize=(8, 5), sharex=True, layout="constrained", height_ratios=(3, 1))
for c, run in runs.items():
    ax.semilogy(run.t, 1e3 * run.tool_error + 1e-6, lw=0.9, label=c)
ax.set_ylabel("tool error (mm)")
ax.legend(fontsize="small", ncols=4)
first = next(iter(runs.values()))
axm.step(first.t, first.payload, where="post", color="C3")
axm.set_ylabel("payload (kg)")
axm.set_xlabel("t (s)")
plt.show()
