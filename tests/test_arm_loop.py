"""The arm's closed loop (``arms/_loop.py``) against a numpy transcription, and its batches against single runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

from payloadctl.arms import planar_2link
from payloadctl.arms.control import ArmController, ArmScenario, Structure, run_arm_batch, simulate_arm
from payloadctl.arms.scenarios import CASES, arm_scenario, compare_arms, feasible, random_arm_scenarios
from payloadctl.controllers import PID, AdaptiveFuzzy, ComputedTorque, SlidingMode
from payloadctl.schedules import Schedule

ARM = planar_2link(tool_offset=(0.05, 0.0, 0.0))
TS = 1e-3


def _pid(j):
    return PID(proportional_gain=300 * j, integral_gain=900 * j, derivative_gain=30 * j, derivative_filter=0.01,
               tracking_time=0.05, initial_integral=0.0)  # fmt: skip


PIDS = ArmController((_pid(1.0), _pid(0.15)))


def _scenario(controller=PIDS, payload=None, duration=0.4, **kw):
    """A short run with step set-points; the tool's error bound off (these tests check the loop's arithmetic)."""
    sp = (Schedule((0.0, 0.05), (0.0, 0.6)), Schedule((0.0, 0.1), (0.0, -0.8)))
    pay = Schedule((0.0, 0.2), (0.0, 1.5)) if payload is None else payload
    kw.setdefault("max_tool_error", np.inf)
    return ArmScenario(arm=ARM, controller=controller, setpoints=sp, payload=pay, duration=duration, **kw)


def _reference_run(sc: ArmScenario, torque):
    """The loop in numpy: exact prefilter by expm, RK4 of ``SerialArm.forward_dynamics`` split at payload switches,
    ``torque(k, x, ref, state) -> (tau, state)`` the controller."""
    n, Ts, N = sc.arm.dof, sc.sample_time, sc.samples
    w = sc.prefilter_frequency
    A = np.array([[0.0, 1.0], [-w * w, -2 * w]])
    E = expm(A * Ts)
    z = np.array([[sc.x0[j], sc.x0[n + j]] for j in range(n)])
    x = np.array(sc.x0, float)
    qs, state = [x[:n].copy()], None
    switches = [t for t in sc.payload.times[1:]]

    def f(x, tau, m):
        return np.r_[x[n:], sc.arm.forward_dynamics(x[:n], x[n:], tau, m)]

    def rk4(x, tau, m, h):
        k1 = f(x, tau, m)
        k2 = f(x + 0.5 * h * k1, tau, m)
        k3 = f(x + 0.5 * h * k2, tau, m)
        k4 = f(x + h * k3, tau, m)
        return x + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)

    for k in range(N):
        t, t1 = k * Ts, (k + 1) * Ts
        r = np.array([s(t + 1e-12).item() for s in sc.setpoints])
        ref = np.array([[z[j, 0], z[j, 1], -(w * w) * (z[j, 0] - r[j]) - 2 * w * z[j, 1]] for j in range(n)])
        tau, state = torque(k, x, ref, state)
        tau = np.clip(tau, -sc.arm.torque_limit, sc.arm.torque_limit)
        cuts = [t] + [s for s in switches if t + 1e-12 < s < t1 - 1e-12] + [t1]
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            x = rk4(x, tau, sc.payload(a + 1e-12).item(), b - a)
        for j in range(n):
            z[j] = r[j] * np.array([1.0, 0.0]) + E @ (z[j] - r[j] * np.array([1.0, 0.0]))
        qs.append(x[:n].copy())
    return np.array(qs)


def _decentralised(laws):
    def torque(k, x, ref, states):
        n = len(laws)
        states = [law.init_state() for law in laws] if states is None else states
        out, new = np.empty(n), []
        for j, law in enumerate(laws):
            lim = ARM.torque_limit[j]
            u, s = law.step(np.array([x[j], x[n + j]]), ref[j], states[j], sample_time=TS, input_limits=(-lim, lim))
            out[j] = u
            new.append(s)
        return out, new

    return torque


def test_decentralised_pid_matches_a_numpy_transcription():
    sc = _scenario()
    run = simulate_arm(sc)
    assert run.result.status[0] == 0
    ref = _reference_run(sc, _decentralised(PIDS.joints))
    np.testing.assert_allclose(run.q, ref, rtol=0, atol=1e-10)
    assert np.max(np.abs(run.q[-1] - run.q[0])) > 0.3  # the arm moved


def test_payload_switch_inside_a_sample_is_exact():
    sc = _scenario(payload=Schedule((0.0, 0.1234567), (0.3, 2.5)), duration=0.3)
    run = simulate_arm(sc)
    ref = _reference_run(sc, _decentralised(PIDS.joints))
    np.testing.assert_allclose(run.q, ref, rtol=0, atol=1e-10)
    late = _reference_run(
        dataclass_replace(sc, payload=Schedule((0.0, 0.124), (0.3, 2.5))), _decentralised(PIDS.joints)
    )
    assert np.max(np.abs(late - ref)) > 1e-9  # the split matters at this resolution


def dataclass_replace(sc, **kw):
    import dataclasses

    return dataclasses.replace(sc, **kw)


@pytest.mark.parametrize("payload", [None, 0.5])
def test_computed_torque_is_inverse_dynamics_of_the_pd_acceleration(payload):
    kp, kd = 400.0, 40.0
    ctl = ArmController((ComputedTorque(feedback=(kd, kp)),) * 2, Structure.COMPUTED_TORQUE, payload)
    sc = _scenario(ctl)

    def torque(k, x, ref, state):
        q, dq = x[:2], x[2:]
        v = ref[:, 2] + kd * (ref[:, 1] - dq) + kp * (ref[:, 0] - q)
        m = sc.payload(k * TS + 1e-12).item() if payload is None else payload
        return ARM.inverse_dynamics(q, dq, v, m) + ARM.damping * dq, None

    run = simulate_arm(sc)
    np.testing.assert_allclose(run.q, _reference_run(sc, torque), rtol=0, atol=1e-10)
    # the oracle: e'' + kd e' + kp e = 0 with e(0) = e'(0) = 0 up to the zero-order hold (O(Ts) per sample); with
    # the wrong payload (0.5 kg, the true one 1.5 kg after 0.2 s) the error is ten times larger
    err = np.max(np.abs(run.q - run.q_ref))
    assert err < 1e-4 if payload is None else err > 1e-3


def test_gravity_compensation_adds_the_model_gravity():
    ctl = ArmController((_pid(1.0), _pid(0.15)), Structure.GRAVITY_COMPENSATION, 0.7)
    sc = _scenario(ctl)
    pid = _decentralised(ctl.joints)

    def torque(k, x, ref, states):
        g = ARM.bias(x[:2], np.zeros(2), 0.7)
        states = [law.init_state() for law in ctl.joints] if states is None else states
        out, new = np.empty(2), []
        for j, law in enumerate(ctl.joints):
            lim = ARM.torque_limit[j]
            u, s = law.step(np.array([x[j], x[2 + j]]), ref[j], states[j], sample_time=TS,
                            input_limits=(-lim - g[j], lim - g[j]))  # fmt: skip
            out[j] = u + g[j]
            new.append(s)
        return out, new

    del pid
    run = simulate_arm(sc)
    np.testing.assert_allclose(run.q, _reference_run(sc, torque), rtol=0, atol=1e-10)


def test_tool_error_is_the_distance_of_the_tool_points():
    run = simulate_arm(_scenario())
    for k in (0, 57, 250, 400):
        d = np.linalg.norm(ARM.tool_position(run.q[k]) - ARM.tool_position(run.q_ref[k]))
        assert run.tool_error[k] == pytest.approx(d, rel=1e-9, abs=1e-13)
    assert run.result.tool_max_error[0] == pytest.approx(np.max(run.tool_error), rel=1e-12)


@pytest.mark.parametrize("lanes", [1, 4, 16])  # 4: a full group and a group of one lane and three repeats; 16: the
# loop the commands run for 32 runs or more (one group, 11 lanes repeating the last scenario)
def test_batch_lanes_equal_single_runs(lanes):
    masses = [0.0, 1.0, 3.0, 40.0, 2.0]  # 40 kg at the tool: joint 1 cannot hold it (a run that ends early)
    scen = [_scenario(payload=Schedule((0.0, 0.2), (0.0, m)), duration=0.5, max_error=0.5) for m in masses]
    gains = [ArmController((_pid(1.0 + 0.1 * i), _pid(0.15))) for i in range(len(masses))]
    scen = [dataclass_replace(s, controller=c) for s, c in zip(scen, gains, strict=True)]
    batch, rec = run_arm_batch(scen, record=True, lanes=lanes, threads=2)
    assert batch.status[3] != 0 and np.all(batch.status[[0, 1, 2, 4]] == 0)
    for i, s in enumerate(scen):
        one = simulate_arm(s)
        np.testing.assert_array_equal(batch.metrics[i], one.result.metrics[0])
        np.testing.assert_array_equal(batch.status[i], one.result.status[0])
        np.testing.assert_array_equal(batch.last[i], one.result.last[0])
        np.testing.assert_array_equal(rec[0][i, :, :2], one.q)
        assert batch.tool_mean_error[i] == one.result.tool_mean_error[0] or np.isnan(batch.tool_mean_error[i])


def test_divergence_retires_every_joint_and_reports_why():
    sc = _scenario(payload=Schedule((0.0, 0.2), (0.0, 40.0)), duration=1.0, max_error=0.5)
    run = simulate_arm(sc)
    assert run.result.status[0] == 3  # ERROR_BOUND
    k = run.result.last[0]
    assert np.all(np.isnan(run.result.metrics[0])) and np.isnan(run.result.tool_max_error[0])
    assert np.all(np.isfinite(run.q[: k + 1])) and np.all(np.isnan(run.q[k + 2 :]))


def test_bad_input_is_a_one_line_error():
    with pytest.raises(ValueError, match="one law class"):
        ArmController((_pid(1.0), SlidingMode(nominal_plant=None)))
    with pytest.raises(ValueError, match="model plant"):
        ArmController((ComputedTorque(),) * 2)  # its DelftArm model, outside computed torque
    with pytest.raises(ValueError, match="structure="):
        ArmController(PIDS.joints, structure=7)
    with pytest.raises(ValueError, match="3 joint laws; allowed: 2"):
        _scenario(ArmController((_pid(1.0),) * 3))
    with pytest.raises(ValueError, match="setpoints has 1"):
        ArmScenario(arm=ARM, controller=PIDS, setpoints=(0.0,))
    with pytest.raises(ValueError, match=r"scenarios\[1\].sample_time"):
        run_arm_batch([_scenario(), _scenario(sample_time=2e-3)])
    with pytest.raises(ValueError, match="allowed: one law and structure"):
        run_arm_batch([_scenario(), _scenario(ArmController((SlidingMode(nominal_plant=None),) * 2))])
    weak = dataclass_replace(ARM, torque_limit=(10.0, 10.0))
    with pytest.raises(ValueError, match=r"scenarios\[1\].arm differs .* in its torque_limit"):
        run_arm_batch([_scenario(), dataclass_replace(_scenario(), arm=weak)])
    with pytest.raises(ValueError, match="allowed: two_link_payload, six_joint_payload"):
        arm_scenario("three_link")


@pytest.mark.parametrize("name, controller", [("two_link_payload", "smc"), ("six_joint_payload", "ct_oracle")])
def test_shipped_scenarios_complete_and_track(name, controller):
    assert set(CASES) == {"two_link_payload", "six_joint_payload"}
    run = simulate_arm(arm_scenario(name, controller))
    assert run.result.status[0] == 0
    assert run.result.tool_mean_error[0] < (0.05 if controller == "smc" else 1e-4)


def test_oracle_computed_torque_beats_the_nominal_one_on_monte_carlo():
    league = compare_arms("two_link_payload", ("ct_oracle", "ct_nominal"), runs=12, seed=3)
    names = [r["controller"] for r in league.rows]
    assert names.index("ct_oracle") < names.index("ct_nominal")
    assert all(r["runs"] == 12 for r in league.rows)


def test_random_scenarios_share_draws_across_controllers_and_feasibility_is_physics():
    a = random_arm_scenarios("two_link_payload", "smc", 5, seed=1)
    b = random_arm_scenarios("two_link_payload", "pid", 5, seed=1)
    assert [s.payload for s in a] == [s.payload for s in b]
    assert all(feasible(s) for s in a)
    heavy = dataclass_replace(a[0], payload=Schedule((0.0, 1.0), (0.0, 50.0)))
    assert not feasible(heavy)


def test_no_jit_path_equals_the_compiled_loop():
    code = (
        "import json;"
        "from tests.test_arm_loop import _scenario, simulate_arm;"
        "r = simulate_arm(_scenario(duration=0.03));"
        "print(json.dumps(r.q.tolist()))"
    )
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, check=True, text=True)
    q = np.array(json.loads(out.stdout.strip().splitlines()[-1]))
    np.testing.assert_allclose(q, simulate_arm(_scenario(duration=0.03)).q, rtol=0, atol=1e-12)


def test_afc_per_joint_adapts():
    sc = arm_scenario("two_link_payload", "afc")
    run = simulate_arm(sc)
    w0 = np.concatenate([law.init_state() for law in sc.controller.joints])
    assert not np.allclose(run.result.final_state[0].ravel(), w0)
    assert isinstance(sc.controller.joints[0], AdaptiveFuzzy)
