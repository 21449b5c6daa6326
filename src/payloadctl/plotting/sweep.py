"""Figures of a sweep: heat maps of summary metrics over a two-axis grid (median IAE, divergence rate)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure

LABELS = {
    "iae_median": "median IAE (rad)",
    "max_abs_error_median": "median max|e| (rad)",
    "steady_state_error_median": "median |e|ss (rad)",
    "divergence_rate": "divergence rate",
}
AXIS_LABELS = {
    "controller.boundary_layer": "boundary layer phi (rad/s)",
    "controller.gain": "switching gain k (m)",
    "controller.learning_rate_f": "gamma_f",
    "controller.learning_rate_g": "gamma_g",
}


def _tick(x) -> str:
    return f"{x:.3g}" if isinstance(x, float) else str(x)


def _grid(table: dict, sweep, metric: str) -> np.ndarray:
    rows, cols = (len(a.ticks()) for a in sweep.axes)
    z = np.full(rows * cols, np.nan)
    z[np.asarray(table["point"], int)] = np.asarray(table[metric], float)
    return z.reshape(rows, cols)


def sweep_heatmap(table: dict, sweep, metrics=("iae_median", "divergence_rate")) -> Figure:
    """Heat maps of ``metrics`` over a two-axis grid sweep: first axis on y, second on x, one panel per metric.

    Parameters
    ----------
    table : dict of str to ndarray
        Columns of the stored points (:meth:`payloadctl.sweep.SweepStore.table`); missing points stay blank.
    sweep : payloadctl.sweep.Sweep
        A grid sweep with exactly two axes.
    metrics : sequence of str
        Summary columns; positive error metrics use a logarithmic colour scale, rates a linear one on [0, 1].

    Returns
    -------
    matplotlib.figure.Figure
    """
    if sweep.sampling != "grid" or len(sweep.axes) != 2:
        raise ValueError(f"sweep {sweep.name!r} is not a two-axis grid; allowed: a grid sweep with two axes")
    ya, xa = sweep.axes
    fig = Figure(figsize=(5.2 * len(metrics), 4.4), layout="constrained")
    axes = fig.subplots(1, len(metrics), squeeze=False)[0]
    for ax, metric in zip(axes, metrics, strict=True):
        z = _grid(table, sweep, metric)
        finite = z[np.isfinite(z)]
        rate = metric.endswith("_rate")
        if rate or finite.size == 0 or finite.min() <= 0:
            norm = Normalize(0.0, 1.0) if rate else None
        else:
            norm = LogNorm(finite.min(), max(finite.max(), finite.min() * (1 + 1e-12)))
        cmap = "Reds" if rate else "viridis"
        mesh = ax.pcolormesh(np.ma.masked_invalid(z), cmap=cmap, norm=norm, edgecolors="white", linewidth=0.5)
        for (r, c), value in np.ndenumerate(z):
            dark = math.isnan(value) or (rate and value < 0.6)  # text on a light cell
            text = "n/a" if math.isnan(value) else f"{value:.2g}"
            ax.text(c + 0.5, r + 0.5, text, ha="center", va="center", fontsize=7, color="0.15" if dark else "w")
        ax.set_xticks(np.arange(len(xa.ticks())) + 0.5, [_tick(x) for x in xa.ticks()], rotation=45)
        ax.set_yticks(np.arange(len(ya.ticks())) + 0.5, [_tick(y) for y in ya.ticks()])
        ax.set_xlabel(AXIS_LABELS.get(xa.key, xa.key))
        ax.set_ylabel(AXIS_LABELS.get(ya.key, ya.key))
        ax.set_title(LABELS.get(metric, metric))
        fig.colorbar(mesh, ax=ax)
    fig.suptitle(f"{sweep.name}: {sweep.scenario}, {sweep.controller}, {sweep.runs} runs per point")
    return fig
