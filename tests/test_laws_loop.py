"""The baseline laws in the simulation loop: registered, single runs equal to batch lanes, compiled equal to
plain Python, mixed in one batch, and a full run of each on the paper's scenarios."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

import payloadctl as pc
from payloadctl import registry, scenarios
from payloadctl.experiments import PAPER_CONTROLLERS
from payloadctl.laws import one_joint
from payloadctl.schedules import Schedule
from payloadctl.simulation import simulate, simulate_batch

# every one-joint law of the one list but the paper's two (tested on their own in test_simulation and others)
# (and but the two-input law, which needs the full joint: tests/test_dual.py)
LAWS = tuple(s.name for s in one_joint() if s.name not in PAPER_CONTROLLERS and s.name != "dual")
DURATION = 2.0


def test_every_law_is_registered_and_in_both_paper_scenarios():
    for name in LAWS:
        cls = registry.controller_class(name)
        for scen in (scenarios.paper_va(), scenarios.paper_vb()):
            c = scen.controller(name)
            assert isinstance(c, cls)
            assert c.kernels.__name__ == cls.__module__
    assert scenarios.paper_va().controller("ct_oracle").payload_known
    assert not scenarios.paper_va().controller("ct_nominal").payload_known


def _common(scenario):
    kw = scenario.simulation_kwargs()
    kw["duration"] = DURATION
    kw["output_disturbance"] = Schedule.pulse(1.3, 1.4, 0.2)
    return kw


def _members(count=11):
    """More members than one small group of lanes: payload and set-point switches inside samples, perturbed
    plants."""
    rng = np.random.default_rng(11)
    out = []
    for i in range(count):
        t_sw = 0.3 + 1.4 * rng.random()
        m = dict(payload=Schedule((0.0, t_sw), (float(rng.uniform(0.35, 2.0)), float(rng.uniform(0.35, 2.0)))))
        if i % 3 == 0:
            m["setpoint"] = Schedule((0.0, float(0.2 + rng.random())), (1.2, float(rng.uniform(1.0, 2.0))))
        if i % 4 == 1:
            m["plant"] = pc.DelftArm(spring_constant=float(rng.uniform(450.0, 600.0)))
        out.append(m)
    return out


def _single(scenario, controller, member):
    kw = dict(_common(scenario))
    kw.update(member)
    return simulate(kw.pop("plant", scenario.plant), controller, **kw)


def _assert_same(out, i, single):
    assert out.status[i] == single.status, i
    if single.ok:
        np.testing.assert_allclose(out.metrics[i], list(single.metrics.as_dict().values()), rtol=1e-12, atol=1e-15)
    size = single.controller_state.size
    np.testing.assert_allclose(out.final_states[i][:size], single.controller_state, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", LAWS)
def test_single_runs_equal_batch_lanes(name):
    va = scenarios.paper_va()
    members = _members()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # payloads outside the paper's range
        out = simulate_batch(va.plant, va.controller(name), members, threads=2, **_common(va))
        assert out.ok.sum() >= len(members) - 2
        for i, member in enumerate(members):
            _assert_same(out, i, _single(va, va.controller(name), member))


def test_laws_mixed_in_one_batch_each_get_their_single_run():
    va = scenarios.paper_va()
    names = ("pid", "payload_est", "ct_oracle", "pid", "robust_afc", "payload_est")
    members = [dict(m, controller=va.controller(n)) for m, n in zip(_members(len(names)), names, strict=True)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = simulate_batch(va.plant, va.controller("smc"), members, threads=2, **_common(va))
        for i, member in enumerate(members):
            member = dict(member)
            _assert_same(out, i, _single(va, member.pop("controller"), member))


_JIT_SCRIPT = r"""
import json, sys
import payloadctl as pc
from payloadctl import scenarios
from payloadctl.schedules import Schedule
out = {}
for scen in (scenarios.paper_va(), scenarios.paper_vb()):
    kw = scen.simulation_kwargs()
    kw["duration"] = 1.5
    if scen.name == "paper_va":
        kw["payload"] = Schedule((0.0, 0.7), (0.35, 1.6))
        kw["output_disturbance"] = Schedule.pulse(1.0, 1.1, 0.2)
    for name in sys.argv[1].split(","):
        r = pc.simulate(scen.plant, scen.controller(name), record_weights=True, **kw)
        out[scen.name + "/" + name] = {"x": r.x.tolist(), "u": r.u.tolist(), "w": r.weights.tolist(),
                                       "m": list(r.metrics.as_dict().values())}
