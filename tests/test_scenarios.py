"""Scenarios as frozen data, their named variants, and the registry (names and --set overrides)."""

import dataclasses
import math

import numpy as np
import pytest

from payloadctl import registry
from payloadctl.controllers import AdaptiveFuzzy, SlidingMode, Switching
from payloadctl.plants import DCServo, DelftArm, DelftArmFull, InputAffinePlant
from payloadctl.scenarios import (
    ENCODER_RESOLUTION,
    SENSOR_NOISE_STD,
    paper_va,
    paper_va_sgn,
    paper_va_unnormalised,
    paper_vb,
    paper_vb_experiment,
    paper_vb_s15,
)

PI = math.pi


# ------------------------------------------------------------------------------------- paper defaults
def test_paper_va_follows_paper_md():
    s = paper_va()
    assert s.plant == DelftArm()
    assert (s.duration, s.sample_time, s.substeps) == (100.0, 1e-3, 1)
    assert s.x0 == (PI / 2, 0.0)
    assert s.payload.times == tuple(10.0 * j for j in range(10))
    assert s.payload.values == (0.35, 1.6, 0.35, 0.9, 0.35, 1.2, 0.35, 0.7, 0.35, 1.8)
    assert s.setpoint.times == (0.0, 25.0, 50.0, 75.0)
    np.testing.assert_allclose(s.setpoint.values, [2 * PI / 3, PI / 3, 5 * PI / 6, PI / 2])
    assert s.output_disturbance(np.array([52.99, 53.0, 53.05, 53.1])).tolist() == [0.0, 0.2, 0.2, 0.0]
    assert s.prefilter_frequency == 2.0
    smc, afc = s.controller("smc"), s.controller("afc")
    assert (smc.surface_slope, smc.gain, smc.boundary_layer, smc.switching) == (10.0, 10.0, 10.0, Switching.SATURATION)
    assert (smc.nominal_drift, smc.nominal_gain) == (24.52, -226.59)
    assert afc.feedback == (20.0, 100.0) and (afc.learning_rate_f, afc.learning_rate_g) == (10.0, 500.0)
    np.testing.assert_allclose(afc.pn(), [10.0, 1.0], rtol=1e-9)
    assert afc.basis.normalised and afc.basis.size == 11
    assert (afc.gain_sign, afc.gain_bound, afc.initial_g_weights) == (-1, 10.0, -226.59)


def test_paper_vb_follows_paper_md():
    s = paper_vb()
    assert s.plant == DCServo() and not s.plant.include_payload_inertia
    assert s.x0 == (0.0, 0.0) and s.payload.values == (0.03,)
    assert s.setpoint.times == (0.0, 20.0, 40.0, 60.0, 80.0)
    np.testing.assert_allclose(s.setpoint.values, [PI / 2, PI / 4, 3 * PI / 4, PI / 3, 2 * PI / 3])
    smc, afc = s.controller("smc"), s.controller("afc")
    assert (smc.surface_slope, smc.gain, smc.boundary_layer) == (15.0, 10.0, 1.0)
    assert afc.feedback == (50.0, 15.0)  # the paper's literal s^2 + 50 s + 15
    assert (afc.learning_rate_f, afc.learning_rate_g, afc.gain_sign, afc.gain_bound) == (100.0, 500.0, 1, 1.0)
    assert s.noise_std == (0.0, 0.0) and s.quantization == 0.0


def test_scenario_is_frozen_and_changed_by_replace():
    s = paper_va()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.duration = 5.0
    short = dataclasses.replace(s, duration=5.0)
    assert short.duration == 5.0 and s.duration == 100.0


# ------------------------------------------------------------------------------------------ variants
def _differences(a, b) -> set[str]:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


def test_sgn_variant_changes_only_the_switching_function():
    base, var = paper_va(), paper_va_sgn()
    assert _differences(base, var) == {"name", "description", "controllers"}
    assert var.controller("smc") == dataclasses.replace(base.controller("smc"), switching=Switching.SIGN)
    assert var.controller("afc") == base.controller("afc")


