"""
Closing the loop in python-control
==================================

:func:`payloadctl.interop.plant_system` turns a plant into a python-control ``NonlinearIOSystem`` (here sampled:
u held over each 1 ms sample, with the RK4 steps of :func:`payloadctl.simulate`), and
:func:`payloadctl.interop.controller_system` turns a controller into a discrete-time one. Their signal names
match, so ``control.interconnect`` closes the loop. The response agrees with ``payloadctl.simulate`` to
1e-12 rad. python-control is slow on a loop sampled every 1 ms, so this page simulates 2 s.
"""

import control
import matplotlib.pyplot as plt
import numpy as np

import payloadctl as pc
from payloadctl.interop import controller_system, plant_system

arm, Ts = pc.DelftArm(), 1e-3
smc = pc.design_sliding_mode(arm, decimals=2).controller(gain=10.0, surface_slope=10.0, boundary_layer=10.0)
plant = plant_system(arm, payload=1.2, sample_time=Ts, name="arm")  # sampled plant: u held over Ts
ctrl = controller_system(smc, Ts, input_limits=(arm.input_min, arm.input_max), name="smc")
refs = ["r[0]", "r[1]", "r[2]"]  # y_r, y_r', y_r''
loop = control.interconnect([plant, ctrl], inplist=refs, inputs=refs, outlist=["x[0]", "u"], outputs=["y", "u"])
t = np.arange(2001) * Ts  # 2 s
r = np.zeros((3, t.size))
r[0] = 2 * np.pi / 3  # set-point step from pi/2 rad, unfiltered
res = control.input_output_response(loop, t, r, initial_state=[[np.pi / 2, 0.0], smc.init_state()])
same = pc.simulate(
    arm, smc, duration=2.0, x0=[np.pi / 2, 0.0], payload=1.2, setpoint=2 * np.pi / 3, prefilter_frequency=0
)
print(f"y(2 s) = {res.outputs[0, -1]:.4f} rad, u(2 s) = {res.outputs[1, -1]:.4f} m")
print("largest difference to payloadctl.simulate:", f"{np.abs(res.outputs[0] - same.y).max():.1e} rad")

# %%
# The response
# ------------
fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(8, 5), layout="constrained")
ax_y.plot(res.time, res.outputs[0], label="python-control")
ax_y.plot(same.t, same.y, "--", label="payloadctl.simulate")
ax_y.axhline(2 * np.pi / 3, color="k", lw=0.8)
ax_y.set_ylabel("angle x1 (rad)")
ax_y.legend(loc="best", fontsize="small")
ax_u.plot(res.time, res.outputs[1])
ax_u.set_ylabel("u (m)")
ax_u.set_xlabel("time t (s)")
for ax in (ax_y, ax_u):
    ax.grid(True, alpha=0.3)
