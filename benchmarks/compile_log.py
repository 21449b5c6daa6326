"""Where the test suite's time goes: a pytest plugin that logs every numba compilation, and its summary.

Log (each test process writes ``DIR/<pid>.jsonl``: function, inclusive wall and CPU seconds, nesting depth, the
current test)::

    PYTHONPATH=benchmarks COMPILE_LOG_DIR=DIR python -m pytest -n 2 --dist worksteal -q -p compile_log

Summary (top-level compilations by kind: one-joint loops, arm loops, other kernels)::

    python benchmarks/compile_log.py DIR

Child processes that tests start (the generic-CPU child, the precompile children) are not logged.
"""

from __future__ import annotations

import collections
import glob
import json
import os
import sys
import time

_current = ["<collect>"]
_stack: list[list] = []
_out = None


def _listener():
    from numba.core import event

    class Listener(event.Listener):
        def on_start(self, ev):
            f = ev.data["dispatcher"].py_func
            _stack.append([f"{f.__module__}.{f.__qualname__}", time.perf_counter(), 0.0, time.process_time()])

        def on_end(self, ev):
            name, t0, inner, c0 = _stack.pop()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if _stack:
                _stack[-1][2] += wall
            row = {"f": name, "incl": wall, "excl": wall - inner, "cpu_incl": cpu, "depth": len(_stack),
                   "test": _current[0], "pid": os.getpid()}  # fmt: skip
            _out.write(json.dumps(row) + "\n")
            _out.flush()

    return event, Listener()


def pytest_configure(config):
    global _out
    folder = os.environ.get("COMPILE_LOG_DIR")
    if folder:
        os.makedirs(folder, exist_ok=True)
        _out = open(os.path.join(folder, f"{os.getpid()}.jsonl"), "a")  # noqa: SIM115 (open for the session)
        event, listener = _listener()
        event.register("numba:compile", listener)


def pytest_runtest_setup(item):
    _current[0] = item.nodeid


def summary(folder: str) -> str:
    rows = [json.loads(line) for path in glob.glob(os.path.join(folder, "*.jsonl")) for line in open(path)]
    top = [r for r in rows if r["depth"] == 0]

    def kind(name: str) -> str:
        return "one-joint loops" if "run_lanes__" in name else "arm loops" if "run_arm_lanes" in name else "other"

    count, wall, cpu = collections.Counter(), collections.Counter(), collections.Counter()
    for r in top:
        k = kind(r["f"])
        count[k] += 1
        wall[k] += r["incl"]
        cpu[k] += r["cpu_incl"]
    lines = [f"{len({r['pid'] for r in rows})} processes, {len(top)} top-level compilations of {len(rows)}: "
             f"{sum(wall.values()):.0f} s wall, {sum(cpu.values()):.0f} s CPU"]  # fmt: skip
    for k in ("one-joint loops", "arm loops", "other"):
        lines.append(f"  {k:<16} {count[k]:4d}  {wall[k]:7.0f} s wall  {cpu[k]:7.0f} s CPU")
    loops = collections.defaultdict(set)
    for r in top:
        if kind(r["f"]) != "other":
            loops[r["f"]].add(r["pid"])
    both = sum(1 for pids in loops.values() if len(pids) > 1)
    lines.append(f"  {len(loops)} loop functions, {both} of them compiled in more than one process")
    return "\n".join(lines)


if __name__ == "__main__":
    print(summary(sys.argv[1]))
