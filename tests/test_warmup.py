"""``simulation.warmup.precompile``: the first law's loop compiled here, the others' in child processes, then
loaded from the cache."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np

import payloadctl as pc
from payloadctl import scenarios
from payloadctl.simulation import warmup

CHILD = """
import json, sys
from numba.core import event
from payloadctl import scenarios
from payloadctl.simulation import _callees, warmup
from payloadctl.simulation._kernels import kernels_for

class Compiled(event.Listener):  # the kernels this process compiles, before and after its first loop job
    def __init__(self):
        self.phase, self.seen = "share", []
    def on_start(self, ev):
        self.seen.append((self.phase, ev.data["dispatcher"].py_func.__qualname__))
    def on_end(self, ev):
        pass

listener = Compiled()
event.register("numba:compile", listener)
run = warmup._run
def first_job(job):
    listener.phase = "loop"
    run(job)
warmup._run = first_job
vb = scenarios.paper_vb()
groups = [[warmup.single(vb, "smc")], [warmup.batch(vb, "pid", 8)]]
before = [warmup._cached(vb, n) for n in ("smc", "pid")]
calls = []
done = warmup.precompile(groups, workers=2, meanwhile=lambda: calls.append(listener.phase))
warmup._run = run
shared = [k for k, _ in _callees.shared(2, 1)]
names = [k.py_func.__qualname__ for k in shared]
compiled = {n: [p for p, q in listener.seen if q == n] for n in names}
hits = {n: sum(k.stats.cache_hits.values()) for n, k in zip(names, shared)}
after = [warmup._cached(vb, n) for n in ("smc", "pid")]
warmup._run(groups[1][0])
here = kernels_for(vb.plant, vb.controller("smc").kernels).run_lanes.stats  # the first group: compiled here
child = kernels_for(vb.plant, vb.controller("pid").kernels).run_lanes.stats  # the other: loaded from the cache
again = warmup.precompile(groups, workers=2)
print(json.dumps([before, done, after, sum(here.cache_misses.values()), sum(child.cache_hits.values()),
                  sum(child.cache_misses.values()), again, compiled, hits, calls]))
"""


def test_precompile_compiles_in_children_and_the_parent_loads_the_cache(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PAYLOADCTL_PRECOMPILE": "1"}
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    before, done, after, compiled_here, hits, misses, again, callees, callee_hits, meanwhile = result
    assert before == [False, False] and done == 2 and after == [True, True]
    assert compiled_here == 1  # the first group's loop was compiled in this process
    assert hits == 1 and misses == 0  # the second group's loop: compiled by the child, loaded here
    assert again == 0  # a warm cache starts no process
    assert meanwhile == ["loop"]  # called once, after this process's own group
    # every law-independent callee of the loops was compiled before them, once, by this process or by the child
    # (then loaded from the cache here): the loop's own compilation compiled none of them again
    for name, phases in callees.items():
        assert phases in (["share"], []), (name, phases)
        assert phases == ["share"] or callee_hits[name] >= 1, name


def test_nothing_is_started_with_one_worker_or_without_jit(monkeypatch):
    monkeypatch.setenv("PAYLOADCTL_PRECOMPILE", "1")
    vb = scenarios.paper_vb()
    groups = [[warmup.single(vb, "smc")], [warmup.single(vb, "afc")]]
    calls = []
    assert warmup.precompile(groups, workers=1, meanwhile=lambda: calls.append(1)) == 0 and calls == []
    monkeypatch.setenv("PAYLOADCTL_PRECOMPILE", "0")
    assert warmup.precompile(groups, workers=2) == 0
    monkeypatch.setenv("PAYLOADCTL_PRECOMPILE", "1")
    monkeypatch.setattr(warmup.numba.config, "DISABLE_JIT", True)
    assert warmup.precompile(groups, workers=2) == 0
    assert warmup.batch(vb, "smc", 10_000)[3] == 32 and warmup.single(vb, "smc")[1].duration == 2e-3


def test_the_analysis_callee_has_the_argument_types_the_analysis_passes():
    """``_callees.analysis`` names the fuzzy basis evaluation a single AFC run's analysis compiles, with the very
    argument types ``fuzzy.basis_table`` passes (then the cache serves it; a wrong type would compile it again)."""
    from payloadctl.fuzzy import _basis_rows, basis_table
    from payloadctl.simulation import _callees

    afc = scenarios.paper_va().controller("afc")
    ((kernel, signature),) = _callees.analysis(afc)
    basis_table(afc.basis_parameters(), np.zeros((3, 2)))
    assert kernel is _basis_rows and tuple(signature) in [tuple(s) for s in _basis_rows.signatures]
    assert _callees.analysis(scenarios.paper_va().controller("smc")) == []


def test_without_a_temporary_folder_the_loops_compile_their_own_callees(monkeypatch):
    """No folder for the claims (a full or read-only temporary directory): no callee is shared out, nothing fails."""
    monkeypatch.setenv("PAYLOADCTL_PRECOMPILE", "1")
    seen = []
    monkeypatch.setattr(warmup, "_cached", lambda scenario, name: False)
    monkeypatch.setattr(warmup, "_compile_groups", lambda todo, jobs, share, *rest: seen.append(share) or 2)

    def no_folder(*args, **kwargs):
        raise OSError(28, "No space left on device")

    vb = scenarios.paper_vb()
    groups = [[warmup.single(vb, "smc")], [warmup.single(vb, "afc")]]
    assert warmup.precompile(groups, workers=2) == 2 and seen[-1] is not None  # a folder: callees shared out
    monkeypatch.setattr(warmup.tempfile, "TemporaryDirectory", no_folder)
    assert warmup.precompile(groups, workers=2) == 2 and seen[-1] is None


def test_one_law_alone_gets_a_helper_child_for_the_shared_callees(monkeypatch):
    """A single group (``payloadctl simulate``): an empty group is added, a child that compiles shared callees and
    runs no loop; it is not counted as a compiled group. A user plant (no shared callees) starts nothing."""
    monkeypatch.setenv("PAYLOADCTL_PRECOMPILE", "1")
    seen = []
    monkeypatch.setattr(warmup, "_cached", lambda scenario, name: False)
    monkeypatch.setattr(warmup, "_compile_groups", lambda todo, jobs, share, *rest: seen.append((todo, share)) or 2)
    vb = scenarios.paper_vb()
    assert warmup.precompile([[warmup.single(vb, "smc")]], workers=2) == 1
    todo, share = seen[-1]
    assert len(todo) == 2 and todo[1] == [] and share is not None
    assert warmup.precompile([[warmup.single(vb, "smc")]], workers=1) == 0
    user = pc.InputAffinePlant(order=2, f_function=_zero, g_function=_one)
    job = warmup.single(dataclasses.replace(vb, plant=user), "smc")
    assert warmup.precompile([[job]], workers=2) == 0 and len(seen) == 1


def _zero(x, m):
    return 0.0


def _one(x, m):
    return 1.0
