"""Figures of Pareto fronts: one law's (``pareto.png`` of ``tune --objectives``) or every law's on the same axes."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from .montecarlo import LABELS


def _xy(rows, x: str, y: str) -> tuple[np.ndarray, np.ndarray]:
    pts = np.array([(float(r[x]), float(r[y])) for r in rows if _ok(r.get(x)) and _ok(r.get(y))]).reshape(-1, 2)
    pts = np.unique(pts, axis=0)  # trials with the same costs (a sampler may ask the same gains again) drawn once
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    return pts[order, 0], pts[order, 1]


def _ok(v) -> bool:
    return isinstance(v, int | float) and math.isfinite(v) and v > 0


def pareto_fronts(
    fronts: dict[str, list[dict]],
    x: str,
    y: str,
    budgets: dict[str, float] | None = None,
    chosen: dict[str, dict] | None = None,
    papers: dict[str, dict] | None = None,
    title: str = "",
) -> Figure:
    """Every law's front on the same axes (log scales), metric ``y`` against metric ``x``.

    Parameters
    ----------
    fronts : dict[str, list of dict]
        Law -> its front's rows (``pareto.csv``: a column per objective, training values in metric units).
    x, y : str
        Objective columns on the horizontal and vertical axes (e.g. ``total_variation`` in m or V, ``iae`` in
        rad).
    budgets : dict[str, float] or None
        Metric -> budget: a dashed line on the axis of that metric.
    chosen : dict[str, dict] or None
        Law -> the row picked within the budget (a ringed marker).
    papers : dict[str, dict] or None
        Law -> the paper's gains' row (a star; drawn when it has both columns).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
        One axes: a step line and dots per law (colour ``Ci`` for the i-th law; trials with the same costs are one
        dot, and the legend counts the distinct points).
    """
    fig = Figure(figsize=(7.0, 4.8), layout="constrained")
    ax = fig.subplots()
    drawn = False
    for i, (law, rows) in enumerate(fronts.items()):
        xs, ys = _xy(rows, x, y)
        if xs.size == 0:
            continue
        colour = f"C{i % 10}"
        ax.step(xs, ys, where="post", color=colour, lw=1.0, alpha=0.7)
        ax.scatter(xs, ys, s=16, color=colour, label=f"{law} ({xs.size} points)", zorder=3)
        drawn = True
        pick = (chosen or {}).get(law)
        if pick is not None and _ok(pick.get(x)) and _ok(pick.get(y)):
            ax.scatter([pick[x]], [pick[y]], s=110, facecolors="none", edgecolors=colour, linewidths=1.8, zorder=4)
        paper = (papers or {}).get(law)
        if paper is not None and _ok(paper.get(x)) and _ok(paper.get(y)):
            ax.scatter([paper[x]], [paper[y]], marker="*", s=110, color=colour, edgecolors="k", zorder=4)
    for metric, bound in (budgets or {}).items():
        if metric == x:
            ax.axvline(bound, color="k", ls="--", lw=0.9, label=f"budget {metric} = {bound:g}")
        elif metric == y:
            ax.axhline(bound, color="k", ls="--", lw=0.9, label=f"budget {metric} = {bound:g}")
    if drawn:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlabel(LABELS.get(x, x))
    ax.set_ylabel(LABELS.get(y, y))
    ax.set_title(title or "Pareto fronts (training values; star: the paper's gains, ring: picked)")
    ax.grid(True, which="both", alpha=0.3)
    if drawn:
        ax.legend(loc="upper right", fontsize="small")
    return fig
