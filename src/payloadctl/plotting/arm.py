"""Figures of arm runs: joint angles against their references, torques, the tool's error and the payload."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def arm_run_figure(run, title: str = "") -> Figure:
    """Four panels over time (s): joint angles q and references (rad), applied torques (N m), the tool's distance
    to its reference point (mm), and the payload (kg). ``run`` is a :class:`payloadctl.arms.control.ArmRun`."""
    fig = Figure(figsize=(8.0, 8.5), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    t = run.t
    colours = [f"C{j % 10}" for j in range(run.q.shape[1])]
    for j, c in enumerate(colours):
        axes[0].plot(t, run.q[:, j], color=c, lw=1.0, label=f"q{j + 1}")
        axes[0].plot(t, run.q_ref[:, j], color=c, lw=0.8, ls="--")
        axes[1].plot(t, run.torque[:, j], color=c, lw=0.8, label=f"tau{j + 1}")
    axes[0].set_ylabel("joint angle (rad)\n(dashed: reference)")
    axes[1].set_ylabel("torque (N m)")
    axes[2].plot(t, 1e3 * run.tool_error, color="k", lw=0.9)
    axes[2].set_ylabel("tool error (mm)")
    axes[3].step(t, run.payload, where="post", color="C3")
    axes[3].set_ylabel("payload (kg)")
    axes[3].set_xlabel("time (s)")
    for ax in axes[:2]:
        ax.legend(loc="upper right", ncols=min(6, run.q.shape[1]), fontsize=7)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    finite = np.isfinite(run.tool_error)
    if finite.any():
        axes[2].set_ylim(bottom=0.0)
    return fig
