"""Batches: many scenarios through the same kernel as single runs, side by side in lanes, on a pool of threads."""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol

import numba
import numpy as np

from ..metrics import NAMES, Metrics
from ._kernels import kernels_for
from ._loop import lanes_token, order_token
from ._pack import controller_arguments, grid_arguments, outcome_arrays, plant_arguments, signal_arguments
from .setup import PER_RUN, Case, PackMemo, Status, prepare, status_message, vary

LANES = 32
"""Scenarios a thread runs side by side (SIMD across scenarios) in a batch of at least ``LANES`` runs. A smaller
batch runs one lane (the single runs' kernel), and so does a noisy batch (numpy's generator is one stream). No
batch size runs 8 lanes any more: measured (BENCHMARKS.md, "Cold start"), 8 lanes ran batches of 4 to 48 runs
no faster than the better of 1 and 32, and they cost every law a third compiled loop."""


def lane_count(runs: int, noisy: bool) -> int:
    """Lanes of a kernel call of ``runs`` cases: :data:`LANES` for at least that many, else one (also when noisy)."""
    return LANES if runs >= LANES and not noisy else 1


class BatchLike(Protocol):
    """What a league table and a summary read of a batch: its run count, outcomes and metric columns.

    :class:`BatchResult` is one; so is an arm batch seen per run with its joints summed
    (``payloadctl.arms.scenarios.JointSum``).
    """

    def __len__(self) -> int: ...

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of runs that did not diverge, shape (S,)."""
        ...

    @property
    def status(self) -> np.ndarray:
        """:class:`Status` codes (0 = OK), shape (S,)."""
        ...

    def column(self, name: str) -> np.ndarray:
        """One metric of :data:`payloadctl.metrics.NAMES` over all runs, shape (S,)."""
        ...


@dataclass(frozen=True)
class BatchResult:
    """Per-scenario outcomes of a batch, in input order.

    Parameters
    ----------
    metrics : ndarray, shape (S, len(NAMES))
        Columns as :data:`payloadctl.metrics.NAMES`; NaN rows for diverged runs.
    status : ndarray of int, shape (S,)
        :class:`Status` codes (0 = OK).
    diverged_at : ndarray, shape (S,)
        Time of divergence, s (NaN when OK).
    final_states : ndarray, shape (S, state size)
        Controller states at the end of each run.
    """

    metrics: np.ndarray
    status: np.ndarray
    diverged_at: np.ndarray
    final_states: np.ndarray

    def __len__(self) -> int:
        return self.status.shape[0]

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of runs that did not diverge."""
        return self.status == Status.OK

    def messages(self) -> list[str]:
        """One reason per run ("completed" or why it diverged)."""
        return [
            status_message(s, 0.0 if np.isnan(t) else t) for s, t in zip(self.status, self.diverged_at, strict=True)
        ]

    def run_metrics(self, i: int) -> Metrics:
        """Metrics of run ``i``."""
        return Metrics.from_array(self.metrics[i])

    def column(self, name: str) -> np.ndarray:
        """One metric over all runs, by name."""
        return self.metrics[:, NAMES.index(name)]


def worker_count(threads: int | None) -> int:
    """Worker threads of a batch: ``threads`` (an integer >= 1, else a ValueError naming it), or numba's thread
    count (all cores unless ``NUMBA_NUM_THREADS`` says otherwise) for None."""
    if threads is None:
        return numba.get_num_threads()
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads={threads!r} is not allowed; allowed: an integer >= 1 or None (all cores)")
    return int(threads)


def _group_key(c: Case) -> tuple:
    """What the cases of one kernel call share: the compiled loop (plant functions, law), the sampling grid and
    prefilter, whether the run is noisy, and the layout of the controller's arrays. Everything else a run takes
    (plant parameters and limits, controller parameters, basis values, schedules, x0, seeds, noise, quantisation,
    max_error) is per lane."""
    plant_key = (c.pkind, getattr(c.plant, "f_function", None), getattr(c.plant, "g_function", None))
    noisy = bool(np.any(c.noise_std > 0.0))  # noisy runs need one lane each (one generator stream)
    return (
        plant_key, c.law, c.model_kind, c.work_size, c.Ts, c.N, c.substeps, c.pf_omega, c.end_start, noisy,
        c.x0.size, c.cs.size, c.cp.size, c.mp.size, c.layout,
    )  # fmt: skip


