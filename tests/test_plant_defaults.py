"""Every law's default for a plant of one's own comes from that plant; contradictions are refused with the reason."""

from __future__ import annotations

import math
import warnings

import numba
import pytest

import payloadctl as pc
from payloadctl.laws import controllers_for, defaults, refused
from payloadctl.lawspec import plant_point


@numba.njit
def joint_f(x, m):
    return (-0.4 * x[1] - m * 9.81 * 0.3 * math.sin(x[0])) / (0.05 + m * 0.09)


@numba.njit
def joint_g(x, m):
    return 3.125 / (0.05 + m * 0.09)


@numba.njit
def flipping_g(x, m):
    return math.cos(x[0])


@numba.njit
def no_authority(x, m):
    return 0.0 * x[0]


def _joint(**kw):
    base = dict(order=2, f_function=joint_f, g_function=joint_g, input_min=-4.0, input_max=4.0,
                lower=(-math.pi, -50.0), upper=(math.pi, 50.0), default_payload=0.0,
                payload_range=(0.0, 1.5))  # fmt: skip
    return pc.InputAffinePlant(**{**base, **kw})


def test_defaults_come_from_the_plant():
    joint = _joint()
    point = plant_point(joint)
    assert point.g0 == pytest.approx(62.5) and point.gain_sign == 1 and point.angle_range == (-math.pi, math.pi)
    got = dict(controllers_for(joint))
    # every law has a default for this plant but the learned policy, which is trained for its scenario's plant,
    # and the two-input law, which needs the full joint's second input
    assert set(got) == {s.name for s in pc.laws.one_joint()} - {"policy", "dual"}
    assert refused(joint) == {
        "policy": "law 'policy' has no default for InputAffinePlant",
        "dual": "law 'dual' has no default for InputAffinePlant",
    }
    afc, smc = got["afc"], got["smc"]
    assert afc.gain_sign == 1 and afc.initial_g_weights == pytest.approx(62.5)
    assert afc.basis.centres[0][0] == -math.pi and afc.basis.centres[0][-1] == math.pi
    assert smc.nominal_plant is joint and smc.nominal_payload == 0.0 and smc.nominal_gain == pytest.approx(62.5)
    assert smc.gain == 2.0  # a quarter of the 8 A span
    assert got["payload_est"].min_payload == 0.0 and got["payload_est"].max_payload == 1.5
    assert got["ct_nominal"].model is joint and got["ct_nominal"].nominal_payload == 0.0


def test_contradictions_are_refused_with_the_reason():
    unbounded = _joint(lower=None, upper=None, payload_range=None)
    reasons = refused(unbounded)
    assert set(reasons) == {"afc", "robust_afc", "payload_est", "policy", "dual"}
    assert "fuzzy basis spans the plant's stated x1 range" in reasons["afc"]
    assert "payload_range=(low, high) kg" in reasons["payload_est"]
    with pytest.raises(ValueError, match=r"has not the sign of g0 .* keeps one sign over its stated x1 range"):
        plant_point(_joint(g_function=flipping_g))
    with pytest.raises(ValueError, match=r"nominal_state=\(0.5, 0.0\) at payload 0.0 kg gives .* g = 0.0; allowed"):
        plant_point(_joint(g_function=no_authority, nominal_state=(0.5, 0.0)))
    assert all(isinstance(c, str) for c in defaults(_joint(g_function=flipping_g)).values())


def test_the_paper_plants_keep_their_defaults():
    arm = dict(controllers_for(pc.DelftArm()))
    assert arm["afc"] == pc.AdaptiveFuzzy() and arm["smc"].nominal_gain == -226.59
    for plant in (pc.DelftArm(), pc.DCServo()):  # the two-input law only: the full joint has every law
        assert refused(plant) == {"dual": f"law 'dual' has no default for {type(plant).__name__}"}
    assert refused(pc.DelftArmFull()) == {}


def test_the_design_rule_takes_the_plants_ranges_in_its_units():
    with pytest.raises(ValueError, match="payload_range=None is not allowed for InputAffinePlant"):
        pc.design_sliding_mode(_joint())
    d = pc.design_sliding_mode(_joint(), payload_range=(0.0, 1.5), angle_range=(-math.pi / 2, math.pi / 2))
    assert d.f0 == 0.0 and d.input_limit == 4.0
    expected = (d.beta * d.F + (d.beta - 1) * abs(d.f0)) / abs(d.g0)
    assert d.consistent_gain_bound() == pytest.approx(expected) and d.consistent_gain_bound() < 4.0
    assert d.gain_bound(0.0) > 4.0 * d.consistent_gain_bound()  # the printed (25) mixes units
    with pytest.warns(UserWarning, match=r"gain bound 3.45\d* \(input units, eta = 0\) exceeds the input limit 1"):
        pc.design_sliding_mode(_joint(input_min=-1.0, input_max=1.0), payload_range=(0.0, 1.5),
                               angle_range=(-math.pi / 2, math.pi / 2))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        arm = pc.design_sliding_mode(pc.DelftArm(), decimals=2)  # at its edge, documented, not warned about
    assert arm.exceeds_input_limit and arm.consistent_gain_bound() == pytest.approx(0.206, abs=1e-3)
