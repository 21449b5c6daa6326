"""Adaptive computed torque (Slotine and Li): the dynamics and the payload regressor at a reference motion against
Pinocchio, the law against computed torque at the true payload, the estimate's convergence, the Lyapunov function,
batches against single runs, refused parameters and the command line."""

from __future__ import annotations

import dataclasses
from importlib import resources

import numpy as np
import pinocchio as pin  # PyPI package "pin", in the test extra
import pytest

from payloadctl import arms
from payloadctl.arms import regressor as reg
from payloadctl.arms.control import ArmController, ArmScenario, Structure, run_arm_batch, simulate_arm
from payloadctl.arms.design import ArmDesign
from payloadctl.arms.scenarios import arm_case, arm_controller, arm_scenario, random_arm_scenarios
from payloadctl.cli import main
from payloadctl.controllers import PID
from payloadctl.controllers.adaptive_ct import PayloadAdaptation, SlotineLi
from payloadctl.lawspec import ArmUse
from payloadctl.schedules import Schedule

SHIPPED = [("planar_2link", arms.planar_2link), ("puma560", arms.puma560)]


def _pinocchio(name):
    with resources.as_file(arms.model_path(name)) as path:
        return pin.buildModelFromUrdf(str(path))


def _pinocchio_torque(model, data, q, dq, v, a):
    """``M(q) a + C(q, dq) v + g(q)`` from Pinocchio's CRBA, Coriolis matrix and gravity."""
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T  # crba fills the upper triangle
    return m @ a + pin.computeCoriolisMatrix(model, data, q, dq) @ v + pin.computeGeneralizedGravity(model, data, q)


@pytest.mark.parametrize(("name", "factory"), SHIPPED)
def test_reference_dynamics_and_payload_regressor_agree_with_pinocchio(name, factory):
    """Links alone against Pinocchio's M a + C v + g; a full rigid load (offset centre, inertia) at an offset tool:
    Y_p pi is Pinocchio's with the load appended to the last joint minus without."""
    arm, model = factory(tool_offset=(0.02, -0.01, 0.04)), _pinocchio(name)
    n = arm.dof
    mass, com = 1.7, np.array([0.03, -0.02, 0.05])
    inertia = np.array([[0.02, 0.001, -0.002], [0.001, 0.03, 0.0], [-0.002, 0.0, 0.025]])
    pi = reg.inertial_parameters(mass, com, inertia)
    loaded = model.copy()
    loaded.appendBodyToJoint(n, pin.Inertia(mass, com, inertia), pin.SE3(np.eye(3), arm.tool_offset))
    data, data_loaded = model.createData(), loaded.createData()
    rng = np.random.default_rng(11)
    for _ in range(30):
        q, dq, v, a = (rng.uniform(-3, 3, n) for _ in range(4))
        links = _pinocchio_torque(model, data, q, dq, v, a)
        np.testing.assert_allclose(reg.reference_dynamics(arm, q, dq, v, a), links, rtol=0, atol=1e-9)
        y = reg.reference_payload_regressor(arm, q, dq, v, a)
        added = _pinocchio_torque(loaded, data_loaded, q, dq, v, a) - links
        np.testing.assert_allclose(y @ pi, added, rtol=0, atol=1e-9)
        # a point mass at the tool: the kernel's own payload input
        point = reg.reference_dynamics(arm, q, dq, v, a, 2.5) - reg.reference_dynamics(arm, q, dq, v, a)
        np.testing.assert_allclose(y @ reg.inertial_parameters(2.5), point, rtol=0, atol=1e-9)


