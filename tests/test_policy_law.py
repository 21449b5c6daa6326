"""The policy law: its network kernel against numpy, its file, its hold, and the shipped policies (no torch)."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import payloadctl as pc
from payloadctl import registry, scenarios
from payloadctl.controllers.policy import LearnedPolicy
from payloadctl.learning import network as nw
from payloadctl.learning.observation import BASE, ObservationSpec, softsign

SPEC = ObservationSpec.for_plant(pc.DelftArm(), hold=10)


@pytest.mark.parametrize("output", ["tanh", "clip"])
@pytest.mark.parametrize("hidden", [(), (16,), (16, 8)])
def test_the_kernel_network_equals_numpy(output, hidden):
    net = nw.Network.random(SPEC.size, hidden=hidden, seed=len(hidden), output=output, scale=2.0)
    obs = np.random.default_rng(1).uniform(-1, 1, (50, SPEC.size))
    a = nw.actions(net, obs)
    np.testing.assert_allclose(a, net(obs), rtol=1e-12, atol=1e-14)
    assert np.all(np.abs(a) <= 1.0) and (output == "tanh" or np.any(np.abs(a) == 1.0))


def test_the_policy_file_round_trips_and_is_written_atomically(tmp_path):
    net = nw.Network.random(SPEC.size, seed=3)
    path = nw.save(tmp_path / "p.npz", net, SPEC, meta={"how": "test"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.npz"]  # no temporary file left
    back, spec, meta = nw.load(path)
    assert spec == SPEC and meta == {"how": "test"} and back.output == net.output
    for a, b in zip(back.weights + back.biases, net.weights + net.biases, strict=True):
        np.testing.assert_array_equal(a, b)
    (tmp_path / "bad.npz").write_bytes(b"not a file")
    with pytest.raises(Exception, match="bad.npz|pickle|zip|load"):
        nw.load(tmp_path / "bad.npz")
    np.savez(tmp_path / "other.npz", x=np.zeros(2))
    with pytest.raises(ValueError, match="other.npz"):
        nw.load(tmp_path / "other.npz")


def test_one_sample_of_the_law_follows_the_observation_design():
    """By hand: the first decision's observation, its action, and the hold of the input over ``hold`` samples."""
    net = nw.Network.random(SPEC.size, hidden=(4,), seed=5, scale=0.5)
    law = LearnedPolicy(network=net, spec=SPEC)
    x, ref = np.array([1.5, 0.2]), np.array([1.6, 0.1, 0.3])
    obs = np.zeros(SPEC.size)
    e = ref[0] - x[0]
    obs[:BASE] = [softsign(e / 0.05), softsign((0.1 - 0.2) / 0.5), softsign((1.6 - math.pi / 2) / 1.0),
                  softsign(0.3 / 2.0), softsign(e / 1.0)]  # fmt: skip
    u_expected = 0.11 + 0.09 * float(net(obs))
    state = law.init_state()
    u, state = law.step(x, ref, state, sample_time=1e-3, input_limits=(0.02, 0.2))
    assert u == pytest.approx(u_expected, rel=1e-12)
    assert state[1] == pytest.approx(e) and state[2] == pytest.approx((u - 0.11) / 0.09)  # integral, action
    for _ in range(SPEC.hold - 1):  # held whatever the state does
        u2, state = law.step(x + 0.3, ref, state, sample_time=1e-3, input_limits=(0.02, 0.2))
        assert u2 == u
    u3, state = law.step(x + 0.3, ref, state, sample_time=1e-3, input_limits=(0.02, 0.2))
    assert u3 != u and state[0] == 1.0


def test_bad_parameters_name_the_field():
    net = nw.Network.random(SPEC.size)
    with pytest.raises(ValueError, match="network takes 13 inputs; allowed: 7"):
        LearnedPolicy(network=net, spec=replace(SPEC, history=1))
    with pytest.raises(ValueError, match="output_gain"):
        LearnedPolicy(network=net, spec=SPEC, output_gain=0.0)
    with pytest.raises(ValueError, match="output='relu' is not allowed"):
        nw.Network(net.weights, net.biases, "relu")
    with pytest.raises(ValueError, match="layer 1 takes"):
        nw.Network((np.zeros((4, 13)), np.zeros((1, 5))), (np.zeros(4), np.zeros(1)))


SHIPPED = [s for s in ("paper_va", "paper_vb") if LearnedPolicy.shipped(s) is not None]


def test_a_policy_is_shipped_for_va():
    assert "paper_va" in SHIPPED
    assert "policy" in registry.scenario("paper_va").controller_names


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_policy_runs_in_the_loop_without_torch_and_tracks(name):
    """The first 30 s of the scenario (two set-points and three payloads on V-A): completed, IAE below 0.02 rad (the
    paper's AFC reaches 0.031 on the whole of V-A), in a process where torch cannot be imported."""
    script = (
        "import sys; sys.modules['torch'] = None; sys.modules['stable_baselines3'] = None\n"
        "import payloadctl as pc; from payloadctl import registry\n"
        f"sc = registry.scenario({name!r}); kw = sc.simulation_kwargs(); kw['duration'] = 30.0\n"
        "r = pc.simulate(sc.plant, sc.controller('policy'), **kw); print(r.ok, r.metrics.iae)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    ok, iae = out.stdout.split()
    assert ok == "True" and float(iae) < 0.02, out.stdout


def test_the_policy_joins_the_scenarios_by_its_spec(tmp_path):
    sc = scenarios.paper_va()
    pol = sc.controller("policy")
    assert isinstance(pol, LearnedPolicy) and Path(pol.source).name == "paper_va.npz"
    assert pol.tunable() == {"output_gain": 1.0}
