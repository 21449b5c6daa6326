"""One law, one spec, one list: every table of laws derives from ``payloadctl.laws``; names are unique."""

from __future__ import annotations

import pytest

from payloadctl import registry, scenarios
from payloadctl.arms import ARM_CONTROLLERS, ARM_SPACES
from payloadctl.controllers import PID
from payloadctl.laws import LAWS, all_laws, arm_laws, behind_actuator, check_names, law, one_joint
from payloadctl.lawspec import ArmUse, LawSpec, Range
from payloadctl.tuning import SPACES

TWO_INPUTS = {"dual"}
"""The laws of two inputs (u and the micro-actuator torque), with a default for the full joint only."""


def test_every_table_of_laws_derives_from_the_one_list():
    assert all_laws()[: len(LAWS)] == LAWS
    assert list(registry.CONTROLLERS) == [s.name for s in one_joint()]
    assert all(registry.CONTROLLERS[s.name] is s.cls for s in one_joint())
    assert SPACES == {s.name: dict(s.space) for s in all_laws() if s.space}
    assert ARM_CONTROLLERS == tuple(s.name for s in arm_laws())
    assert ARM_SPACES == {s.name: dict(s.arm.space) for s in arm_laws()}
    single_input = tuple(s for s in one_joint() if s.name not in TWO_INPUTS)
    for scen in (scenarios.paper_va(), scenarios.paper_vb()):
        assert scen.controller_names == tuple(s.name for s in single_input)
        for s in single_input:
            assert scen.controller(s.name) == s.instance(scen.plant)
    full = scenarios.paper_va_dual()
    for s in one_joint():  # a two-input law has a default for the full joint only, which every law has
        ((_, behind),) = behind_actuator(((s.name, s.instance(full.plant)),), full.actuator)
        assert full.controller(s.name) == behind  # its fields that follow the drive (MPC's rate limit) set
        assert (s.name in TWO_INPUTS) == (s.instance(scenarios.paper_va().plant) is None)


def test_pd_gravity_is_an_arm_controller_only():
    spec = law("pd_gravity")
    assert spec.default is None and spec.arm.structure == "gravity_compensation" and spec.cls is PID
    assert "pd_gravity" in ARM_CONTROLLERS and "pd_gravity" not in registry.CONTROLLERS
    with pytest.raises(ValueError, match="controller='pd_gravity' is not known; allowed: smc"):
        registry.controller_class("pd_gravity")


def test_a_name_is_one_law():
    one_joint_pd = LawSpec("pd_gravity", PID, default=lambda plant: PID())
    with pytest.raises(ValueError, match=r"law name 'pd_gravity' of mine is already taken by payloadctl\.contr"):
        check_names([*LAWS, one_joint_pd], [s.cls.__module__ for s in LAWS] + ["mine"])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(name="PD", cls=PID, default=None, arm=ArmUse(lambda *a: ())), "name='PD'"),
        (dict(name="pd", cls=PID(), default=None), "cls="),
        (dict(name="pd", cls=PID, default=None), "no default and no arm use"),
        (dict(name="pd", cls=PID, default=lambda p: None, space={"kp": (1, 2)}), "space="),
        (dict(name="pd", cls=PID, default=lambda p: None, actuated=0.5), "actuated=0.5"),
    ],
)
def test_a_spec_is_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LawSpec(**kwargs)


def test_an_arm_use_is_checked():
    with pytest.raises(ValueError, match="structure='central'"):
        ArmUse(lambda *a: (), structure="central")
    assert ArmUse(lambda *a: (), space={"bandwidth": Range(1.0, 2.0)}).structure == "decentralised"
