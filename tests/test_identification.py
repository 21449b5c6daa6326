"""Payload identification on simulated logs (exact inverse dynamics + 1 % torque noise, 10 s at 1 kHz): batch
least squares, weighted least squares and the consistent estimate on the 2-link arm and the PUMA 560, the
excitation design, and the online estimator after a payload step."""

from __future__ import annotations

import numpy as np
import pytest

from payloadctl import arms
from payloadctl import identification as idf

LOAD = dict(mass=2.0, com=(0.03, -0.02, 0.04), inertia=np.diag([0.004, 0.006, 0.005]))


def _random_trajectory(n, seed, scale=0.3):
    rng = np.random.default_rng(seed)
    return idf.FourierTrajectory(np.zeros(n), scale * rng.normal(size=(n, 5)), scale * rng.normal(size=(n, 5)), 10.0)


def _log(arm, trajectory, noise=0.01, seed=1):
    load, pi = idf.tool_load(arm, **LOAD)
    log = idf.simulate_log(arm, trajectory, load, noise=noise, seed=seed)
    y = arm.payload_regressor(log.q, log.dq, log.ddq)
    return y, idf.payload_torque(arm, log.q, log.dq, log.ddq, log.tau), pi, log


def _errors(est, pi):
    """Relative mass error and largest centre-of-mass error (m) over the identified first moments."""
    com = [k - 1 for k in (1, 2, 3) if k in est.columns]
    return abs(est.mass - pi[0]) / pi[0], float(np.abs(est.com - pi[1:4] / pi[0])[com].max())


@pytest.fixture(scope="module")
def two_link_design():
    return idf.design_excitation(arms.planar_2link(), maxiter=8, samples=100)


def test_excitation_design_lowers_the_condition_number_within_its_limits(two_link_design):
    arm, d = arms.planar_2link(), two_link_design
    assert d.columns == (0, 1, 3, 6)  # planar arm: m, m c_x, m c_z, Iyy (joint axes along y)
    assert d.condition < d.start_condition
    q, dq, ddq = d.trajectory.evaluate(np.arange(100) * 0.1)  # the constraints hold at the design's instants
    assert np.all(np.abs(q - d.trajectory.q0) <= 1.0 + 1e-6) and np.all(np.abs(dq) <= 2.0 + 1e-6)
    assert np.all(np.abs(ddq) <= 10.0 + 1e-6)
    t = np.linspace(0, 10, 1001)
    q, dq, ddq = d.trajectory.evaluate(t)
    assert np.all(np.abs(q - d.trajectory.q0) <= 1.01)  # and nearly so between them
    expected = idf.condition_number(arm, d.trajectory, np.arange(100) * 0.1, d.columns)
    assert expected == pytest.approx(d.condition, rel=1e-9)
    # closed-form derivatives against central differences
    h = 1e-5
    qp, dqp, _ = d.trajectory.evaluate(t + h)
    qm, dqm, _ = d.trajectory.evaluate(t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), dq, atol=1e-6)
    np.testing.assert_allclose((dqp - dqm) / (2 * h), ddq, atol=1e-5)


def test_two_link_batch_estimates_meet_the_goals(two_link_design):
    arm = arms.planar_2link()
    y, b, pi, log = _log(arm, two_link_design.trajectory)
    assert log.t.shape == (10000,) and np.all(log.sigma > 0)
    for est in (idf.least_squares(y, b), idf.weighted_least_squares(y, b), idf.consistent_estimate(y, b)):
        mass_error, com_error = _errors(est, pi)
        assert mass_error < 0.01 and com_error < 2e-3, (est.method, mass_error, com_error)
    ls = idf.least_squares(y, b)
    assert ls.columns == (0, 1, 3, 6) and np.all(ls.std[[2, 4, 5, 7, 8, 9]] == 0.0)
    assert np.all(ls.std[[0, 1, 3, 6]] > 0.0)
    # the unidentified entries at zero make an inconsistent body; the semidefinite program's is consistent
    assert np.linalg.eigvalsh(idf.pseudo_inertia(ls.parameters)).min() < 0.0
    consistent = idf.consistent_estimate(y, b, solver="SCS")
    assert np.linalg.eigvalsh(idf.pseudo_inertia(consistent.parameters)).min() > -1e-6


def test_puma_batch_estimates_meet_the_goals():
    arm = arms.puma560()
    y, b, pi, _ = _log(arm, _random_trajectory(6, 0))
    wls = idf.weighted_least_squares(y, b)
    assert wls.columns == tuple(range(10))
    for est in (idf.least_squares(y, b), wls, idf.consistent_estimate(y, b)):
        mass_error, com_error = _errors(est, pi)
        assert mass_error < 0.01 and com_error < 2e-3, (est.method, mass_error, com_error)
    # the estimate's covariance describes its error: within 5 standard deviations
    assert np.all(np.abs(wls.parameters - pi) < 5 * wls.std + 1e-12)


def test_consistent_estimate_repairs_a_noisy_fit():
    """Few samples and 20 % noise: least squares gives a pseudo-inertia with a negative eigenvalue, the
    semidefinite program a positive semidefinite one with no worse a mass."""
    arm = arms.puma560()
    load, pi = idf.tool_load(arm, 0.5, (0.0, 0.0, 0.02), np.diag([1e-4, 1e-4, 2e-4]))
    log = idf.simulate_log(arm, _random_trajectory(6, 3), load, duration=0.5, noise=0.2, seed=4)
    y, b = arm.payload_regressor(log.q, log.dq, log.ddq), idf.payload_torque(arm, log.q, log.dq, log.ddq, log.tau)
    wls = idf.weighted_least_squares(y, b)
    assert np.linalg.eigvalsh(idf.pseudo_inertia(wls.parameters)).min() < 0.0
    est = idf.consistent_estimate(y, b)
    assert np.linalg.eigvalsh(idf.pseudo_inertia(est.parameters)).min() > -1e-7
    assert abs(est.mass - pi[0]) <= abs(wls.mass - pi[0]) + 0.02


