"""League table: the summary of a hand-computed small case, the CLI with paper and tuned gains, the figures."""

import csv
import dataclasses

import numpy as np
import pytest

from payloadctl import registry
from payloadctl.cli import main
from payloadctl.metrics import NAMES
from payloadctl.montecarlo import bootstrap_median_interval
from payloadctl.simulation import BatchResult
from payloadctl.tuning.compare import COLUMNS, League, compare, league_rows, markdown

SHORT = ["--set", "duration=2"]


def _batch(iae, max_error, effort, tv, status):
    n = len(iae)
    metrics = np.full((n, len(NAMES)), np.nan)
    metrics[:, 0], metrics[:, 1], metrics[:, 4], metrics[:, 5] = max_error, iae, effort, tv
    status = np.asarray(status, dtype=np.int64)
    return BatchResult(metrics, status, np.where(status == 0, np.nan, 1.0), np.zeros((n, 0)))


def _hand_case():
    feasible = [True, True, True, True, False]
    a = _batch([0.1, 0.2, 0.4, np.nan, np.nan], [1.0, 2.0, 4.0, np.nan, np.nan], [5.0, 6.0, 7.0, np.nan, np.nan],
               [0.5, 0.1, 0.3, np.nan, np.nan], [0, 0, 0, 2, 2])  # fmt: skip
    # b completes everything; its infeasible run (0.5) is left out of its statistics
    b = _batch([0.3, 0.3, 0.3, 0.3, 0.5], [1.0, 2.0, 3.0, 4.0, 9.0], [1.0, 2.0, 3.0, 4.0, 9.0],
               [2.0, 2.0, 2.0, 2.0, 9.0], [0] * 5)  # fmt: skip
    return {"a": a, "b": b}, feasible


def test_league_summary_against_a_hand_computed_case():
    results, feasible = _hand_case()
    rows = league_rows(results, feasible, penalty=1.0, gains={"a": "paper", "b": "tuned: gain=2"})
    assert [r["controller"] for r in rows] == ["b", "a"] and [r["rank"] for r in rows] == [1, 2]
    b, a = rows
    assert set(a) == set(COLUMNS)
    # a: median of its completed feasible runs 0.1, 0.2, 0.4; one failed of four feasible
    assert a["median"] == pytest.approx(0.2) and a["cost"] == pytest.approx(0.2 + 1.0 / 4)
    assert (a["failed_rate"], a["infeasible_rate"], a["completed"], a["feasible"], a["runs"]) == (0.2, 0.2, 3, 4, 5)
    assert a["max_abs_error_p95"] == pytest.approx(2.0 + 0.9 * 2.0)  # numpy's linear percentile of 1, 2, 4
    assert a["control_effort_median"] == 6.0 and a["total_variation_median"] == 0.3
    assert (a["ci_low"], a["ci_high"]) == bootstrap_median_interval([0.1, 0.2, 0.4])
    assert (a["ci_low"], a["ci_high"]) == (0.1, 0.4)  # medians of three resampled values: 0.1 ... 0.4
    # b: 0.3 everywhere it was feasible, nothing failed
    assert (b["median"], b["cost"], b["ci_low"], b["ci_high"]) == (0.3, 0.3, 0.3, 0.3)
    assert b["max_abs_error_p95"] == pytest.approx(3.85) and b["control_effort_median"] == 2.5
    # the infeasible share is the run's, not the law's: b completed run 4 (infeasible), and it is still infeasible
    assert (b["failed_rate"], b["infeasible_rate"], b["completed"], b["gains"]) == (0.0, 0.2, 5, "tuned: gain=2")
    assert a["ties"] == "b" and b["ties"] == "a"  # [0.1, 0.4] contains 0.3
    text = markdown(League(rows, {}, "iae", 5, 0))
    lines = text.strip().splitlines()
    assert len(lines) == 4 and lines[2].startswith("| 1 | b | tuned: gain=2 | 0.3 | 0.3 [0.3, 0.3] | a |")
    assert "| 20.0 % | 20.0 % | 3/5 |" in lines[3]


