"""Regrouping: lanes whose runs have ended take runs parked by other groups, and every run keeps its own numbers.

The kernel is called directly with every signal recorded. With several lanes it parks the runs that go on every
``ceil(N / REGROUPINGS)`` samples and regroups them, so a run may start in one lane and end in another, beside
other neighbours. Each run's outcome must equal, bit for bit, the same kernel run on that run alone and
``simulate``'s single run. Runs end early by their error bound (``max_error``) at different samples; some have a
payload and a set-point switch between two samples (prefilter on). The kernel returns its iterations (one per
group and sample), which must be the count of the regrouping schedule (``_schedule``) and less than lock-step
groups would take.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payloadctl import scenarios
from payloadctl.metrics import NAMES
from payloadctl.schedules import Schedule
from payloadctl.simulation import Status, run_cases, simulate
from payloadctl.simulation._kernels import kernels_for
from payloadctl.simulation._lanes import REGROUPINGS
from payloadctl.simulation._loop import lanes_token, order_token
from payloadctl.simulation._pack import (
    controller_arguments,
    grid_arguments,
    outcome_arrays,
    plant_arguments,
    signal_arguments,
)
from payloadctl.simulation.batch import LANES
from payloadctl.simulation.setup import prepare

DURATION = 0.25  # s: 250 samples, the prefiltered set-point step drives |e| through every bound below
BOUNDS = (math.inf, 5e-3, 2e-3, 1e-3, 1e-4)  # rad: completed, or diverged at samples 3 to 185
PAYLOADS = (0.35, 0.9, 1.6, 2.0)  # kg
SWITCHES = (None, 0.0417, 0.1234)  # s: none, or a payload and a set-point switch between two samples
UNWRITTEN = -7.0  # what the recorded signals hold before the kernel writes them
_OUTCOME = ("metrics", "status", "last", "final state", "x", "y_ref", "y_measured", "e", "u_cmd", "u", "payload",
            "weights")  # fmt: skip


def _run_kwargs(payload: float, bound: float, switch: float | None = None) -> dict:
    """``simulate``'s arguments of paper V-A, shortened, with this payload, error bound and switch."""
    kw = {**scenarios.paper_va().simulation_kwargs(), "duration": DURATION, "payload": payload, "max_error": bound}
    if switch is not None:
        kw["payload"] = Schedule((0.0, switch), (payload, 2.35 - payload))
        kw["setpoint"] = Schedule((0.0, switch + 0.0306), (kw["setpoint"].values[0], 1.9))
    return kw


def _cases(law: str, members: list[tuple]):
    """Prepared runs of paper V-A, one per (payload, error bound[, switch])."""
    va = scenarios.paper_va()
    return [prepare(va.plant, va.controller(law), **_run_kwargs(*m)) for m in members]


def _kernel(cases, lanes: int, lo: int = 0, hi: int | None = None):
    """``run_lanes`` over runs ``lo <= s < hi`` of ``cases`` in ``lanes`` lanes, every signal recorded; the
    outcome arrays in the order of ``_OUTCOME``, and the kernel's iterations."""
    c0 = cases[0]
    S, N, n = len(cases), c0.N, c0.x0.size
    hi = S if hi is None else hi
    controller = controller_arguments(cases)
    out_x = np.full((S, N + 1, n), UNWRITTEN)
    signals = [np.full((S, N + 1), UNWRITTEN) for _ in range(6)]
    out_w = np.full((S, N + 1, max(controller[2].shape[1], 1)), UNWRITTEN)
    metrics, status, last = outcome_arrays(S, len(NAMES))
    outputs = (True, True, out_x, *signals, out_w, metrics, status, last)
    K = kernels_for(c0.plant, c0.law)
    steps = K.run_lanes(
        order_token(n), lanes_token(lanes), lo, hi, plant_arguments(cases), controller, signal_arguments(cases),
        grid_arguments(cases), outputs,
    )  # fmt: skip
    return [metrics, status, last, controller[2], out_x, *signals, out_w], steps


def _occupancy(status: int, last: int) -> int:
    """The sample before which a run frees its lane: ``last`` if its state left the admissible set during the
    step before it, ``last + 1`` if its error, its input or the last sample ended it at ``last``."""
    return last if status in (Status.NONFINITE_STATE, Status.OUT_OF_BOUNDS) else last + 1


