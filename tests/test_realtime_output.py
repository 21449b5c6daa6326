"""Files and figure of a real-time run, from a log built here (no device), and the commands' bad input."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from payloadctl.cli import main
from payloadctl.realtime import Outcome, RunLog, RunResult, log_metrics
from payloadctl.realtime.output import read_log, write_outputs
from payloadctl.realtime.runlog import MISSED, NO_REPLY, difference_velocity
from payloadctl.realtime.timing import timing_report


def _result(rows: int = 201, Ts: float = 1e-3) -> RunResult:
    log = RunLog(rows)
    log.size = rows
    k = np.arange(rows)
    log.t[:] = k * Ts
    log.t_start[:] = k * Ts + 1e-5 * (k % 3)  # 0, 10, 20 us late in turn
    log.t_start[50] = np.nan
    log.flags[50] = MISSED
    log.flags[120] = NO_REPLY
    log.t_device[:] = log.t_applied[:] = k * Ts
    log.read_latency[:], log.compute_latency[:], log.write_latency[:] = 2e-4, 2e-5, 3e-5
    log.compute_latency[rows - 1] = np.nan  # the closing sample writes nothing
    log.y_ref[:] = 1.0 - np.exp(-k * Ts)
    log.y[:] = log.y_ref - 0.01 * np.sin(k * Ts)
    log.velocity[:] = 0.1
    log.u[:] = log.u_cmd[:] = np.cos(k * Ts)
    metrics = log_metrics(log, Ts)
    return RunResult(log=log, outcome=Outcome.COMPLETED, message="completed", metrics=metrics,
                     timing=timing_report(log, Ts), sample_time=Ts, dropped={}, device_status={})  # fmt: skip


def test_timing_report_of_a_known_log():
    r = _result()
    t = r.timing
    assert t["deadlines"] == 201 and t["missed"] == 1 and t["no_reply"] == 1 and t["overruns"] == 0
    assert t["missed_rate"] == pytest.approx(1 / 201)
    assert t["lateness_max"] == pytest.approx(2e-5) and t["lateness_p50"] == pytest.approx(1e-5)
    # the period across the missed row is two samples long; the others 1 ms + 10 or - 20 us
    assert t["period_max"] == pytest.approx(2e-3 - 1e-5)  # rows 49 (+10 us) to 51 (+0)
    assert t["period_p50"] == pytest.approx(1.01e-3)  # lateness 0, 10, 20 us in turn: +10, +10, -20 us
    assert t["read_to_write_p50"] == pytest.approx(2.5e-4)  # the closing and the unanswered rows left out
    assert t["compute_max"] == pytest.approx(2e-5)


def test_metrics_of_a_log_are_the_paper_measures():
    r = _result()
    e = np.abs(r.log.y_ref - r.log.y)
    assert r.metrics.max_abs_error == pytest.approx(np.max(e))
    assert r.metrics.iae == pytest.approx(np.trapezoid(e, dx=1e-3) / 0.2)
    assert r.metrics.control_effort == pytest.approx(np.sum(r.log.u[:-1] ** 2) * 1e-3)


@pytest.mark.parametrize("parquet", [True, False])
def test_files_round_trip(tmp_path, monkeypatch, parquet):
    if parquet:
        pytest.importorskip("pyarrow")
    else:
        monkeypatch.setitem(sys.modules, "pyarrow", None)  # as if pyarrow were not installed: CSV
    r = _result()
    paths = write_outputs(r, tmp_path, "run", "paper_vb", "afc", "udp://127.0.0.1:1")
    assert paths[0].suffix == (".parquet" if parquet else ".csv")
    columns = read_log(paths[0])
    for name, values in r.log.columns().items():
        np.testing.assert_array_equal(columns[name], values)
    again = RunLog.from_columns(columns)
    assert log_metrics(again, 1e-3) == r.metrics
    record = json.loads((tmp_path / "run_metrics.json").read_text())
    assert record["table_iii"]["iae"] == pytest.approx(r.metrics.iae) and record["outcome"] == "COMPLETED"
    assert json.loads((tmp_path / "run_timing.json").read_text())["missed"] == 1
    assert not list(tmp_path.glob(".*.tmp*"))  # atomic writes leave no temporary file


def test_figure_has_tracking_input_and_period_histogram():
    from payloadctl.plotting.realtime import run_figure

    fig = run_figure(_result(), "paper_vb / afc")
    ax_y, ax_u, ax_h = fig.axes
    assert len(ax_y.lines) == 2 and ax_y.get_ylabel() == "angle (rad)"
    assert len(ax_u.lines) == 1 and ax_u.get_ylabel() == "input u (V)"
    assert len(ax_h.patches) == 100 and "period" in ax_h.get_xlabel()


def test_difference_velocity_is_the_filtered_difference_quotient():
    v = 0.0
    for k in range(1, 2000):  # a ramp of 2 rad/s sampled every ms: the estimate converges to 2
        v = difference_velocity(v, 2.0 * k * 1e-3, 2.0 * (k - 1) * 1e-3, 1e-3, 100.0)
    assert v == pytest.approx(2.0, rel=1e-9)
    assert difference_velocity(0.5, 1.0, 0.0, 0.0, 100.0) == 0.5  # no time passed: unchanged


@pytest.mark.parametrize(
    "argv, message",
    [(["servo-sim", "--port", "70000"], "--port=70000"), (["servo-sim", "--port", "0", "--loss", "2"], "loss=2"),
     (["servo-sim", "--port", "0", "--scenario", "nope"], "nope"),
     (["experiment", "--device", "udp://127.0.0.1:9", "--controller", "nope"], "controller='nope'"),
     (["experiment", "--device", "udp://127.0.0.1:9", "--controller", "smc", "--rate", "0"], "rate=0"),
     (["experiment", "--device", "udp://127.0.0.1:9", "--controller", "smc", "--velocity", "x"], "velocity='x'")],
)  # fmt: skip
def test_bad_command_input_is_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("payloadctl: error: ") and message in err


def test_scheduling_is_obtained_or_explained_and_restored():
    import os

    from payloadctl.realtime.timing import scheduling

    before = (os.sched_getscheduler(0), os.sched_getaffinity(0))
    cpu = min(before[1])
    messages: list = []
    with scheduling(10, cpu, report=messages.append) as got:
        if got["fifo"]:
            assert os.sched_getscheduler(0) == os.SCHED_FIFO and got["priority"] == 10
        else:
            assert any("SCHED_FIFO priority 10 not permitted" in m for m in messages)
        assert got["cpu"] == cpu and os.sched_getaffinity(0) == {cpu}
    assert (os.sched_getscheduler(0), os.sched_getaffinity(0)) == before
    with pytest.raises(ValueError, match="priority=0"):
        with scheduling(0, None):
            pass
    with pytest.raises(ValueError, match="cpu=100000"):
        with scheduling(None, 100000):
            pass
