"""Batches: many scenarios through the same kernel as single runs, side by side in lanes, on a pool of threads."""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np

from ..controllers import _kernels as ctrl
from ..fuzzy import basis_structure
from ..metrics import NAMES, Metrics
from ._kernels import kernels_for
from ._loop import kind_token, lanes_token, order_token
from .setup import Case, Status, prepare, status_message

# fields that every case of one batch must share (they are scalars or shared arrays of the kernel)
_SHARED = ("pkind", "ckind", "work_size", "Ts", "N", "substeps", "pf_omega", "quant", "max_error", "end_start")
_SHARED_ARRAYS = ("xlo", "xhi", "pf_a", "pf_np", "E_Ts", "noise_std")
LANES = 32
"""Scenarios a thread runs side by side (SIMD across scenarios) in a large batch. A batch of fewer than
``2 * LANES`` runs 8 (the vector width of AVX-512 in doubles), so that few lanes idle; a noisy batch runs one
(numpy's generator is one stream)."""
SMALL_LANES = 8


@dataclass(frozen=True)
class BatchResult:
    """Per-scenario outcomes of a batch, in input order.

    Attributes
    ----------
    metrics : ndarray, shape (S, 6)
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


def _pad(rows: list[np.ndarray], fill: float) -> np.ndarray:
    width = max(r.shape[-1] for r in rows)
    out = np.full((len(rows),) + rows[0].shape[:-1] + (width,), fill)
    for i, r in enumerate(rows):
        out[i, ..., : r.shape[-1]] = r
    return out


def _threads(threads: int | None) -> int:
    if threads is None:
        return numba.get_num_threads()
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads={threads!r} is not allowed; allowed: an integer >= 1 or None (all cores)")
    return int(threads)


def run_cases(plant, cases: Sequence[Case], threads: int | None = None) -> BatchResult:
    """Run prepared cases (same plant kind, controller kind, grid and sensor settings) in parallel.

    ``threads`` (default: numba's thread count, all cores unless ``NUMBA_NUM_THREADS`` says otherwise) run
    disjoint ranges of cases through the GIL-free kernel, :data:`LANES` cases side by side in each (vectorised
    across cases). Every case is independent (its noise generator is seeded at its start; a noisy batch runs one
    case per lane group), so the results do not depend on the number of threads, and they agree with
    :func:`~payloadctl.simulate` to 1e-12 (tested). Besides the grid and sensor settings, the cases share the
    controller's structure: whether a sliding-mode controller uses a nominal model, and the fuzzy basis layout.

    ``plant`` selects the kernel (it matters for :class:`InputAffinePlant` only); per-case plant
    parameters come from the cases.
    """
    if len(cases) == 0:
        raise ValueError("cases=[] is not allowed; allowed: at least one scenario")
    c0 = cases[0]
    for name in _SHARED:
        if any(getattr(c, name) != getattr(c0, name) for c in cases):
            raise ValueError(f"{name} differs between the scenarios of one batch; allowed: the same value")
    for name in _SHARED_ARRAYS:
        if any(not np.array_equal(getattr(c, name), getattr(c0, name)) for c in cases):
            raise ValueError(f"{name} differs between the scenarios of one batch; allowed: the same value")
    if c0.ckind == ctrl.SLIDING_MODE:
        for j, name in ((ctrl.SMC_MODEL, "the nominal model"), (ctrl.SMC_KIND, "the nominal plant kind")):
            if any(c.cp[j] != c0.cp[j] for c in cases):
                raise ValueError(f"{name} differs between the scenarios of one batch; allowed: the same")
    if c0.ckind == ctrl.ADAPTIVE_FUZZY and any(basis_structure(c.bp) != basis_structure(c0.bp) for c in cases):
        raise ValueError("the fuzzy basis layout differs between the scenarios of one batch; allowed: the same")
    S, n = len(cases), c0.x0.size
    sch_t = _pad([c.sch_t for c in cases], np.inf)
    sch_v = np.zeros_like(sch_t)
    for i, c in enumerate(cases):
        L = c.sch_v.shape[1]
        sch_v[i, :, :L] = c.sch_v
        sch_v[i, :, L:] = c.sch_v[:, -1:]
    cs = np.stack([c.cs for c in cases]) if c0.cs.size else np.zeros((S, 0))
    metrics = np.empty((S, 6))
    status = np.zeros(S, dtype=np.int64)
    last = np.zeros(S, dtype=np.int64)
    d1, d2 = np.zeros((1, 1)), np.zeros((1, 1, n))  # no trajectories are recorded
    dw = np.zeros((1, 1, max(cs.shape[1], 1)))
    K = kernels_for(plant)
    args = (
        kind_token(c0.pkind), np.stack([c.pp for c in cases]), np.stack([c.x0 for c in cases]), c0.xlo, c0.xhi,
        c0.ulo, c0.uhi,
        c0.ckind, _pad([c.cp for c in cases], 0.0), _pad([c.bp for c in cases], 0.0), cs, c0.work_size,
        sch_t, sch_v,
        c0.Ts, c0.N, c0.substeps,
        c0.pf_omega, c0.pf_a, c0.pf_np, c0.E_Ts,
        c0.noise_std, c0.quant, np.array([c.seed for c in cases], dtype=np.int64),
        c0.max_error, _pad([c.ev_end for c in cases], np.inf), _pad([c.ev_ws for c in cases], np.inf),
        c0.end_start,
        False, False,
        d2, d1, d1, d1, d1, d1, d1, dw,
        metrics, status, last,
    )  # fmt: skip
    workers = _threads(threads)
    lanes = 1 if np.any(c0.noise_std > 0.0) else (LANES if S >= 2 * LANES else min(SMALL_LANES, LANES))
    order, lanes_t = order_token(n), lanes_token(lanes)
    # without JIT the kernel is plain Python: no parallelism, and numpy's global noise generator is shared
    if workers == 1 or S <= lanes or numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        K.run_lanes(order, lanes_t, 0, S, *args)
    else:
        # disjoint ranges of whole lane groups, handed out dynamically (runs that diverge early are short)
        size = lanes * max(1, math.ceil(S / (8 * workers * lanes)))
        with ThreadPoolExecutor(max_workers=workers) as pool:
            jobs = [pool.submit(K.run_lanes, order, lanes_t, lo, min(lo + size, S), *args) for lo in range(0, S, size)]  # type: ignore[arg-type]
            for f in jobs:
                f.result()
    diverged_at = np.where(status == Status.OK, np.nan, last * c0.Ts)
    return BatchResult(metrics=metrics, status=status, diverged_at=diverged_at, final_states=cs)


def simulate_batch(plant, controller, variations: Sequence[dict], threads: int | None = None, **common) -> BatchResult:
    """Run many variations of one closed loop in parallel (metrics only, O(S) memory).

    Parameters
    ----------
    plant, controller :
        Defaults for every run; a variation may override them with ``plant=`` / ``controller=`` (same kinds).
    variations : sequence of dict
        Per-run keyword arguments of :func:`payloadctl.simulate` (payload, setpoint, x0, seed, ...).
    threads : int or None
        numba threads (default: all). Results do not depend on it.
    **common :
        Keyword arguments of :func:`payloadctl.simulate` shared by all runs.
    """
    cases = []
    for var in variations:
        kw = dict(common)
        kw.update(var)
        p = kw.pop("plant", plant)
        c = kw.pop("controller", controller)
        if p.kind != plant.kind or c.kind != controller.kind:
            raise ValueError("a variation changes the plant or controller kind; allowed: the same kinds")
        cases.append(prepare(p, c, **kw))
    return run_cases(plant, cases, threads)
