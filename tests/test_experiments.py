"""The paper's tables and claims as regression tests on the default scenarios, the CSV schema, diagnostics.

Each claim test asserts what payloadctl shows today, whether the paper's claim holds or not, so that a change
flipping it is noticed. Tolerances are explicit: relative bands of a few per cent on quantities that a sign
error (the arm falls) or a wrong unit (cm instead of m: a factor 1e4 in the effort) would miss by far. The tables'
numbers are pinned to their committed values (tests/data) to 1e-9, and checked against references that share no
code with the engine in ``test_independent.py``.
"""

import csv
import dataclasses
import io
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from payloadctl import experiments as ex
from payloadctl.scenarios import paper_va

DATA = Path(__file__).parent / "data"
RTOL = 0.05  # bands on our own numbers: loose enough for a re-optimised kernel, tight enough for units/signs


@pytest.fixture(scope="module")
def rep(reproduced):
    return reproduced  # one reproduce() per test process (conftest.py), shared with the other modules


def _claim(rep, key):
    return next(c for c in rep.claims if c.key == key)


# ------------------------------------------------------------------------------------------ tables
def test_paper_rows_are_as_printed():
    smc, afc = ex.PAPER_TABLE_I
    assert (smc.max_abs_error, smc.iae, smc.steady_state_error, smc.control_effort) == (0.19, 6.6e-3, 3.4e-3, 361.58)
    assert (afc.max_abs_error, afc.iae, afc.steady_state_error, afc.control_effort) == (0.53, 26.2e-3, 0.046e-3, 361.42)
    smc, afc = ex.PAPER_TABLE_III
    assert (smc.max_abs_error, smc.iae, smc.steady_state_error, smc.control_effort) == (0.12, 6.0e-3, 1.3e-3, 533.47)
    assert (afc.max_abs_error, afc.iae, afc.steady_state_error, afc.control_effort) == (0.23, 9.8e-3, 0.41e-3, 515.86)
    assert all(r.end_error is None and r.source == "paper" for r in ex.PAPER_TABLE_I + ex.PAPER_TABLE_III)


def test_tables_pair_paper_and_payloadctl_rows(rep):
    for table in (rep.table1, rep.table3):
        assert [(r.controller, r.source) for r in table.rows] == [
            ("smc", "paper"),
            ("smc", "payloadctl"),
            ("afc", "paper"),
            ("afc", "payloadctl"),
        ]
    assert rep.table1.effort_unit == "m^2 s" and rep.table3.effort_unit == "V^2 s"


def test_table_i_regression(rep):
    # the numbers themselves are pinned by test_tables_are_pinned_to_their_committed_values and the SMC's |e|end is
    # derived in test_independent.py; here what the table's columns say about each other
    smc = rep.table1.row("smc")
    # the paper's convention: e of the measured output, which carries the +0.2 rad pulse at 53 s, so the SMC's
    # max|e| is the pulse itself (the paper's 0.19 rad), at its first sample, off 0.2 rad by the plant's own error
    r = rep.va_results["smc"]
    k = int(np.argmax(np.abs(r.e)))
    assert r.t[k] == pytest.approx(53.0) and smc.max_abs_error == abs(r.e[k])
    assert abs(smc.max_abs_error - 0.2) <= abs(r.y_ref[k] - r.x[k, 0]) + 1e-12
    assert smc.max_abs_state_error < 0.5 * smc.max_abs_error  # the plant itself never strays by the pulse
    # the pulse lasts 0.1 s of 100: it raises IAE by at most 0.2 * 0.1 / 100 rad
    assert 0 <= smc.iae - smc.iae_state <= 0.2 * 0.1 / 100 + 1e-12


def test_table_iii_regression(rep):
    smc, afc = rep.table3.row("smc"), rep.table3.row("afc")
    # the SMC's nominal model is the exact servo: tracking to micro-radians, error at the numerical floor
    assert smc.max_abs_error < 1e-4 and smc.iae < 1e-5
    assert smc.steady_state_error < ex.ERROR_FLOOR and afc.steady_state_error < ex.ERROR_FLOOR
    # no noise, quantisation or output disturbance in paper_vb: both conventions agree
    assert (afc.max_abs_error, afc.iae) == (afc.max_abs_state_error, afc.iae_state)