@pytest.mark.parametrize(("name", "factory"), SHIPPED)
def test_at_the_actual_motion_it_is_the_plain_regressor_and_inverse_dynamics(name, factory):
    arm = factory(tool_offset=(0.0, 0.01, 0.05))
    rng = np.random.default_rng(12)
    q, dq, ddq = (rng.uniform(-3, 3, (20, arm.dof)) for _ in range(3))
    np.testing.assert_allclose(
        reg.reference_payload_regressor(arm, q, dq, dq, ddq), arm.payload_regressor(q, dq, ddq), rtol=0, atol=1e-12
    )
    for i in range(20):
        np.testing.assert_allclose(
            reg.reference_dynamics(arm, q[i], dq[i], dq[i], ddq[i], 1.3),
            arm.inverse_dynamics(q[i], dq[i], ddq[i], 1.3),
            rtol=0,
            atol=1e-9,
        )


def test_its_coriolis_matrix_makes_dM_dt_minus_2C_skew():
    """The property the Lyapunov argument needs: C's columns from the kernel, dM/dt by central differences."""
    arm = arms.puma560()
    rng = np.random.default_rng(13)
    q, dq = rng.uniform(-2, 2, 6), rng.uniform(-2, 2, 6)
    zero = np.zeros(6)
    g = reg.reference_dynamics(arm, q, dq, zero, zero)
    c = np.column_stack([reg.reference_dynamics(arm, q, dq, e, zero) - g for e in np.eye(6)])
    h = 1e-6
    m_dot = (arm.mass_matrix(q + h * dq) - arm.mass_matrix(q - h * dq)) / (2 * h)
    np.testing.assert_allclose(c @ dq, arm.bias(q, dq) - g, rtol=0, atol=1e-10)
    n = m_dot - 2 * c
    np.testing.assert_allclose(n + n.T, 0.0, atol=1e-7)


def _constant_case(gains, initial, mass=2.0, x0=(0.2, -0.3, 0.0, 0.0), duration=1.5, projection=True):
    """The planar arm from a state off its constant set-points (no prefilter: q_d' = q_d'' = 0), a constant point
    payload from the start."""
    arm = arms.planar_2link()
    laws = (SlotineLi(slope=8.0, damping=6.0), SlotineLi(slope=8.0, damping=2.0))
    adaptation = PayloadAdaptation(gains=gains, initial=initial, projection=projection)
    ctl = ArmController(laws, Structure.ADAPTIVE_COMPUTED_TORQUE, adaptation=adaptation)
    sc = ArmScenario(arm=arm, controller=ctl, setpoints=(0.5, 0.4), payload=Schedule.constant(mass), x0=x0,
                     duration=duration, prefilter_frequency=0.0, max_tool_error=np.inf)  # fmt: skip
    return sc, laws


def _sliding(run, laws, setpoints):
    lam = np.array([p.slope for p in laws])
    qr_dot = -lam * (run.q - setpoints)
    return qr_dot, -lam * run.dq, run.dq - qr_dot


def test_without_adaptation_at_the_true_payload_it_is_computed_torque_at_the_true_payload():
    """Gamma = 0 and pi_hat = the true point payload: every torque the loop applied equals M(q, m) q_r'' + C(q, dq,
    m) q_r' + g(q, m) + D dq - K_D s at the true payload, to rounding (the loop sums the links' and the payload's
    torques apart)."""
    m = 2.0
    sc, laws = _constant_case((0.0,) * 10, reg.inertial_parameters(m))
    run = simulate_arm(sc)
    assert run.result.status[0] == 0
    np.testing.assert_array_equal(run.payload_estimate, np.tile(reg.inertial_parameters(m), (sc.samples + 1, 1)))
    qr_dot, qr_ddot, s = _sliding(run, laws, np.array([0.5, 0.4]))
    k_d = np.array([p.damping for p in laws])
    expected = np.array([
        reg.reference_dynamics(sc.arm, run.q[k], run.dq[k], qr_dot[k], qr_ddot[k], m) + sc.arm.damping * run.dq[k]
        - k_d * s[k] for k in range(sc.samples)
    ])  # fmt: skip
    assert np.all(np.abs(expected) < sc.arm.torque_limit)  # no saturation: the applied torque is the law's
    np.testing.assert_allclose(run.torque[:-1], expected, rtol=1e-12, atol=1e-12)


