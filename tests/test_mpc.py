"""Model predictive control: its QP against an independent least-squares solution, its constraints, batch equal to
single runs, the adaptive estimate, refused parameters, the CLI, plain Python, and the missing solver."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

pytest.importorskip("daqp")

import payloadctl as pc  # noqa: E402
from payloadctl import scenarios  # noqa: E402
from payloadctl.controllers import _mpc_qp as qp  # noqa: E402
from payloadctl.controllers import payload_estimation as pe  # noqa: E402
from payloadctl.controllers.mpc import MPC  # noqa: E402
from payloadctl.schedules import Schedule  # noqa: E402
from payloadctl.simulation import simulate, simulate_batch  # noqa: E402

# the servo at 0 kg is linear: x2' = -a x2 + b u (no gravity term), a = (K^2 + b R) / (R J), b = K / (R J)
WIDE = pc.DCServo(input_min=-1e6, input_max=1e6)


def _stacked(plant, x0, ref, u_h, N, delta, q_e, q_v, r_du, derivatives=True):
    """The condensed problem of a linear servo, built independently: exact ZOH by scipy's expm, prediction
    matrices by matrix powers, and the cost as a least-squares residual ``W (S u + p - R)``, ``sqrt(r) (D u - d)``.
    Returns (H, h) of ``1/2 u^T H u + h^T u`` and the unconstrained minimiser."""
    a = (plant.torque_constant**2 + plant.damping * plant.resistance) / (plant.resistance * plant.inertia)
    b = plant.torque_constant / (plant.resistance * plant.inertia)
    M = np.zeros((3, 3))
    M[0, 1], M[1, 1], M[1, 2] = 1.0, -a, b
    E = scipy.linalg.expm(M * delta)
    Ad, Bd = E[:2, :2], E[:2, 2]
    S = np.zeros((2 * N, N))
    p = np.zeros(2 * N)
    R = np.zeros(2 * N)
    for j in range(1, N + 1):
        p[2 * (j - 1) : 2 * j] = np.linalg.matrix_power(Ad, j) @ x0
        for i in range(j):
            S[2 * (j - 1) : 2 * j, i] = np.linalg.matrix_power(Ad, j - 1 - i) @ Bd
        tau = j * delta
        R[2 * (j - 1) : 2 * j] = (
            [ref[0] + ref[1] * tau + ref[2] * tau**2 / 2, ref[1] + ref[2] * tau] if derivatives else [ref[0], 0.0]
        )
    w = np.tile([np.sqrt(q_e), np.sqrt(q_v)], N)
    D = np.eye(N) - np.eye(N, k=-1)
    d = np.zeros(N)
    d[0] = u_h
    A = np.vstack([w[:, None] * S, np.sqrt(r_du) * D])
    y = np.concatenate([w * (R - p), np.sqrt(r_du) * d])
    u = np.linalg.lstsq(A, y, rcond=None)[0]
    return A.T @ A, -A.T @ y, u


def _state(c, u_h):
    """A controller state at a decision after an earlier one: counter 0, ``u_h`` held."""
    return np.array([c.nominal_payload(), 0.0, u_h, 1.0])


@pytest.mark.parametrize(("N", "prediction"), [(1, "derivatives"), (6, "derivatives"), (12, "held")])
def test_unconstrained_linear_plant_gives_the_least_squares_solution(N, prediction):
    c = MPC(model=WIDE, payload=0.0, horizon=N, decision_interval=0.02, velocity_weight=0.05,
            input_rate_weight=1e-3, reference_prediction=prediction)  # fmt: skip
    x, ref, u_h = np.array([0.3, -0.4]), np.array([1.1, 0.5, -2.0]), 0.7
    _, _, u_ls = _stacked(WIDE, x, ref, u_h, N, 0.02, 1.0, 0.05, 1e-3, prediction == "derivatives")
    u, _ = c.step(x, ref, _state(c, u_h), sample_time=1e-3)
    assert u == pytest.approx(u_ls[0], rel=1e-8, abs=1e-9)
    # and the kernels' H, h themselves
    Ad, Bd, cd = np.empty((2, 2)), np.empty(2), np.empty(2)
    qp.discretise(WIDE.kind, np.r_[WIDE.parameters()], x, 0.0, u_h, WIDE.f(x, 0.0), WIDE.g(x, 0.0), 0.02, Ad, Bd, cd)
    H, h = np.empty((N, N)), np.empty(N)
    qp.condense(Ad, Bd, cd, x, ref, N, 0.02, np.array([1.0, 0.05]), 1e-3, u_h, prediction == "derivatives", H, h)
    H_ls, h_ls, _ = _stacked(WIDE, x, ref, u_h, N, 0.02, 1.0, 0.05, 1e-3, prediction == "derivatives")
    # the kernel's Jacobian is a central difference (step 1e-6): exact for a linear plant but for the rounding of
    # F over the step, ~1e-16 / 1e-6 relative (measured 1.7e-10)
    np.testing.assert_allclose(H, H_ls, rtol=1e-8, atol=1e-10 * np.abs(H_ls).max())
    np.testing.assert_allclose(h, h_ls, rtol=1e-8, atol=1e-10 * np.abs(h_ls).max())


def test_expm_equals_scipy():
    rng = np.random.default_rng(4)
    for scale in (1e-3, 0.3, 5.0, 80.0):
        M = rng.normal(size=(4, 4)) * scale
        out = np.empty((4, 4))
        qp.expm(M, out)
        np.testing.assert_allclose(out, scipy.linalg.expm(M), rtol=1e-11, atol=1e-12 * np.abs(out).max())


def test_constrained_decision_is_the_qp_optimum():
    """Bounds and a rate limit active: the first input of the optimum found by SLSQP on the same QP."""
    plant = pc.DCServo(input_min=-2.0, input_max=2.0)
    lin = dataclasses.replace(WIDE)
    N, delta, rho, u_h = 8, 0.02, 40.0, 0.5
    c = MPC(model=plant, payload=0.0, horizon=N, velocity_weight=0.05, input_rate_weight=1e-3, rate_limit=rho)
    x, ref = np.array([0.0, 0.0]), np.array([1.0, 0.0, 0.0])
    H, h, _ = _stacked(lin, x, ref, u_h, N, delta, 1.0, 0.05, 1e-3)
    D = np.eye(N) - np.eye(N, k=-1)
    d = np.zeros(N)
    d[0] = u_h
    cons = [{"type": "ineq", "fun": lambda u: rho * delta - (D @ u - d)},
            {"type": "ineq", "fun": lambda u: rho * delta + (D @ u - d)}]  # fmt: skip
    best = scipy.optimize.minimize(lambda u: 0.5 * u @ H @ u + h @ u, np.full(N, u_h), jac=lambda u: H @ u + h,
                                   bounds=[(-2.0, 2.0)] * N, constraints=cons, method="SLSQP",
                                   options={"ftol": 1e-14, "maxiter": 500})  # fmt: skip
    u, _ = c.step(x, ref, _state(c, u_h), sample_time=1e-3, input_limits=(-2.0, 2.0))
    assert best.success and abs(best.x[0] - u_h) == pytest.approx(rho * delta)  # the rate row is active
    assert u == pytest.approx(best.x[0], abs=1e-6)


def test_inputs_keep_the_rate_limit_in_the_loop():
    """The arm at a known payload (the rate-limited law cannot undo a wrong first guess of it: the arm falls)."""
    va = scenarios.paper_va()
    rho = 0.05
    c = dataclasses.replace(va.controller("mpc"), rate_limit=rho, estimator=None, payload=0.35)
    r = simulate(va.plant, c, **dict(va.simulation_kwargs(), duration=30.0, payload=0.35))
    assert r.ok
    held = r.u_cmd[:-1:20]  # one decision every 20 samples, held in between
    np.testing.assert_array_equal(r.u_cmd[:-1].reshape(-1, 20), np.repeat(held[:, None], 20, axis=1))
    steps = np.abs(np.diff(held))
    assert steps.max() <= rho * 0.02 * (1 + 1e-9) and steps.max() >= rho * 0.02 * (1 - 1e-9)  # active, honoured


def test_inputs_keep_the_limits_in_the_loop():
    servo = pc.DCServo(input_min=-3.0, input_max=3.0)
    c = MPC(model=servo, payload=0.03, input_rate_weight=1e-3, velocity_weight=1e-3)
    steps = Schedule.every(10.0, [1.5, 0.5])
    r = simulate(servo, c, duration=20.0, payload=0.03, setpoint=steps, prefilter_frequency=0.0)  # raw steps
    assert r.ok and abs(r.e[-1]) < 1e-3
    # active, and never beyond to rounding: the QP's bounds (DAQP's solution within 1e-12), not the loop's clipping
    assert -3.0 - 1e-12 <= r.u_cmd.min() < -3.0 + 1e-9 and 3.0 - 1e-9 < r.u_cmd.max() <= 3.0 + 1e-12


def _members():
    rng = np.random.default_rng(5)
    out = []
    for i in range(9):
        t_sw = 0.5 + 2.0 * rng.random()
        m = dict(payload=Schedule((0.0, t_sw), (float(rng.uniform(0.35, 1.9)), float(rng.uniform(0.35, 1.9)))))
        if i % 3 == 0:
            m["setpoint"] = Schedule((0.0, 0.7), (1.3, float(rng.uniform(1.0, 2.0))))
        if i % 4 == 1:
            m["plant"] = pc.DelftArm(spring_constant=float(rng.uniform(450.0, 600.0)))
        out.append(m)
    return out


def test_batch_equals_single_runs_bitwise():
    """Lanes and threads mixed with nominal, adaptive, rate-limited and other-horizon instances."""
    va = scenarios.paper_va()
    base = va.controller("mpc")
    kinds = [base, dataclasses.replace(base, estimator=None), dataclasses.replace(base, rate_limit=2.0),
             dataclasses.replace(base, horizon=7, reference_prediction="held")]  # fmt: skip
    members = [dict(m, controller=kinds[i % len(kinds)]) for i, m in enumerate(_members())]
    kw = va.simulation_kwargs()
    kw.update(duration=4.0, output_disturbance=Schedule.pulse(1.3, 1.4, 0.2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # payloads near the paper's range's edge
        out = simulate_batch(va.plant, base, members, threads=2, **kw)
        for i, member in enumerate(members):
            member = dict(member)
            one = dict(kw, **member)
            single = simulate(one.pop("plant", va.plant), one.pop("controller"), **one)
            assert out.status[i] == single.status
            np.testing.assert_array_equal(out.metrics[i], list(single.metrics.as_dict().values()))
            np.testing.assert_array_equal(out.final_states[i][: single.controller_state.size], single.controller_state)
    assert out.ok.sum() >= len(members) - 2


def test_adaptive_estimate_converges_and_beats_the_nominal_model():
    va = scenarios.paper_va()
    kw = dict(va.simulation_kwargs(), duration=12.0, payload=1.6)
    adaptive = simulate(va.plant, va.controller("mpc"), record_weights=True, **kw)
    nominal = simulate(va.plant, dataclasses.replace(va.controller("mpc"), estimator=None), **kw)
    m_hat = adaptive.weights[:, 0]
    assert m_hat[0] == 1.175 and m_hat[-1] == pytest.approx(1.6, rel=0.01)
    assert adaptive.metrics.iae < 0.5 * nominal.metrics.iae
    # without an estimator the payload stays at the nominal one: the middle of the arm's range, the servo's default
    assert nominal.controller_state[0] == 1.175 and MPC(model=pc.DCServo()).nominal_payload() == 0.03


def test_bad_parameters_are_refused_by_name():
    for kw, match in [
        (dict(horizon=0), "horizon=0"), (dict(horizon=201), "horizon=201"), (dict(horizon=2.5), "horizon=2.5"),
        (dict(decision_interval=0.0), "decision_interval"), (dict(error_weight=-1.0), "error_weight"),
        (dict(error_weight=0.0, velocity_weight=0.0), "error_weight=0.0"), (dict(input_rate_weight=0.0),
        "input_rate_weight"), (dict(rate_limit=0.0), "rate_limit=0.0"), (dict(reference_prediction="cubic"),
        "reference_prediction='cubic'"), (dict(payload=0.0), "payload=0.0 is not allowed with the model DelftArm"),
        (dict(estimator=pe.PayloadEstimator(), payload=1.0), "payload=1.0 with an estimator"),
        (dict(estimator=pe.PayloadEstimator(model=pc.DelftArm(spring_constant=500.0))), "estimator.model"),
        (dict(estimator=0.3), "estimator=0.3"), (dict(model=pc.DCServo(), order=3), "model has order 2"),
    ]:  # fmt: skip
        with pytest.raises(ValueError, match=match):
            MPC(**kw)
    with pytest.raises(ValueError, match=r"decision_interval=0.0025 is not allowed with sample_time=0.001"):
        simulate(pc.DelftArm(), MPC(decision_interval=0.0025), duration=1.0, x0=[1.5, 0.0])


def test_a_user_plant_gets_a_default_that_tracks():
    sys.path.insert(0, os.path.dirname(__file__))
    from test_plant_defaults import _joint

    joint = _joint()
    c = pc.laws.law("mpc").instance(joint)
    assert c.model is joint and c.estimator is None and c.payload == 0.0
    r = simulate(joint, c, duration=4.0, setpoint=1.0, payload=0.0)
    assert r.ok and abs(r.e[-1]) < 1e-3


def test_the_cli_runs_the_law(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "payloadctl", "simulate", "--scenario", "paper_va", "--controller", "mpc", "--set",
         "duration=5", "--out", str(tmp_path), "--no-figure"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    data = json.loads((tmp_path / "paper_va_mpc.json").read_text())
    assert "iae" in json.dumps(data)
    bad = subprocess.run(
        [sys.executable, "-m", "payloadctl", "simulate", "--scenario", "paper_va", "--controller", "mpc", "--set",
         "mpc.decision_interval=0.0015", "--set", "duration=1", "--out", str(tmp_path), "--no-figure"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2 and "decision_interval=0.0015" in bad.stderr and len(bad.stderr.splitlines()) == 1


_SCRIPT = r"""
import json, sys
import payloadctl as pc
from payloadctl import scenarios
out = {}
for sc in (scenarios.paper_va(), scenarios.paper_vb()):
    kw = dict(sc.simulation_kwargs(), duration=1.0)
    r = pc.simulate(sc.plant, sc.controller("mpc"), record_weights=True, **kw)
    out[sc.name] = {"u": r.u.tolist(), "m": list(r.metrics.as_dict().values()), "w": r.weights.tolist()}
json.dump(out, sys.stdout)
"""


def test_plain_python_gives_the_compiled_numbers():
    runs = []
    for extra in ({}, {"NUMBA_DISABLE_JIT": "1"}):
        env = dict(os.environ, **extra)
        p = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True, env=env, check=True)
        runs.append(json.loads(p.stdout))
    for name in ("paper_va", "paper_vb"):
        for key in ("u", "m", "w"):
            np.testing.assert_allclose(runs[0][name][key], runs[1][name][key], rtol=1e-9, atol=1e-12)


def test_without_the_solver_the_law_is_refused_before_a_run():
    script = (
        "import sys; sys.modules['daqp'] = None\n"
        "from payloadctl import registry\nfrom payloadctl.controllers.mpc import MPC\n"
        "print('mpc' in registry.scenario('paper_va').controller_names)\n"
        "try:\n    MPC()\nexcept ValueError as exc:\n    print(exc)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert lines[0] == "False" and lines[1].endswith('allowed: pip install "payloadctl[mpc]"')
