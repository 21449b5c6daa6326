"""The URDF reader: fixed joints folded in, arbitrary axes and inertial frames (checked by Pinocchio reading the
same file), tool links, and one-line errors naming the element."""

from __future__ import annotations

import numpy as np
import pinocchio as pin  # PyPI package "pin", in the test extra
import pytest

from payloadctl import arms
from payloadctl.arms import SerialArm


def _inertial(mass, xyz, rpy, diag, off=(0.0, 0.0, 0.0)):
    ixx, iyy, izz = diag
    ixy, ixz, iyz = off
    return (
        f'<inertial><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
        f'<mass value="{mass}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>'
        "</inertial>"
    )


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), extra=""):
    limit = '<limit lower="-3" upper="3" effort="50" velocity="5"/>' if kind == "revolute" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="{rpy[0]} {rpy[1]} {rpy[2]}"/>'
        f'<axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>{limit}{extra}</joint>'
    )


def _random_chain(rng, joints=4):
    """A chain with skew axes, rotated inertial frames, a fixed link between two moving ones and a fixed tool."""
    links = ['<link name="base"/>', '<link name="tool"/>']
    body, parent = [], "base"
    for i in range(joints):
        diag = rng.uniform(0.01, 0.1, 3)
        diag[2] = min(diag[2], diag[0] + diag[1])  # a physical inertia (triangle inequality)
        links.append(
            f'<link name="l{i}">{_inertial(rng.uniform(0.5, 3), rng.normal(0, 0.1, 3), rng.uniform(-1, 1, 3), diag)}'
            "</link>"
        )
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        body.append(_joint(f"j{i}", "revolute", parent, f"l{i}", rng.normal(0, 0.2, 3), rng.uniform(-2, 2, 3), axis))
        parent = f"l{i}"
        if i == 1:  # a fixed bracket with mass of its own between joints 1 and 2
            links.append(f'<link name="bracket">{_inertial(0.7, (0.05, 0, 0), (0.3, 0, 0), (0.01, 0.02, 0.02))}</link>')
            body.append(_joint("bracket_joint", "fixed", parent, "bracket", (0.1, 0.0, 0.05), (0.0, 0.4, 0.2)))
            parent = "bracket"
    body.append(_joint("tool_joint", "fixed", parent, "tool", (0.0, 0.02, 0.12), (0.5, -0.3, 1.0)))
    return '<robot name="random">' + "".join(links) + "".join(body) + "</robot>"


def _write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_random_chain_with_fixed_joints_agrees_with_pinocchio(tmp_path):
    rng = np.random.default_rng(21)
    for k in range(3):
        path = _write(tmp_path, _random_chain(rng), f"chain{k}.urdf")
        offset = rng.normal(0, 0.05, 3)
        arm = SerialArm.from_urdf(path, tool_offset=offset, tool_link="tool")
        assert arm.dof == 4 and arm.joint_names == ("j0", "j1", "j2", "j3")
        model = pin.buildModelFromUrdf(str(path))
        frame = model.getFrameId("tool")
        for _ in range(20):
            q, dq, tau, m = rng.uniform(-3, 3, 4), rng.uniform(-2, 2, 4), rng.uniform(-5, 5, 4), rng.uniform(0, 3)
            mm = model.copy()
            mm.inertias[4] = mm.inertias[4] + pin.Inertia(m, arm.tool_offset, np.zeros((3, 3)))
            data = mm.createData()
            Mp = pin.crba(mm, data, q)
            Mp = np.triu(Mp) + np.triu(Mp, 1).T
            np.testing.assert_allclose(arm.mass_matrix(q, m), Mp, rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(arm.bias(q, dq, m), pin.nonLinearEffects(mm, data, q, dq), rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau, m), pin.aba(mm, data, q, dq, tau), rtol=1e-9)
            pin.framesForwardKinematics(mm, data, q)
            tool = data.oMf[frame].act(np.asarray(offset))  # the offset is given in the tool link's frame
            np.testing.assert_allclose(arm.tool_position(q), tool, rtol=0, atol=1e-12)


def test_limits_damping_and_continuous_joints_are_read(tmp_path):
    text = (
        '<robot name="r"><link name="a"/><link name="b">'
        + _inertial(1.0, (0.1, 0, 0), (0, 0, 0), (0.01, 0.01, 0.01))
        + '</link><link name="c">'
        + _inertial(0.5, (0.1, 0, 0), (0, 0, 0), (0.01, 0.01, 0.01))
        + "</link>"
        + _joint("j1", "revolute", "a", "b", extra='<dynamics damping="0.2" friction="1.0"/>')
        + _joint("j2", "continuous", "b", "c", (0.3, 0, 0), axis=(1, 0, 0))
        + "</robot>"
    )
    arm = SerialArm.from_urdf(_write(tmp_path, text))
    assert arm.position_lower.tolist() == [-3.0, -np.inf] and arm.position_upper.tolist() == [3.0, np.inf]
    assert arm.torque_limit.tolist() == [50.0, np.inf] and arm.damping.tolist() == [0.2, 0.0]
    assert arm.name == "r" and arm.link_names == ("b", "c")
    np.testing.assert_allclose(arm.friction_torque([2.0, 1.0]), [0.4, 0.0])