def _submit_group(pool: Executor, cases: Sequence[Case], workers: int) -> tuple:
    """Submit one kernel call (on ``workers`` threads of ``pool``) for cases that share :func:`_group_key`:
    its futures and the arrays it fills, ``(metrics, status, last, final controller states)``."""
    c0 = cases[0]
    S, n = len(cases), c0.x0.size
    controller = controller_arguments(cases)
    metrics, status, last = outcome_arrays(S, len(NAMES))
    d1, d2 = np.zeros((1, 1)), np.zeros((1, 1, n))  # no trajectories are recorded
    dw = np.zeros((1, 1, max(controller[2].shape[1], 1)))
    outputs = (False, False, d2, d1, d1, d1, d1, d1, d1, dw, metrics, status, last)
    args = (plant_arguments(cases), controller, signal_arguments(cases), grid_arguments(cases), outputs)
    K = kernels_for(c0.plant, c0.law)
    lanes = lane_count(S, bool(np.any(c0.noise_std > 0.0)))
    order, lanes_t = order_token(n), lanes_token(lanes)
    futures = submit_ranges(pool, K.run_lanes, (order, lanes_t), S, lanes, workers, args)
    return futures, (metrics, status, last, controller[2])


def _ranges(S: int, lanes: int, workers: int) -> list[tuple[int, int]]:
    """Disjoint ``(lo, hi)`` ranges of whole lane groups covering ``0 .. S - 1``, largest first (guided).

    Each takes a share of the groups left (``1 / (2 workers)``, at least one group), so the last ranges handed out
    are single groups: a thread that finishes early waits at most about one group for the others.
    """
    groups = math.ceil(S / lanes)
    out, g = [], 0
    while g < groups:
        take = max(1, math.ceil((groups - g) / (2 * workers)))
        out.append((g * lanes, min((g + take) * lanes, S)))
        g += take
    return out


def _serial(workers: int, S: int, lanes: int) -> bool:
    """Whether a kernel call runs in the calling thread: one group, one worker, or plain Python (without JIT the
    kernel gains nothing from threads, and numpy's global noise generator is shared)."""
    return workers == 1 or S <= lanes or bool(numba.config.DISABLE_JIT)  # type: ignore[attr-defined]


def submit_ranges(pool: Executor, kernel, tokens: tuple, S: int, lanes: int, workers: int, args: tuple) -> list:
    """Submit ``kernel(*tokens, lo, hi, *args)`` over the ranges of :func:`_ranges` to ``pool``; their futures.

    Runs in the calling thread instead (and returns no futures) where :func:`_serial` says so.
    """
    if _serial(workers, S, lanes):
        kernel(*tokens, 0, S, *args)
        return []
    return [pool.submit(kernel, *tokens, lo, hi, *args) for lo, hi in _ranges(S, lanes, workers)]


def run_ranges(kernel, tokens: tuple, S: int, lanes: int, workers: int, args: tuple) -> None:
    """``kernel(*tokens, lo, hi, *args)`` over scenarios ``0 .. S - 1``, on ``workers`` threads.

    The ranges are disjoint runs of whole lane groups, largest first, handed out dynamically (runs that diverge
    early are short); the kernel releases the GIL. One call, in this thread, for a batch of one group, one worker
    or without JIT (:func:`_serial`). The one dispatch of the one-joint loop and the arms' loop
    (``payloadctl.arms.control``).
    """
    with ThreadPoolExecutor(max_workers=workers) as pool:  # no thread starts for a serial call
        for f in submit_ranges(pool, kernel, tokens, S, lanes, workers, args):
            f.result()


class PendingBatch:
    """Cases submitted to a thread pool by :func:`submit_cases`; :meth:`result` waits for them.

    Several pending batches on one pool run back to back: a thread that has finished one batch's ranges takes the
    next batch's instead of waiting for the other threads (what a Monte Carlo's chunks and laws do).
    """

    def __init__(self, cases: Sequence[Case], groups: list, parts: list) -> None:
        self._cases, self._groups, self._parts = cases, groups, parts

    def result(self) -> BatchResult:
        """The batch's :class:`BatchResult`, once every one of its kernel calls has ended (re-raises their errors)."""
        cases = self._cases
        S = len(cases)
        width = max(c.cs.size for c in cases)
        metrics = np.empty((S, len(NAMES)))
        status = np.zeros(S, dtype=np.int64)
        last = np.zeros(S, dtype=np.int64)
        final = np.full((S, width), np.nan)
        Ts = np.empty(S)
        for members, (futures, (m, st, la, cs)) in zip(self._groups, self._parts, strict=True):
            for f in futures:
                f.result()
            idx = np.asarray(members)
            metrics[idx], status[idx], last[idx] = m, st, la
            final[idx, : cs.shape[1]] = cs
            Ts[idx] = cases[members[0]].Ts
        diverged_at = np.where(status == Status.OK, np.nan, last * Ts)
        return BatchResult(metrics=metrics, status=status, diverged_at=diverged_at, final_states=final)