def test_the_lyapunov_function_does_not_increase():
    """V = s' M s / 2 + pi_tilde' Gamma^-1 pi_tilde / 2 along a run without saturation, the payload unknown (the
    estimate from zero): non-increasing but for the sampling's error, a decrease over the run."""
    m = 2.0
    design = PayloadAdaptation.scaled(2.0, 0.1)
    sc, laws = _constant_case(design.gains, (0.0,) * 10, mass=m)
    run = simulate_arm(sc)
    assert run.result.status[0] == 0 and np.all(np.abs(run.torque) < sc.arm.torque_limit)
    _, _, s = _sliding(run, laws, np.array([0.5, 0.4]))
    tilde = run.payload_estimate - reg.inertial_parameters(m)
    kinetic = np.array([0.5 * s[k] @ sc.arm.mass_matrix(run.q[k], m) @ s[k] for k in range(sc.samples + 1)])
    v = kinetic + 0.5 * np.sum(tilde**2 / np.array(design.gains), axis=1)
    steps = np.diff(v)
    # measured: V falls from 16.2 to 0.41 in 1.5 s; its largest rise in one sample is 1.1e-5 (7e-7 of V(0)): the
    # torque is held over the sample and the estimate advanced by forward Euler, so V' = -s' K_D s holds to O(Ts)
    assert v[-1] < 0.05 * v[0]
    assert steps.max() < 1e-5 * v[0]


def test_after_a_payload_step_the_mass_estimate_converges():
    """The nominal pick-and-place cycle of the planar arm (2 kg, estimate from zero): the mass estimate at the end
    of the carry phase; with the projection the mass estimate never goes below zero."""
    name = "two_link_payload"
    sc = arm_scenario(name, "adaptive_ct")
    run = simulate_arm(sc)
    case = arm_case(name)
    carry_end = int(round(case.times[3] / sc.sample_time)) - 1  # the last sample before the release
    assert run.result.status[0] == 0 and run.payload[carry_end] == 2.0
    # measured 1.78 kg with the shipped design (from 0 kg at the pick, t = 2 s; 1.64 kg at 3 s, 1.74 kg at 4 s):
    # the first moment's estimate takes part of the load, and the slowest mode of the estimate is still converging
    assert abs(run.payload_estimate[carry_end, 0] - 2.0) < 0.3
    assert run.payload_estimate[:, 0].min() >= 0.0


def test_the_projection_keeps_the_mass_estimate_at_or_above_zero():
    """After the release (2 kg -> 0) the estimate falls; without the projection it overshoots below zero (measured
    -4.3e-5 kg)."""
    sc = arm_scenario("two_link_payload", "adaptive_ct")
    ad = sc.controller.adaptation
    free = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, adaptation=dataclasses.replace(
        ad, projection=False)))  # fmt: skip
    low_free = simulate_arm(free).payload_estimate[:, 0].min()
    low = simulate_arm(sc).payload_estimate[:, 0].min()
    assert low_free < 0.0 and low == 0.0


@pytest.mark.parametrize("lanes", [4, 16])
def test_batch_lanes_equal_single_runs(lanes):
    scen = [dataclasses.replace(s, duration=3.0) for s in random_arm_scenarios("two_link_payload", "adaptive_ct", 5, 2)]
    batch, rec = run_arm_batch(scen, record=True, lanes=lanes, threads=2)
    assert rec[5].shape == (5, scen[0].samples + 1, 10)
    for i, s in enumerate(scen):
        one = simulate_arm(s)
        np.testing.assert_array_equal(batch.metrics[i], one.result.metrics[0])
        np.testing.assert_array_equal(batch.status[i], one.result.status[0])
        np.testing.assert_array_equal(batch.payload_estimate[i], one.result.payload_estimate[0])
        np.testing.assert_array_equal(rec[0][i], np.concatenate([one.q, one.dq], axis=1))
        np.testing.assert_array_equal(rec[5][i], one.payload_estimate)
        np.testing.assert_array_equal(one.payload_estimate[-1], one.result.payload_estimate[0])


