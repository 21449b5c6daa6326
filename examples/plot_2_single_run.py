"""
One simulation, plotted
=======================

One closed loop: the Delft arm (eq. 2) under the adaptive fuzzy controller, with a payload that changes every
10 s and a set-point that changes every 25 s. The result holds named arrays (``t``, ``x``, ``y``, ``y_ref``,
``e``, ``u``, ``payload``, ...) and the metrics, so plotting it is plain matplotlib.
"""

import matplotlib.pyplot as plt
import numpy as np

import payloadctl as pc

arm = pc.DelftArm()  # eq. (2): u in metres, limited to [0.02, 0.20] m
payload = pc.Schedule.every(10.0, [0.35, 1.6, 0.35, 0.9, 0.35, 1.2])  # kg
setpoint = pc.Schedule.every(25.0, [2 * np.pi / 3, np.pi / 3, 5 * np.pi / 6])  # rad
afc = pc.AdaptiveFuzzy(feedback=(20.0, 100.0), learning_rate_f=10.0, learning_rate_g=500.0)

result = pc.simulate(
    arm, afc, duration=60.0, sample_time=1e-3, x0=[np.pi / 2, 0.0], payload=payload, setpoint=setpoint,
    record_weights=True,
)  # fmt: skip
print(f"status {result.status.name}, {result.t.size} samples")
m = result.metrics
print(f"max|e| = {m.max_abs_error:.4f} rad, IAE = {m.iae:.3e} rad, |e|ss = {m.steady_state_error:.3e} rad")
print(f"effort = {m.control_effort:.4f} m^2 s")

# %%
# Angle, error, input and payload
# -------------------------------
fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 8), layout="constrained")
axes[0].plot(result.t, result.y_ref, "k-", lw=0.8, label="reference y_r")
axes[0].plot(result.t, result.y, "tab:red", lw=1.0, label="angle x1")
axes[0].set_ylabel("rad")
axes[0].legend(loc="best", fontsize="small")
axes[1].plot(result.t, result.e, "tab:red", lw=1.0)
axes[1].set_ylabel("e = y_r - y (rad)")
axes[2].plot(result.t, result.u, "tab:red", lw=1.0)
axes[2].set_ylabel("u (m)")
axes[3].step(result.t, result.payload, "k-", where="post", lw=1.0)
axes[3].set_ylabel("payload (kg)")
axes[3].set_xlabel("time t (s)")
for ax in axes:
    ax.grid(True, alpha=0.3)

# %%
# The adaptive weights
# --------------------
# ``record_weights=True`` keeps the controller's state at every sample: here the 11 weights of g_hat
# (``split_state`` separates the f- and g-weights). Each weight moves only while the arm is near its
# membership's centre.
w_f, w_g = afc.split_state(result.weights)
fig, ax = plt.subplots(figsize=(8, 3.5), layout="constrained")
ax.plot(result.t[::50], w_g[::50], lw=0.8)
ax.set_xlabel("time t (s)")
ax.set_ylabel("w_g (rad/s^2 per m)")
ax.grid(True, alpha=0.3)