@pytest.mark.parametrize("new_mass", [3.0, 1.3])
def test_online_estimate_follows_a_payload_step(two_link_design, new_mass):
    arm = arms.planar_2link()
    first, _ = idf.tool_load(arm, 1.0, (0.02, 0.0, 0.01), name="a")
    second, _ = idf.tool_load(arm, new_mass, (0.04, 0.0, -0.02), np.diag([0.003, 0.004, 0.003]), name="b")
    log = idf.simulate_log(arm, two_link_design.trajectory, [(0.0, first), (5.0, second)], noise=0.01, seed=2)
    y, b = arm.payload_regressor(log.q, log.dq, log.ddq), idf.payload_torque(arm, log.q, log.dq, log.ddq, log.tau)
    r = idf.online_estimate(y, b, log.sigma)
    mass = r.parameters[:, 0]
    step = int(np.searchsorted(log.t, 5.0))
    changes = log.t[r.detections]
    assert changes[0] < 0.01  # the zero start is a change too
    later = changes[changes > 0.5]
    assert later.size == 1 and 5.0 <= later[0] <= 5.5  # detected, once, within 0.5 s, no false alarm
    off = np.flatnonzero(np.abs(mass[step:] - new_mass) > 0.05 * new_mass)
    settle = (off[-1] + 1) / 1000.0 if off.size else 0.0
    assert settle <= 0.5
    assert np.all(np.abs(mass[1000:step] - 1.0) < 0.05)


def test_bad_input_names_the_parameter():
    arm = arms.planar_2link()
    with pytest.raises(ValueError, match="harmonics=0 is not allowed"):
        idf.design_excitation(arm, harmonics=0)
    with pytest.raises(ValueError, match=r"period=-1.0 is not allowed; allowed: a number > 0 s"):
        idf.FourierTrajectory(np.zeros(2), np.zeros((2, 1)), np.zeros((2, 1)), -1.0)
    with pytest.raises(ValueError, match=r"y, tau_p have shapes \(3, 2, 10\), \(3, 3\)"):
        idf.least_squares(np.zeros((3, 2, 10)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="columns=\\(\\) is not allowed"):
        idf.least_squares(np.zeros((3, 2, 10)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"solver='MOSEK' is not allowed; allowed: CLARABEL, SCS"):
        idf.consistent_estimate(np.zeros((3, 2, 10)), np.zeros((3, 2)), solver="MOSEK")
    with pytest.raises(ValueError, match=r"forgetting=1.5 is not allowed; allowed: a number in \(0, 1\]"):
        idf.online_estimate(np.ones((3, 2, 10)), np.zeros((3, 2)), [1.0, 1.0], forgetting=1.5)
    with pytest.raises(ValueError, match="noise=-0.1 is not allowed"):
        idf.simulate_log(arm, _random_trajectory(2, 0), None, noise=-0.1)


def test_identify_command_writes_the_estimate_residuals_and_figure(tmp_path, capsys):
    import json

    from payloadctl.cli import main

    out = tmp_path / "out"
    code = main(["identify", "--scenario", "two_link_payload", "--out", str(out), "--duration", "2", "--maxiter", "2"])
    assert code == 0
    data = json.loads((out / "estimate.json").read_text())
    assert data["parameters"][0] == "m" and data["truth"][0] == 2.0
    assert set(data["estimates"]) == {"ls", "wls", "consistent"}
    wls = data["estimates"]["wls"]
    assert wls["identified"] == [0, 1, 3, 6] and len(wls["covariance"]) == 10
    assert wls["mass_error_relative"] < 0.01 and wls["std"][0] > 0
    rows = (out / "residuals.csv").read_text().splitlines()
    assert rows[0] == "t,shoulder,elbow" and len(rows) == 2001
    assert (out / "estimate.csv").read_text().splitlines()[1].startswith("m,2.0,")
    assert (out / "identification.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wls" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "paper_vb"], "--scenario='paper_vb' is not allowed; allowed: two_link_payload, six_joint"),
        (["--scenario", "two_link_payload", "--noise", "nan"], "--noise=nan is not allowed"),
        (["--scenario", "two_link_payload", "--seed", "-1"], "--seed=-1 is not allowed"),
        (["--scenario", "two_link_payload", "--duration", "0"], "--duration=0.0 is not allowed"),
    ],
)
def test_identify_command_refuses_bad_input_in_one_line(tmp_path, capsys, args, message):
    from payloadctl.cli import main

    assert main(["identify", "--out", str(tmp_path), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_guide_code_runs_and_prints_what_the_page_shows():
    import contextlib
    import io
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "identification.rst").read_text()
    blocks = re.findall(r"\.\. code-block:: python\n\n((?:   .*\n|\n)+)", page)
    assert len(blocks) == 3
    ns: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for code in blocks:
            exec("\n".join(line[3:] for line in code.splitlines()), ns)
    assert out.getvalue() == "(0, 1, 3, 6) 2.0\n"
    assert "prints ``(0, 1, 3, 6) 2.0``" in page
