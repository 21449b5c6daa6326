"""The paper's figures (Figs. 3, 5, 6), the adaptation diagnostics, and the figure of a single run.

Styled like the paper: SMC dashed, AFC dotted, the set-point solid. Each function returns a
``matplotlib.figure.Figure`` built without pyplot (no global state, Agg when saved); :func:`save` writes it
atomically as PNG. Units: angles rad, velocities rad/s, the arm's input m, the servo's V, payload kg.
"""

from __future__ import annotations

import os

import numpy as np
from matplotlib.figure import Figure

from .._io import write_with
from ..experiments import Reproduction, gain_estimate, persistent_excitation

STYLE = {
    "smc": {"linestyle": "--", "color": "tab:blue", "label": "SMC"},
    "afc": {"linestyle": ":", "color": "tab:red", "label": "AFC"},
}
"""Line style per controller short name (the paper: SMC dashed, AFC dotted)."""

SETPOINT_STYLE = {"linestyle": "-", "color": "black", "linewidth": 0.8, "label": "set-point"}

_MAX_POINTS = 20_000  # per line: enough to show chattering at 1 ms sampling in a page-wide figure


def _every(n: int) -> int:
    return max(1, n // _MAX_POINTS)


def _input_unit(scenario) -> str:
    return "V" if type(scenario.plant).__name__ == "DCServo" else "m"


def _lines(ax, results: dict, signal, ylabel: str) -> None:
    for name, r in results.items():
        s = slice(None, None, _every(r.t.size))
        ax.plot(r.t[s], signal(r)[s], linewidth=1.0, **STYLE.get(name, {"label": name}))
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _setpoint(ax, scenario, results: dict) -> None:
    t = next(iter(results.values())).t
    ax.step(t, scenario.setpoint(t), where="post", **SETPOINT_STYLE)


def _finish(fig: Figure, axes, title: str) -> Figure:
    axes[-1].set_xlabel("time t (s)")
    axes[0].legend(loc="best", fontsize="small")
    fig.suptitle(title)
    fig.align_ylabels(axes)
    return fig


def _panels(rows: int, height: float):
    """A figure 8 in wide and ``height`` in high with ``rows`` panels over one time axis.

    Fixed margins in inches (room for the title, the y labels and their ticks, the time axis), not matplotlib's
    constrained layout, which measured every tick label of every panel twice per figure: the four figures of
    ``payloadctl reproduce`` drew in 0.8 in place of 1.5 s (measured in one process, three rounds, when the margins
    were fixed; the commit that fixed them gives the figures)."""
    fig = Figure(figsize=(8.0, height))
    fig.subplots_adjust(left=0.95 / 8.0, right=1.0 - 0.2 / 8.0, top=1.0 - 0.45 / height, bottom=0.5 / height,
                        hspace=0.3 * rows / (height - 0.95))  # fmt: skip
    return fig, fig.subplots(rows, 1, sharex=True)


def _tracking(axes, scenario, results: dict) -> None:
    """Set-point and outputs on ``axes[0]``, errors on ``axes[1]``."""
    _setpoint(axes[0], scenario, results)
    _lines(axes[0], results, lambda r: r.y, "angle x1 (rad)")
    _lines(axes[1], results, lambda r: r.e, "error e (rad)")


def _inputs_and_payload(axes, scenario, results: dict) -> None:
    """Inputs on ``axes[0]``, the payload schedule on ``axes[1]``."""
    _lines(axes[0], results, lambda r: r.u, f"input u ({_input_unit(scenario)})")
    first = next(iter(results.values()))
    axes[1].step(first.t, first.payload, where="post", color="black", linewidth=1.0, label="payload")
    axes[1].set_ylabel("payload m (kg)")
    axes[1].grid(True, alpha=0.3)


def fig3(rep: Reproduction) -> Figure:
    """Fig. 3: arm with varying payload (V-A): set-point and outputs, errors, inputs, payload."""
    fig, axes = _panels(4, 9.0)
    _tracking(axes, rep.va, rep.va_results)
    _inputs_and_payload(axes[2:], rep.va, rep.va_results)
    return _finish(fig, axes, "Fig. 3: Delft arm, varying payload (SMC dashed, AFC dotted)")


def fig5(rep: Reproduction) -> Figure:
    """Fig. 5: DC servo (V-B): (a) set-point and outputs, (b) tracking errors."""
    fig, axes = _panels(2, 6.0)
    _tracking(axes, rep.vb, rep.vb_results)
    return _finish(fig, axes, "Fig. 5: DC servo tracking (SMC dashed, AFC dotted)")


def fig6(rep: Reproduction) -> Figure:
    """Fig. 6: DC servo (V-B): (a) angular velocities, (b) input voltages."""
    fig, axes = _panels(2, 6.0)
    res = rep.vb_results
    _lines(axes[0], res, lambda r: r.x[:, 1], "velocity x2 (rad/s)")
    _lines(axes[1], res, lambda r: r.u, f"input u ({_input_unit(rep.vb)})")
    return _finish(fig, axes, "Fig. 6: DC servo velocities and inputs (SMC dashed, AFC dotted)")


def adaptation(rep: Reproduction, window: float = 10.0) -> Figure:
    """AFC diagnostics the paper does not show: g_hat(x) against g(x), and the excitation level of eq. (16).

    Rows: V-A gains; V-B gains; ``lambda_min`` of the windowed integral of phi phi^T (window ``window`` s)
    for both scenarios, on a log scale (values at or below 1e-16 s are drawn at 1e-16 s).
    """
    fig, axes = _panels(3, 8.0)
    for ax, scen, res, tag in ((axes[0], rep.va, rep.va_results, "V-A"), (axes[1], rep.vb, rep.vb_results, "V-B")):
        t, g_hat, g_true = gain_estimate(res["afc"], scen, "afc")
        unit = _input_unit(scen)
        ax.plot(t, g_true, color="black", linewidth=1.0, label="true g(x)")
        ax.plot(t, g_hat, linewidth=1.0, **{**STYLE["afc"], "label": "AFC g_hat(x)"})
        ax.set_ylabel(f"{tag} g (rad/s^2/{unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    ax = axes[2]
    for scen, res, tag, ls in ((rep.va, rep.va_results, "V-A", ":"), (rep.vb, rep.vb_results, "V-B", "-.")):
        t, alpha = persistent_excitation(res["afc"], scen.controller("afc").basis, window)
        ax.semilogy(t, np.maximum(alpha, 1e-16), linestyle=ls, linewidth=1.0, label=f"{tag} lambda_min")
    ax.set_ylabel(f"lambda_min over {window:g} s (s)")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time t (s)")
    fig.suptitle("AFC adaptation: estimated vs true input gain, persistent excitation (Definition 1)")
    fig.align_ylabels(axes)
    return fig


def run_figure(scenario, controller: str, result) -> Figure:
    """One run of ``payloadctl simulate``: set-point and output, error, input, payload."""
    fig, axes = _panels(4, 8.0)
    res = {controller: result}
    s = slice(None, None, _every(result.t.size))
    axes[0].plot(result.t[s], result.y_ref[s], color="gray", linewidth=0.8, label="reference y_r")
    _tracking(axes, scenario, res)
    _inputs_and_payload(axes[2:], scenario, res)
    status = "" if result.ok else f" [{result.message}]"
    return _finish(fig, axes, f"{scenario.name}, {controller.upper()}{status}")


def save(fig: Figure, path: str | os.PathLike, dpi: int = 110) -> None:
    """Write ``fig`` as PNG to ``path`` atomically (temporary name, then rename)."""
    write_with(path, lambda p: fig.savefig(p, format="png", dpi=dpi))


def paper_figures(rep: Reproduction) -> dict[str, Figure]:
    """Every figure of ``payloadctl reproduce`` by file name."""
    return {"fig3.png": fig3(rep), "fig5.png": fig5(rep), "fig6.png": fig6(rep), "adaptation.png": adaptation(rep)}
