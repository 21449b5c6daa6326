"""Serial-arm dynamics: the kernels against Pinocchio, the 2-link arm's closed form, energy, lanes, plain Python."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin  # PyPI package "pin", in the test extra
import pytest

import payloadctl
from payloadctl import arms

MODELS = {"planar-2link": ("planar_2link", "tool"), "puma560": ("puma560", "tool0")}
SAMPLES = 300
TOL = 1e-9


def _pinocchio(name: str):
    """Pinocchio's model of the same URDF file; the payload is added per sample by :func:`_with_payload`."""
    with resources.as_file(arms.model_path(MODELS[name][0])) as path:
        return pin.buildModelFromUrdf(str(path))


def _with_payload(model, arm, payload):
    """A copy of ``model`` with the payload as a point inertia at ``tool_offset`` in the last joint's frame."""
    m = model.copy()
    j = m.njoints - 1
    m.inertias[j] = m.inertias[j] + pin.Inertia(float(payload), arm.tool_offset, np.zeros((3, 3)))
    return m


def _samples(arm, count, seed):
    rng = np.random.default_rng(seed)
    n = arm.dof
    q = rng.uniform(-np.pi, np.pi, (count, n))
    dq = rng.uniform(-3.0, 3.0, (count, n))
    tau = rng.uniform(-0.5, 0.5, (count, n)) * arm.torque_limit
    m = rng.uniform(0.0, 5.0, count)
    m[: min(3, count)] = [0.0, 0.35, 2.0][: min(3, count)]  # no payload, the paper's least, a heavy one
    return q, dq, tau, m


def _flat(rows):
    """Samples (S, k) to the lane layout: component i of lane l at i * S + l."""
    return np.ascontiguousarray(np.asarray(rows).T).reshape(-1)


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module", params=list(MODELS))
def case(request):
    name = request.param
    arm = arms.ARM_MODELS[name]()
    return name, arm, _pinocchio(name)


def test_mass_matrix_bias_and_forward_dynamics_agree_with_pinocchio(case):
    """The lane kernels at SAMPLES random (q, dq, tau, m), one lane each, against crba, nonLinearEffects, aba."""
    name, arm, model = case
    n, S = arm.dof, SAMPLES
    q, dq, tau, m = _samples(arm, S, seed=11)
    p, x, sc = arm.parameters(), _flat(np.hstack([q, dq])), np.empty(arms.scratch_size(n) * S)
    M, b, a = np.empty(n * n * S), np.empty(n * S), np.empty(n * S)
    arms.arm_mass_matrix_lanes(p, x, m, M, sc, 0, S, S, n)
    arms.arm_bias_lanes(p, x, m, b, sc, 0, S, S, n)
    arms.arm_accel_lanes(p, x, _flat(tau), m, a, sc, 0, S, S, n)
    M, b, a = M.reshape(n, n, S), b.reshape(n, S), a.reshape(n, S)
    worst = {"M": 0.0, "bias": 0.0, "ddq": 0.0}
    for s in range(S):
        model_m = _with_payload(model, arm, m[s])
        data = model_m.createData()
        Mp = pin.crba(model_m, data, q[s])
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        bp = pin.nonLinearEffects(model_m, data, q[s], dq[s])
        ap = pin.aba(model_m, data, q[s], dq[s], tau[s] - arm.damping * dq[s])  # friction acts on our side
        worst["M"] = max(worst["M"], _rel(M[:, :, s], Mp))
        worst["bias"] = max(worst["bias"], _rel(b[:, s], bp))
        worst["ddq"] = max(worst["ddq"], _rel(a[:, s], ap))
    print(f"{name}: max relative error against Pinocchio {worst}")
    assert max(worst.values()) < TOL, worst


