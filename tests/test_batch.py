"""The batch engine: the same numbers as single runs, independent of threads, failures kept per member."""

from __future__ import annotations

import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import payloadctl as pc
from payloadctl import scenarios
from payloadctl.schedules import Schedule
from payloadctl.simulation import Status, simulate, simulate_batch

sys.path.insert(0, str(Path(__file__).parent))
from user_plants import USER_ARM  # noqa: E402

DURATION = 3.0


def _common(scenario):
    kw = scenario.simulation_kwargs()
    kw["duration"] = DURATION
    kw["output_disturbance"] = Schedule.pulse(1.3, 1.4, 0.2)
    return kw


def _members():
    """Payload schedules with switches inside samples, set-points, a perturbed plant, noise seeds."""
    arm = pc.DelftArm()
    return [
        dict(payload=Schedule((0.0, 0.7005, 2.1), (0.35, 1.6, 0.9)), seed=3),
        dict(payload=1.2, setpoint=Schedule((0.0, 1.5), (1.2, 1.9)), seed=4),
        dict(payload=0.5, plant=dataclasses.replace(arm, spring_constant=500.0), seed=5),
        dict(payload=0.8, seed=6),
        dict(payload=Schedule((0.0, 1.0), (1.8, 0.35)), seed=7),
    ]


@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_batch_gives_the_metrics_and_final_states_of_simulate(controller):
    va = scenarios.paper_va()
    common = dict(_common(va), noise_std=np.array([1e-3, 0.0]), quantization=1e-4)  # shared by a batch
    batch = simulate_batch(va.plant, va.controller(controller), _members(), **common)
    for i, member in enumerate(_members()):
        kw = dict(common)
        kw.update(member)
        single = simulate(kw.pop("plant", va.plant), va.controller(controller), **kw)
        assert batch.status[i] == single.status
        np.testing.assert_allclose(batch.metrics[i], list(single.metrics.as_dict().values()), rtol=1e-12, atol=0)
        np.testing.assert_allclose(batch.final_states[i], single.controller_state, rtol=1e-12, atol=0)


@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_same_results_with_one_and_two_threads(controller):
    va = scenarios.paper_va()
    members = [dict(payload=float(m), seed=i) for i, m in enumerate(np.linspace(0.4, 1.7, 9))]
    common = dict(_common(va), noise_std=np.array([5e-4, 0.0]))
    one = simulate_batch(va.plant, va.controller(controller), members, threads=1, **common)
    two = simulate_batch(va.plant, va.controller(controller), members, threads=2, **common)
    np.testing.assert_array_equal(one.metrics, two.metrics)
    np.testing.assert_array_equal(one.status, two.status)
    np.testing.assert_array_equal(one.final_states, two.final_states)


def test_a_diverging_member_is_flagged_and_the_others_are_unaffected():
    va = scenarios.paper_va()
    good = [dict(payload=0.5, seed=1), dict(payload=1.0, seed=2)]
    too_heavy = dict(payload=2.5, seed=9)  # beyond the 2.17 kg the actuator can hold: the arm falls
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 2.5 kg is outside the paper's range (warned once)
        mixed = simulate_batch(va.plant, va.controller("smc"), [good[0], too_heavy, good[1]], threads=2, **_common(va))
    alone = simulate_batch(va.plant, va.controller("smc"), good, **_common(va))
    assert list(mixed.ok) == [True, False, True]
    assert mixed.status[1] == Status.OUT_OF_BOUNDS
    assert np.all(np.isnan(mixed.metrics[1]))
    assert 0 < mixed.diverged_at[1] < DURATION
    assert "left the admissible range" in mixed.messages()[1]
    np.testing.assert_array_equal(mixed.metrics[[0, 2]], alone.metrics)


def test_user_plant_batch_matches_simulate_and_leaves_builtin_kernels_alone():
    smc = pc.SlidingMode()
    members = [dict(payload=1.0, setpoint=1.3), dict(payload=2.0, setpoint=1.8)]
    kw = dict(duration=2.0, x0=np.array([1.2, 0.0]))
    batch = simulate_batch(USER_ARM, smc, members, **kw)
    for i, m in enumerate(members):
        single = simulate(USER_ARM, smc, **kw, **m)
        np.testing.assert_allclose(batch.metrics[i], list(single.metrics.as_dict().values()), rtol=1e-12)
    # the built-in arm still runs its own plant after a user plant was compiled in this process
    va = scenarios.paper_va()
    arm = simulate_batch(va.plant, va.controller("smc"), [dict(seed=0)], **_common(va))
    ref = simulate(va.plant, va.controller("smc"), **_common(va))
    np.testing.assert_allclose(arm.metrics[0], list(ref.metrics.as_dict().values()), rtol=1e-12)


@pytest.mark.parametrize("threads", [0, -1, 1.5, True])
def test_bad_thread_count_is_rejected(threads):
    va = scenarios.paper_va()
    with pytest.raises(ValueError, match="threads="):
        simulate_batch(va.plant, va.controller("smc"), [dict(seed=0)], threads=threads, **_common(va))