@pytest.mark.parametrize("name, table", [("table1.csv", "table1"), ("table3.csv", "table3")])
def test_tables_are_pinned_to_their_committed_values(rep, name, table):
    """Every number of table1.csv and table3.csv equals its committed value (tests/data) to 1e-9 relative: the
    "Tables I and III unchanged" promise after a kernel change, checked. Regenerate the files with
    ``payloadctl reproduce --out tests/data`` only for a change that is meant to move them.

    Errors at the numerical floor (Table III: the AFC's |e|ss and |e|end of 1e-15 rad, rounding noise of the rest
    point that a re-ordered sum changes by 100 %, and the SMC's exact zeros) are held to an absolute 1e-12 rad
    instead: three orders below :data:`payloadctl.experiments.ERROR_FLOOR`, so a value that leaves the floor
    still fails. It widens the bound appreciably only for the SMC's max|e| and IAE of Table III (6.8e-6 and
    1.7e-7 rad), which it holds to 1.5e-7 and 6e-6 relative; above 1e-3 rad the 1e-9 relative bound is tighter."""
    committed = list(csv.DictReader(io.StringIO((DATA / name).read_text())))
    now = list(csv.DictReader(io.StringIO(getattr(rep, table).to_csv())))
    assert [r.keys() for r in now] == [r.keys() for r in committed]
    for want, got in zip(committed, now, strict=True):
        for key, value in want.items():
            if key in ("controller", "source") or value == "":
                assert got[key] == value, (name, key)
            else:
                assert float(got[key]) == pytest.approx(float(value), rel=1e-9, abs=1e-12), (
                    name,
                    want["controller"],
                    key,
                )


def test_arm_effort_is_in_square_metres_seconds(rep):
    # hand computation: holding the payload needs u = m g L / (K r) at any angle, so integral u^2 dt is about
    # sum over the 10 s payload intervals of 10 s * u_hold^2 (0.776 m^2 s); transients add a fraction of a per cent
    arm = rep.va.plant
    hold = sum(10.0 * arm.holding_input(m) ** 2 for m in rep.va.payload.values)
    assert hold == pytest.approx(0.776, rel=1e-3)
    for c in ("smc", "afc"):
        assert rep.table1.row(c).control_effort == pytest.approx(hold, rel=0.02)


def test_servo_effort_is_in_square_volts_seconds(rep):
    # at rest u = m_L g L R sin(x1) / K: 2.19 V * sin(set-point), each held 20 s (335.9 V^2 s)
    s = rep.vb.plant
    u1 = 0.03 * s.gravity * s.payload_distance * s.resistance / s.torque_constant
    hold = sum(20.0 * (u1 * math.sin(r)) ** 2 for r in rep.vb.setpoint.values)
    assert hold == pytest.approx(335.9, rel=1e-3)
    for c in ("smc", "afc"):
        assert rep.table3.row(c).control_effort == pytest.approx(hold, rel=0.03)


def test_csv_schema(rep):
    for table in (rep.table1, rep.table3):
        rows = list(csv.reader(io.StringIO(table.to_csv())))
        assert rows[0] == list(ex.CSV_COLUMNS)
        assert rows[0] == ["controller", "source", "max_abs_error", "iae", "steady_state_error", "end_error",
                           "control_effort", "max_abs_state_error", "iae_state", "steady_state_error_state",
                           "end_error_state"]  # fmt: skip
        body = rows[1:]
        assert [(r[0], r[1]) for r in body] == [(r.controller, r.source) for r in table.rows]
        for r, row in zip(body, table.rows, strict=True):
            assert len(r) == 11
            if row.source == "paper":
                assert r[5] == "" and r[7:] == [""] * 4
            for text, value in zip(r[2:], dataclasses.astuple(row)[2:], strict=True):
                assert (text == "" and value is None) or float(text) == value


