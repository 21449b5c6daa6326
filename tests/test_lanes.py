"""Batches run scenarios side by side in lanes: the same numbers as single runs, whatever the grouping."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import payloadctl as pc
from payloadctl import scenarios
from payloadctl.schedules import Schedule
from payloadctl.simulation import Status, batch, simulate, simulate_batch

DURATION = 2.0


def _common(scenario):
    kw = scenario.simulation_kwargs()
    kw["duration"] = DURATION
    kw["output_disturbance"] = Schedule.pulse(1.3, 1.4, 0.2)
    kw["quantization"] = 1e-4
    return kw


def _members(count=43):
    """More members than one group of lanes: switches inside samples at different times in different lanes
    (payload and set-point), perturbed plants, and one member that falls (it ends early, mid-group)."""
    arm = pc.DelftArm()
    rng = np.random.default_rng(7)
    out = []
    for i in range(count):
        t_sw = 0.3 + 1.4 * rng.random()  # almost never on a sample
        m = dict(payload=Schedule((0.0, t_sw), (float(rng.uniform(0.35, 2.0)), float(rng.uniform(0.35, 2.0)))))
        if i % 3 == 0:
            m["setpoint"] = Schedule((0.0, float(0.2 + rng.random())), (1.2, float(rng.uniform(1.0, 2.0))))
        if i % 4 == 1:
            m["plant"] = dataclasses.replace(arm, spring_constant=float(rng.uniform(400.0, 600.0)))
        out.append(m)
    out[5] = dict(payload=2.5)  # beyond the 2.17 kg the actuator can hold: the arm falls
    return out


def _single(scenario, controller, member):
    kw = dict(_common(scenario))
    kw.update(member)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 2.5 kg is outside the paper's range
        ctrl = scenario.controller(controller) if isinstance(controller, str) else controller
        return simulate(kw.pop("plant", scenario.plant), ctrl, **kw)


@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_lanes_give_the_metrics_states_and_ends_of_simulate(controller):
    va = scenarios.paper_va()
    members = _members()
    # two groups of LANES lanes on two threads, the last one part-filled
    assert batch.LANES <= len(members) < 2 * batch.LANES and len(members) % batch.LANES != 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = simulate_batch(va.plant, va.controller(controller), members, threads=2, **_common(va))
    assert out.status[5] == Status.OUT_OF_BOUNDS and out.ok.sum() > len(members) // 2
    for i, member in enumerate(members):
        single = _single(va, controller, member)
        assert out.status[i] == single.status, i
        if single.ok:
            np.testing.assert_allclose(out.metrics[i], list(single.metrics.as_dict().values()), rtol=1e-12, atol=0)
        else:
            assert np.all(np.isnan(out.metrics[i]))
            assert out.diverged_at[i] == pytest.approx(single.diverged_at, abs=1e-12)
        np.testing.assert_allclose(out.final_states[i], single.controller_state, rtol=1e-12, atol=0)


def test_lane_results_do_not_depend_on_threads_or_on_the_lane_count(monkeypatch):
    va = scenarios.paper_va()
    members = _members(70)
    assert len(members) >= 2 * batch.LANES and len(members) % batch.LANES != 0  # three groups, the last part-filled
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        two = simulate_batch(va.plant, va.controller("afc"), members, threads=2, **_common(va))
        one = simulate_batch(va.plant, va.controller("afc"), members, threads=1, **_common(va))
        monkeypatch.setattr(batch, "LANES", 1)  # one lane: the single-run kernel
        solo = simulate_batch(va.plant, va.controller("afc"), members, threads=2, **_common(va))
    np.testing.assert_array_equal(one.metrics, two.metrics)
    np.testing.assert_array_equal(one.final_states, two.final_states)
    np.testing.assert_array_equal(one.status, solo.status)
    np.testing.assert_allclose(one.metrics, solo.metrics, rtol=1e-12, atol=0)


def test_a_batch_mixing_nominal_models_or_basis_layouts_gives_each_run_its_own_result():
    """Runs whose laws, models or basis layouts differ cannot share one kernel call: the batch groups them and
    every run gets exactly what simulate gives it."""
    va = scenarios.paper_va()
    smc = va.controller("smc")
    with_model = dataclasses.replace(smc, nominal_plant=va.plant)
    afc = va.controller("afc")
    finer = dataclasses.replace(afc, basis=pc.GaussianBasis.evenly_spaced(0.0, np.pi, 11, np.pi / 10, 1))
    variations = [dict(), dict(controller=with_model), dict(controller=afc), dict(controller=finer), dict()]
    batch = simulate_batch(va.plant, smc, variations, **_common(va))
    for i, var in enumerate(variations):
        single = simulate(va.plant, var.get("controller", smc), **_common(va))
        np.testing.assert_allclose(batch.metrics[i], single.metrics.as_array(), rtol=1e-12, atol=1e-15)
        cs = single.controller_state
        np.testing.assert_allclose(batch.final_states[i, : cs.size], cs, rtol=1e-12, atol=1e-12)
        assert np.all(np.isnan(batch.final_states[i, cs.size :]))


_BASES = {
    "3 even": pc.GaussianBasis.evenly_spaced(0.0, np.pi, 3),
    "9 even, not normalised": pc.GaussianBasis.evenly_spaced(0.0, np.pi, 9, np.pi / 8, normalised=False),
    "17 even": pc.GaussianBasis.evenly_spaced(0.0, np.pi, 17),
    "5 uneven": pc.GaussianBasis(centres=(0.0, 0.5, 1.5, 2.0, 3.0), widths=(0.4, 0.5, 0.6, 0.5, 0.4)),
    "3 x 4 on x1, x2": pc.GaussianBasis(
        centres=((0.0, 1.5, 3.0), (-2.0, -0.5, 0.5, 2.0)), widths=(1.0, 1.0), components=(0, 1)
    ),
}


@pytest.mark.parametrize("name", list(_BASES))
def test_single_runs_equal_lanes_for_any_basis(name):
    """A single run computes the memberships and the adaptation by loops over rules (the rule count rounded up to
    8 for an evenly spaced basis), a batch by loops over lanes: the same numbers, for counts below, between and
    above multiples of 8, and for the general basis kernel."""
    va = scenarios.paper_va()
    afc = dataclasses.replace(va.controller("afc"), basis=_BASES[name])
    members = _members(10)[:4] + _members(10)[6:]  # no falling member
    out = simulate_batch(va.plant, afc, members, threads=2, **_common(va))
    assert out.ok.all()
    for i, member in enumerate(members):
        single = _single(va, afc, member)
        np.testing.assert_allclose(out.metrics[i], list(single.metrics.as_dict().values()), rtol=1e-12, atol=0)
        np.testing.assert_allclose(out.final_states[i], single.controller_state, rtol=1e-12, atol=0)
        assert not np.allclose(single.controller_state, afc.init_state())  # the weights did adapt


def test_a_stack_array_lives_in_the_frame_of_the_kernel_that_asks_for_it():
    """``_stack``'s memory belongs to the calling kernel, whatever LLVM inlines: compiled without optimisation
    (NUMBA_OPT=0, where no function is inlined by LLVM), an array filled, then a call that uses the stack, then the
    array read back. When the alloca sat in a function of its own, this read the other call's garbage."""
    code = textwrap.dedent(
        """
        import numba, numpy as np
        from payloadctl.simulation._lanes import _stack

        @numba.njit
        def other(v):
            b = np.zeros(8)
            for i in range(8):
                b[i] = 7.0 * i + v
            return b.sum()

        @numba.njit
        def kernel():
            a = _stack((0.0, 0.0, 0.0, 0.0), (0.0,))
            for i in range(4):
                a[i] = i + 1.0
            s = other(3.0)
            return a[0], a[1], a[2], a[3], s

        print(kernel())
        """
    )
    env = {**os.environ, "NUMBA_OPT": "0", "NUMBA_DISABLE_JIT": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(1.0, 2.0, 3.0, 4.0, 220.0)"
