"""The same answer on every machine: an arm's batch is bitwise the same for any x86-64 target numba compiles for.

The arm loop is compiled without fast-math flags (``payloadctl._jit.jit_exact_loop``), so every product and sum
is rounded as the source writes it: a CPU with fused multiply-add and one without, scalar code and vector code of
any width, all compute the same bits. The test runs one batch in two child processes, one compiled for
``NUMBA_CPU_NAME=generic`` (baseline x86-64: SSE2, no FMA, no AVX), one for this machine's CPU, each into an
empty cache, and compares every output bit for bit. (With ``fastmath={"contract"}`` in the arm loop, as before,
the two differ in the last bits on any CPU with FMA.)
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

_BATCH = """
import dataclasses, hashlib
import numpy as np
from payloadctl.arms.control import run_arm_batch
from payloadctl.arms.scenarios import random_arm_scenarios

def digest(law, lanes):
    scen = [dataclasses.replace(s, duration=0.6) for s in random_arm_scenarios("two_link_payload", law, 5, seed=2)]
    batch, rec = run_arm_batch(scen, record=True, lanes=lanes, threads=1)
    h = hashlib.sha256()
    for a in (batch.metrics, batch.status, batch.last, batch.tool_max_error, batch.tool_mean_error, *rec):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()
"""


_ONE_JOINT_FIRST = """
import payloadctl as pc
pc.simulate(pc.DelftArm(), pc.AdaptiveFuzzy(), duration=0.05, sample_time=1e-3, x0=[1.5, 0.0], payload=1.0,
            setpoint=1.6)
"""
"""A one-joint AFC run (its loop fuses multiply-adds) compiled before the arm: the fuzzy basis and the metrics
kernels it shares with the arm loop are then compiled with contraction first, in memory and in the cache."""


def _child(tmp_path, name: str, cpu: str | None, prelude: str = "") -> subprocess.Popen:
    """A fresh interpreter printing the digests, compiling for ``cpu`` (None: this machine's) into an empty cache,
    after running ``prelude``; started, not waited for (the two sides compile at once)."""
    script = _BATCH + prelude + f"\nfor law, lanes in {CASES!r}:\n    print(digest(law, lanes))\n"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / name)}
    env.pop("NUMBA_CPU_FEATURES", None)
    env.pop("NUMBA_CPU_NAME", None)
    if cpu is not None:
        env["NUMBA_CPU_NAME"] = cpu
    return subprocess.Popen(
        [sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _digests(child: subprocess.Popen) -> list[str]:
    out, err = child.communicate()
    assert child.returncode == 0, err
    return out.split()


CASES = [("afc", 4)]  # a law inlined by numba whose fuzzy basis is compiled on its own (jit_leaf), 4 lanes


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="compiles for a CPU target")
def test_an_arm_batch_is_bitwise_the_same_compiled_for_the_generic_x86_64_cpu(tmp_path):
    """Both sides compile afresh, each into an empty cache of its own; the host's side compiles a one-joint AFC loop
    first, whose shared kernels must not carry its fused multiply-adds into the arm's run."""
    children = _child(tmp_path, "host", None, _ONE_JOINT_FIRST), _child(tmp_path, "generic", "generic")
    host, generic = (_digests(c) for c in children)
    assert len(host) == len(CASES) and generic == host
