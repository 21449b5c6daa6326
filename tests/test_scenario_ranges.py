"""Monte Carlo ranges belong to the scenario: the shipped ones keep theirs, a scenario without them is refused."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from payloadctl import registry
from payloadctl.montecarlo import RandomSpec, variations
from payloadctl.scenarios import MonteCarloRanges, paper_va, paper_vb

# what ``RandomSpec.for_scenario`` gave before the ranges were the scenario's (the arm's and the servo's branches)
ARM_BEFORE = RandomSpec(parameter_spread=0.2)
SERVO_BEFORE = RandomSpec(
    payload_low=0.01, payload_high=0.06, setpoint_low=math.pi / 4, setpoint_high=3 * math.pi / 4,
    setpoint_interval=20.0, parameter_spread=0.2, perturbed_parameters=("torque_constant", "inertia"),
)  # fmt: skip


@pytest.mark.parametrize("name", list(registry.SCENARIOS))
def test_shipped_scenarios_keep_their_distributions(name):
    scenario = registry.scenario(name)
    before = SERVO_BEFORE if name.startswith("paper_vb") else ARM_BEFORE
    assert RandomSpec.for_scenario(scenario) == before
    assert RandomSpec.for_scenario(scenario, 0.0, 1e-3) == replace(before, parameter_spread=0.0, noise_std=1e-3)


def test_the_default_spec_of_variations_is_the_scenarios_own():
    va = replace(paper_va(), duration=30.0)
    assert variations(va, 3, 7) == variations(va, 3, 7, RandomSpec())  # the arm's: what the old default gave
    vb = replace(paper_vb(), duration=30.0)
    for run in variations(vb, 5, 7):
        assert all(0.01 <= m <= 0.06 for m in run["payload"].values)


def test_a_scenario_without_ranges_is_refused_saying_what_to_declare():
    bare = replace(paper_vb(), name="mine", ranges=None)
    with pytest.raises(ValueError, match=r"scenario 'mine' declares no Monte Carlo ranges; allowed: a scenario with "
                                         r"ranges=MonteCarloRanges\(payload=\(low, high\) kg"):  # fmt: skip
        RandomSpec.for_scenario(bare)
    with pytest.raises(ValueError, match="declares no Monte Carlo ranges"):
        variations(bare, 2, 0)


def test_declared_ranges_are_drawn_and_checked():
    own = MonteCarloRanges(payload=(0.0, 0.02), setpoint=(0.1, 0.2), setpoint_interval=10.0)
    vb = replace(paper_vb(), duration=30.0, ranges=own)
    spec = RandomSpec.for_scenario(vb)
    assert spec.parameter_spread == 0.0 and spec.perturbed_parameters == ()  # nothing declared to perturb
    for run in variations(vb, 8, 3, spec):
        assert all(0.0 <= m <= 0.02 for m in run["payload"].values)
        assert all(0.1 <= r <= 0.2 for r in run["setpoint"].values)
    swapped = replace(paper_vb(), ranges=replace(own, perturbed_parameters=("spring_constant",)))
    with pytest.raises(ValueError, match=r"ranges.perturbed_parameters contains 'spring_constant', not a number "
                                         r"field of DCServo; allowed: .*torque_constant"):  # fmt: skip
        RandomSpec.for_scenario(swapped, parameter_spread=0.2)
    assert RandomSpec.for_scenario(swapped, parameter_spread=0.0).parameter_spread == 0.0  # nothing perturbed
    with pytest.raises(ValueError, match=r"payload=\(-1.0, 1.0\) is not allowed; allowed: masses >= 0 kg"):
        MonteCarloRanges(payload=(-1.0, 1.0), setpoint=(0.0, 1.0))


def test_the_paper_names_are_the_registered_ones():
    from payloadctl.scenarios import PAPER_NAMES

    assert PAPER_NAMES == set(registry.SCENARIOS)
