"""Compile the loops a command is about to run in parallel processes, so that a first run waits less.

A cold first run compiles one loop per control law (and one specialisation per plant kind) one after the
other, and compilation is single-threaded: on a machine with two cores the second idles. :func:`precompile`
compiles each law's loop in its own process (a short run of the very scenarios the command will run, so the
specialisations are the ones it needs) and numba's disk cache hands them to the command. One process per law:
numba keeps one index file per compiled function, and two processes adding entries to the same index at once
could lose one. A law whose loop is in the cache already is skipped, so a warm run starts no process.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys

import numba


def _short(scenario):
    """``scenario`` cut to two samples (the same argument types, so the same compiled specialisation)."""
    return dataclasses.replace(scenario, duration=2 * scenario.sample_time)


def _compile(runs) -> int:
    for scenario, name in runs:
        scenario.simulate(name)
    return len(runs)


def _worker() -> None:  # pragma: no cover - runs in the child processes
    _compile(pickle.load(sys.stdin.buffer))


def _cached(scenario, name: str) -> bool:
    """Whether the loop of ``name`` in ``scenario`` has a cache index on disk (numba internals; False if unknown)."""
    try:
        from ._kernels import kernels_for

        dispatcher = kernels_for(scenario.plant, scenario.controller(name).kernels).run_lanes
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except Exception:  # noqa: BLE001 - an internal layout numba may change: then compile in the command itself
        return False


def precompile(groups, workers: int | None = None) -> int:
    """Compile the loops of ``groups`` in parallel processes; returns how many groups were compiled there.

    Parameters
    ----------
    groups : sequence of sequences of (Scenario, str)
        One group per control law: the (scenario, controller name) pairs whose runs will follow.
    workers : int or None
        Processes (None: the number of cores, at most the number of groups). With one, or without JIT
        (``NUMBA_DISABLE_JIT=1``), nothing is started.

    Returns
    -------
    int
        Groups compiled in worker processes (0: none needed or possible; the command compiles what it runs).
    """
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        return 0
    todo = [[(_short(s), n) for s, n in g] for g in groups if not all(_cached(s, n) for s, n in g)]
    workers = min(len(todo), os.cpu_count() or 1) if workers is None else min(int(workers), len(todo))
    if workers < 2:
        return 0
    # plain child interpreters fed a pickle on stdin: unlike multiprocessing's spawn they do not import the
    # caller's __main__ (a user's script without a main guard would run again in every worker)
    try:
        jobs = [pickle.dumps(g) for g in todo]
    except Exception:  # noqa: BLE001 - e.g. a user plant's functions do not pickle: compile in the command
        return 0
    code = "from payloadctl.simulation.warmup import _worker; _worker()"
    procs = []
    for job in jobs[:workers]:  # the groups beyond the cores are left to the command
        p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)  # fmt: skip
        p.stdin.write(job)  # type: ignore[union-attr]
        p.stdin.close()  # type: ignore[union-attr]
        procs.append(p)
    return sum(p.wait() == 0 for p in procs)
