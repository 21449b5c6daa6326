"""Bounds checked before any work, the loop's status semantics, and one-line errors for bad command lines."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import payloadctl as pc
from payloadctl._jit import python_function
from payloadctl.cli import main
from payloadctl.simulation import Status, _loop, simulate
from payloadctl.simulation.simulate import memory_budget


# ------------------------------------------------------------------------------------------- loop status
def _status(x, lo, hi):
    n = len(x)
    return python_function(_loop._state_status)(np.array(x, float), np.array(lo, float), np.array(hi, float), 0, 1, n)


def test_a_nonfinite_component_wins_over_an_out_of_bounds_one():
    lo, hi = [0.0, -10.0], [math.pi, 10.0]
    assert _status([1.0, 0.0], lo, hi) == _loop.OK
    assert _status([4.0, 0.0], lo, hi) == _loop.OUT_OF_BOUNDS
    assert _status([math.nan, 0.0], lo, hi) == _loop.NONFINITE_STATE
    # x1 out of bounds, then x2 non-finite: still non-finite (it was "out of bounds" when a later component won)
    assert _status([4.0, math.inf], lo, hi) == _loop.NONFINITE_STATE
    assert _status([math.inf, 20.0], lo, hi) == _loop.NONFINITE_STATE
    assert _status([4.0, 2e9], lo, hi) == _loop.NONFINITE_STATE  # beyond the blow-up bound


def test_max_error_is_checked_at_the_last_sample_too():
    """An arm that cannot hold 1.5 kg with u <= 0.10 m falls: its |y_r - x1| grows to the last sample. A bound
    between the last two samples' errors must flag the run at the last sample, N."""
    arm = dataclasses.replace(pc.DelftArm(), input_max=0.10)
    kw = dict(duration=0.3, x0=[math.pi / 2, 0.0], payload=1.5, setpoint=math.pi / 2, prefilter_frequency=0.0)
    free = simulate(arm, pc.SlidingMode(), **kw)
    assert free.ok
    state_error = np.abs(free.y_ref - free.x[:, 0])
    assert state_error[-1] > state_error[-2] > 0
    bound = 0.5 * (state_error[-1] + state_error[-2])
    flagged = simulate(arm, pc.SlidingMode(), max_error=bound, **kw)
    assert flagged.status is Status.ERROR_BOUND
    assert flagged.diverged_at == pytest.approx(0.3)
    assert np.isnan(flagged.metrics.iae)


# ------------------------------------------------------------------------------------------- bounds
def test_a_run_too_long_to_record_is_refused_before_anything_is_allocated():
    budget = memory_budget()
    with pytest.raises(ValueError, match=r"duration=1e\+07 s .* 10000000001 samples, .* GB; allowed: at most"):
        simulate(pc.DelftArm(), pc.SlidingMode(), duration=1e7, x0=[math.pi / 2, 0.0])
    assert 0 < budget < 2**50


def test_basis_components_beyond_the_order_are_refused():
    basis = pc.GaussianBasis(centres=(0.0, 1.0, 2.0), widths=(0.5, 0.5, 0.5), components=(2,))
    with pytest.raises(ValueError, match=r"basis.components=\(2,\) is not allowed for an order-2 controller"):
        pc.AdaptiveFuzzy(basis=basis, initial_g_weights=-20.0, gain_bound=10.0)


# ------------------------------------------------------------------------------------------- command line
def _bad_inputs(tmp: Path) -> list[list[str]]:
    afile = tmp / "afile"
    afile.write_text("x")
    sweep = tmp / "s.toml"
    sweep.write_text('[sweep]\nname = "s"\ncontroller = "smc"\nruns = 1\n[axes.controller.gain]\nvalues = [1.0]\n')
    sim = ["simulate", "--scenario", "paper_va", "--controller", "smc"]
    mc = ["montecarlo", "--scenario", "paper_va", "--runs", "3"]
    return [
        [*sim, "--set", "duration=1e7", "--out", str(tmp / "o1")],
        [*sim, "--set", "duration=1e9", "--out", str(tmp / "o2")],
        [*sim, "--set", "duration=-1"],
        [*sim, "--set", "smc.gain=-3"],
        [*sim, "--set", "nope=1"],
        [*sim, "--out", str(afile)],
        [*sim, "--out", str(afile / "sub")],
        [*sim, "--out", "/proc/payloadctl-cannot-be-made"],
        ["simulate", "--scenario", "nope", "--controller", "smc"],
        ["simulate", "--scenario", "paper_va", "--controller", "nope"],
        [*mc, "--out", str(afile / "sub")],
        [*mc, "--out", str(afile)],
        ["montecarlo", "--scenario", "paper_va", "--runs", "1000000000000"],
        ["montecarlo", "--scenario", "paper_va", "--runs", "0"],
        [*mc, "--seed", "-1"],
        [*mc, "--parameter-spread", "2"],
        ["sweep", str(sweep), "--out", str(afile)],
        ["sweep", str(sweep), "--out", str(afile / "sub")],
        ["sweep", str(tmp / "missing.toml")],
        ["reproduce", "--out", str(afile)],
        ["reproduce", "--out", str(afile / "sub" / "deeper")],
        ["nope"],
    ]


def test_every_bad_input_is_one_line_and_exit_code_2_before_any_work(tmp_path, capsys):
    cases = _bad_inputs(tmp_path)
    for argv in cases:
        assert main(argv) == 2, argv
        captured = capsys.readouterr()
        assert captured.out == "", (argv, captured.out)  # nothing ran: no progress, no table
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("payloadctl: error: "), (argv, captured.err)
    # nothing was written (checking --out may leave an empty folder it created)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["afile", "s.toml"]
    assert len(cases) == 22


def test_an_oserror_anywhere_is_one_line(monkeypatch, tmp_path, capsys):
    from payloadctl.cli import reproduce_cmd

    def broken(args):
        raise PermissionError(13, "Permission denied", str(tmp_path / "x"))

    monkeypatch.setattr(reproduce_cmd, "run", broken)
    assert main(["reproduce", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"payloadctl: error: Permission denied ({tmp_path / 'x'})"]


def test_memory_errors_are_one_line(monkeypatch, capsys):
    from payloadctl.cli import list_cmd

    def exhausted(args):
        raise MemoryError

    monkeypatch.setattr(list_cmd, "run", exhausted)
    assert main(["list"]) == 2
    assert capsys.readouterr().err.strip().splitlines()[0].startswith("payloadctl: error: out of memory")