def test_other_structures_record_no_estimate():
    s = dataclasses.replace(arm_scenario("two_link_payload", "pd_gravity"), duration=0.01)
    result, rec = run_arm_batch([s], record=True)
    assert result.payload_estimate is None and rec[5].shape == (1, s.samples + 1, 0)
    assert simulate_arm(s).payload_estimate is None


_GAMMA = PayloadAdaptation((1.0,) * 10)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: SlotineLi(slope=0.0), "slope=0.0"),
        (lambda: SlotineLi(damping=-1.0), "damping=-1.0"),
        (lambda: SlotineLi(order=3), "order=3"),
        (lambda: PayloadAdaptation(gains=(1.0,) * 9), "gains="),
        (lambda: PayloadAdaptation(gains=(1.0,) * 9 + (-1.0,)), "allowed: numbers >= 0"),
        (lambda: PayloadAdaptation(gains=(1.0,) * 10, initial=(np.nan,) * 10), "initial="),
        (lambda: PayloadAdaptation(gains=(1.0,) * 10, initial=(-1.0,) + (0.0,) * 9), "initial[0]=-1.0"),
        (lambda: PayloadAdaptation.scaled(1.0, 0.0), "length=0.0"),
        (lambda: ArmController((SlotineLi(),) * 2, Structure.ADAPTIVE_COMPUTED_TORQUE), "adaptation=None"),
        (
            lambda: ArmController((PID(),) * 2, Structure.ADAPTIVE_COMPUTED_TORQUE, None, _GAMMA),
            "joints of PID",
        ),
        (lambda: ArmController((SlotineLi(),) * 2), "joints of SlotineLi"),
        (
            lambda: ArmController((PID(),) * 2, Structure.COMPUTED_TORQUE, None, _GAMMA),
            "not allowed for COMPUTED_TORQUE",
        ),
        (
            lambda: ArmController((SlotineLi(),) * 2, Structure.ADAPTIVE_COMPUTED_TORQUE, 1.0, _GAMMA),
            "model_payload=1.0",
        ),
        (lambda: ArmDesign(bandwidth=10.0, sliding_gain=0.0), "sliding_gain=0.0"),
        (lambda: ArmDesign(bandwidth=10.0, adaptation_rate=-1.0), "adaptation_rate=-1.0"),
        (lambda: ArmUse(lambda *a: (), structure="adaptive_computed_torque"), "adaptation=None"),
        (lambda: ArmUse(lambda *a: (), structure="computed_torque", adaptation=lambda *a: None), "structure="),
    ],
)
def test_bad_parameters_are_refused_by_name(build, message):
    with pytest.raises(ValueError, match=None) as err:
        build()
    assert message in str(err.value)


def test_the_tuning_knobs_reach_the_law():
    """Lambda = w, K_D proportional to sliding_gain w, Gamma's mass gain to adaptation_rate / (y' K_D^-1 y)."""
    case = arm_case("two_link_payload")
    arm, shipped = case.arm(), case.default_design()
    base = arm_controller("adaptive_ct", arm, case)
    tuned = arm_controller("adaptive_ct", arm, case, dataclasses.replace(
        shipped, bandwidth=20.0, sliding_gain=4.0, adaptation_rate=10.0))  # fmt: skip
    assert [p.slope for p in tuned.joints] == [20.0, 20.0]
    damping = np.array([p.damping for p in tuned.joints]) / np.array([p.damping for p in base.joints])
    scale = 4.0 / shipped.sliding_gain * 20.0 / case.bandwidth
    np.testing.assert_allclose(damping, scale)
    gain = np.array(tuned.adaptation.gains) / np.array(base.adaptation.gains)
    np.testing.assert_allclose(gain, 10.0 / shipped.adaptation_rate * scale)


def test_compare_runs_it_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--scenario", "two_link_payload", "--controllers", "adaptive_ct", "--runs", "4",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    table = (out / "league.md").read_text()
    assert "| 1 | adaptive_ct |" in table
    capsys.readouterr()
