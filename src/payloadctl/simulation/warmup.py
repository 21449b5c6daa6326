"""Compile the loops a command is about to run in parallel processes, so that a first run waits less.

A cold first run compiles one loop per control law (and one specialisation per lane count) one after the other,
and compilation is single-threaded: on a machine with two cores the second idles. :func:`precompile` compiles the
first law's loop in this process and each other law's in a child process of its own, at most one per core at a
time, by a short run of the very scenarios the command will run (two samples, the same argument types: the same
specialisations), and numba's disk cache hands the children's to the command. One process per law: numba keeps
one index file per compiled function, and two processes adding entries to the same index at once could lose one.
A law whose loop is in the cache already is skipped, so a warm run starts no process.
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


def single(scenario, name: str) -> tuple:
    """A job: one run of ``scenario`` with its controller ``name`` (the loop of a single run, one lane)."""
    return ("single", _short(scenario), name, 1, None)


def batch(scenario, name: str, runs: int, spec=None) -> tuple:
    """A job: a Monte Carlo batch of ``runs`` variations (drawn by ``spec``) with controller ``name``.

    Only the lane count a batch of ``runs`` picks matters, so at most ``LANES`` short runs are made.
    """
    from .batch import LANES

    return ("batch", _short(scenario), name, min(int(runs), LANES), spec)


def _run(job) -> None:
    kind, scenario, name, runs, spec = job
    if kind == "single":
        scenario.simulate(name)
        return
    from ..montecarlo import RandomSpec, run_montecarlo

    run_montecarlo(scenario, name, runs, 0, RandomSpec.for_scenario(scenario) if spec is None else spec)


def _worker() -> None:  # pragma: no cover - runs in the child processes
    for job in pickle.load(sys.stdin.buffer):
        _run(job)


def _cached(scenario, name: str) -> bool:
    """Whether the loop of ``name`` in ``scenario`` has a cache index on disk (numba internals; False if unknown)."""
    try:
        from ._kernels import kernels_for

        dispatcher = kernels_for(scenario.plant, scenario.controller(name).kernels).run_lanes
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except Exception:  # noqa: BLE001 - an internal layout numba may change: then compile in the command itself
        return False


def precompile(groups, workers: int | None = None) -> int:
    """Compile the loops of ``groups`` in parallel, at most ``workers`` at a time: the first group in this
    process, each other one in a child process; returns how many groups were compiled.

    Parameters
    ----------
    groups : sequence of sequences of jobs
        One group per control law: the jobs (:func:`single`, :func:`batch`) whose runs will follow.
    workers : int or None
        Processes at a time (None: the number of cores). With one, without JIT (``NUMBA_DISABLE_JIT=1``) or with
        the environment variable ``PAYLOADCTL_PRECOMPILE=0`` (the test suite's setting: its workers already use
        every core), nothing is started.

    Returns
    -------
    int
        Groups compiled, here or in child processes (0: none needed or possible; the command compiles what it
        runs).
    """
    if numba.config.DISABLE_JIT or os.environ.get("PAYLOADCTL_PRECOMPILE", "1") == "0":  # type: ignore[attr-defined]
        return 0
    todo = [g for g in groups if g and not all(_cached(job[1], job[2]) for job in g)]
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 2 or len(todo) < 2:
        return 0
    # plain child interpreters fed a pickle on stdin: unlike multiprocessing's spawn they do not import the
    # caller's __main__ (a user's script without a main guard would run again in every worker)
    try:
        jobs = [pickle.dumps(list(g)) for g in todo]
    except Exception:  # noqa: BLE001 - e.g. a user plant's functions do not pickle: compile in the command
        return 0
    code = "from payloadctl.simulation.warmup import _worker; _worker()"
    running, done = [], 0

    def start(job) -> None:
        p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)  # fmt: skip
        p.stdin.write(job)  # type: ignore[union-attr]
        p.stdin.close()  # type: ignore[union-attr]
        running.append(p)

    # the first group compiles in this process, on one core, while children compile the others: this process
    # then has that group's loop in memory already, and one interpreter fewer starts
    rest = jobs[1:]
    while rest and len(running) < workers - 1:
        start(rest.pop(0))
    try:
        for job in todo[0]:
            _run(job)
        done += 1
    except Exception:  # noqa: BLE001 - the command runs the same jobs next and reports what is wrong itself
        pass
    for job in rest:
        if len(running) == workers - 1:
            done += running.pop(0).wait() == 0
        start(job)
    return done + sum(p.wait() == 0 for p in running)
