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
    "input_limit_share": "share of samples at the input limit",
}


def as_tables(result) -> dict[str, dict]:
    """The per-run tables of ``result``: a ``MonteCarloResult`` or a ``League`` (their ``tables``), or the tables
    themselves (controller -> columns)."""
    tables = getattr(result, "tables", result)
    if not isinstance(tables, dict) or not all(isinstance(t, dict) for t in tables.values()):
        raise ValueError(
            f"tables of type {type(result).__name__} are not allowed; allowed: a MonteCarloResult, a League, or a "
            "dict of controller -> per-run columns"
        )
    return tables


def _ok(table: dict) -> np.ndarray:
    return np.asarray(table["status"]) == "OK"


def metric_distributions(tables: dict[str, dict], metrics=NAMES) -> Figure:
    """One panel per metric: the distribution over the runs that did not diverge, one box per controller.

    Parameters
    ----------
    tables : MonteCarloResult or dict[str, dict]
        A :func:`payloadctl.montecarlo.monte_carlo` result, or controller short name -> per-run table
        (:func:`payloadctl.montecarlo.table.runs_table` columns).
    metrics : sequence of str
        Metric columns to show (:data:`payloadctl.metrics.NAMES` by default).
    """
    tables = as_tables(tables)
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
    """``metric`` of every run against its load ratio; diverged runs marked on top, failures apart from physics.

    The x axis is the run's load ratio (the input its true plant needs to hold its payloads over the actuator
    limit; the payload over the largest holdable payload for the arm and the servo): right of 1 no admissible
    input can hold the payload (shaded). Diverged runs are drawn above the finite errors: red crosses where the run
    was feasible (the law failed), grey ones where it was not (physics). Tables without a load ratio fall back to
    the largest payload (kg). ``tables``: a :func:`payloadctl.montecarlo.monte_carlo` result or its ``tables``.
    """
    tables = as_tables(tables)
    fig = Figure(figsize=(5.0 * len(tables), 3.8), layout="constrained")
    axes = fig.subplots(1, len(tables), squeeze=False, sharey=True).ravel()
    for ax, (name, t) in zip(axes, tables.items(), strict=True):
        ok = _ok(t)
        load = np.asarray(t.get("load_ratio", np.full(ok.size, np.nan)), float)
        use_load = bool(np.isfinite(load).any())
        x = load if use_load else np.asarray(t["largest_payload"], float)
        feasible = np.asarray(t.get("feasible", np.ones(ok.size, bool)), bool)
        y = np.asarray(t[metric], float)
        ax.scatter(x[ok], y[ok], s=6, alpha=0.5, label=f"completed ({ok.sum()})")
        finite = y[ok][np.isfinite(y[ok])]
        top = finite.max() * 2 if finite.size else 1.0
        for mask, colour, label in ((~ok & feasible, "C3", "failed"), (~ok & ~feasible, "0.5", "infeasible")):
            if mask.any():
                ax.scatter(x[mask], np.full(mask.sum(), top), marker="x", color=colour, s=14,
                           label=f"{label} ({mask.sum()})")  # fmt: skip
        if use_load:
            ax.axvspan(1.0, max(1.05, float(np.nanmax(np.where(np.isfinite(x), x, 1.0))) * 1.02), color="0.9",
                       zorder=0, label="no input can hold")  # fmt: skip
            ax.set_xlabel("load ratio: hold input / actuator limit (1 = holdable maximum)")
        else:
            ax.set_xlabel("largest payload of the run (kg)")
        ax.set_yscale("log")
        ax.set_title(name.upper())
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
    axes[0].set_ylabel(LABELS.get(metric, metric))
    return fig
