"""Running a sweep: chunks of points, each point a Monte Carlo batch, locally or as Dask tasks.

Locally (the default) the chunks run one after the other in this process and numba's parallel batch uses the local
cores; nothing imports Dask. With a scheduler address every missing chunk is one task on that Dask cluster, and the
results are stored here, chunk by chunk, as they arrive. Dask re-runs the tasks of a lost worker elsewhere; a
chunk that still fails is reported, and ``resume=True`` later computes just the chunks that are missing.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..montecarlo import run_montecarlo, summarize
from . import _fields as fl
from ._config import Sweep
from ._points import arm_design, base_scenario, build, is_arm, point_seed, point_values
from ._store import SweepStore


def run_point(sweep: Sweep, i: int, threads: int | None = None) -> dict:
    """Run the Monte Carlo batch of one point of a sweep.

    Parameters
    ----------
    sweep : Sweep
    i : int
        Point index, ``0 .. sweep.points - 1``.
    threads : int or None
        numba threads of the batch (default: all cores); the row does not depend on it.

    Returns
    -------
    dict
        ``point``, ``seed``, the swept values by key (``controller.gain``, ...) and
        :func:`payloadctl.montecarlo.summarize` of the batch (``iae_median`` in rad, ``divergence_rate``, ...).
    """
    values = point_values(sweep, i)
    seed = point_seed(sweep, i)
    if is_arm(sweep):  # random pick-and-place cycles under the point's design (payloadctl.arms.tuning)
        from ..arms.tuning import design_summary

        family = base_scenario(sweep.scenario)
        summary = design_summary(family, sweep.controller, arm_design(sweep, values), sweep.runs, seed, threads)
        return {"point": i, "seed": seed, **{k: fl.to_json(x) for k, x in values}, **summary}
    scenario, spec = build(sweep, values)
    result = run_montecarlo(scenario, sweep.controller, sweep.runs, seed, spec, threads=threads)
    return {"point": i, "seed": seed, **{k: fl.to_json(x) for k, x in values}, **summarize(result)}


def run_chunk(sweep: Sweep, chunk: int, threads: int | None = None) -> dict:
    """Run every point of one chunk (the unit of work, of storage and of ``--resume``).

    Parameters
    ----------
    sweep : Sweep
    chunk : int
        Chunk index, ``0 .. sweep.chunks - 1``.
    threads : int or None
        numba threads per batch, as :func:`run_point`.

    Returns
    -------
    dict
        ``chunk``, ``rows`` (one :func:`run_point` row per point, with its ``chunk``), ``seconds`` (wall time,
        s) and ``worker`` (``host:pid``); picklable, so that a Dask task can return it.
    """
    t0 = time.perf_counter()
    rows = [{**run_point(sweep, i, threads), "chunk": chunk} for i in sweep.chunk_points(chunk)]
    return {
        "chunk": chunk,
        "rows": rows,
        "seconds": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


@dataclass(frozen=True)
class SweepReport:
    """Outcome of :func:`run_sweep`.

    Parameters
    ----------
    sweep : Sweep
    store : Path
        The SQLite store.
    computed, skipped : int
        Chunks computed by this call, and chunks found already stored.
    failed : tuple of (int, str)
        Chunks that failed in this call, with the reason (resume to retry them).
    seconds : float
        Wall time of this call, s.
    """

    sweep: Sweep
    store: Path
    computed: int
    skipped: int
    failed: tuple
    seconds: float

    @property
    def complete(self) -> bool:
        """Whether every chunk of the sweep is stored."""
        return self.computed + self.skipped == self.sweep.chunks


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike,
    *,
    resume: bool = False,
    scheduler=None,
    threads: int | None = None,
    source: str | None = None,
    on_chunk: Callable[[dict], None] | None = None,
    progress: bool = False,
) -> SweepReport:
    """Run (or continue) ``sweep`` into the store under ``out``.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Output folder (``sweep.sqlite``, ``sweep.json``, ``sweep.toml``).
    resume : bool
        Continue the store under ``out`` (computing only its missing chunks); it must hold the same sweep.
    scheduler : str, distributed.Client or None
        None: run here. A Dask scheduler address (``tcp://host:port``) or client: one task per chunk there.
    threads : int or None
        numba threads per Monte Carlo batch. Default: all local cores locally, 1 per Dask task (one task per
        worker thread). Results do not depend on it.
    source : str or None
        The sweep file's text, kept beside the store.
    on_chunk : callable or None
        Called with each chunk's result after it is stored.
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    SweepReport
        Chunks computed, skipped (already stored) and failed, and the wall time; failed chunks are data, not
        exceptions, so that ``--resume`` can retry them.
    """
    t0 = time.perf_counter()
    store = SweepStore.open(out, sweep, resume=resume, source=source)
    try:
        done = store.done_chunks()
        todo = [c for c in range(sweep.chunks) if c not in done]
        from tqdm import tqdm

        bar = tqdm(total=sweep.chunks, initial=len(done), unit="chunk", desc=sweep.name, disable=not progress)

        def finish(result: dict) -> None:
            store.commit_chunk(result["chunk"], result["rows"], result["seconds"], result["worker"])
            bar.update(1)
            if on_chunk is not None:
                on_chunk(result)

        if scheduler is None:
            failed = []
            for c in todo:
                finish(run_chunk(sweep, c, threads))
        else:
            failed = _run_dask(sweep, todo, scheduler, 1 if threads is None else threads, finish)
        bar.close()
        computed = len(todo) - len(failed)
        return SweepReport(sweep, store.path, computed, len(done), tuple(failed), time.perf_counter() - t0)
    finally:
        store.close()


def _run_dask(sweep: Sweep, todo: list[int], scheduler, threads: int, finish) -> list[tuple[int, str]]:
    """Submit one task per chunk and store the results as they complete; the chunks that failed, with why."""
    from distributed import Client, as_completed

    own = not isinstance(scheduler, Client)
    client = Client(scheduler, set_as_default=False) if own else scheduler
    try:
        _check_workers(client)
        prefix = f"payloadctl-sweep-{sweep.fingerprint()[:16]}"
        futures = {client.submit(run_chunk, sweep, c, threads, key=f"{prefix}-{c}", retries=2): c for c in todo}
        failed = []
        for future in as_completed(futures, loop=client.loop):
            try:
                result = future.result()
            except Exception as exc:  # a failed task is data: the others go on, resume retries it
                failed.append((futures[future], f"{type(exc).__name__}: {' '.join(str(exc).split())}"))
                continue
            finish(result)
            future.release()
        return sorted(failed)
    finally:
        if own:
            client.close()


def _worker_version() -> str:
    """payloadctl's version where this runs (on a Dask worker)."""
    from .. import __version__

    return __version__


def _check_workers(client) -> None:
    """Refuse a cluster whose workers run another payloadctl version (their rows would not match the store's)."""
    from .. import __version__

    try:
        versions = client.run(_worker_version)
    except Exception as exc:  # the workers cannot import payloadctl at all
        raise ValueError(
            f"the Dask workers cannot run payloadctl ({type(exc).__name__}: {' '.join(str(exc).split())}); "
            f"allowed: workers with payloadctl {__version__} installed"
        ) from None
    other = {w: v for w, v in versions.items() if v != __version__}
    if other:
        w, v = next(iter(other.items()))
        raise ValueError(
            f"Dask worker {w} runs payloadctl {v}, this is {__version__}; allowed: the same version on every worker"
        )