def test_inspection_methods_agree_with_pinocchio(case):
    """SerialArm's one-state methods (mass_matrix, bias, forward and inverse dynamics, tool_position)."""
    name, arm, model = case
    q, dq, tau, m = _samples(arm, 5, seed=5)
    for s in range(5):
        model_m = _with_payload(model, arm, m[s])
        data = model_m.createData()
        M = arm.mass_matrix(q[s], m[s])
        assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
        Mp = pin.crba(model_m, data, q[s])
        assert _rel(M, np.triu(Mp) + np.triu(Mp, 1).T) < TOL
        assert _rel(arm.bias(q[s], dq[s], m[s]), pin.nonLinearEffects(model_m, data, q[s], dq[s])) < TOL
        ddq = arm.forward_dynamics(q[s], dq[s], tau[s], m[s])
        assert _rel(ddq, pin.aba(model_m, data, q[s], dq[s], tau[s] - arm.friction_torque(dq[s]))) < TOL
        assert _rel(arm.inverse_dynamics(q[s], dq[s], ddq, m[s]), tau[s] - arm.friction_torque(dq[s])) < TOL
        assert _rel(arm.inverse_dynamics(q[s], dq[s], ddq, m[s]), pin.rnea(model_m, data, q[s], dq[s], ddq)) < TOL
        frame = model.getFrameId(MODELS[name][1])
        pin.framesForwardKinematics(model_m, data, q[s])
        assert np.allclose(arm.tool_position(q[s]), data.oMf[frame].translation, rtol=0, atol=1e-12)


def test_payload_changes_the_dynamics_of_every_joint():
    arm = arms.puma560(tool_offset=(0.02, 0.0, 0.1))  # off the axis of joint 6, which then feels it too
    q, dq, _, _ = _samples(arm, 1, seed=2)
    assert np.all(np.abs(arm.bias(q[0], dq[0], 2.0) - arm.bias(q[0], dq[0], 0.0)) > 1e-6)
    dM = arm.mass_matrix(q[0], 2.0) - arm.mass_matrix(q[0], 0.0)
    assert np.all(np.linalg.eigvalsh(dM) > -1e-12) and np.abs(dM).max() > 0.1  # a heavier tool, more inertia


def _closed_form(q, dq, m):
    """Spong et al., Robot Modeling and Control, sec. 7.4.1, for planar_2link.urdf with payload m at the tip."""
    l1, l2, g = 0.4, 0.3, 9.81
    m1, c1, j1 = 2.0, 0.2, 0.027  # link 1: mass, centre of mass along the link, inertia about it (axis y)
    m2, c2, j2 = 1.5, 0.15, 0.0115
    i1 = j1 + m1 * c1**2  # about joint 1
    mass2, h2, i2 = m2 + m, m2 * c2 + m * l2, j2 + m2 * c2**2 + m * l2**2  # link 2 with the payload, about joint 2
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[i1 + i2 + mass2 * l1**2 + 2 * l1 * h2 * cos2, i2 + l1 * h2 * cos2], [i2 + l1 * h2 * cos2, i2]])
    c = l1 * h2 * sin2
    coriolis = np.array([-c * (2 * dq[0] * dq[1] + dq[1] ** 2), c * dq[0] ** 2])
    gravity = np.array(
        [(m1 * c1 + mass2 * l1) * g * np.cos(q[0]) + h2 * g * np.cos(q[0] + q[1]), h2 * g * np.cos(q[0] + q[1])]
    )
    return M, coriolis + gravity


def test_planar_2link_matches_its_closed_form():
    arm = arms.planar_2link()
    assert np.allclose(arm.tool_offset, [0.3, 0.0, 0.0])
    q, dq, tau, m = _samples(arm, 50, seed=3)
    for s in range(50):
        M, b = _closed_form(q[s], dq[s], m[s])
        assert _rel(arm.mass_matrix(q[s], m[s]), M) < TOL
        assert _rel(arm.bias(q[s], dq[s], m[s]), b) < TOL
        expected = np.linalg.solve(M, tau[s] - arm.damping * dq[s] - b)
        assert _rel(arm.forward_dynamics(q[s], dq[s], tau[s], m[s]), expected) < TOL
    # q = 0: the arm horizontal along +x, the tip at l1 + l2; q1 = pi/2: straight up
    assert np.allclose(arm.tool_position([0.0, 0.0]), [0.7, 0.0, 0.0], atol=1e-15)
    assert np.allclose(arm.tool_position([np.pi / 2, 0.0]), [0.0, 0.0, 0.7], atol=1e-15)