json.dump(out, sys.stdout)
"""


def _run(env_extra):
    env = dict(os.environ, **env_extra)
    p = subprocess.run(
        [sys.executable, "-c", _JIT_SCRIPT, ",".join(LAWS)], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(p.stdout)


# Laws that amplify rounding: the adaptive gain's sgn(|sigma| - epsilon) and super-twisting's sgn(sigma) and
# |sigma|^(1/2) are discontinuous or not Lipschitz at a switch, so a last-bit difference (the compiled loop fuses
# multiply-adds) can flip a switch; the payload estimator's regressor is a forward difference over dm = 1e-6 m,
# which scales a last-bit difference of f, g by 1e6. Measured (x, any signal): adaptive_smc 4.5e-3 rad, 1e-2;
# st_smc 4.6e-12 rad, 5.3e-11; payload_est 8.2e-12 rad, 7.1e-11. The shipped V-A policy is a high-gain law (its input
# chatters between the limits) whose network sums hundreds of products, each fused or not: x 9.2e-10 rad, its state
# 4.6e-9, metrics 7.6e-10 relative (V-B: 1.3e-13). MPC runs payload_est's estimator (its QP is built without
# fast-math). Bounds (signals, metrics relative) for them; every other law to 1e-12.
LOOSE = {
    "adaptive_smc": (2e-2, 0.2),
    "st_smc": (1e-8, 1e-8),
    "payload_est": (1e-9, 1e-9),
    "policy": (5e-8, 1e-8),
    "mpc": (1e-9, 1e-9),
}


def _compare(jit, py):
    assert set(jit) == set(py) and len(jit) == 2 * len(LAWS)
    for key in jit:
        tol, rtol = LOOSE.get(key.split("/")[1], (1e-12, 1e-12))
        for signal in ("x", "u", "w"):
            a, b = np.array(jit[key][signal], dtype=float), np.array(py[key][signal], dtype=float)
            np.testing.assert_allclose(a, b, rtol=tol, atol=tol, err_msg=f"{key} {signal}")
        np.testing.assert_allclose(jit[key]["m"], py[key]["m"], rtol=rtol, atol=1e-12, err_msg=f"{key} metrics")


def test_compiled_path_equals_plain_python_path():
    _compare(_run({}), _run({"NUMBA_DISABLE_JIT": "1"}))


# one full run of each law on each paper scenario: status and bounds on the error (regression, loose on purpose)
BOUNDS = {
    # name: (V-A max|e| rad, V-A IAE rad, V-B max|e| rad, V-B IAE rad), about 1.5 times the runs of December 2026
    "pid": (0.13, 0.0055, 0.15, 0.0052),
    "ct_oracle": (0.11, 3.2e-4, 5e-4, 2e-5),
    "ct_nominal": (0.26, 0.16, 5e-4, 2e-5),
    "st_smc": (0.18, 6.2e-4, 1e-4, 1e-5),
    "adaptive_smc": (0.15, 0.0033, 2e-4, 1e-5),
    "robust_afc": (0.35, 0.033, 0.0065, 1.7e-4),
    "payload_est": (0.23, 0.0056, 0.04, 1e-4),
    "policy": (0.15, 0.0047, 0.0041, 7.5e-4),  # the shipped policies of payloadctl/policies
    "mpc": (0.23, 0.0049, 0.042, 2.9e-4),  # adaptive, payload_est's estimator
}


@pytest.fixture(scope="module")
def paper_runs():
    out = {}
    for scen in (scenarios.paper_va(), scenarios.paper_vb()):
        for name in LAWS:
            out[scen.name, name] = scen.simulate(name, record_weights=name == "payload_est")
    return out


@pytest.mark.parametrize("name", LAWS)
def test_each_law_runs_the_paper_scenarios(paper_runs, name):
    va_max, va_iae, vb_max, vb_iae = BOUNDS[name]
    for scen, max_e, iae in (("paper_va", va_max, va_iae), ("paper_vb", vb_max, vb_iae)):
        r = paper_runs[scen, name]
        assert r.ok, (scen, r.message)
        # the plant's own error (the V-A measured output carries the 0.2 rad pulse, whatever the law)
        assert r.metrics.max_abs_state_error < max_e and r.metrics.iae_state < iae, (scen, r.metrics)
        assert np.all((r.u >= r.u.min()) & np.isfinite(r.u))
    va = paper_runs["paper_va", name]
    assert va.u.min() >= 0.02 and va.u.max() <= 0.20  # the arm's actuator limits


def test_payload_estimate_follows_the_payload_on_va(paper_runs):
    r = paper_runs["paper_va", "payload_est"]
    m_hat = r.weights[:, 0]
    # 2 s after each payload change (every 10 s) the estimate is within 2 % of the new payload
    for k in range(10):
        i = int(round((10.0 * k + 9.9) / 1e-3))
        assert m_hat[i] == pytest.approx(r.payload[i], rel=0.02), (k, m_hat[i], r.payload[i])
    # the plot of it
    from payloadctl.plotting.payload import plot_payload_estimate

    fig = plot_payload_estimate(r)
    top = fig.get_axes()[0]
    assert len(top.get_lines()) == 2 and math.isclose(top.get_lines()[1].get_ydata()[-1], m_hat[-1])