def test_format_shows_both_sources(rep):
    text = rep.table1.format()
    assert "paper" in text and "payloadctl" in text and "m^2 s" in text and "361.6" in text


# ------------------------------------------------------------------------------------------ claims
def test_claim_smc_smaller_transient_error_in_va_holds(rep):
    s, a = rep.table1.row("smc"), rep.table1.row("afc")
    # measured output: both carry the 0.2 rad pulse at 53 s; the plant's own error shows the gap
    assert s.max_abs_error < 0.8 * a.max_abs_error and s.iae < 0.3 * a.iae
    assert s.max_abs_state_error < 0.6 * a.max_abs_state_error and s.iae_state < 0.3 * a.iae_state
    assert _claim(rep, "va_transient").holds


def test_claim_afc_smaller_steady_state_error_fails_in_va(rep):
    # |e|ss over the last 10 % of every interval: the AFC is still adapting after each payload change
    s, a = rep.table1.row("smc"), rep.table1.row("afc")
    assert a.steady_state_error > 1.2 * s.steady_state_error
    assert not _claim(rep, "va_steady_state").holds


def test_claim_afc_eventually_smaller_error_holds_in_va(rep):
    s, a = rep.table1.row("smc"), rep.table1.row("afc")
    assert a.end_error < 0.5 * s.end_error
    assert _claim(rep, "va_end_error").holds


def test_claim_afc_smaller_steady_state_error_in_vb_is_a_numerical_tie(rep):
    assert not _claim(rep, "vb_steady_state").holds
    assert not _claim(rep, "vb_end_error").holds
    assert "tie" in _claim(rep, "vb_steady_state").evidence


@pytest.mark.parametrize("table, key", [("table1", "va_effort"), ("table3", "vb_effort")])
def test_claim_nearly_equal_effort_afc_slightly_lower_holds(rep, table, key):
    s, a = getattr(rep, table).row("smc"), getattr(rep, table).row("afc")
    assert 0.0 < (s.control_effort - a.control_effort) / s.control_effort < 1e-3
    assert _claim(rep, key).holds


def test_claim_smc_converges_faster_in_vb_holds(rep):
    changes = [0.0, 20.0, 40.0, 60.0, 80.0]
    ts = ex.settling_times(rep.vb_results["smc"], changes, 1e-3)
    ta = ex.settling_times(rep.vb_results["afc"], changes, 1e-3)
    assert np.all(ts == 0.0)  # never leaves the 1 mrad band
    assert np.all(ta > 0.1) and np.all(ta < 5.0)
    assert _claim(rep, "vb_convergence").holds


def test_claim_smc_input_more_oscillatory_after_disturbance_holds(rep):
    tv_s = ex.input_variation(rep.va_results["smc"], 53.0, 58.0)
    tv_a = ex.input_variation(rep.va_results["afc"], 53.0, 58.0)
    assert tv_s == pytest.approx(0.367, rel=RTOL) and tv_a == pytest.approx(0.244, rel=RTOL)
    assert tv_s > 1.2 * tv_a
    assert _claim(rep, "va_disturbance").holds


@pytest.mark.parametrize("key, low, high", [("va_effort_value", 300.0, 1000.0), ("vb_effort_value", 1.2, 2.0)])
def test_claim_paper_effort_values_not_reproduced(rep, key, low, high):
    c = _claim(rep, key)
    assert not c.holds
    table, paper = (rep.table1, ex.PAPER_TABLE_I) if key.startswith("va") else (rep.table3, ex.PAPER_TABLE_III)
    for p in paper:
        assert low < p.control_effort / table.row(p.controller).control_effort < high
    # in centimetres the arm's effort would be 1e4 times ours: no unit reading gives 361.58 either
    assert table is rep.table3 or not 300 < 1e4 * table.row("smc").control_effort < 400


