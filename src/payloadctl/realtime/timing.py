"""Deadlines, the scheduler, and the timing report of a real-time run.

Deadlines are absolute: sample ``k`` is due at ``t0 + k Ts`` on the monotonic clock
(``time.perf_counter_ns``, CLOCK_MONOTONIC on Linux), so a late sample does not delay the ones after it.
:func:`wait_until` sleeps until ``spin`` s before the deadline, then spins on the clock.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Iterator

import numpy as np

from .runlog import MISSED, NO_REPLY, OVERRUN

PERCENTILES = (50.0, 99.0, 99.9)

MAX_RATE = 10_000.0
"""The highest sample rate the loop accepts, Hz (period 100 us).

From the measured cost of a sample (BENCHMARKS.md, "Real-time loop"): the host's compute alone (reference and
law) takes up to 67.5 us at p99 (SMC, SCHED_FIFO, at 1 kHz), so above about 14.8 kHz it would not fit in a period
even against a device that answered at once; at 10 kHz it leaves a third of the period for the READ and the
COMMAND. (Over loopback UDP to servo-sim the read-to-write time was 142 us at the median at 5 kHz, with 12 %
overruns: the rates that keep their deadlines are lower still, 1 kHz under SCHED_FIFO on that machine.)"""

RATE_ALLOWED = (
    f"a number in (0, {MAX_RATE:g}] Hz (the loop's ceiling: its compute alone takes up to 67.5 us a sample, p99 in "
    "BENCHMARKS.md)"
)
"""What :func:`check_rate` allows, as its messages say it."""


def check_rate(name: str, rate) -> float:
    """``rate`` as float if the loop can keep it, else a ValueError naming ``name``, the value and the range.

    Parameters
    ----------
    name : str
        How the message names the parameter (``rate``, ``--rate``).
    rate : float
        Sample rate, Hz: finite, > 0 and at most :data:`MAX_RATE`.

    Returns
    -------
    float
        The rate, Hz.
    """
    try:
        value = float(rate)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={rate!r} is not a number; allowed: {RATE_ALLOWED}") from None
    if not (math.isfinite(value) and 0.0 < value <= MAX_RATE):
        raise ValueError(f"{name}={rate!r} is not allowed; allowed: {RATE_ALLOWED}")
    return value


def wait_until(deadline_ns: int, spin_ns: int) -> int:
    """Return at or just after ``deadline_ns`` (perf_counter ns): sleep to ``spin_ns`` before it, then spin.

    Returns the clock reading on return, ns.
    """
    clock = time.perf_counter_ns
    now = clock()
    rest = deadline_ns - spin_ns - now
    if rest > 0:
        time.sleep(rest * 1e-9)
    now = clock()
    while now < deadline_ns:
        now = clock()
    return now


@contextlib.contextmanager
def scheduling(priority: int | None, cpu: int | None, report=print) -> Iterator[dict]:
    """SCHED_FIFO at ``priority`` (1..99) and affinity to ``cpu`` for the calling process, where the OS permits.

    Yields a dict saying what was obtained (``fifo``, ``priority``, ``cpu``, ``messages``); each refusal is a
    message (also passed to ``report``), never an error. The previous policy and affinity are restored on exit.
    """
    got: dict = {"fifo": False, "priority": None, "cpu": None, "messages": []}
    restore_policy = restore_affinity = None
    if priority is not None:
        if not 1 <= priority <= 99:
            raise ValueError(f"priority={priority!r} is not allowed; allowed: an integer in 1..99 (SCHED_FIFO)")
        if not hasattr(os, "sched_setscheduler"):
            got["messages"].append("SCHED_FIFO is not available on this OS; running with the default scheduler")
        else:
            try:
                old = (os.sched_getscheduler(0), os.sched_getparam(0))
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
                restore_policy = old
                got.update(fifo=True, priority=priority)
            except OSError as exc:
                got["messages"].append(
                    f"SCHED_FIFO priority {priority} not permitted ({exc.strerror or exc}); running with the "
                    "default scheduler (run as root or grant CAP_SYS_NICE / an rtprio limit)"
                )
    if cpu is not None:
        if not hasattr(os, "sched_setaffinity"):
            got["messages"].append("CPU affinity is not available on this OS; running on any CPU")
        else:
            allowed = os.sched_getaffinity(0)
            if cpu not in allowed:
                raise ValueError(f"cpu={cpu!r} is not allowed; allowed: one of {sorted(allowed)}")
            try:
                os.sched_setaffinity(0, {cpu})
                restore_affinity = allowed
                got["cpu"] = cpu
            except OSError as exc:
                got["messages"].append(f"CPU affinity to {cpu} not permitted ({exc.strerror or exc}); any CPU")
    for m in got["messages"]:
        report(m)
    try:
        yield got
    finally:
        if restore_policy is not None:
            with contextlib.suppress(OSError):
                os.sched_setscheduler(0, restore_policy[0], restore_policy[1])
        if restore_affinity is not None:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, restore_affinity)


def _stats(values: np.ndarray, prefix: str) -> dict[str, float | None]:
    if values.size == 0:
        return {f"{prefix}_{k}": None for k in ("mean", "std", "p50", "p99", "p99.9", "max")}
    out: dict[str, float | None] = {f"{prefix}_mean": float(np.mean(values)), f"{prefix}_std": float(np.std(values))}
    for p, q in zip(PERCENTILES, np.percentile(values, PERCENTILES), strict=True):
        out[f"{prefix}_p{p:g}"] = float(q)
    out[f"{prefix}_max"] = float(np.max(values))
    return out


def timing_report(log, sample_time: float) -> dict:
    """The timing of a run from its log (all times in s).

    Parameters
    ----------
    log : RunLog
        The run's log (:class:`~payloadctl.realtime.runlog.RunLog`), up to its last sample.
    sample_time : float
        The nominal period Ts, s.

    Returns
    -------
    dict
        ``period_*`` (interval between the starts of consecutive executed samples), ``lateness_*`` (start
        minus deadline), ``read_to_write_*`` (from the start of the read to the end of the write) and
        ``compute_*``: mean, std, p50, p99, p99.9 and max; ``deadlines``, ``overruns`` (samples whose work ended
        after the next deadline), ``missed`` (deadlines skipped), ``overrun_rate`` and ``missed_rate`` (per
        deadline), ``no_reply`` (samples without a valid reading).
    """
    K = log.size
    flags = log.flags[:K]
    done = (flags & MISSED) == 0
    start = log.t_start[:K][done]
    deadline = log.t[:K][done]
    r2w_all = (log.read_latency + log.compute_latency + log.write_latency)[:K]
    written = done & ((flags & NO_REPLY) == 0) & np.isfinite(r2w_all)  # the last sample writes nothing
    r2w = r2w_all[written]
    out: dict = {"sample_time": sample_time, "deadlines": int(K)}
    out.update(_stats(np.diff(start), "period"))
    out.update(_stats(start - deadline, "lateness"))
    out.update(_stats(r2w, "read_to_write"))
    out.update(_stats(log.compute_latency[:K][written], "compute"))
    out["overruns"] = int(np.count_nonzero(flags & OVERRUN))
    out["missed"] = int(np.count_nonzero(flags & MISSED))
    out["no_reply"] = int(np.count_nonzero(flags & NO_REPLY))
    out["overrun_rate"] = out["overruns"] / K if K else 0.0
    out["missed_rate"] = out["missed"] / K if K else 0.0
    return out