def test_shipped_models_are_read():
    puma = arms.puma560()
    assert puma.dof == 6 and puma.torque_limit.tolist() == [97.6, 186.4, 89.4, 24.2, 20.1, 21.3]
    np.testing.assert_allclose(puma.tool_offset, [0.0, 0.0, 0.05])
    np.testing.assert_allclose(puma.link_mass, [0.0, 17.4, 4.8, 0.82, 0.34, 0.09])
    assert sorted(arms.ARM_MODELS) == ["planar-2link", "puma560"]
    np.testing.assert_allclose(arms.ARM_MODELS["puma560"](tool_offset=(0.0, 0.0, 0.1)).tool_offset, [0, 0, 0.15])


_LINK = '<link name="{}">' + _inertial(1.0, (0.1, 0, 0), (0, 0, 0), (0.01, 0.01, 0.01)) + "</link>"


def _two(joint2="", link2=None, extra_links=""):
    """A two-joint chain; parts of it replaced to break it."""
    l2 = link2 if link2 is not None else _LINK.format("c")
    j2 = joint2 or _joint("j2", "revolute", "b", "c", (0.3, 0, 0))
    return (
        '<robot name="r"><link name="a"/>'
        + _LINK.format("b")
        + l2
        + extra_links
        + _joint("j1", "revolute", "a", "b")
        + j2
        + "</robot>"
    )


@pytest.mark.parametrize(
    "text, kwargs, match",
    [
        (_two(_joint("slider", "prismatic", "b", "c")), {}, r"joint 'slider': type='prismatic' is not allowed"),
        (_two(_joint("j2", "floating", "b", "c")), {}, r"joint 'j2': type='floating'"),
        (_two(_joint("j2", "revolute", "b", "nowhere")), {}, r"joint 'j2': child link='nowhere' is not defined"),
        (_two(_joint("j2", "revolute", "gone", "c")), {}, r"joint 'j2': parent link='gone' is not defined; allowed"),
        (_two(_joint("j2", "revolute", "b", "c").replace(' type="revolute"', "")), {}, r"joint 'j2': type=None"),
        (
            _two(extra_links=_LINK.format("d")).replace("</robot>", _joint("j3", "revolute", "d", "c") + "</robot>"),
            {},
            r"joint 'j\d': link 'c' is already the child of joint 'j\d'",
        ),
        (_two(extra_links=_LINK.format("loose")), {}, r"link 'loose' is not attached to the chain by any joint"),
        (
            _two(link2='<link name="c">' + _inertial(-1.0, (0, 0, 0), (0, 0, 0), (0.01, 0.01, 0.01)) + "</link>"),
            {},
            r"link 'c': mass=-1.0 is not allowed; allowed: a finite number >= 0 kg",
        ),
        (
            _two(link2='<link name="c">' + _inertial(1.0, (0, 0, 0), (0, 0, 0), (0.01, 0.01, -0.01)) + "</link>"),
            {},
            r"link 'c': inertia=.* has eigenvalue -0.01 kg m\^2; allowed: a positive definite matrix",
        ),
        (
            _two(
                link2='<link name="c">'
                + _inertial(1.0, (0, 0, 0), (0, 0, 0), (0.01, 0.01, 0.01), (0.1, 0, 0))
                + "</link>"
            ),
            {},
            r"link 'c': inertia=.* allowed: a positive definite matrix",
        ),
        (
            _two(link2='<link name="c"><inertial><mass value="1.0"/></inertial></link>'),
            {},
            r"link 'c': <inertial> has no <inertia>",
        ),
        (
            _two(link2=_LINK.format("c").replace("value", "v")),
            {},
            r"link 'c': attribute 'value' is missing",
        ),
        (_two(), {"tool_link": "flange"}, r"tool_link='flange' is not a link of the URDF; allowed: one of"),
        (_two(), {"tool_link": "b"}, r"tool_link='b' does not ride on the last moving link; allowed: 'c'"),
        (
            _two(extra_links=_LINK.format("d")).replace(
                "</robot>", _joint("j3", "revolute", "b", "d", (0, 0.2, 0)) + "</robot>"
            ),
            {},
            r"joint 'j\d': it branches the chain at link 'b'; allowed: a serial chain",
        ),
        (_two(_joint("j2", "revolute", "b", "c").replace('effort="50"', 'effort="-1"')), {}, r"'j2': effort=-1.0"),
        (_two(_joint("j2", "revolute", "b", "c", axis=(0, 0, 0))), {}, r"joint 'j2': axis=\[0.0, 0.0, 0.0\]"),
        (_two().replace('xyz="0.3 0 0"', 'xyz="0.3 0"'), {}, r"joint 'j2': xyz='0.3 0' is not allowed"),
        ("<robot><link name='a'/></robot>", {}, r"has no revolute or continuous joint"),
        ("<robot><link/></robot>", {}, r"a <link> has no name"),
        ("<model><link name='a'/></model>", {}, r"has root <model>; allowed: a URDF file with root <robot>"),
        ("<robot><link name='a'></robot>", {}, r"is not well-formed XML"),
    ],
)
def test_bad_urdf_is_a_one_line_error_naming_the_element(tmp_path, text, kwargs, match):
    with pytest.raises(ValueError, match=match) as info:
        SerialArm.from_urdf(_write(tmp_path, text), **kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(link_mass=[1.0, -2.0]), r"link 'link2': mass=-2.0 is not allowed"),
        (dict(damping=[0.0, -0.1]), r"joint 'joint2': damping=-0.1 is not allowed"),
        (dict(torque_limit=[0.0, 1.0]), r"joint 'joint1': torque_limit=0.0 is not allowed"),
        (dict(position_lower=[1.0, 0.0], position_upper=[0.0, 1.0]), r"joint 'joint1': position limits"),
        (dict(joint_axis=[[0, 0, 2.0], [0, 0, 1.0]]), r"joint 'joint1': axis=\[0.0, 0.0, 2.0\] is not allowed"),
        (dict(gravity=[0.0, np.nan, 0.0]), r"gravity\[1\]=nan is not allowed"),
        (dict(link_com=np.zeros((3, 3))), r"link_com has shape \(3, 3\); allowed: shape \(2, 3\)"),
    ],
)
def test_bad_parameters_raise_naming_the_field(change, match):
    base = dict(
        joint_xyz=np.zeros((2, 3)),
        joint_rpy=np.zeros((2, 3)),
        joint_axis=[[0, 0, 1.0], [0, 0, 1.0]],
        link_mass=[1.0, 1.0],
        link_com=np.zeros((2, 3)),
        link_inertia=np.array([np.eye(3) * 0.01] * 2),
    )
    SerialArm(**base)  # the base arm is valid
    with pytest.raises(ValueError, match=match):
        SerialArm(**{**base, **change})