def test_unnormalised_variant_changes_only_the_afc_basis():
    base, var = paper_va(), paper_va_unnormalised()
    assert _differences(base, var) == {"name", "description", "controllers"}
    assert not var.controller("afc").basis.normalised
    assert dataclasses.replace(var.controller("afc"), basis=base.controller("afc").basis) == base.controller("afc")
    assert var.controller("smc") == base.controller("smc")


def test_s15_variant_has_poles_minus_5_and_minus_10():
    var = paper_vb_s15()
    assert var.controller("afc").feedback == (15.0, 50.0)
    np.testing.assert_allclose(sorted(np.roots([1.0, 15.0, 50.0]).real), [-10.0, -5.0])
    assert var.controller("smc") == paper_vb().controller("smc")


def test_experiment_variant_has_noise_quantisation_and_inertia_mismatch():
    base, var = paper_vb(), paper_vb_experiment()
    assert _differences(base, var) == {"name", "description", "plant", "noise_std", "quantization"}
    assert var.plant == DCServo(include_payload_inertia=True)
    assert var.noise_std == SENSOR_NOISE_STD and var.quantization == ENCODER_RESOLUTION
    # the SMC's nominal model keeps eq. (28) without m_L L^2: a genuine mismatch of about 28 % in J
    assert not var.controller("smc").nominal_plant.include_payload_inertia
    x = np.array([1.0, 0.0])
    assert var.plant.g(x, 0.03) == pytest.approx(base.plant.g(x, 0.03) / (1 + 0.03 * 0.042**2 / 1.91e-4), rel=1e-12)


LOST_BEHIND_THE_DRIVE = {("paper_va_actuated", "smc"), ("paper_va_dual", "smc")}
"""The paper's SMC chatters its preload command; behind the ball-screw drive's 20 Hz position loop it loses the arm
within the first second (docs/guide/actuators.rst): a physical outcome the scenario exists to show. On
``paper_va_dual`` the SMC alone is its "macro only" entry (no micro torque), the same run on the full joint."""


@pytest.mark.parametrize("name", sorted(registry.SCENARIOS))
@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_every_registered_scenario_runs_and_is_deterministic(name, controller):
    s = dataclasses.replace(registry.scenario(name), duration=2.0)
    a, b = s.simulate(controller), s.simulate(controller)
    if (name, controller) in LOST_BEHIND_THE_DRIVE:  # a flagged divergence, at a fixed time: data, not an error
        assert not a.ok and a.status.name == "OUT_OF_BOUNDS" and a.diverged_at == b.diverged_at < 2.0
    else:
        assert a.ok, a.message
        assert np.all(np.isfinite(a.x)) and np.all(np.isfinite(a.u[:-1]))
    np.testing.assert_array_equal(a.x, b.x)
    assert s.name == name


# ------------------------------------------------------------------------------------------ registry
def test_registry_tables():
    assert registry.PLANTS == {
        "arm": DelftArm,
        "arm_full": DelftArmFull,
        "servo": DCServo,
        "input_affine": InputAffinePlant,
    }
    assert registry.controller_class("smc") is SlidingMode and registry.controller_class("afc") is AdaptiveFuzzy
    assert registry.switching("sgn") is Switching.SIGN
    assert registry.switching("sat") is Switching.SATURATION
    assert registry.switching("tanh") is Switching.TANH
    d = registry.descriptions()
    assert set(d) == {"plants", "controllers", "scenarios", "arms"}
    from payloadctl.arms import ARM_MODELS, CASES

    assert set(CASES) <= set(d["scenarios"]) and set(d["arms"]) == set(ARM_MODELS)
    assert all(text and "\n" not in text for table in d.values() for text in table.values())


@pytest.mark.parametrize(
    "lookup, table",
    [
        (registry.scenario, registry.SCENARIOS),
        (registry.plant_class, registry.PLANTS),
        (registry.controller_class, registry.CONTROLLERS),
        (registry.switching, registry.SWITCHING),
    ],
)
def test_unknown_names_list_the_valid_ones(lookup, table):
    with pytest.raises(ValueError, match="'nope' is not known; allowed: ") as exc:
        lookup("nope")
    assert all(name in str(exc.value) for name in table)