def test_puma_link1_inertia_off_the_joint_axis_does_not_enter_the_dynamics():
    """The URDF sets link 1's Ixx = Iyy (unpublished) to make it positive definite: they must not matter."""
    arm = arms.puma560()
    inertia = np.array(arm.link_inertia)
    inertia[0, 0, 0] = inertia[0, 1, 1] = 0.3
    other = dataclasses.replace(arm, link_inertia=inertia)
    q, dq, _, m = _samples(arm, 3, seed=4)
    for s in range(3):
        assert _rel(other.mass_matrix(q[s], m[s]), arm.mass_matrix(q[s], m[s])) < 1e-14
        assert _rel(other.bias(q[s], dq[s], m[s]), arm.bias(q[s], dq[s], m[s])) < 1e-14


ENERGY_DRIFT = 2e-3
"""Bound on |E(t) - E(0)| over 10 s of RK4 at 1 ms, relative to the run's largest kinetic energy. Measured: at most
4.1e-5 for the PUMA 560 over seeds 0 to 7 of this setup (seed 3 below: 5.8e-6; 1.8e-4 with the kernels before
their rework for speed, the free wrist reaching ~100 rad/s, where RK4's error per step grows like (omega h)^4),
at most 2.0e-6 for the 2-link arm (seed 3: 2.3e-7); the bound leaves a margin of 10 over the largest drift
measured (1.8e-4). The free PUMA is chaotic: a change in the last bits of the kernels moves the measured
drift by a factor of several (it was 3.2e-5 with general rotations in the kernels). RK4 is not symplectic: the
drift grows with t."""


@pytest.mark.parametrize("name", list(MODELS))
def test_energy_is_conserved_without_torque_and_friction(name):
    arm = dataclasses.replace(arms.ARM_MODELS[name](), damping=None)
    n, L = arm.dof, 4
    rng = np.random.default_rng(3)
    q0, dq0, m = rng.uniform(-1.5, 1.5, (n, L)), rng.uniform(-1.0, 1.0, (n, L)), np.array([0.0, 0.5, 1.0, 2.0])
    x = np.concatenate([q0, dq0]).reshape(-1)
    sc, tau = np.empty(arms.rk4_scratch_size(n) * L), np.zeros(n * L)
    e0 = np.array([arm.energy(q0[:, l], dq0[:, l], m[l]) for l in range(L)])
    drift, kinetic = np.zeros(L), np.zeros(L)
    for _ in range(100):  # 100 x 100 steps of 1 ms
        arms.arm_run_lanes(arm.parameters(), x, tau, m, 1e-3, 100, sc, arms.token(L), arms.token(n))
        X = x.reshape(2 * n, L)
        for l in range(L):
            drift[l] = max(drift[l], abs(arm.energy(X[:n, l], X[n:, l], m[l]) - e0[l]))
            dq = X[n:, l]
            kinetic[l] = max(kinetic[l], 0.5 * dq @ arm.mass_matrix(X[:n, l], m[l]) @ dq)
    print(f"{name}: energy drift / max kinetic energy {drift / kinetic}")
    assert np.all(kinetic > 0.5)  # the arms really move
    assert np.all(drift < ENERGY_DRIFT * kinetic), drift / kinetic
    # with friction the energy falls
    damped = arms.ARM_MODELS[name]()
    if np.any(damped.damping > 0):
        x = np.concatenate([q0, dq0]).reshape(-1)
        arms.arm_run_lanes(damped.parameters(), x, tau, m, 1e-3, 1000, sc, arms.token(L), arms.token(n))
        X = x.reshape(2 * n, L)
        assert all(damped.energy(X[:n, l], X[n:, l], m[l]) < e0[l] - 1e-3 for l in range(L))


def _run_states(arm, x0, m, steps, L):
    n = arm.dof
    x = np.ascontiguousarray(x0, dtype=float).copy()
    tau = np.linspace(-1.0, 1.0, n * L)
    sc = np.empty(arms.rk4_scratch_size(n) * L)
    arms.arm_run_lanes(arm.parameters(), x, tau, m, 1e-3, steps, sc, arms.token(L), arms.token(n))
    return x


