"""Figures of a league table: metric distributions per law, and the error against the load ratio."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .montecarlo import LABELS, as_tables, metric_distributions


def feasible_distributions(
    tables: dict[str, dict], metrics=("iae", "max_abs_error", "control_effort", "total_variation")
) -> Figure:
    """:func:`payloadctl.plotting.montecarlo.metric_distributions` over the feasible runs of each law (``tables``: a
    :func:`payloadctl.tuning.compare` League or its ``tables``)."""
    tables = as_tables(tables)
    kept = {}
    for name, t in tables.items():
        f = np.asarray(t["feasible"], bool)
        kept[name] = {k: np.asarray(x)[f] for k, x in t.items()}
    return metric_distributions(kept, metrics)


def error_against_load(tables: dict[str, dict], metric: str = "iae") -> Figure:
    """``metric`` of every run against its load ratio (1 = the heaviest payload the actuator can hold).

    One panel per law: completed runs as dots (grey when infeasible), diverged runs as crosses above the finite
    errors, red when the run was feasible (a failure of the law), grey when it was not; a dashed line at 1.

    Parameters
    ----------
    tables : League or dict[str, dict]
        A league, or law -> per-run columns with ``status``, ``feasible``, ``load_ratio`` and the metrics
        (:attr:`payloadctl.tuning.compare.League.tables`).
    metric : str
        Metric column (``iae``: rad).
    """
    tables = as_tables(tables)
    fig = Figure(figsize=(4.6 * len(tables), 3.8), layout="constrained")
    axes = fig.subplots(1, len(tables), squeeze=False, sharey=True).ravel()
    finite = np.concatenate([np.asarray(t[metric], float) for t in tables.values()])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    top = finite.max() * 2 if finite.size else 1.0  # diverged runs are drawn at this height
    for ax, (name, t) in zip(axes, tables.items(), strict=True):
        ok = np.asarray(t["status"]) == "OK"
        feas = np.asarray(t["feasible"], bool)
        x = np.asarray(t["load_ratio"], float)
        y = np.asarray(t[metric], float)
        groups = (
            (ok & feas, y, dict(s=7, alpha=0.5, color="C0"), "completed"),
            (ok & ~feas, y, dict(s=7, alpha=0.5, color="0.6"), "completed, infeasible"),
            (~ok & feas, np.full(y.shape, top), dict(marker="x", s=16, color="C3"), "failed"),
            (~ok & ~feas, np.full(y.shape, top), dict(marker="x", s=16, color="0.5"), "diverged, infeasible"),
        )
        for mask, ys, style, label in groups:
            if mask.any():
                ax.scatter(np.minimum(x[mask], 3.0), ys[mask], label=f"{label} ({mask.sum()})", **style)
        ax.axvline(1.0, color="k", ls="--", lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel("load ratio (1 = holdable maximum)")
        ax.set_title(name.upper())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper left", fontsize="x-small")
    axes[0].set_ylabel(LABELS.get(metric, metric))
    return fig