@pytest.mark.parametrize(
    "assignment, check",
    [
        ("duration=20", lambda s: s.duration == 20.0),
        ("sample_time=0.002", lambda s: s.sample_time == 0.002),
        ("seed=7", lambda s: s.seed == 7),
        ("noise_std=0.01", lambda s: s.noise_std == (0.01, 0.01)),
        ("noise_std=0,0.1", lambda s: s.noise_std == (0.0, 0.1)),
        ("smc.gain=8.5", lambda s: s.controller("smc").gain == 8.5),
        ("smc.boundary_layer=2", lambda s: s.controller("smc").boundary_layer == 2.0),
        ("smc.switching=sgn", lambda s: s.controller("smc").switching is Switching.SIGN),
        ("afc.learning_rate_f=3", lambda s: s.controller("afc").learning_rate_f == 3.0),
        ("afc.feedback=15,50", lambda s: s.controller("afc").feedback == (15.0, 50.0)),
        ("afc.normalised=false", lambda s: not s.controller("afc").basis.normalised),
        ("plant.spring_constant=500", lambda s: s.plant.spring_constant == 500.0),
    ],
)
def test_resolve_set_applies_an_override_to_a_copy(assignment, check):
    base = paper_va()
    out = registry.resolve_set(base, assignment)
    assert check(out)
    assert base == paper_va()
    assert _differences(base, out) <= {"duration", "sample_time", "seed", "noise_std", "controllers", "plant"}


def test_resolve_set_servo_plant_field_leaves_the_nominal_model():
    s = registry.resolve_set(paper_vb(), "plant.include_payload_inertia=true")
    assert s.plant.include_payload_inertia and not s.controller("smc").nominal_plant.include_payload_inertia


def test_unknown_set_key_lists_the_valid_keys():
    with pytest.raises(ValueError, match="'smc.gian' is not known") as exc:
        registry.resolve_set(paper_va(), "smc.gian=3")
    for key in ("duration", "sample_time", "seed", "smc.gain", "smc.boundary_layer", "afc.learning_rate_f"):
        assert key in str(exc.value)
    assert set(registry.settable_keys(paper_va())) >= {"plant.spring_constant", "smc.switching"}
    assert "plant.torque_constant" in registry.settable_keys(paper_vb())


@pytest.mark.parametrize(
    "assignment, allowed",
    [
        ("duration=0", "> 0"),
        ("duration=-5", "> 0"),
        ("sample_time=0.3", "dividing duration"),
        ("seed=-1", "[0, 2**32)"),
        ("seed=1.5", "[0, 2**32)"),
        ("noise_std=1,2,3", "one per state component"),
        ("smc.gain=-1", ">= 0"),
        ("smc.gain=abc", "a finite number"),
        ("smc.boundary_layer=0", "> 0"),
        ("smc.boundary_layer=nan", "a finite number"),
        ("smc.switching=sign", "sgn or sat or tanh"),
        ("afc.feedback=-1,2", "Hurwitz"),
        ("afc.learning_rate_f=-3", ">= 0"),
        ("plant.spring_constant=0", "> 0"),
        ("plant.input_min=0.5", "input_min < input_max"),
        ("afc.normalised=maybe", "true or false"),
    ],
)
def test_bad_set_value_names_key_value_and_range(assignment, allowed):
    key, _, value = assignment.partition("=")
    with pytest.raises(ValueError) as exc:
        registry.resolve_set(paper_va(), assignment)
    msg = str(exc.value)
    assert msg.startswith(f"{key}={value!r} is not allowed; allowed: ")
    assert allowed in msg and "\n" not in msg


def test_malformed_assignment():
    with pytest.raises(ValueError, match="allowed: KEY=VALUE"):
        registry.resolve_set(paper_va(), "smc.gain")


def test_resolve_sets_applies_in_order():
    s = registry.resolve_sets(paper_va(), ["smc.gain=5", "smc.gain=6", "duration=10"])
    assert s.controller("smc").gain == 6.0 and s.duration == 10.0