# --------------------------------------------------------------------------------------- diagnostics
def test_input_variation_and_settling_on_hand_made_signals():
    t = np.arange(11) * 0.1
    r = SimpleNamespace(t=t, u=np.array([0, 1, 0, 1, 0, 0, 0, 0, 0, 0, 0], float), e=np.zeros(11))
    assert ex.input_variation(r, 0.0, 0.5) == 4.0  # samples 0..4
    assert ex.input_variation(r, 0.4, 1.0) == 0.0
    r.e = np.array([0.5, 0.2, 0.01, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.2])
    np.testing.assert_allclose(ex.settling_times(r, [0.0, 0.5], 0.05), [0.2, math.nan], equal_nan=True)
    with pytest.raises(ValueError, match="start < end"):
        ex.input_variation(r, 1.0, 0.5)


def test_persistent_excitation_of_the_paper_basis(rep):
    basis = rep.va.controller("afc").basis
    t, eig = ex.excitation_spectrum(rep.va_results["afc"], basis, window=10.0)
    assert t[0] == pytest.approx(10.0) and t[-1] == pytest.approx(100.0)
    assert eig.shape == (t.size, basis.size)
    # the normalised basis sums to 1, so the trace (integral of |phi|^2) lies in [T0/11, T0]
    trace = eig.sum(axis=1)
    assert np.all(trace <= 10.0 + 1e-9) and np.all(trace >= 10.0 / 11 - 1e-9)
    _, alpha = ex.persistent_excitation(rep.va_results["afc"], basis, window=10.0)
    np.testing.assert_array_equal(alpha, eig[:, 0])
    # x1 stays in [pi/3, 5pi/6]: the memberships at 0 and pi are never excited (Definition 1 fails)
    assert np.all(alpha < 1e-8) and np.all(alpha > -1e-10)
    assert np.all(eig[:, -1] > 1.0)
    with pytest.raises(ValueError, match="window"):
        ex.persistent_excitation(rep.va_results["afc"], basis, window=1e3)


def test_gain_estimate_starts_at_the_initial_weights(rep):
    t, g_hat, g_true = ex.gain_estimate(rep.va_results["afc"], rep.va)
    assert t[0] == 0.0 and g_hat.shape == g_true.shape == t.shape
    assert g_hat[0] == pytest.approx(-226.59, rel=1e-9)  # normalised basis: g_hat(0) = w_g(0)
    assert g_true[0] == pytest.approx(rep.va.plant.g([math.pi / 2, 0.0], 0.35), rel=1e-12)
    assert np.all(g_hat <= -10.0 + 1e-9)  # the projection (Assumption 1 for a negative gain)
    unrecorded = dataclasses.replace(rep.va_results["afc"], weights=None)
    with pytest.raises(ValueError, match="record_weights"):
        ex.gain_estimate(unrecorded, rep.va)


def test_reproduce_raises_on_a_diverged_run():
    bad = dataclasses.replace(paper_va(), duration=5.0)
    bad = bad.with_controller("smc", dataclasses.replace(bad.controller("smc"), gain=0.0, nominal_drift=1e3))
    with pytest.raises(RuntimeError, match="diverged"):
        ex.reproduce(va=bad)


def test_effort_readings_scale_with_the_unit(rep):
    r = ex.effort_readings(rep.va_results["smc"])
    assert r["m^2 s"] == pytest.approx(rep.table1.row("smc").control_effort, rel=1e-9)
    assert r["cm^2 s"] == pytest.approx(1e4 * r["m^2 s"], rel=1e-12)
    assert r["m^2 per sample"] == pytest.approx(r["m^2 s"] / rep.va.sample_time, rel=1e-12)
    assert not any(340 < value < 380 for value in r.values())  # none of them gives the paper's 361.58


def test_markdown_table(rep):
    lines = rep.table3.to_markdown().splitlines()
    assert len(lines) == 6 and lines[1].count("---") == 11
    assert lines[2].startswith("| smc | paper | 0.12 |") and "max\\|e\\|" in lines[0]
