"""Figures of a Monte Carlo: the distribution of each metric per controller, and the error against the payload."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..metrics import NAMES

LABELS = {
    "max_abs_error": "max|e| (rad)",
    "iae": "IAE (rad)",
    "steady_state_error": "|e|ss (rad)",
    "end_error": "|e|end (rad)",
    "control_effort": "integral u^2 dt (input unit^2 s)",
    "total_variation": "total variation of u (input unit)",
}


def _ok(table: dict) -> np.ndarray:
    return np.asarray(table["status"]) == "OK"


def metric_distributions(tables: dict[str, dict], metrics=NAMES) -> Figure:
    """One panel per metric: the distribution over the runs that did not diverge, one box per controller.

    Parameters
    ----------
    tables : dict[str, dict]
        Controller short name -> per-run table (:func:`payloadctl.montecarlo.table.runs_table` columns).
    metrics : sequence of str
        Metric columns to show (:data:`payloadctl.metrics.NAMES` by default).
    """
    cols = 3
    rows = int(np.ceil(len(metrics) / cols))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    names = list(tables)
    for ax, metric in zip(axes, metrics, strict=False):
        data = []
        for name in names:
            x = np.asarray(tables[name][metric], float)[_ok(tables[name])]
            data.append(x[np.isfinite(x) & (x > 0)])
        if any(d.size for d in data):
            ax.boxplot([d if d.size else np.array([np.nan]) for d in data], whis=(5, 95), showfliers=True)
            ax.set_xticks(range(1, len(names) + 1), [n.upper() for n in names])
            ax.set_yscale("log")
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    runs = max(len(t["run"]) for t in tables.values())
    fig.suptitle(f"Monte Carlo, {runs} runs per controller: whiskers 5th-95th percentile (diverged runs left out)")
    return fig


def error_against_payload(tables: dict[str, dict], metric: str = "max_abs_error") -> Figure:
    """``metric`` of every run against the largest payload of its schedule; diverged runs marked on top.

    Shows where each controller fails: the heaviest payload a run met against its error, with the runs that
    diverged as crosses above the axis of finite errors.
    """
    fig = Figure(figsize=(5.0 * len(tables), 3.8), layout="constrained")
    axes = fig.subplots(1, len(tables), squeeze=False, sharey=True).ravel()
    for ax, (name, t) in zip(axes, tables.items(), strict=True):
        ok = _ok(t)
        m = np.asarray(t["largest_payload"], float)
        y = np.asarray(t[metric], float)
        ax.scatter(m[ok], y[ok], s=6, alpha=0.5, label=f"completed ({ok.sum()})")
        finite = y[ok][np.isfinite(y[ok])]
        top = finite.max() * 2 if finite.size else 1.0
        if (~ok).any():
            ax.scatter(
                m[~ok], np.full((~ok).sum(), top), marker="x", color="C3", s=14, label=f"diverged ({(~ok).sum()})"
            )
        ax.set_yscale("log")
        ax.set_xlabel("largest payload of the run (kg)")
        ax.set_title(name.upper())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    axes[0].set_ylabel(LABELS.get(metric, metric))
    return fig
