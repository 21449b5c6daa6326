"""The kernel's arguments, one tuple per concern, each packed in one place from prepared cases.

``run_lanes(order, lanes, lo, hi, plant, controller, signals, grid, outputs)``: a single run passes one case, a
batch many; a field added to one concern changes one packer here.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .setup import Case


def pad(rows: list[np.ndarray], fill: float) -> np.ndarray:
    """Stack 1-D or 2-D ``rows`` along a new first axis, the last axis padded with ``fill`` to the widest."""
    width = max(r.shape[-1] for r in rows)
    out = np.full((len(rows),) + rows[0].shape[:-1] + (width,), fill)
    for i, r in enumerate(rows):
        out[i, ..., : r.shape[-1]] = r
    return out


def plant_arguments(cases: Sequence[Case]) -> tuple:
    """``(kind, pp, x0, xlo, xhi, ulo, uhi)``: every array per scenario (the plant's limits are per run)."""
    c0 = cases[0]
    return (
        int(c0.pkind),
        np.stack([c.pp for c in cases]),
        np.stack([c.x0 for c in cases]),
        np.stack([c.xlo for c in cases]),
        np.stack([c.xhi for c in cases]),
        np.array([c.ulo for c in cases]),
        np.array([c.uhi for c in cases]),
    )


def controller_arguments(cases: Sequence[Case]) -> tuple:
    """``(cp, bp, cs, work_size, model_kind, mp)``; ``cs`` is written with the final states."""
    c0 = cases[0]
    S = len(cases)
    cs = np.stack([c.cs for c in cases]) if c0.cs.size else np.zeros((S, 0))
    mp = pad([c.mp for c in cases], 0.0)
    return pad([c.cp for c in cases], 0.0), pad([c.bp for c in cases], 0.0), cs, c0.work_size, c0.model_kind, mp


def signal_arguments(cases: Sequence[Case]) -> tuple:
    """``(sch_t, sch_v, noise_std, quant, seeds, blocks)``; schedules padded with their last piece; all per
    scenario."""
    sch_t = pad([c.sch_t for c in cases], np.inf)
    sch_v = np.zeros_like(sch_t)
    for i, c in enumerate(cases):
        P = c.sch_v.shape[1]
        sch_v[i, :, :P] = c.sch_v
        sch_v[i, :, P:] = c.sch_v[:, -1:]
    noise = np.stack([c.noise_std for c in cases])
    quant = np.array([c.quant for c in cases])
    seeds = np.array([c.seed for c in cases], dtype=np.int64)
    return sch_t, sch_v, noise, quant, seeds, np.stack([c.blocks for c in cases])


def grid_arguments(cases: Sequence[Case]) -> tuple:
    """``(Ts, N, substeps, pf_omega, pf_a, pf_np, E_Ts, max_error, ev_end, ev_ws, end_start)``; the error bound
    and the metric windows per scenario, the rest shared by the cases of one kernel call."""
    c0 = cases[0]
    ev_end = pad([c.ev_end for c in cases], np.inf)
    ev_ws = pad([c.ev_ws for c in cases], np.inf)
    return (
        c0.Ts, c0.N, c0.substeps, c0.pf_omega, c0.pf_a, c0.pf_np, c0.E_Ts, np.array([c.max_error for c in cases]),
        ev_end, ev_ws, c0.end_start,
    )  # fmt: skip


def outcome_arrays(S: int, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fresh ``metrics`` (S, width), ``status`` and ``last`` (S,) for the kernel to fill."""
    return np.empty((S, width)), np.zeros(S, dtype=np.int64), np.zeros(S, dtype=np.int64)
