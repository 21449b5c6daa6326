"""Compile the loops a command is about to run in parallel processes, so that a first run waits less.

A cold first run compiles one loop per control law (and one specialisation per lane count) one after the other,
and compilation is single-threaded: on a machine with two cores the second idles. :func:`precompile` compiles the
first law's loop in this process and each other law's in a child process of its own, at most one per core at a
time, by a short run of the very scenarios the command will run (two samples, the same argument types: the same
specialisations), and numba's disk cache hands the children's to the command. One process per law: numba keeps
one index file per compiled function, and two processes adding entries to the same index at once could lose one.
A law whose loop is in the cache already is skipped, so a warm run starts no process.

Before any loop, the processes of the first round compile the kernels the loops call without inlining them
(``_callees``): each its own law's first, then the law-independent ones (the plant's integration, the prefilter,
the metrics), which every loop needs and which each process compiled for itself before. Those are shared out by
claims (the first process to create a callee's folder compiles it), then each process waits for the others and
loads theirs from the cache. A command that runs one law alone (``payloadctl simulate``) gets a helper child that
compiles the shared callees and runs no loop, while the command's process compiles its law's own. Once this
process has compiled its own group it only waits, so the remaining groups then get a child per core.

An arm's loop (``arms/_loop.py``) is warmed the same way: an :func:`arm` job per loop, the arm's callees listed in
``arms/callees.py``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pickle
import subprocess
import sys
import tempfile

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


def arm(scenario, name: str, runs: int) -> tuple:
    """A job: a batch of ``runs`` runs of the arm scenario ``scenario`` (an ``ArmScenario``, its controller named
    ``name``); only the lane count such a batch picks matters (``arms.control.lane_count``): one short run."""
    from ..arms.control import lane_count

    return ("arm", _short(scenario), name, lane_count(int(runs)), None)


def _run(job) -> None:
    kind, scenario, name, runs, spec = job
    if kind == "single":
        scenario.simulate(name)
        return
    if kind == "arm":  # runs: the lane count
        from ..arms.control import run_arm_batch

        run_arm_batch([scenario], lanes=runs)
        return
    from ..montecarlo import RandomSpec, run_montecarlo

    run_montecarlo(scenario, name, runs, 0, RandomSpec.for_scenario(scenario) if spec is None else spec)


def _lanes(job) -> int:
    """The lane count of the loop ``job`` runs (as ``batch.lane_count`` picks it)."""
    kind, scenario, _, runs, spec = job
    if kind == "single":
        return 1
    if kind == "arm":
        return runs
    from .batch import lane_count

    noisy = any(s > 0.0 for s in scenario.noise_std) or (spec is not None and spec.noise_std > 0.0)
    return lane_count(runs, noisy)


def _shapes(groups) -> list[tuple]:
    """The ``(order, lanes)`` of every loop the groups run (``("arm", joints, lanes)`` for an arm's), in order of
    first use; empty when a group runs a user plant (its loop's callees are copies bound to the plant's functions,
    compiled with the loop)."""
    from ..plants import GENERIC

    shapes: list[tuple] = []
    for group in groups:
        for job in group:
            if job[0] == "arm":
                shape: tuple = ("arm", job[1].arm.dof, _lanes(job))
            elif job[1].plant.kind == GENERIC:
                return []
            else:
                shape = (job[1].plant.order, _lanes(job))
            if shape not in shapes:
                shapes.append(shape)
    return shapes


def _shared_callees(shape) -> list[tuple]:
    """The law-independent callees of the loops of one shape of :func:`_shapes`."""
    if shape[0] == "arm":
        from ..arms import callees as arm_callees

        return arm_callees.shared(*shape[1:])
    from . import _callees

    return _callees.shared(*shape)


def _compile_share(group, shapes, claims: str) -> None:
    """Compile, before any loop, the callees of this process's own ``group``'s law (and, for a single run of a
    fuzzy controller, the basis its analysis evaluates), then each law-independent callee of the loops of
    ``shapes`` that no other process has claimed yet (a folder per callee made in ``claims``, which only one
    process can create): so the processes of the first round share those out by how fast each gets through its
    own, however long the laws' own take (the AFC's fuzzy basis about 4 s, the SMC's model rows under 1 s)."""
    from . import _callees
    from ._kernels import kernels_for

    own: list[tuple] = []
    for job in group:
        if job[0] == "arm":
            from ..arms import callees as arm_callees

            own += [c for c in arm_callees.law_specific(job[1].controller.law) if c not in own]
            continue
        controller = job[1].controller(job[2])
        law, shape = controller.kernels, (job[1].plant.order, _lanes(job))
        own += [c for c in _callees.law_specific(kernels_for(job[1].plant, law), law, *shape) if c not in own]
        if job[0] == "single":
            own += [c for c in _callees.analysis(controller) if c not in own]
    _callees.compile_all(own)
    for i, callee in enumerate(c for shape in shapes for c in _shared_callees(shape)):
        try:
            os.mkdir(os.path.join(claims, str(i)))
        except FileExistsError:  # another process compiles it
            continue
        _callees.compile_all([callee])


def _worker() -> None:  # pragma: no cover - runs in the child processes
    share, jobs = pickle.load(sys.stdin.buffer)
    if share is not None:
        # first the callees this process takes, then wait until every process of the first round has compiled
        # its own (the parent's line, or the end of its input if it stopped): the loops below then load theirs
        # from the cache
        try:
            _compile_share(jobs, *share)
        except Exception:  # noqa: BLE001 - the loops compile what is missing themselves
            pass
        sys.stdout.write("ready\n")
        sys.stdout.flush()
        sys.stdin.buffer.readline()
        os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # nobody reads this process's output any more
    for job in jobs:
        _run(job)


def _cached(scenario, name: str) -> bool:
    """Whether the loop of ``name`` in ``scenario`` (or of an arm scenario's law) has a cache index on disk (numba
    internals; False if unknown)."""
    try:
        from ._kernels import kernels_for

        # an arm scenario has imported its module; a one-joint command does not import the arms (50 ms)
        arms = sys.modules.get("payloadctl.arms.control")
        if arms is not None and isinstance(scenario, arms.ArmScenario):
            dispatcher = arms._kernel(scenario.controller.law)
        else:
            dispatcher = kernels_for(scenario.plant, scenario.controller(name).kernels).run_lanes
        return os.path.exists(dispatcher._cache._cache_file._index_path)
    except Exception:  # noqa: BLE001 - an internal layout numba may change: then compile in the command itself
        return False


def precompile(groups, workers: int | None = None, meanwhile=None) -> int:
    """Compile the loops of ``groups`` in parallel, at most ``workers`` at a time: the first group in this
    process, each other one in a child process (a single group: a helper child for the shared callees); returns
    how many groups were compiled.

    Parameters
    ----------
    groups : sequence of sequences of jobs
        One group per control law: the jobs (:func:`single`, :func:`batch`) whose runs will follow.
    workers : int or None
        Processes at a time (None: the number of cores). With one, without JIT (``NUMBA_DISABLE_JIT=1``) or with
        the environment variable ``PAYLOADCTL_PRECOMPILE=0`` (the test suite's setting: its workers already use
        every core), nothing is started.
    meanwhile : callable or None
        Called without arguments in this process once its own group is compiled, before it waits for the
        children (a command's own imports, say, which then cost no time); not called when nothing is started.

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
    # one law alone: a helper child, an empty group that runs no loop, compiles the shared callees while this
    # process compiles its law's own, and then this process compiles the loop
    shapes = _shapes(todo)
    helper = len(todo) == 1 and bool(shapes)
    if workers < 2 or len(todo) < 2 and not helper:
        return 0
    if helper:
        todo = [*todo, []]
    # plain child interpreters fed a pickle on stdin: unlike multiprocessing's spawn they do not import the
    # caller's __main__ (a user's script without a main guard would run again in every worker)
    first = min(workers, len(todo))  # processes of the first round: this one and first - 1 children
    claims: contextlib.AbstractContextManager[str | None]
    try:
        claims = tempfile.TemporaryDirectory(prefix="payloadctl-claims-")
    except OSError:  # no temporary folder: the loops compile their callees themselves
        claims = contextlib.nullcontext(None)
    with claims as folder:
        share = (shapes, folder) if shapes and folder is not None else None
        if helper and share is None:  # no folder for the claims: nothing to share with a helper
            return 0
        try:
            jobs = [(i, pickle.dumps((share if i < first else None, list(g)))) for i, g in enumerate(todo)]
        except Exception:  # noqa: BLE001 - e.g. a user plant's functions do not pickle: compile in the command
            return 0
        return _compile_groups(todo, jobs, share, workers, first, meanwhile) - helper


def _compile_groups(todo, jobs, share, workers: int, first: int, meanwhile) -> int:
    """:func:`precompile` once the jobs are pickled: ``share`` is ``(shapes, claims)`` or None (no callees compiled
    ahead), ``first`` the number of processes of the first round."""
    code = "from payloadctl.simulation.warmup import _worker; _worker()"
    running, waiting, done = [], [], 0

    def start(i, job) -> None:
        sync = share is not None and i < first  # a child of the first round: compiles callees, then waits
        out = subprocess.PIPE if sync else subprocess.DEVNULL
        p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=out, stderr=subprocess.DEVNULL)
        p.stdin.write(job)  # type: ignore[union-attr]
        if sync:
            p.stdin.flush()  # type: ignore[union-attr]
            waiting.append(p)
        else:
            p.stdin.close()  # type: ignore[union-attr]
        running.append(p)

    # the first group compiles in this process, on one core, while children compile the others: this process
    # then has that group's loop in memory already, and one interpreter fewer starts. Before any loop, the
    # processes of the first round compile the loops' callees, shared out between them (_compile_share)
    rest = jobs[1:]
    while rest and len(running) < workers - 1:
        start(*rest.pop(0))
    try:
        if share is not None:
            _compile_share(todo[0], *share)
    except Exception:  # noqa: BLE001 - the loop compiles what is missing itself
        pass
    for p in waiting:
        p.stdout.readline()  # type: ignore[union-attr]  # its callees are in the cache (or it has stopped)
        p.stdout.close()  # type: ignore[union-attr]
    for p in waiting:
        try:
            p.stdin.write(b"go\n")  # type: ignore[union-attr]
            p.stdin.close()  # type: ignore[union-attr]
        except OSError:  # it has stopped: wait() below reports it
            pass
    try:
        for job in todo[0]:
            _run(job)
        done += 1
    except Exception:  # noqa: BLE001 - the command runs the same jobs next and reports what is wrong itself
        pass
    if meanwhile is not None:
        try:
            meanwhile()
        except Exception:  # noqa: BLE001 - the command does the same later and reports what is wrong itself
            pass
    for job in rest:  # this process now only waits: ``workers`` children at a time
        if len(running) == workers:
            done += running.pop(0).wait() == 0
        start(*job)
    return done + sum(p.wait() == 0 for p in running)