def test_a_built_in_nominal_model_stays_built_in_when_the_simulated_plant_is_a_user_plant():
    # the SMC's nominal model is an arm with a 20 % softer spring; the simulated plant is the nominal arm, once as
    # the built-in plant and once written by the user (USER_ARM): the nominal model must stay the softer arm in both
    nominal = pc.DelftArm()
    soft = dataclasses.replace(nominal, spring_constant=nominal.spring_constant / 1.2)
    smc = pc.SlidingMode(surface_slope=5.0, gain=0.05, boundary_layer=0.5, nominal_plant=soft, nominal_payload=1.0)
    kw = dict(duration=5.0, x0=np.array([np.pi / 2, 0.0]), payload=1.5, setpoint=1.8)
    builtin = simulate(nominal, smc, **kw)
    user = simulate(USER_ARM, smc, **kw)
    assert builtin.ok and user.ok
    np.testing.assert_allclose(user.x, builtin.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(user.u, builtin.u, rtol=0, atol=1e-12)
    # and the nominal model is not the simulated plant: with the nominal arm as model the inputs differ
    exact = simulate(nominal, dataclasses.replace(smc, nominal_plant=nominal), **kw)
    assert np.max(np.abs(exact.u - builtin.u)) > 1e-6


def test_a_user_plant_as_nominal_model_of_another_plant_is_refused():
    smc = pc.SlidingMode(
        surface_slope=5.0,
        gain=0.05,
        boundary_layer=0.5,
        nominal_plant=USER_ARM,
        nominal_payload=1.0,
    )
    with pytest.raises(ValueError, match="nominal_plant"):
        simulate(pc.DelftArm(), smc, duration=1.0, x0=np.array([np.pi / 2, 0.0]))


@settings(max_examples=300, deadline=None)
@given(S=st.integers(1, 3000), lanes=st.sampled_from([1, 4, 16, 32]), workers=st.integers(2, 8))
def test_ranges_cover_every_scenario_once_in_whole_groups_largest_first(S, lanes, workers):
    from payloadctl.simulation.batch import _ranges

    r = _ranges(S, lanes, workers)
    assert r[0][0] == 0 and r[-1][1] == S
    assert all(a[1] == b[0] for a, b in zip(r[:-1], r[1:], strict=True))  # contiguous, so disjoint and complete
    assert all(lo % lanes == 0 and (hi % lanes == 0 or hi == S) and hi > lo for lo, hi in r)
    sizes = [hi - lo for lo, hi in r]
    assert sizes[:-1] == sorted(sizes[:-1], reverse=True)  # guided: the shares shrink
    assert sizes[-1] <= lanes  # the last range handed out is one group


def test_batches_pending_on_one_pool_equal_each_batch_run_alone():
    # two laws' batches and two chunks submitted back to back on one pool, collected out of order
    from concurrent.futures import ThreadPoolExecutor

    from payloadctl.montecarlo import RandomSpec, variations
    from payloadctl.montecarlo.generate import prepare_variations
    from payloadctl.simulation.batch import run_cases, submit_cases

    sc = dataclasses.replace(scenarios.paper_va(), duration=1.0)
    var = variations(sc, 80, 4, RandomSpec.for_scenario(sc, 0.4))
    parts = [(law, var[a:b]) for law in ("smc", "afc") for a, b in ((0, 45), (45, 80))]
    alone = [run_cases(prepare_variations(sc, law, v), threads=2) for law, v in parts]
    with ThreadPoolExecutor(max_workers=2) as pool:
        pending = [submit_cases(prepare_variations(sc, law, v), pool, 2) for law, v in parts]
        together = [p.result() for p in reversed(pending)][::-1]
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a.metrics, b.metrics)
        np.testing.assert_array_equal(a.status, b.status)
        np.testing.assert_array_equal(a.final_states, b.final_states)


def _fields_equal(a, b) -> bool:
    da, db = vars(a), vars(b)
    if da.keys() != db.keys():
        return False
    for k in da:
        x, y = da[k], db[k]
        same = np.array_equal(x, y) if isinstance(x, np.ndarray) else (x == y)
        if not same:
            return False
    return True


@pytest.mark.parametrize("name", ["paper_va", "paper_vb"])
def test_batch_cases_packed_from_a_template_equal_prepare_of_each_run(name):
    # Monte Carlo variations (plant, payload, set-point, seed) take setup.vary's path; a variation with other keys,
    # or a plant of another kind, is prepared in full; every case equals prepare's, field by field
    from payloadctl.montecarlo import RandomSpec, variations
    from payloadctl.plants import DelftArmFull
    from payloadctl.simulation.batch import prepare_batch
    from payloadctl.simulation.setup import prepare

    sc = scenarios.paper_va() if name == "paper_va" else scenarios.paper_vb()
    common = sc.simulation_kwargs()
    var = variations(sc, 12, 9, RandomSpec.for_scenario(sc, 0.3))
    var[3] = {**var[3], "noise_std": 1e-4}
    var[5] = {k: x for k, x in var[5].items() if k != "setpoint"}  # the common set-point
    var[6] = {"seed": 7}  # the common plant, payload and set-point
    if name == "paper_va":
        var[8] = {**var[8], "plant": DelftArmFull()}
    controller = sc.controller("afc")
    got = prepare_batch(sc.plant, controller, var, **common)
    for v, case in zip(var, got, strict=True):
        kw = {**common, **v}
        expected = prepare(kw.pop("plant", sc.plant), controller, **kw)
        assert _fields_equal(case, expected), v


def test_a_law_without_model_rows_refuses_a_controller_with_a_model_plant():
    # USES_MODEL = False prunes the model rows from that law's loop: a controller that brings a model anyway is
    # refused before anything runs, not silently run without it
    from payloadctl.controllers.adaptive_fuzzy import AdaptiveFuzzy

    sc = scenarios.paper_va()

    class WithModel(AdaptiveFuzzy):
        def model_plant(self):
            return sc.plant

    base = sc.controller("afc")
    odd = WithModel(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base) if f.init})
    with pytest.raises(ValueError, match="USES_MODEL = False"):
        simulate(sc.plant, odd, duration=0.01)
