"""``simulation.warmup`` for the arms: the arm loop's callees listed with the types a run compiles, a pickled
scenario compiling no second loop, and the children's schedule once this process's own group is done."""

import dataclasses
import io
import pickle

import numpy as np

from payloadctl.arms import callees as arm_callees
from payloadctl.arms.control import _kernel, lane_count, run_arm_batch
from payloadctl.arms.scenarios import arm_scenario
from payloadctl.simulation import warmup


def _short(name, controller):
    s = arm_scenario(name, controller)
    return dataclasses.replace(s, duration=2 * s.sample_time)


def _signatures(kernel):
    return [tuple(s) for s in kernel.signatures]


def _misses(kernel) -> int:
    return sum(kernel.stats.cache_misses.values())


def test_the_arm_callees_have_the_argument_types_the_loop_passes():
    """Every entry of ``arms.callees`` is a signature a run compiles (a wrong type would compile it once more).

    The loop may have been compiled in this process (its callees then hold the signature) or loaded from the disk
    cache that another process filled (its callees were cached on disk with it): either way, compiling a listed
    signature now finds it and compiles nothing."""
    for controller, lanes in (("ct_oracle", 1), ("ct_oracle", 4), ("afc", 1)):
        s = _short("two_link_payload", controller)
        run_arm_batch([s], lanes=lanes)
        listed = arm_callees.shared(s.arm.dof, lanes) + arm_callees.law_specific(s.controller.law)
        for kernel, signature in listed:
            if tuple(signature) not in _signatures(kernel):
                misses = _misses(kernel)
                kernel.compile(signature)  # loaded from the cache the loop's compilation filled
                assert _misses(kernel) == misses, (controller, lanes, kernel.py_func.__qualname__)
            assert tuple(signature) in _signatures(kernel), (controller, lanes, kernel.py_func.__qualname__)
    afc = _short("two_link_payload", "afc").controller.law
    # the AFC's leaves as the arm loop compiles them: copies without fast-math flags (``control.joint_law``)
    names = [k.py_func.__name__ for k, _ in arm_callees.law_specific(afc)]
    assert [n.split("__")[0] for n in names] == ["command", "update"] and all("__arm_" in n for n in names)
    assert arm_callees.law_specific(_short("two_link_payload", "smc").controller.law) == []


def test_a_scenario_from_a_child_process_runs_the_same_compiled_loop():
    """A scenario pickled to a child (its arrays then writeable) passes the loop the same types as the original: the
    cache a child fills serves the command."""
    s = _short("two_link_payload", "ct_oracle")
    first, _ = run_arm_batch([s], lanes=1)
    loop = _kernel(s.controller.law)
    before = _signatures(loop)
    again, _ = run_arm_batch([pickle.loads(pickle.dumps(s))], lanes=1)
    assert _signatures(loop) == before
    np.testing.assert_array_equal(first.metrics, again.metrics)
    assert warmup._cached(s, "ct_oracle")  # its loop's cache index is found: a warm command starts no process


def test_arm_jobs_share_out_the_arm_callees(monkeypatch):
    """An arm job: the lane count of its batch, the arm's shape for the shared callees, a helper child when alone."""
    monkeypatch.setenv("PAYLOADCTL_PRECOMPILE", "1")
    seen = []
    monkeypatch.setattr(warmup, "_cached", lambda scenario, name: False)
    monkeypatch.setattr(warmup, "_compile_groups", lambda todo, jobs, share, *rest: seen.append((todo, share)) or 2)
    s = arm_scenario("two_link_payload", "smc")
    job = warmup.arm(s, "smc", 8)
    assert job[0] == "arm" and job[3] == lane_count(8) == 4 and job[1].duration == 2 * s.sample_time
    assert warmup._shapes([[job]]) == [("arm", 2, 4)]
    assert warmup._shared_callees(("arm", 2, 4)) == arm_callees.shared(2, 4)
    assert warmup.precompile([[job]], workers=2) == 1
    todo, share = seen[-1]
    assert len(todo) == 2 and todo[1] == [] and share[0] == [("arm", 2, 4)]


class _Child:
    """A stand-in for a child process: counts how many are running when each starts."""

    running, most = 0, 0

    def __init__(self, *args, **kwargs):
        type(self).running += 1
        type(self).most = max(type(self).most, type(self).running)
        self.stdin = io.BytesIO()

    def wait(self):
        type(self).running -= 1
        return 0


def test_once_its_own_group_is_done_this_process_runs_as_many_children_as_workers(monkeypatch):
    """With two workers and three groups: one child beside this process's own group, then two at a time."""
    monkeypatch.setattr(warmup.subprocess, "Popen", _Child)
    jobs = [(i, b"") for i in range(3)]
    assert warmup._compile_groups([[], [], []], jobs, None, 2, 2, None) == 3
    assert _Child.most == 2 and _Child.running == 0
    _Child.most = 0
    jobs = [(i, b"") for i in range(2)]
    assert warmup._compile_groups([[], []], jobs, None, 2, 2, None) == 2
    assert _Child.most == 1  # the second group's child beside this process's own: one core each