def submit_cases(cases: Sequence[Case], pool: Executor, workers: int) -> PendingBatch:
    """Submit prepared cases to ``pool`` (``workers`` threads) and return at once; see :func:`run_cases`.

    A group of one lane group, one worker or plain Python runs in the calling thread before this returns.
    """
    if len(cases) == 0:
        raise ValueError("cases=[] is not allowed; allowed: at least one scenario")
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(cases):
        groups.setdefault(_group_key(c), []).append(i)
    members = list(groups.values())
    return PendingBatch(cases, members, [_submit_group(pool, [cases[i] for i in m], workers) for m in members])


def run_cases(cases: Sequence[Case], threads: int | None = None) -> BatchResult:
    """Run prepared cases in parallel; each case gets exactly what :func:`~payloadctl.simulate` would give it.

    Cases are grouped by what one kernel call shares (plant kind and user functions, control law, grid, limits
    and sensor settings, array layouts); each group runs through the GIL-free kernel on ``threads`` (default:
    numba's thread count, all cores unless ``NUMBA_NUM_THREADS`` says otherwise), :data:`LANES` cases side by
    side (vectorised across cases); the cases of one kernel call are regrouped 16 times per run, so a lane whose
    case has ended (diverged) takes another instead of idling. Every case is independent (its noise generator is
    seeded at its start; a noisy batch runs one case per lane group), so the results do not depend on the number
    of threads or on the other cases, and they agree with :func:`~payloadctl.simulate` to 1e-12 (tested).

    Parameters
    ----------
    cases : sequence of Case
        Runs packed by ``payloadctl.simulation.setup.prepare``.
    threads : int or None
        Worker threads (default: all cores).

    Returns
    -------
    BatchResult
        One row per case, in order; ``final_states`` padded with NaN to the widest controller state.
    """
    workers = worker_count(threads)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return submit_cases(cases, pool, workers).result()


def simulate_batch(plant, controller, variations: Sequence[dict], threads: int | None = None, **common) -> BatchResult:
    """Run many variations of one closed loop in parallel (metrics only, O(S) memory).

    Parameters
    ----------
    plant, controller :
        Defaults for every run; a variation may override them with ``plant=`` / ``controller=`` (any plant and
        law: runs are grouped by what one kernel call shares, and each gets what :func:`simulate` gives it).
    variations : sequence of dict
        Per-run keyword arguments of :func:`payloadctl.simulate` (payload, setpoint, x0, seed, ...).
    threads : int or None
        numba threads (default: all). Results do not depend on it.
    **common :
        Keyword arguments of :func:`payloadctl.simulate` shared by all runs.

    Returns
    -------
    BatchResult
        Metrics, status, divergence time and final controller state of every run, in order; each equals what
        :func:`payloadctl.simulate` gives the same run (to 1e-12).
    """
    return run_cases(prepare_batch(plant, controller, variations, **common), threads)


def prepare_batch(plant, controller, variations: Sequence[dict], **common) -> list[Case]:
    """The cases of :func:`simulate_batch` (same arguments), packed for :func:`run_cases` or :func:`submit_cases`.

    A variation that sets only a plant, payload, set-point and seed (``setup.PER_RUN``: a Monte Carlo's) is packed
    from the first such run's case (``setup.vary``), which checks and packs only those four; the cases are the ones
    :func:`~payloadctl.simulation.setup.prepare` gives (tested field by field).
    """
    cases = []
    memo = PackMemo()
    template = None
    for var in variations:
        kw = dict(common)
        kw.update(var)
        p = kw.pop("plant", plant)
        per_run = var.keys() <= PER_RUN
        if per_run and template is not None:
            case = vary(template, p, kw.get("payload"), kw.get("setpoint"), kw.get("seed", 0), memo)
            if case is not None:
                cases.append(case)
                continue
        case = prepare(p, kw.pop("controller", controller), memo=memo, **kw)
        if per_run and template is None:
            template = case
        cases.append(case)
    return cases
