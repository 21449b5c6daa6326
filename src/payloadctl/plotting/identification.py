"""A payload identification run: the load's torque measured and predicted by the estimate, and the residuals."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

_MAX_POINTS = 5_000


def plot_identification(t, tau_p, estimate, *, joint_names=None, title: str | None = None) -> Figure:
    """Figure of each joint's load torque (measured and ``Y pi`` of the estimate, N m) and of the residuals.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times, s.
    tau_p : array_like, shape (T, n)
        Measured load torque, N m (:func:`payloadctl.identification.payload_torque`).
    estimate : PayloadEstimate
        The estimate; its ``residuals`` (T, n) are ``tau_p - Y pi``.
    joint_names : sequence of str, optional
        Legend labels (default ``joint 1..n``).
    title : str or None
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Built without pyplot; save it with :func:`payloadctl.plotting.paper.save`.
    """
    t = np.asarray(t, dtype=float)
    tau = np.asarray(tau_p, dtype=float)
    res = np.asarray(estimate.residuals, dtype=float)
    n = tau.shape[1]
    names = list(joint_names) if joint_names is not None else [f"joint {i + 1}" for i in range(n)]
    step = max(1, t.size // _MAX_POINTS)
    fig = Figure(figsize=(8.0, 5.5), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for i in range(n):
        line = top.plot(t[::step], tau[::step, i], lw=0.6, alpha=0.5)[0]
        top.plot(t[::step], (tau - res)[::step, i], lw=1.0, color=line.get_color(), label=names[i])
        bottom.plot(t[::step], res[::step, i], lw=0.6, color=line.get_color())
    top.set_ylabel("load torque (N m)")
    top.legend(loc="upper right", fontsize="small", ncols=min(n, 3), title="thin: measured; thick: estimate")
    bottom.set_ylabel("residual (N m)")
    bottom.set_xlabel("time (s)")
    fig.suptitle(title or f"payload identification ({estimate.method}): m = {estimate.mass:.4g} kg")
    return fig
