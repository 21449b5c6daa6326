"""``benchmarks/league_learned.py``: ``--laws all`` comes from the law list, infeasible runs are no law's failure."""

from __future__ import annotations

import csv
import importlib.util
import math
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from payloadctl import laws, registry
from payloadctl.controllers import policy, sliding_mode
from payloadctl.feasibility import variation_feasible
from payloadctl.montecarlo import RandomSpec, variations

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "league_learned.py"
POLICY = str(resources.files("payloadctl") / "policies" / "paper_va.npz")


@pytest.fixture(scope="module")
def league():
    spec = importlib.util.spec_from_file_location("league_learned", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    del sys.modules[spec.name]


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_all_is_every_law_with_a_default_for_the_plant(league, monkeypatch):
    sc = registry.scenario("paper_va")
    names = league.law_names(sc, "all")
    assert names == [s.name for s in laws.all_laws() if s.instance(sc.plant) is not None]
    assert {"smc", "afc", "policy", "mpc"} <= set(names) and not {"dual", "pd_gravity", "adaptive_ct"} & set(names)
    monkeypatch.setattr(laws, "all_laws", lambda: tuple(s for s in laws.LAWS if s.name != "mpc"))
    assert league.law_names(sc, "all") == [n for n in names if n != "mpc"]  # no list of its own


def test_csv_rows_follow_the_law_list_and_infeasible_runs_are_no_failure(league, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(laws, "all_laws", lambda: (sliding_mode.SPEC, policy.SPEC))  # one law and the policy law
    out = tmp_path / "league.csv"
    argv = ["--scenario", "paper_va", "--laws", "all", "--policies", POLICY, "--label", "ppo", "--runs", "4"]
    assert league.main([*argv, "--strata", "2", "--csv", str(out)]) == 0
    rows = _rows(out)
    assert [r["method"] for r in rows] == ["smc", "policy", "ppo"]
    assert rows[1]["source"] == "payloadctl/policies/paper_va.npz" and rows[2]["source"] == POLICY
    assert list(rows[0]) == list(league.COLUMNS)
    sc = registry.scenario("paper_va")
    feasible = np.array([variation_feasible(sc, v) for v in variations(sc, 4, 2, RandomSpec.for_scenario(sc))])
    infeasible = int((~feasible).sum())
    assert infeasible >= 1 and feasible.any()  # both kinds, or the test tells nothing
    for r in rows:
        assert (int(r["feasible"]), int(r["infeasible"])) == (int(feasible.sum()), infeasible)
        assert int(r["completed_feasible"]) + int(r["failed_feasible"]) == int(r["feasible"])
        # every method loses the arm on the infeasible run, and none of them is charged with it
        assert int(r["completed_infeasible"]) == 0 and int(r["failed_feasible"]) == 0
        assert float(r["failed_share"]) == 0.0 and float(r["median_iae_rad"]) > 0
    assert f"{infeasible} infeasible" in capsys.readouterr().out


def test_no_feasible_scenario_leaves_the_statistics_empty(league, tmp_path):
    out = tmp_path / "league.csv"
    argv = ["--scenario", "paper_va", "--laws", "smc", "--runs", "2", "--payload-scale", "5", "--csv", str(out)]
    assert league.main(argv) == 0
    (row,) = _rows(out)
    assert (row["feasible"], row["infeasible"], row["failed_feasible"], row["completed_infeasible"]) == (
        "0",
        "2",
        "0",
        "0",
    )
    assert math.isnan(float(row["failed_share"])) and math.isnan(float(row["median_iae_rad"]))
    assert math.isnan(float(row["p_better"])) and float(row["payload_high_kg"]) == pytest.approx(10.0)


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--laws", "smc,nope"], "--laws"),
        (["--laws", "smc,smc"], "--laws"),
        (["--payload-scale", "0"], "--payload-scale"),
        (["--runs", "0"], "--runs"),
        (["--policies", POLICY, "--label", "smc"], "--label"),
        (["--laws", "afc"], "--versus"),
    ],
)
def test_bad_options_exit_2_with_one_line(league, capsys, argv, option):
    assert league.main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and option in err and "allowed:" in err
