"""The figure of a real-time run: tracking and input (as the paper's Figs. 5-6) and the period jitter.

Built without pyplot (no global state; Agg when saved with :func:`payloadctl.plotting.paper.save`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

_MAX_POINTS = 20_000


def run_figure(result, title: str = "") -> Figure:
    """Three panels: y_r and the measured y (rad), the applied input u (V), a histogram of the period (us).

    Parameters
    ----------
    result : RunResult
        A real-time run (:func:`payloadctl.realtime.run`).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    cols = result.log.columns()
    t = cols["t"]
    step = max(1, t.size // _MAX_POINTS)
    s = slice(None, None, step)
    fig = Figure(figsize=(8.0, 7.5))
    ax_y, ax_u, ax_h = fig.subplots(3, 1)
    ax_y.plot(t[s], cols["y_ref"][s], color="black", linewidth=0.8, label="reference $y_r$")
    ax_y.plot(t[s], cols["y"][s], color="tab:red", linestyle=":", linewidth=1.2, label="measured $y$")
    ax_y.set_ylabel("angle (rad)")
    ax_y.legend(loc="best", fontsize=8)
    ax_u.plot(t[s], cols["u"][s], color="tab:blue", linewidth=0.8)
    ax_u.set_ylabel("input u (V)")
    ax_u.set_xlabel("time (s)")
    start = cols["t_start"][np.isfinite(cols["t_start"])]
    periods = np.diff(start) * 1e6
    if periods.size:
        ax_h.hist(periods, bins=100, color="tab:gray", log=True)
    ax_h.axvline(result.sample_time * 1e6, color="black", linewidth=0.8)
    ax_h.set_xlabel("period between sample starts (us)")
    ax_h.set_ylabel("samples")
    fig.suptitle(f"{title}\n{result.message}" if title else result.message, fontsize=9)
    fig.tight_layout()
    return fig
