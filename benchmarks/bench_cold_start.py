"""Where a cold start's compile time goes: every numba compilation of a command, per function and signature.

Run a ``payloadctl`` command (or a pytest file) in this process with a listener on numba's compile events::

    NUMBA_CACHE_DIR=$(mktemp -d) PAYLOADCTL_PRECOMPILE=0 python benchmarks/bench_cold_start.py reproduce --out DIR
    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/bench_cold_start.py --pytest tests/test_batch.py

For each compilation (a function and argument types that were neither compiled nor in the disk cache) it prints
the wall time of its own compilation (nested compilations of its callees excluded), and how much of that was
spent inside LLVM (numba's ``llvm_lock`` event: parsing, optimisation and machine-code generation) against
numba's front end (bytecode analysis, typing, numba-IR inlining, lowering to LLVM IR). ``--passes`` adds the
slowest numba compiler passes. A compilation that was served by the disk cache costs a load, listed as such.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict

from _common import cpu_model
from numba.core import event


class CompileTimes(event.Listener):
    """Exclusive wall time per compilation, and the LLVM time inside it (attributed to the innermost one)."""

    def __init__(self):
        self.stack: list[list] = []  # [key, start, child time, llvm time]
        self.rows: list[tuple] = []  # (key, exclusive s, llvm s)
        self.llvm_start = None

    def on_start(self, ev):
        d = ev.data
        args = ", ".join(_short_type(a) for a in d["args"])
        self.stack.append([f"{d['dispatcher'].py_func.__qualname__}({args})", time.perf_counter(), 0.0, 0.0])

    def on_end(self, ev):
        key, t0, child, llvm = self.stack.pop()
        total = time.perf_counter() - t0
        if self.stack:
            self.stack[-1][2] += total
        self.rows.append((key, total - child, llvm))


class LlvmTimes(event.Listener):
    """Time inside LLVM calls, added to the innermost compilation of ``owner`` (if any)."""

    def __init__(self, owner: CompileTimes):
        self.owner, self.t0, self.depth, self.outside = owner, 0.0, 0, 0.0

    def on_start(self, ev):
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1

    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            dt = time.perf_counter() - self.t0
            if self.owner.stack:
                self.owner.stack[-1][3] += dt
            else:
                self.outside += dt


class PassTimes(event.Listener):
    """Wall time per numba compiler pass (nested compilations inside a pass excluded)."""

    def __init__(self, owner: CompileTimes):
        self.owner = owner
        self.stack: list[list] = []
        self.times: dict = defaultdict(float)

    def on_start(self, ev):
        self.stack.append([ev.data["name"], time.perf_counter(), self._nested()])

    def _nested(self) -> float:
        return sum(r[1] for r in self.owner.rows)

    def on_end(self, ev):
        name, t0, nested0 = self.stack.pop()
        dt = time.perf_counter() - t0 - (self._nested() - nested0)
        for frame in self.stack:  # a pass inside another pass (a nested pipeline) is not counted twice
            frame[1] += dt
        self.times[name] += dt


def _short_type(t) -> str:
    s = str(t)
    return s if len(s) <= 60 else s[:57] + "..."


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--pytest", action="store_true", help="run pytest with the remaining arguments")
    ap.add_argument("--passes", type=int, default=0, help="also list the N slowest numba compiler passes")
    ap.add_argument("--min", type=float, default=0.05, help="list compilations of at least this many s")
    args, rest = ap.parse_known_args(argv)
    ct = CompileTimes()
    lt = LlvmTimes(ct)
    pt = PassTimes(ct)
    event.register("numba:compile", ct)
    event.register("numba:llvm_lock", lt)
    if args.passes:
        event.register("numba:run_pass", pt)
    t0 = time.perf_counter()
    if args.pytest:
        import pytest

        rc = pytest.main(["-p", "no:cacheprovider", *rest])
    else:
        from payloadctl.cli import main as cli_main

        rc = cli_main(rest)
    wall = time.perf_counter() - t0
    rows = sorted(ct.rows, key=lambda r: -r[1])
    total = sum(r[1] for r in rows)
    llvm = sum(r[2] for r in rows)
    print(f"\n# cold-start compile times ({cpu_model()})", file=sys.stderr)
    print(f"{'s':>7} {'llvm s':>7}  function(argument types)", file=sys.stderr)
    for key, excl, lv in rows:
        if excl >= args.min:
            print(f"{excl:7.2f} {lv:7.2f}  {key}", file=sys.stderr)
    print(
        f"{total:7.2f} {llvm:7.2f}  all {len(rows)} compilations; LLVM outside any: {lt.outside:.2f} s; "
        f"command wall {wall:.1f} s",
        file=sys.stderr,
    )
    if args.passes:
        print("\n# numba compiler passes (s, nested compilations excluded)", file=sys.stderr)
        for name, dt in sorted(pt.times.items(), key=lambda kv: -kv[1])[: args.passes]:
            print(f"{dt:7.2f}  {name}", file=sys.stderr)
    return int(rc)


if __name__ == "__main__":
    raise SystemExit(main())
