"""Figure of a tuning study: the cost of every trial and the best cost so far."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def tuning_history(table: dict, title: str = "", objective: str = "iae") -> Figure:
    """Cost per trial (dots; the paper's gains as a star) and the best so far (a step line), log scale.

    Parameters
    ----------
    table : dict
        Columns of :func:`payloadctl.tuning.output.trials_table`: ``trial``, ``cost``, ``best_so_far``, ``paper``.
    title : str
        Figure title.
    objective : str
        Metric name for the axis label (the cost is in its unit: rad for IAE).
    """
    n = np.asarray(table["trial"])
    cost = np.asarray(table["cost"], float)
    best = np.asarray(table["best_so_far"], float)
    paper = np.asarray(table["paper"], bool)
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.subplots()
    ok = np.isfinite(cost) & (cost > 0)
    ax.scatter(n[ok & ~paper], cost[ok & ~paper], s=10, alpha=0.6, label="trial")
    if (ok & paper).any():
        ax.scatter(n[ok & paper], cost[ok & paper], marker="*", s=120, color="C3", zorder=3, label="paper's gains")
    shown = np.isfinite(best) & (best > 0)
    if shown.any():
        ax.step(n[shown], best[shown], where="post", color="k", label="best so far")
    if ok.any():
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"cost: median {objective} + penalty x failure rate")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize="small")
    return fig