def test_league_checks_its_inputs():
    results, feasible = _hand_case()
    with pytest.raises(ValueError, match="results\\['a'\\] has 5 runs; allowed: 4"):
        league_rows(results, feasible[:4])
    with pytest.raises(ValueError, match="objective='itae' is not known"):
        league_rows(results, feasible, objective="itae")


def test_compare_runs_every_law_on_the_same_scenarios():
    scen = registry.resolve_sets(registry.scenario("paper_va"), ["duration=2"])
    tuned = dataclasses.replace(scen.controller("smc"), gain=0.5)
    league = compare(scen, {"smc": scen.controller("smc"), "fast": tuned, "afc": scen.controller("afc")}, 6, 3)
    assert {r["controller"] for r in league.rows} == {"smc", "fast", "afc"}
    tables = league.tables
    np.testing.assert_array_equal(tables["smc"]["feasible"], tables["afc"]["feasible"])
    np.testing.assert_array_equal(tables["smc"]["seed"], tables["fast"]["seed"])
    assert not np.array_equal(tables["smc"]["iae"], tables["fast"]["iae"])


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_cli_paper_and_tuned_gains(tmp_path, capsys):
    pytest.importorskip("optuna")
    tuned = tmp_path / "tune"
    args = ["--scenario", "paper_va", "--controller", "smc", "--runs", "2", "--trials", "6", *SHORT]
    assert main(["tune", *args, "--out", str(tuned / "va_smc"), "--no-progress", "--no-figure"]) == 0
    out = tmp_path / "league"
    base = ["compare", "--scenario", "paper_va", *SHORT, "--runs", "4", "--no-figures"]
    assert main([*base, "--controllers", "smc", "--gains", str(tuned), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    [row] = _rows(out / "league.csv")
    assert row["controller"] == "smc" and row["gains"].startswith("tuned: gain=")
    assert "| 1 | smc | tuned: gain=" in printed and (out / "league.md").read_text() in printed
    from payloadctl.tuning.output import read_best

    _, _, gains, _ = read_best(tuned / "va_smc" / "best.toml")
    scen = registry.resolve_sets(registry.scenario("paper_va"), ["duration=2"])
    direct = compare(scen, {"smc": dataclasses.replace(scen.controller("smc"), **gains)}, 4, 2)
    assert float(row["cost"]) == direct.rows[0]["cost"]
    assert main([*base, "--controllers", "smc,afc", "--out", str(tmp_path / "paper")]) == 0
    assert [r["gains"] for r in _rows(tmp_path / "paper" / "league.csv")] == ["paper", "paper"]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--controllers", "nope"], "--controllers contains 'nope', not a controller of 'paper_va'; allowed: all, smc"),
        (["--gains", "nowhere"], "--gains='nowhere' is not a folder"),
        (["--runs", "0"], "--runs=0 is not allowed"),
        (["--objective", "itae"], "objective='itae' is not known"),
    ],
)
def test_cli_errors_are_one_line(capsys, tmp_path, extra, message):
    assert main(["compare", "--scenario", "paper_va", *SHORT, "--out", str(tmp_path / "x"), *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert not (tmp_path / "x").exists()


def test_cli_tuned_gains_missing_for_a_law(capsys, tmp_path):
    assert main(["compare", "--scenario", "paper_va", *SHORT, "--gains", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no best.toml for 'smc', 'afc', " in err


def test_figures_structure():
    from payloadctl.plotting.compare import error_against_load, feasible_distributions

    scen = registry.resolve_sets(registry.scenario("paper_va"), ["duration=2"])
    league = compare(scen, {n: scen.controller(n) for n in ("smc", "afc")}, 5, 1)
    fig = error_against_load(league.tables)
    assert [ax.get_title() for ax in fig.axes] == ["SMC", "AFC"]
    assert all(ax.get_xlabel().startswith("load ratio") for ax in fig.axes)
    assert fig.axes[0].get_ylabel() == "IAE (rad)"
    dist = feasible_distributions(league.tables)
    assert [ax.get_ylabel() for ax in dist.axes if ax.get_visible()][:2] == ["IAE (rad)", "max|e| (rad)"]