@pytest.mark.parametrize("name", list(MODELS))
def test_single_runs_equal_batch_lanes(name):
    """L = 8 lanes with different states, torques and payloads against eight runs of one lane."""
    arm = arms.ARM_MODELS[name]()
    n, L = arm.dof, 8
    rng = np.random.default_rng(8)
    X0 = np.vstack([rng.uniform(-2, 2, (n, L)), rng.uniform(-1, 1, (n, L))])
    m = rng.uniform(0.0, 3.0, L)
    batch = _run_states(arm, X0.reshape(-1), m, 300, L).reshape(2 * n, L)
    tau_all = np.linspace(-1.0, 1.0, n * L).reshape(n, L)
    for l in range(L):
        x = X0[:, l].copy()
        sc = np.empty(arms.rk4_scratch_size(n))
        arms.arm_run_lanes(arm.parameters(), x, tau_all[:, l].copy(), m[l : l + 1], 1e-3, 300, sc, arms.token(1),
                           arms.token(n))  # fmt: skip
        np.testing.assert_allclose(batch[:, l], x, rtol=1e-12, atol=1e-12)
    assert np.ptp(batch[0]) > 0.1  # the lanes are different runs


_PLAIN_SCRIPT = r"""
import json, sys
import numpy as np
from payloadctl import arms
arm = arms.puma560(tool_offset=(0.01, 0.0, 0.02))
n, L = arm.dof, 3
rng = np.random.default_rng(1)
x = np.concatenate([rng.uniform(-2, 2, (n, L)), rng.uniform(-1, 1, (n, L))]).reshape(-1)
m = np.array([0.0, 1.0, 2.5])
tau = np.linspace(-3.0, 3.0, n * L)
sc = np.empty(arms.rk4_scratch_size(n) * L)
arms.arm_run_lanes(arm.parameters(), x, tau, m, 1e-3, 20, sc, arms.token(L), arms.token(n))
json.dump({"x": x.tolist(), "M": arm.mass_matrix(x[:n * L:L], 1.0).tolist()}, sys.stdout)
"""


def _run_script(env_extra):
    src = str(Path(payloadctl.__file__).resolve().parents[1])  # this tree's package, whatever is installed
    env = dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""), **env_extra)
    p = subprocess.run([sys.executable, "-c", _PLAIN_SCRIPT], capture_output=True, text=True, env=env, check=True)
    return json.loads(p.stdout)


def test_plain_python_path_equals_compiled():
    compiled = _run_script({})
    plain = _run_script({"NUMBA_DISABLE_JIT": "1"})
    np.testing.assert_allclose(plain["x"], compiled["x"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plain["M"], compiled["M"], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda a: a.mass_matrix([0.0]), r"q=\[0.0\] is not allowed; allowed: 2 finite numbers"),
        (lambda a: a.bias([0.0, 0.0], [0.0, np.nan]), "dq="),
        (lambda a: a.forward_dynamics([0, 0], [0, 0], [0, 0], payload=-1.0), "payload=-1.0"),
        (lambda a: a.forward_dynamics([0, 0], [0, 0], [0, 0, 0]), "tau="),
        (lambda a: a.inverse_dynamics([0, 0], [0, 0], [1.0]), "ddq="),
    ],
)
def test_bad_arguments_raise_one_line_errors(call, match):
    with pytest.raises(ValueError, match=match) as info:
        call(arms.planar_2link())
    assert "\n" not in str(info.value)


def test_kernels_touch_only_lanes_lo_to_hi():
    """The engine runs groups of lanes through one call: lanes outside lo..hi are neither read nor written."""
    arm = arms.puma560()
    n, L, lo, hi = arm.dof, 8, 2, 5
    q, dq, tau, m = _samples(arm, L, seed=9)
    x, t, p = _flat(np.hstack([q, dq])), _flat(tau), arm.parameters()
    full, part = np.empty(n * L), np.full(n * L, 7.0)
    arms.arm_accel_lanes(p, x, t, m, full, np.empty(arms.scratch_size(n) * L), 0, L, L, n)
    x_bad = x.reshape(2 * n, L).copy()
    x_bad[:, [0, 1, 5, 6, 7]] = np.nan  # lanes outside the range hold garbage
    arms.arm_accel_lanes(p, x_bad.reshape(-1), t, m, part, np.full(arms.scratch_size(n) * L, np.nan), lo, hi, L, n)
    part, full = part.reshape(n, L), full.reshape(n, L)
    np.testing.assert_array_equal(part[:, lo:hi], full[:, lo:hi])
    assert np.all(part[:, :lo] == 7.0) and np.all(part[:, hi:] == 7.0)
