"""The kernel's arguments, one tuple per concern, each packed in one place from prepared cases.

``run_lanes(order, lanes, lo, hi, plant, controller, signals, grid, outputs)``: a single run passes one case, a
batch many; a field added to one concern changes one packer here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._loop import kind_token
from .setup import Case


def pad(rows: list[np.ndarray], fill: float) -> np.ndarray:
    """Stack 1-D or 2-D ``rows`` along a new first axis, the last axis padded with ``fill`` to the widest."""
    width = max(r.shape[-1] for r in rows)
    out = np.full((len(rows),) + rows[0].shape[:-1] + (width,), fill)
    for i, r in enumerate(rows):
        out[i, ..., : r.shape[-1]] = r
    return out


def plant_arguments(cases: Sequence[Case]) -> tuple:
    """``(kind, pp, x0, xlo, xhi, ulo, uhi)``."""
    c0 = cases[0]
    return (
        kind_token(c0.pkind),
        np.stack([c.pp for c in cases]),
        np.stack([c.x0 for c in cases]),
        c0.xlo,
        c0.xhi,
        c0.ulo,
        c0.uhi,
    )


def controller_arguments(cases: Sequence[Case]) -> tuple:
    """``(cp, bp, cs, work_size, model_kind, mp)``; ``cs`` is written with the final states."""
    c0 = cases[0]
    S = len(cases)
    cs = np.stack([c.cs for c in cases]) if c0.cs.size else np.zeros((S, 0))
    mp = pad([c.mp for c in cases], 0.0)
    return pad([c.cp for c in cases], 0.0), pad([c.bp for c in cases], 0.0), cs, c0.work_size, c0.model_kind, mp


def signal_arguments(cases: Sequence[Case]) -> tuple:
    """``(sch_t, sch_v, noise_std, quant, seeds)``; schedules padded with their last piece."""
    c0 = cases[0]
    sch_t = pad([c.sch_t for c in cases], np.inf)
    sch_v = np.zeros_like(sch_t)
    for i, c in enumerate(cases):
        P = c.sch_v.shape[1]
        sch_v[i, :, :P] = c.sch_v
        sch_v[i, :, P:] = c.sch_v[:, -1:]
    return sch_t, sch_v, c0.noise_std, c0.quant, np.array([c.seed for c in cases], dtype=np.int64)


def grid_arguments(cases: Sequence[Case]) -> tuple:
    """``(Ts, N, substeps, pf_omega, pf_a, pf_np, E_Ts, max_error, ev_end, ev_ws, end_start)``."""
    c0 = cases[0]
    ev_end = pad([c.ev_end for c in cases], np.inf)
    ev_ws = pad([c.ev_ws for c in cases], np.inf)
    return (
        c0.Ts, c0.N, c0.substeps, c0.pf_omega, c0.pf_a, c0.pf_np, c0.E_Ts, c0.max_error, ev_end, ev_ws, c0.end_start,
    )  # fmt: skip


def outcome_arrays(S: int, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fresh ``metrics`` (S, width), ``status`` and ``last`` (S,) for the kernel to fill."""
    return np.empty((S, width)), np.zeros(S, dtype=np.int64), np.zeros(S, dtype=np.int64)