def _schedule(status, last, lanes: int, N: int) -> tuple[int, int]:
    """The iterations of the kernel with regrouping, and of lock-step groups without it.

    Every ``span`` samples the runs that go on (in their order) fill groups of ``lanes``; a group runs until its
    round ends or none of its runs is left.
    """
    ends = [_occupancy(a, b) for a, b in zip(status, last, strict=True)]
    span = -(-N // REGROUPINGS) if lanes > 1 else N + 1
    regrouped, pending, k_begin = 0, list(range(len(ends))), 0
    while pending:
        k_stop = min(N, k_begin + span)
        cap = k_stop + 1 if k_stop == N else k_stop
        for g0 in range(0, len(pending), lanes):
            regrouped += min(cap, max(ends[s] for s in pending[g0 : g0 + lanes])) - k_begin
        pending = [s for s in pending if ends[s] > k_stop and k_stop < N]
        k_begin = k_stop
    lock_step = sum(max(ends[g0 : g0 + lanes]) for g0 in range(0, len(ends), lanes))
    return regrouped, lock_step


def _assert_each_run_is_its_own(law: str, members: list[tuple], lanes: int) -> tuple[list, int, int]:
    """The batch of ``members`` in ``lanes`` lanes against each run alone and against ``simulate``, bitwise; the
    batch's arrays, its iterations and those of lock-step groups."""
    cases = _cases(law, members)
    batch, steps = _kernel(cases, lanes)
    regrouped, lock_step = _schedule(batch[1], batch[2], lanes, cases[0].N)
    assert steps == regrouped
    va = scenarios.paper_va()
    for s, member in enumerate(members):
        alone, _ = _kernel(cases, lanes, s, s + 1)
        for name, a, b in zip(_OUTCOME, batch, alone, strict=True):
            assert np.array_equal(a[s], b[s], equal_nan=True), (s, name, lanes)
        assert not np.any(batch[4][s] == UNWRITTEN) and not np.any(batch[5][s] == UNWRITTEN)  # every sample
        single = simulate(va.plant, va.controller(law), record_weights=True, **_run_kwargs(*member))
        assert batch[1][s] == single.status, s
        if single.ok:
            assert batch[2][s] == cases[s].N and np.all(np.isfinite(batch[0][s]))
        else:
            assert batch[2][s] * cases[s].Ts == pytest.approx(single.diverged_at, abs=1e-12)
            assert np.all(np.isnan(batch[0][s]))
        recorded = (single.x, single.y_ref, single.y_measured, single.e, single.u_cmd, single.u, single.payload)
        assert np.array_equal(batch[0][s], single.metrics.as_array(), equal_nan=True), s
        assert np.array_equal(batch[3][s], single.controller_state), s
        for name, a, b in zip(_OUTCOME[4:11], [batch[j][s] for j in range(4, 11)], recorded, strict=True):
            assert np.array_equal(a, b, equal_nan=True), (s, name)
        width = single.controller_state.size  # the recorded weights (none for a stateless law)
        assert np.array_equal(batch[11][s][:, :width], single.weights, equal_nan=True), s
    return batch, steps, lock_step


def _mixed(count: int) -> list[tuple[float, float, float | None]]:
    """``count`` runs cycling through the bounds, payloads and switches: most end early, at different samples."""
    return [(PAYLOADS[i % len(PAYLOADS)], BOUNDS[i % len(BOUNDS)], SWITCHES[i % len(SWITCHES)]) for i in range(count)]


@pytest.mark.parametrize("law", ["smc", "afc"])
def test_regrouped_lanes_give_every_run_its_own_numbers_in_fewer_iterations(law):
    """75 runs in lanes of 32 (three groups, the last one partly filled): completed and ended early at many
    samples, so runs change lanes and neighbours at the regroupings, and the rounds need fewer groups."""
    (_, status, last, *_), steps, lock_step = _assert_each_run_is_its_own(law, _mixed(75), LANES)
    N = round(DURATION / scenarios.paper_va().sample_time)
    assert np.sum(status == Status.OK) >= 10 and np.all(last[status == Status.OK] == N)
    ended_early = last[status == Status.ERROR_BOUND]
    assert len(np.unique(ended_early)) >= 3 and np.all(ended_early < N)
    # a third or more of the runs end early, so the later rounds need fewer groups than lock-step groups keep
    assert steps < 0.6 * lock_step


def test_one_lane_never_regroups():
    """A single run's loop runs each run to its end before the next: its iterations are the runs' lengths."""
    (_, status, last, *_), steps, lock_step = _assert_each_run_is_its_own("smc", _mixed(7), 1)
    assert steps == lock_step == sum(_occupancy(a, b) for a, b in zip(status, last, strict=True))


def test_a_batch_on_threads_is_its_single_runs():
    """``run_cases`` with 32 lanes per thread, on 1 and 2 threads: 70 runs, a fifth of them ending early."""
    va = scenarios.paper_va()
    members = [(PAYLOADS[i % 4], 1e-3 if i % 5 == 0 else math.inf, SWITCHES[i % 3]) for i in range(70)]
    cases = _cases("smc", members)
    singles = [simulate(va.plant, va.controller("smc"), **_run_kwargs(*m)) for m in members]
    for threads in (1, 2):
        result = run_cases(cases, threads)
        assert np.sum(~result.ok) == 14
        for s, single in enumerate(singles):
            assert result.status[s] == single.status, s
            assert np.array_equal(result.metrics[s], single.metrics.as_array(), equal_nan=True), s
            assert np.array_equal(result.final_states[s], single.controller_state), s


_MEMBER = st.tuples(st.sampled_from(PAYLOADS), st.sampled_from(BOUNDS), st.sampled_from(SWITCHES))


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(st.lists(_MEMBER, min_size=LANES + 1, max_size=3 * LANES))
def test_any_mix_of_runs_gives_every_run_its_own_numbers(members):
    _, steps, lock_step = _assert_each_run_is_its_own("smc", members, LANES)
    assert steps <= lock_step


def test_a_noisy_call_with_several_lanes_is_refused():
    """Sensor noise draws from numpy's one generator stream: lanes side by side, or regrouped, would share it."""
    va = scenarios.paper_va()
    kws = [{**_run_kwargs(0.9, math.inf), "noise_std": np.array([1e-3, 0.0]), "seed": 5 + i} for i in range(2)]
    cases = [prepare(va.plant, va.controller("smc"), **kw) for kw in kws]
    with pytest.raises(ValueError, match="more than one lane"):
        _kernel(cases, LANES)
