"""Property: a batch of heterogeneous runs gives every run exactly what ``simulate`` gives it.

Hypothesis draws batches whose runs differ in everything ``simulate`` takes per run (plant parameters and
actuator limits, controller parameters and basis, schedules, x0, seeds, sensor noise, quantisation, max_error),
for every plant kind (arm, full arm, servo, a user plant) and both laws (and the SMC with a nominal model), and
asserts equality with single runs to 1e-12: metrics, status, divergence time and final controller state.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import payloadctl as pc
from payloadctl.schedules import Schedule
from payloadctl.simulation import simulate, simulate_batch

sys.path.insert(0, str(Path(__file__).parent))
from user_plants import USER_ARM  # noqa: E402
from user_plants import arm_g as _arm_g  # noqa: E402

DURATION = 0.4  # s: 400 samples, long enough for saturation, errors and divergences to show


PLANTS = {
    "arm": pc.DelftArm(),
    "arm_full": pc.DelftArmFull(),
    "servo": pc.DCServo(),
    "user": USER_ARM,
}


def _controllers(name: str, plant) -> dict:
    if name == "servo":
        smc = pc.SlidingMode(surface_slope=15.0, gain=10.0, boundary_layer=1.0, nominal_drift=0.0, nominal_gain=28.0)
        afc = pc.AdaptiveFuzzy(feedback=(50.0, 15.0), p_n=(10.0, 1.0), learning_rate_f=100.0, gain_sign=1,
                               gain_bound=1.0, initial_g_weights=20.0)  # fmt: skip
        model = dataclasses.replace(smc, nominal_plant=plant, nominal_payload=0.03)
    else:
        smc = pc.SlidingMode()
        afc = pc.AdaptiveFuzzy()
        model = dataclasses.replace(smc, nominal_plant=plant, nominal_payload=1.175)
    return {"smc": smc, "afc": afc, "smc_model": model}


def _payload_range(name: str) -> tuple[float, float]:
    return (0.01, 0.06) if name == "servo" else (0.35, 2.0)


@st.composite
def _run(draw, name: str, plant, law: str):
    """One run's keyword arguments of simulate, every per-run field drawn."""
    lo_m, hi_m = _payload_range(name)
    kw: dict = {}
    if name == "servo":
        kw["plant"] = dataclasses.replace(
            plant,
            input_max=draw(st.sampled_from([10.0, 3.0, 0.5])),
            torque_constant=draw(st.floats(0.04, 0.07)),
            include_payload_inertia=draw(st.booleans()),
        )
        x1 = draw(st.floats(-0.5, 0.5))
    elif name != "user":
        kw["plant"] = dataclasses.replace(
            plant, input_max=draw(st.sampled_from([0.2, 0.1, 0.05])), spring_constant=draw(st.floats(450.0, 650.0))
        )
        x1 = draw(st.floats(0.9, 2.2))
    else:
        x1 = draw(st.floats(0.9, 2.2))
    kw["x0"] = np.array([x1, draw(st.floats(-0.5, 0.5))])
    switch = draw(st.floats(0.05, 0.35))
    kw["payload"] = Schedule((0.0, switch), (draw(st.floats(lo_m, hi_m)), draw(st.floats(lo_m, hi_m))))
    kw["setpoint"] = draw(st.floats(x1 - 0.4, x1 + 0.4))
    kw["seed"] = draw(st.integers(0, 2**32 - 1))
    if draw(st.booleans()):
        kw["noise_std"] = np.array([draw(st.floats(0.0, 2e-3)), draw(st.floats(0.0, 2e-2))])
    kw["quantization"] = draw(st.sampled_from([0.0, 1e-3, 2 * math.pi / 4096]))
    kw["max_error"] = draw(st.sampled_from([math.inf, 0.3, 0.05]))
    base = _controllers(name, plant)[law]
    if law == "afc":
        kw["controller"] = dataclasses.replace(
            base, learning_rate_f=draw(st.floats(1.0, 300.0)), learning_rate_g=draw(st.floats(10.0, 5e3))
        )
    else:
        kw["controller"] = dataclasses.replace(
            base, gain=draw(st.floats(0.0, 12.0)), boundary_layer=draw(st.floats(0.5, 20.0))
        )
    return kw


def _batches(name: str):
    plant = PLANTS[name]
    laws = st.sampled_from(["smc", "afc", "smc_model"])
    return st.lists(laws.flatmap(lambda law: _run(name, plant, law)), min_size=2, max_size=6)


def _assert_batch_equals_single_runs(plant, runs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # payloads outside a plant's range notice
        batch = simulate_batch(plant, runs[0]["controller"], runs, duration=DURATION)
        for i, kw in enumerate(runs):
            kw = dict(kw)
            single = simulate(kw.pop("plant", plant), kw.pop("controller"), duration=DURATION, **kw)
            assert batch.status[i] == single.status, (i, single.message)
            want = single.metrics.as_array()
            np.testing.assert_allclose(batch.metrics[i], want, rtol=1e-12, atol=1e-15, equal_nan=True)
            if single.ok:
                assert math.isnan(batch.diverged_at[i])
            else:
                assert batch.diverged_at[i] == pytest.approx(single.diverged_at, rel=1e-12)
            cs = single.controller_state
            np.testing.assert_allclose(batch.final_states[i, : cs.size], cs, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", list(PLANTS))
def test_heterogeneous_batches_equal_single_runs(name):
    @settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(_batches(name))
    def check(runs):
        _assert_batch_equals_single_runs(PLANTS[name], runs)

    check()


def test_the_issues_actuator_limit_example():
    """Two runs differing only in the actuator limit: alone, the second diverges; in one batch it must too."""
    arm = pc.DelftArm()
    smc = pc.SlidingMode()
    variations = [dict(plant=arm), dict(plant=dataclasses.replace(arm, input_max=0.10))]
    common = dict(duration=20.0, x0=[math.pi / 2, 0.0], payload=1.5, setpoint=2.0)
    for order in (variations, variations[::-1]):
        batch = simulate_batch(arm, smc, order, **common)
        for i, var in enumerate(order):
            single = simulate(var["plant"], smc, **common)
            assert batch.status[i] == single.status
            np.testing.assert_allclose(batch.metrics[i], single.metrics.as_array(), rtol=1e-12, equal_nan=True)
    alone = simulate(dataclasses.replace(arm, input_max=0.10), smc, **common)
    assert not alone.ok  # 1.5 kg needs 0.138 m of the 0.10 m allowed


def test_user_plants_with_other_functions_run_their_own():
    """A batch of user plants with different f, g runs each with its own functions (grouped by kernel)."""

    @numba.njit
    def g_half(x, m):
        return 0.5 * _arm_g(x, m)

    other = dataclasses.replace(USER_ARM, g_function=g_half)
    smc = pc.SlidingMode()
    runs = [dict(plant=USER_ARM, payload=1.0), dict(plant=other, payload=1.0), dict(plant=USER_ARM, payload=0.5)]
    common = dict(duration=2.0, x0=[1.2, 0.0], setpoint=1.6)
    batch = simulate_batch(USER_ARM, smc, runs, **common)
    singles = [simulate(r["plant"], smc, payload=r["payload"], **common) for r in runs]
    for i, single in enumerate(singles):
        np.testing.assert_allclose(batch.metrics[i], single.metrics.as_array(), rtol=1e-12, equal_nan=True)
    assert singles[0].metrics.iae != singles[1].metrics.iae  # the functions do differ
