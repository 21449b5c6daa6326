"""Attaching rigid loads to links and detaching them: the dynamics against Pinocchio with the same inertia
appended to the joint, and detaching restoring the arm bit for bit."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pinocchio as pin  # PyPI package "pin", in the test extra
import pytest

from payloadctl import arms
from payloadctl.arms import Payload
from payloadctl.arms import regressor as reg

_INERTIA = np.array([[0.02, 0.001, -0.002], [0.001, 0.03, 0.0], [-0.002, 0.0, 0.025]])


def _pinocchio(name):
    with resources.as_file(arms.model_path(name)) as path:
        return pin.buildModelFromUrdf(str(path))


def _fields(arm):
    return [getattr(arm, f) for f in ("link_mass", "link_com", "link_inertia", "joint_xyz", "joint_axis", "damping")]


@pytest.mark.parametrize(("name", "link"), [("puma560", 2), ("puma560", "link6"), ("planar_2link", 0)])
def test_attached_load_agrees_with_pinocchio(name, link):
    arm = getattr(arms, name)()
    model = _pinocchio(name)
    load = Payload(1.3, (0.05, -0.02, 0.1), _INERTIA, link=link, name="box")
    loaded = arm.attach(load)
    i = arm.link_names.index(link) if isinstance(link, str) else link
    ref = model.copy()
    ref.appendBodyToJoint(i + 1, pin.Inertia(load.mass, load.com, load.inertia), pin.SE3.Identity())
    data = ref.createData()
    rng = np.random.default_rng(8)
    for _ in range(20):
        q, dq, tau = rng.uniform(-3, 3, arm.dof), rng.uniform(-2, 2, arm.dof), rng.uniform(-5, 5, arm.dof)
        m = pin.crba(ref, data, q)
        np.testing.assert_allclose(loaded.mass_matrix(q), np.triu(m) + np.triu(m, 1).T, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(loaded.bias(q, dq), pin.nonLinearEffects(ref, data, q, dq), rtol=1e-9, atol=1e-9)
        expected = pin.aba(ref, data, q, dq, tau - arm.damping * dq)  # Pinocchio's model has no joint friction
        np.testing.assert_allclose(loaded.forward_dynamics(q, dq, tau), expected, rtol=1e-9, atol=1e-9)


def test_load_at_the_tool_adds_the_payload_regressor_torque():
    arm = arms.puma560(tool_offset=(0.0, 0.0, 0.08))
    com = np.array([0.01, 0.02, -0.03])
    loaded = arm.attach(Payload(2.0, arm.tool_offset + com, _INERTIA))
    pi = reg.inertial_parameters(2.0, com, _INERTIA)
    rng = np.random.default_rng(9)
    for _ in range(10):
        q, dq, ddq = (rng.uniform(-3, 3, 6) for _ in range(3))
        added = loaded.inverse_dynamics(q, dq, ddq) - arm.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(added, arm.payload_regressor(q, dq, ddq) @ pi, rtol=0, atol=1e-9)


def test_detach_restores_the_arm_bit_for_bit():
    arm = arms.puma560()
    a = arm.attach(Payload(0.7, (0.1, 0.0, 0.0), link=1, name="a"))
    ab = a.attach(Payload(1.1, (0.0, 0.02, 0.05), _INERTIA, name="b"))
    abc = ab.attach(Payload(0.3, (0.01, 0.01, 0.0), link=-1, name="c"))
    assert [p.name for p, _ in abc.attached] == ["a", "b", "c"]
    assert not np.array_equal(abc.link_inertia, arm.link_inertia)
    bare = abc.detach("a").detach().detach()
    assert bare.attached == ()
    for x, y in zip(_fields(bare), _fields(arm), strict=True):
        assert np.array_equal(x, y)
    assert np.array_equal(bare.parameters(), arm.parameters())
    # one of several: as if the others had been attached alone, in their order
    ac = abc.detach("b")
    expected = a.attach(Payload(0.3, (0.01, 0.01, 0.0), link=-1, name="c"))
    for x, y in zip(_fields(ac), _fields(expected), strict=True):
        assert np.array_equal(x, y)
    assert np.array_equal(arm.link_mass, arms.puma560().link_mass)  # the original arm is unchanged


def test_bad_loads_name_the_parameter():
    arm = arms.planar_2link()
    with pytest.raises(ValueError, match=r"payload 'x': mass=-1.0 is not allowed; allowed: a number > 0 kg"):
        Payload(-1.0, name="x")
    with pytest.raises(ValueError, match=r"payload 'payload': com=.* allowed: 3 finite numbers, m"):
        Payload(1.0, (0.0, 0.0))
    with pytest.raises(ValueError, match="has eigenvalue"):
        Payload(1.0, inertia=-np.eye(3))
    with pytest.raises(ValueError, match=r"link='hand' is not a link of the arm; allowed: one of \['link1', 'link2'\]"):
        arm.attach(Payload(1.0, link="hand"))
    with pytest.raises(ValueError, match=r"link=2 is not allowed; allowed: an index in \[-2, 1\] or a link name"):
        arm.attach(Payload(1.0, link=2))
    with pytest.raises(ValueError, match="carries no attached payload"):
        arm.detach()
    one = arm.attach(Payload(1.0))
    with pytest.raises(ValueError, match=r"name='other' is not an attached payload; allowed: one of \['payload'\]"):
        one.detach("other")
    with pytest.raises(ValueError, match="is already attached"):
        one.attach(Payload(2.0))
