"""The payload estimate of a run against the true payload m(t), for laws that estimate the payload online."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

_MAX_POINTS = 20_000


def plot_payload_estimate(result, *, index: int = 0, title: str | None = None, ax=None) -> Figure:
    """Figure of the estimate ``m_hat(t)`` against the true payload ``m(t)``, kg, and of their difference.

    Parameters
    ----------
    result : SimulationResult
        A run with ``record_weights=True`` of a law whose controller state holds the estimate (e.g.
        :class:`~payloadctl.controllers.payload_estimation.PayloadEstimator`, whose state is ``[m_hat]``).
        ``result.t`` (s), ``result.payload`` (kg), ``result.weights`` shape (N+1, state size).
    index : int
        Entry of the controller state that is the estimate (0 for the payload estimator).
    title : str or None
        Figure title.
    ax : matplotlib Axes or None
        Draw the estimate and the true payload on this axes (one panel, no error panel); its figure is returned.

    Returns
    -------
    matplotlib.figure.Figure
        Built without pyplot; save it with :func:`payloadctl.plotting.paper.save`.

    Raises
    ------
    ValueError
        If the run has no recorded controller state or ``index`` is outside it.
    """
    if result.weights is None:
        raise ValueError("result.weights=None is not allowed; allowed: a run with simulate(..., record_weights=True)")
    weights = np.asarray(result.weights)
    size = weights.shape[1] if weights.ndim == 2 else 0
    if not isinstance(index, int | np.integer) or not 0 <= index < size:
        raise ValueError(f"index={index!r} is not allowed; allowed: an integer in [0, {size}) (the state size)")
    t, m_true, m_hat = np.asarray(result.t), np.asarray(result.payload), weights[:, index]
    s = slice(None, None, max(1, t.size // _MAX_POINTS))
    if ax is None:
        fig = Figure(figsize=(8.0, 4.5), layout="constrained")
        top, bottom = fig.subplots(2, 1, sharex=True)
    else:
        fig, top, bottom = ax.figure, ax, None
    top.plot(t[s], m_true[s], color="black", linewidth=0.8, label="true payload m(t)")
    top.plot(t[s], m_hat[s], color="tab:green", linewidth=1.0, label="estimate m_hat(t)")
    top.set_ylabel("payload (kg)")
    top.legend(loc="best", fontsize="small")
    if bottom is not None:
        bottom.plot(t[s], (m_hat - m_true)[s], color="tab:green", linewidth=1.0)
        bottom.axhline(0.0, color="black", linewidth=0.5)
        bottom.set_ylabel("m_hat - m (kg)")
        bottom.set_xlabel("time (s)")
    else:
        top.set_xlabel("time (s)")
    if title is not None:
        fig.suptitle(title)
    return fig
