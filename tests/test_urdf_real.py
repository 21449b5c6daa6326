"""Arms from standard robot descriptions (the ``example-robot-data`` package, skipped without it) against
Pinocchio (mass matrix, bias, forward dynamics, the full regressor): the chain up to a tool link, the joints
beyond it (a gripper's fingers) locked as Pinocchio's ``buildReducedModel`` locks them, and ``effort="0"`` or a
missing limit read as no torque limit."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio as pin  # PyPI package "pin", in the test extra
import pytest

from payloadctl.arms import SerialArm


def _robots() -> Path:
    """The folder of example-robot-data's descriptions (its Python module where installed, else its data)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    for rel in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(str(dist.locate_file(rel)))
        if path.is_dir():
            return path
    pytest.skip("example-robot-data's robots folder was not found")


# file, tool link, locked joints (rad or m), lock every joint beyond the tool link
ARMS = [
    ("ur_description/urdf/ur5_robot.urdf", "tool0", {}, False),
    ("ur_description/urdf/ur10_robot.urdf", "tool0", {}, False),
    ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", {}, False),
    ("xarm_description/urdf/xarm7.urdf", "link7", {}, False),
    (
        "panda_description/urdf/panda.urdf",
        "panda_hand",
        {"panda_finger_joint1": 0.03, "panda_finger_joint2": 0.01},
        True,
    ),
    ("z1_description/urdf/z1.urdf", "link06", {"jointGripper": -0.8}, True),
    ("talos_data/robots/talos_left_arm.urdf", "arm_left_7_link", {}, True),
    ("baxter_description/urdf/baxter.urdf", "left_gripper", {"head_pan": 0.4, "right_s0": -0.3}, True),
]


def _pinocchio_q(model, values: dict[str, float]) -> np.ndarray:
    """A configuration of ``model`` with the named joints at ``values`` (continuous joints as cos, sin)."""
    q = pin.neutral(model)
    for j in range(1, model.njoints):
        x = values.get(model.names[j], 0.0)
        i, nq = model.idx_qs[j], model.nqs[j]
        q[i : i + nq] = [np.cos(x), np.sin(x)] if nq == 2 else [x]
    return q


@pytest.mark.parametrize(("file", "tool", "lock", "beyond"), ARMS, ids=[a[0].split("/")[-1] for a in ARMS])
def test_arm_agrees_with_pinocchio(file, tool, lock, beyond):
    path = _robots() / file
    arm = SerialArm.from_urdf(path, tool_offset=(0.0, 0.0, 0.05), tool_link=tool, lock=lock, lock_beyond_tool=beyond)
    full = pin.buildModelFromUrdf(str(path))
    locked = [j for j in range(1, full.njoints) if full.names[j] not in arm.joint_names]
    model = pin.buildReducedModel(full, locked, _pinocchio_q(full, lock)) if locked else full
    assert tuple(model.names[1:]) == arm.joint_names
    data = model.createData()
    frame = model.getFrameId(tool, pin.FrameType.BODY)
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, dq, tau = rng.uniform(-2, 2, arm.dof), rng.uniform(-2, 2, arm.dof), rng.uniform(-5, 5, arm.dof)
        qp = _pinocchio_q(model, dict(zip(arm.joint_names, q, strict=True)))
        m = pin.crba(model, data, qp)
        np.testing.assert_allclose(arm.mass_matrix(q), np.triu(m) + np.triu(m, 1).T, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(arm.bias(q, dq), pin.nonLinearEffects(model, data, qp, dq), rtol=1e-9, atol=1e-9)
        ddq = pin.aba(model, data, qp, dq, tau - arm.damping * dq)
        np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau), ddq, rtol=1e-9, atol=1e-8)
        ddq = rng.uniform(-5, 5, arm.dof)
        y = pin.computeJointTorqueRegressor(model, data, qp, dq, ddq)
        np.testing.assert_allclose(arm.regressor(q, dq, ddq), y, rtol=1e-9, atol=1e-9)
        pin.framesForwardKinematics(model, data, qp)
        np.testing.assert_allclose(arm.tool_position(q), data.oMf[frame].act(np.array([0.0, 0.0, 0.05])), atol=1e-12)


def test_panda_fingers_are_refused_unless_locked():
    path = _robots() / "panda_description/urdf/panda.urdf"
    with pytest.raises(ValueError, match=r"joint 'panda_finger_joint\d': type='prismatic' is not allowed in the chain"):
        SerialArm.from_urdf(path, tool_link="panda_hand")
    arm = SerialArm.from_urdf(path, tool_link="panda_hand", lock_beyond_tool=True)  # fingers at 0 (closed)
    assert arm.dof == 7 and arm.joint_names[-1] == "panda_joint7"
    assert arm.torque_limit.tolist() == [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
    with pytest.raises(ValueError, match=r"lock\['panda_finger_joint1'\]=0.5 is not allowed; allowed: a number in"):
        SerialArm.from_urdf(path, tool_link="panda_hand", lock={"panda_finger_joint1": 0.5}, lock_beyond_tool=True)
    with pytest.raises(ValueError, match=r"lock names joint 'nope', which is not in the URDF"):
        SerialArm.from_urdf(path, tool_link="panda_hand", lock={"nope": 0.0})
    with pytest.raises(ValueError, match=r"lock names joint 'panda_joint8', which is fixed"):
        SerialArm.from_urdf(path, tool_link="panda_hand", lock={"panda_joint8": 0.0})
    with pytest.raises(ValueError, match=r"lock_beyond_tool=True is not allowed without tool_link"):
        SerialArm.from_urdf(path, lock_beyond_tool=True)


def test_zero_effort_means_no_torque_limit():
    path = _robots() / "double_pendulum_description/urdf/double_pendulum.urdf"
    arm = SerialArm.from_urdf(path)
    assert arm.dof == 2 and np.all(np.isinf(arm.torque_limit))
    model = pin.buildModelFromUrdf(str(path))
    assert np.all(model.effortLimit == 0.0)  # the description says 0


def test_missing_limit_means_no_limit(tmp_path):
    text = (
        '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<link name="c"><inertial><origin xyz="0.1 0 0"/><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0.3 0 0"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1"/></joint></robot>'
    )
    path = tmp_path / "r.urdf"
    path.write_text(text)
    arm = SerialArm.from_urdf(path)
    assert np.all(np.isinf(arm.torque_limit))
    assert arm.position_lower.tolist() == [-np.inf, -1.0] and arm.position_upper.tolist() == [np.inf, 1.0]
