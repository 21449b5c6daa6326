"""The arm scenarios through ``payloadctl simulate``, ``montecarlo`` and ``compare``: outputs and one-line errors."""

import json

import pytest

from payloadctl.cli import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_simulate_an_arm_scenario_writes_metrics_per_joint_and_the_figure(tmp_path, capsys):
    out = tmp_path / "arm"
    argv = ["simulate", "--scenario", "two_link_payload", "--controller", "ct_oracle", "--set", "mass=3",
            "--set", "duration=3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "two_link_payload / ct_oracle: completed" in text and "joint 2:" in text and "tool:" in text
    record = json.loads((out / "two_link_payload_ct_oracle.json").read_text())
    assert record["ok"] and len(record["joints"]) == 2 and 0 < record["tool_mean_error"] < 1e-3
    assert (out / "two_link_payload_ct_oracle.png").read_bytes()[:8] == PNG_MAGIC


def test_montecarlo_and_compare_on_an_arm(tmp_path, capsys):
    mc = tmp_path / "mc"
    argv = ["montecarlo", "--scenario", "two_link_payload", "--controllers", "ct_oracle,ct_nominal", "--runs", "6",
            "--out", str(mc), "--no-progress", "--format", "csv"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads((mc / "summary.json").read_text())["summary"]
    assert summary["ct_oracle"]["iae_sum_median"] < summary["ct_nominal"]["iae_sum_median"]
    rows = (mc / "runs.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 12 and "tool_mean_error" in rows[0] and "iae_joint2" in rows[0]
    cmp = tmp_path / "cmp"
    argv = ["compare", "--scenario", "two_link_payload", "--controllers", "ct_oracle,ct_nominal", "--runs", "6",
            "--out", str(cmp)]  # fmt: skip
    assert main(argv) == 0
    table = (cmp / "league.md").read_text()
    assert table.index("| 1 | ct_oracle |") < table.index("| 2 | ct_nominal |")
    capsys.readouterr()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["simulate", "--scenario", "two_link_payload", "--controller", "lqr"], "allowed for arm scenarios: smc"),
        (["simulate", "--scenario", "two_link_payload", "--controller", "smc", "--set", "gain=2"], "allowed: mass=KG"),
        (["simulate", "--scenario", "two_link_payload", "--controller", "smc", "--set", "mass=-1"], "mass=-1.0"),
        (["montecarlo", "--scenario", "two_link_payload", "--parameter-spread", "0.1"], "--parameter-spread=0.1"),
        (["montecarlo", "--scenario", "two_link_payload", "--runs", "0"], "--runs=0"),
        (["compare", "--scenario", "six_joint_payload", "--gains", "/nonexistent"], "is not a folder"),
        (["tune", "--scenario", "two_link_payload", "--controller", "pid", "--set", "mass=2"], "--set is not allowed"),
        (["tune", "--scenario", "two_link_payload", "--controller", "smc", "--space", "gain=1,2"], "'smc.gain'"),
        (["compare", "--scenario", "six_joint_payload", "--runs", "-3"], "--runs=-3"),
    ],
)
def test_bad_arm_input_is_one_line_exit_2(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err and err.strip().count("\n") == 0


def test_tune_an_arm_controller_then_simulate_and_compare_its_best_gains(tmp_path, capsys):
    out = tmp_path / "tune"
    argv = ["tune", "--scenario", "two_link_payload", "--controller", "ct_nominal", "--trials", "5", "--runs", "4",
            "--out", str(out), "--no-progress", "--no-figure", "--format", "csv"]  # fmt: skip
    assert main(argv) == 0
    best = (out / "best.toml").read_text()
    assert "ct_nominal.bandwidth = " in best and "ct_nominal.damping_ratio = " in best
    sets = [line.split(" = ") for line in best.splitlines() if line.startswith("ct_nominal.")]
    argv = ["simulate", "--scenario", "two_link_payload", "--controller", "ct_nominal", "--no-figure",
            "--out", str(tmp_path / "sim")]  # fmt: skip
    for key, value in sets:
        argv += ["--set", f"{key}={value}"]
    assert main(argv) == 0
    argv = ["compare", "--scenario", "two_link_payload", "--controllers", "ct_nominal", "--gains", str(tmp_path),
            "--runs", "4", "--seed", "0", "--out", str(tmp_path / "cmp")]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "ct_nominal: tuned: bandwidth=" in text
    # the tuned cost on the tuning set (seed 0, 4 runs) is what compare reports on the same runs
    cost = float(next(ln for ln in best.splitlines() if ln.startswith("cost = ")).split(" = ")[1])
    import csv

    with (tmp_path / "cmp" / "league.csv").open() as fh:
        row = next(csv.DictReader(fh))
    assert float(row["cost"]) == pytest.approx(cost, rel=1e-12)


def test_sweep_of_an_arm_design_equals_its_points_run_alone(tmp_path, capsys):
    import sqlite3

    from payloadctl.arms import ArmDesign, ArmFamily
    from payloadctl.arms.tuning import design_summary

    toml = tmp_path / "arm.toml"
    toml.write_text(
        '[sweep]\nname = "arm"\nscenario = "two_link_payload"\ncontroller = "ct_nominal"\nruns = 4\nseed = 5\n'
        "common_random_numbers = true\n[controller]\ndamping_ratio = 1.5\n"
        "[axes.controller.bandwidth]\nvalues = [15.0, 40.0]\n"
    )
    assert main(["sweep", str(toml), "--out", str(tmp_path / "out"), "--no-plot", "--quiet"]) == 0
    db = sqlite3.connect(tmp_path / "out" / "sweep.sqlite")
    rows = db.execute('select seed, "controller.bandwidth", iae_median, tool_mean_error_median from points').fetchall()
    db.close()
    assert len(rows) == 2 and rows[0][0] == rows[1][0]  # common random numbers: one seed
    for seed, w, iae, tool in rows:
        alone = design_summary(ArmFamily("two_link_payload"), "ct_nominal", ArmDesign(w, damping_ratio=1.5), 4, seed)
        assert (iae, tool) == (alone["iae_median"], alone["tool_mean_error_median"])
    assert rows[1][2] < rows[0][2]  # a higher bandwidth: less error from the wrong payload
    capsys.readouterr()
