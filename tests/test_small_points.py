"""The smaller points of bringing one's own plant: top-level names, league labels and Markdown, plot inputs, the
Monte Carlo summary's wording."""

from __future__ import annotations

import numpy as np
import pytest

import payloadctl as pc
from payloadctl.cli.montecarlo_cmd import summary_lines
from payloadctl.montecarlo import MonteCarloResult
from payloadctl.plotting.montecarlo import as_tables
from payloadctl.tuning.compare import League, league_rows, markdown


class _Batch:
    def __init__(self, iae, ok):
        self._iae, self.ok = np.asarray(iae, float), np.asarray(ok, bool)
        self.status = np.where(self.ok, 0, 3)

    def __len__(self):
        return self._iae.size

    def column(self, name):
        return self._iae


def test_baseline_laws_are_top_level_names():
    assert (pc.PID, pc.ComputedTorque, pc.SuperTwisting) == (
        pc.controllers.PID, pc.controllers.ComputedTorque, pc.controllers.SuperTwisting
    )  # fmt: skip
    assert (pc.AdaptiveGainSMC, pc.RobustFuzzy, pc.PayloadEstimator) == (
        pc.controllers.AdaptiveGainSMC, pc.controllers.RobustFuzzy, pc.controllers.PayloadEstimator
    )  # fmt: skip


def test_league_rows_say_given_without_a_source_and_markdown_takes_them():
    rows = league_rows({"mine": _Batch([0.1, 0.2, np.nan], [True, True, False])}, [True, True, True])
    assert rows[0]["gains"] == "given" and rows[0]["failed_rate"] == pytest.approx(1 / 3)
    text = markdown(rows, "my league")
    assert "| 1 | mine | given |" in text and "median iae" in text
    league = League(rows=rows, tables={}, objective="iae", runs=3, seed=0)
    assert markdown(league, "my league") == text


def test_plots_take_a_monte_carlo_result():
    tables = {"smc": {"status": np.array(["OK"]), "run": np.array([0])}}
    assert as_tables(MonteCarloResult(batches={}, tables=tables)) is tables
    assert as_tables(tables) is tables
    with pytest.raises(ValueError, match="tables of type list are not allowed; allowed: a MonteCarloResult"):
        as_tables([1, 2])


def test_the_summary_counts_lost_runs_of_the_feasible_ones():
    keys = ("max_abs_error", "iae", "steady_state_error", "control_effort", "input_limit_share")
    s = {f"{m}_{q}": 0.1 for m in keys for q in ("median", "median_ci_low", "median_ci_high", "p5", "p95")}
    s.update(runs=10.0, diverged=3.0, divergence_rate=0.3, failed=1.0, infeasible=2.0, failure_rate=0.1,
             infeasible_rate=0.2)  # fmt: skip
    text = "\n".join(summary_lines({"smc": s}))
    assert "(1 of 8 feasible runs lost)" in text and "(2 of 10 runs no admissible input could hold)" in text