def test_coincident_antiparallel_and_parallel_axes_agree_with_pinocchio(tmp_path):
    """The kernels' Denavit-Hartenberg frames in the degenerate cases: a joint on the same axis line as the one
    before (no unique common normal), one with the opposite axis, one parallel and offset."""
    link = '<link name="{}">' + _inertial(1.2, (0.05, 0.02, 0.1), (0.2, 0.1, 0), (0.02, 0.03, 0.04)) + "</link>"
    text = (
        '<robot name="degenerate"><link name="base"/>'
        + "".join(link.format(f"l{i}") for i in range(4))
        + _joint("j0", "revolute", "base", "l0", (0.1, 0.2, 0.3), (0.3, 0.0, 0.0), (0, 0, 1))
        + _joint("j1", "revolute", "l0", "l1", (0, 0, 0.2), (0, 0, 0.7), (0, 0, 1))  # the same axis line
        + _joint("j2", "revolute", "l1", "l2", (0, 0, 0.1), (0, 0, 0), (0, 0, -1))  # the same line, reversed
        + _joint("j3", "revolute", "l2", "l3", (0.3, 0.1, 0), (0, 0, 0), (0, 0, 1))  # parallel, offset
        + "</robot>"
    )
    path = _write(tmp_path, text)
    arm = SerialArm.from_urdf(path, tool_offset=(0.1, 0.0, 0.05))
    model = pin.buildModelFromUrdf(str(path))
    model.inertias[4] = model.inertias[4] + pin.Inertia(1.5, arm.tool_offset, np.zeros((3, 3)))
    data = model.createData()
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, dq, tau = rng.uniform(-3, 3, 4), rng.uniform(-2, 2, 4), rng.uniform(-5, 5, 4)
        Mp = pin.crba(model, data, q)
        np.testing.assert_allclose(arm.mass_matrix(q, 1.5), np.triu(Mp) + np.triu(Mp, 1).T, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(
            arm.bias(q, dq, 1.5), pin.nonLinearEffects(model, data, q, dq), rtol=1e-9, atol=1e-12
        )
        np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau, 1.5), pin.aba(model, data, q, dq, tau), rtol=1e-9)
