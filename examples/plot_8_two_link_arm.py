"""
A two-link arm with a payload at the tool
=========================================

``payloadctl.arms`` models serial arms of revolute joints (from a URDF file or from parameters) with a point
payload at the tool, and evaluates their dynamics with numba kernels (recursive Newton-Euler, composite rigid
body, checked against Pinocchio in the tests). Here the shipped planar 2-link arm, its joint friction set to
zero, falls freely from rest carrying 0.5 kg at its tip, integrated by RK4 at 1 ms; without friction and torque
its energy is conserved, which the plot shows to the integrator's error. The next example runs the arm in closed
loop.
"""

import dataclasses

import matplotlib.pyplot as plt
import numpy as np

from payloadctl import arms

arm = dataclasses.replace(arms.planar_2link(), damping=(0.0, 0.0))  # no joint friction: energy is conserved
m, h, steps = 0.5, 1e-3, 3000  # kg, s, samples
q, dq = np.array([0.3, -0.2]), np.zeros(2)  # rad, rad/s


def rk4(q, dq):
    """One RK4 step of ``M(q) ddq + bias(q, dq) = 0`` with the payload ``m``."""

    def f(q, dq):
        return dq, arm.forward_dynamics(q, dq, np.zeros(2), payload=m)

    k1 = f(q, dq)
    k2 = f(q + 0.5 * h * k1[0], dq + 0.5 * h * k1[1])
    k3 = f(q + 0.5 * h * k2[0], dq + 0.5 * h * k2[1])
    k4 = f(q + h * k3[0], dq + h * k3[1])
    return (
        q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
        dq + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
    )


t = np.arange(steps + 1) * h
Q, E, tip = np.empty((steps + 1, 2)), np.empty(steps + 1), np.empty((steps + 1, 3))
for k in range(steps + 1):
    Q[k], E[k], tip[k] = q, arm.energy(q, dq, payload=m), arm.tool_position(q)
    q, dq = rk4(q, dq)
print(f"energy drift over {t[-1]:.0f} s: {abs(E[-1] - E[0]) / abs(E[0]):.2e} (relative)")

# %%
# Joint angles, tool path and energy
# ----------------------------------
fig, axes = plt.subplots(1, 3, figsize=(10, 3), layout="constrained")
axes[0].plot(t, Q[:, 0], label="q1")
axes[0].plot(t, Q[:, 1], label="q2")
axes[0].set_xlabel("t (s)")
axes[0].set_ylabel("rad")
axes[0].legend(fontsize="small")
axes[1].plot(tip[:, 0], tip[:, 2] if np.ptp(tip[:, 2]) > np.ptp(tip[:, 1]) else tip[:, 1], lw=0.8)
axes[1].set_xlabel("tool x (m)")
axes[1].set_ylabel("tool height (m)")
axes[1].set_aspect("equal", adjustable="datalim")
axes[2].plot(t, E - E[0])
axes[2].set_xlabel("t (s)")
axes[2].set_ylabel("E(t) - E(0) (J)")
plt.show()
