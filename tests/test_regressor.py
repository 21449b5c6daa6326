"""The regressors: the full one against Pinocchio's ``computeJointTorqueRegressor``, the payload one against the
inverse dynamics with and without the load (the package's own and Pinocchio's with the load appended), the lanes
against one state at a time."""

from __future__ import annotations

from importlib import resources

import numpy as np
import pinocchio as pin  # PyPI package "pin", in the test extra
import pytest

from payloadctl import arms
from payloadctl.arms import regressor as reg

SHIPPED = [("planar_2link", arms.planar_2link), ("puma560", arms.puma560)]


def _pinocchio(name):
    with resources.as_file(arms.model_path(name)) as path:
        return pin.buildModelFromUrdf(str(path))


def _state(rng, n):
    return rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-8, 8, n)


@pytest.mark.parametrize(("name", "factory"), SHIPPED)
def test_full_regressor_agrees_with_pinocchio(name, factory):
    arm, model = factory(), _pinocchio(name)
    data = model.createData()
    rng = np.random.default_rng(3)
    pi = reg.arm_parameters(arm)
    for _ in range(30):
        q, dq, ddq = _state(rng, arm.dof)
        y = arm.regressor(q, dq, ddq)
        expected = pin.computeJointTorqueRegressor(model, data, q, dq, ddq)
        assert y.shape == (arm.dof, 10 * arm.dof)
        np.testing.assert_allclose(y, expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(y @ pi, arm.inverse_dynamics(q, dq, ddq), rtol=0, atol=1e-9)


@pytest.mark.parametrize(("name", "factory"), SHIPPED)
def test_payload_regressor_is_the_torque_the_load_adds(name, factory):
    """A full rigid load (mass, offset centre, inertia) at the tool frame: Y pi equals Pinocchio's inverse
    dynamics with the load appended to the last joint minus without; a point mass: the package's own."""
    arm, model = factory(tool_offset=(0.02, -0.01, 0.04)), _pinocchio(name)
    n = arm.dof
    mass, com, inertia = (
        1.7,
        np.array([0.03, -0.02, 0.05]),
        np.array([[0.02, 0.001, -0.002], [0.001, 0.03, 0.0], [-0.002, 0.0, 0.025]]),
    )
    pi = reg.inertial_parameters(mass, com, inertia)
    loaded = model.copy()
    loaded.inertias[n] = loaded.inertias[n] + pin.Inertia(mass, arm.tool_offset + com, inertia)
    data, data_loaded = model.createData(), loaded.createData()
    rng = np.random.default_rng(4)
    for _ in range(30):
        q, dq, ddq = _state(rng, n)
        y = arm.payload_regressor(q, dq, ddq)
        added = pin.rnea(loaded, data_loaded, q, dq, ddq) - pin.rnea(model, data, q, dq, ddq)
        np.testing.assert_allclose(y @ pi, added, rtol=0, atol=1e-9)
        point = arm.inverse_dynamics(q, dq, ddq, 2.5) - arm.inverse_dynamics(q, dq, ddq, 0.0)
        np.testing.assert_allclose(y @ reg.inertial_parameters(2.5), point, rtol=0, atol=1e-9)


def test_payload_regressor_is_the_last_block_moved_to_the_tool():
    """The payload's columns are the last link's, for the parameters moved from the link origin to the tool."""
    arm = arms.puma560(tool_offset=(0.0, 0.01, 0.1))
    rng = np.random.default_rng(5)
    q, dq, ddq = _state(rng, 6)
    pi = reg.inertial_parameters(0.8, (0.01, 0.02, -0.01), np.diag([0.01, 0.02, 0.03]))
    m, c, i = reg.inertial_from_parameters(pi)
    at_link = reg.inertial_parameters(m, c + arm.tool_offset, i)
    np.testing.assert_allclose(
        arm.payload_regressor(q, dq, ddq) @ pi, arm.regressor(q, dq, ddq)[:, 50:] @ at_link, atol=1e-10
    )


@pytest.mark.parametrize("full", [False, True])
def test_lanes_equal_one_state_at_a_time(full):
    arm = arms.puma560()
    rng = np.random.default_rng(6)
    qs, dqs, ddqs = (rng.uniform(-3, 3, (7, 6)) for _ in range(3))
    f = arm.regressor if full else arm.payload_regressor
    batch = f(qs, dqs, ddqs)
    assert batch.shape == (7, 6, 60 if full else 10)
    for t in range(7):
        assert np.array_equal(batch[t], f(qs[t], dqs[t], ddqs[t]))


def test_parameters_round_trip_and_bad_input():
    pi = reg.inertial_parameters(1.2, (0.1, -0.2, 0.3), np.diag([0.01, 0.02, 0.03]))
    m, c, i = reg.inertial_from_parameters(pi)
    assert m == 1.2
    np.testing.assert_allclose(c, [0.1, -0.2, 0.3], atol=1e-15)
    np.testing.assert_allclose(i, np.diag([0.01, 0.02, 0.03]), atol=1e-15)
    np.testing.assert_allclose(pin.Inertia.FromDynamicParameters(pi).toDynamicParameters(), pi, atol=1e-15)
    with pytest.raises(ValueError, match=r"pi\[0\]=0.0 \(mass\) is not allowed; allowed: a mass > 0 kg"):
        reg.inertial_from_parameters(np.zeros(10))
    with pytest.raises(ValueError, match=r"dq has shape \(3,\); allowed: .*shape \(2,\) or \(T, 2\)"):
        arms.planar_2link().payload_regressor([0, 0], [0, 0, 0], [0, 0])
    with pytest.raises(ValueError, match="allowed: the same count"):
        arms.planar_2link().payload_regressor(np.zeros((3, 2)), np.zeros((2, 2)), np.zeros((3, 2)))


def test_kernels_run_inside_compiled_code_on_a_range_of_lanes():
    """As an arm law would call them: from a compiled function, lanes lo..hi of L, the other lanes untouched."""
    from payloadctl._jit import jit
    from payloadctl.arms._regressor import arm_payload_regressor_lanes, arm_regressor_lanes, regressor_scratch_size

    @jit
    def both(params, targets, x, ddq, out_p, out_f, scratch, lo, hi, lanes, n):
        arm_payload_regressor_lanes(params, targets, x, ddq, out_p, scratch, lo, hi, lanes, n)
        arm_regressor_lanes(params, targets, x, ddq, out_f, scratch, lo, hi, lanes, n)

    arm, lanes = arms.puma560(), 5
    rng = np.random.default_rng(7)
    qs, dqs, ddqs = (rng.uniform(-3, 3, (lanes, 6)) for _ in range(3))
    x = np.concatenate([qs.T, dqs.T]).reshape(-1)
    out_p, out_f = np.full(60 * lanes, -1.0), np.full(360 * lanes, -1.0)
    scratch = np.empty(regressor_scratch_size(6) * lanes)
    params, targets = reg.packed(arm)
    both(params, targets, x, ddqs.T.reshape(-1), out_p, out_f, scratch, 1, 4, lanes, 6)
    yp, yf = out_p.reshape(6, 10, lanes), out_f.reshape(6, 60, lanes)
    for l in range(lanes):
        if 1 <= l < 4:
            assert np.array_equal(yp[:, :, l], arm.payload_regressor(qs[l], dqs[l], ddqs[l]))
            assert np.array_equal(yf[:, :, l], arm.regressor(qs[l], dqs[l], ddqs[l]))
        else:
            assert np.all(yp[:, :, l] == -1.0) and np.all(yf[:, :, l] == -1.0)


def test_moved_parameters_agree_with_pinocchio_and_invert():
    rng = np.random.default_rng(12)
    pi = reg.inertial_parameters(1.4, (0.05, -0.02, 0.08), np.diag([0.02, 0.03, 0.025]))
    origin = rng.normal(0, 0.1, 3)
    rot = pin.rpy.rpyToMatrix(*rng.uniform(-2, 2, 3))
    moved = reg.moved_parameters(pi, origin, rot)
    # Pinocchio: the inertia of frame A seen from frame B is X_AB^-1 applied: B.actInv
    expected = pin.SE3(rot, origin).actInv(pin.Inertia.FromDynamicParameters(pi)).toDynamicParameters()
    np.testing.assert_allclose(moved, expected, atol=1e-14)
    back = reg.moved_parameters(moved, -rot.T @ origin, rot.T)
    np.testing.assert_allclose(back, pi, atol=1e-14)
    m, c, _ = reg.inertial_from_parameters(moved)
    np.testing.assert_allclose(c, rot.T @ (np.array([0.05, -0.02, 0.08]) - origin), atol=1e-14)
