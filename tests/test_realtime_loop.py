"""The real-time loop against ``payloadctl servo-sim`` in another process, over loopback UDP, at 1 kHz.

Nothing here asserts a duration: the machine may be loaded, samples may be late or missed. Each test checks what
must hold whatever the timing was, and synchronises on printed lines and device counters, never on sleeping.
"""

from __future__ import annotations

import json
import math
import re
import signal
import time

import numpy as np
import pytest

from payloadctl import registry
from payloadctl.cli import main
from payloadctl.realtime import LoopConfig, Outcome, ServoConfig, SimulatedServo, open_device, run
from payloadctl.realtime import protocol as pr
from payloadctl.realtime.offline import replay
from payloadctl.realtime.output import read_log
from payloadctl.realtime.runlog import DEVICE_WATCHDOG, MISSED, NO_REPLY, log_metrics
from realtime_support import Lines as _Lines
from realtime_support import ServoSim, device_state, payloadctl_process, progress_at_least, query_state

RATE = 1000.0
N_SAMPLES = 3000


@pytest.fixture(scope="module")
def scenario():
    return registry.scenario("paper_vb")


@pytest.fixture(scope="module")
def servo():
    with ServoSim() as sim:
        yield sim


def _tolerant(**kw) -> LoopConfig:
    """Timing faults of a loaded test machine do not stop the run (the fault tests set their own limits)."""
    return LoopConfig(rate=RATE, device_timeout=2.0, max_consecutive_overruns=10**6, **kw)


def _check_replay(result, scenario, controller):
    """The replay gives bitwise the run's log (see test_realtime_run_is_its_offline_replay)."""
    rows = result.log.size
    rep = replay(result.log, scenario, controller, result.sample_time)
    np.testing.assert_array_equal(rep.y_ref, result.log.y_ref[:rows])
    np.testing.assert_array_equal(rep.y, result.log.y[:rows])
    np.testing.assert_array_equal(rep.u, result.log.u[:rows])
    assert rep.metrics == result.metrics
    return rep


@pytest.mark.parametrize("controller", ["smc", "afc"])
def test_realtime_run_is_its_offline_replay(scenario, controller):
    """3 s at 1 kHz: the log is complete and its metrics are those of the offline run with the measured latencies.

    The offline run (:func:`~payloadctl.realtime.offline.replay`) takes the latency of every sample as a delay:
    the state is sampled at the device's time stamp of each reading, each input reaches the plant at the device
    time the next STATE reports, missed and unanswered samples hold as in the loop, and the device's watchdog
    zeroes an input 0.1 s after it was applied unless another came (a stall of this loaded machine). (With every
    latency zero it is ``simulate``: tests/test_realtime_stepper.py.) The tolerance is zero, and this is why:
    time stamps are whole ns on both sides, so the replay has the device's instants as the same floats; its plant
    is servo-sim's own ``HeldPlant``, which integrates only from event to event (inputs, watchdog, 50 ms
    checkpoints), never at a reading, so it takes the same RK4 steps from the same states; the law and the
    prefilter are the same compiled kernels on the same inputs. Any difference is a bug. (A tolerance would not
    do here: on a loaded machine the AFC, missing samples, saturates and becomes chaotic, and differences of
    1e-16 grew to 0.1 rad within a second when servo-sim's steps were split at its readings.)
    """
    with ServoSim() as servo:  # a fresh servo, at rest at the paper's x(0)
        result = run(open_device(servo.url), scenario, controller, _tolerant(duration=3.0))
    N = N_SAMPLES
    assert result.outcome is Outcome.COMPLETED, result.message
    assert result.log.size == N + 1
    np.testing.assert_allclose(result.log.t[: N + 1], np.arange(N + 1) / RATE, atol=1e-12)
    done = (result.log.flags[: N + 1] & (MISSED | NO_REPLY)) == 0
    assert np.all(np.isfinite(result.log.t_device[: N + 1][done]))
    assert np.all(np.diff(result.log.t_device[: N + 1][done]) > 0)
    assert result.stop_acknowledged
    reported = np.count_nonzero(np.isfinite(result.log.t_applied[:N]))  # all but perhaps the last, unreported
    assert reported <= servo.status["commands"] <= reported + 1
    _check_replay(result, scenario, controller)
    # the metrics are those of the log itself
    assert result.metrics == log_metrics(result.log, 1 / RATE, [])


def test_packet_loss_is_counted_and_survived(scenario):
    """5 % of the frames the device receives are dropped: the run completes, the losses are counted on both
    sides, and the replay (which applies only the inputs the device reported) still agrees."""
    config = ServoConfig(plant=scenario.plant, payload=0.03, loss=0.05, seed=3)
    with SimulatedServo(config) as lossy:  # the same server as servo-sim, started from Python
        result = run(lossy.device(), scenario, "afc", _tolerant(duration=3.0))
    assert result.outcome is Outcome.COMPLETED, result.message
    no_reply = int(np.count_nonzero(result.log.flags[: result.log.size] & NO_REPLY))
    assert result.timing["no_reply"] == no_reply >= 1
    lost = lossy.status["injected_loss"]
    never_applied = int(np.count_nonzero(np.isnan(result.log.t_applied[: result.log.size - 1]))) - int(
        np.count_nonzero(result.log.flags[: result.log.size - 1] & (MISSED | NO_REPLY))
    )
    # a COMMAND that reaches the device is applied (its number is always the newest), so each unapplied one was
    # lost; each lost frame is a READ (a row without an answer: the rest are answers later than read_timeout), a
    # COMMAND, or one of the at most 7 STOPs (open, final stop, the context manager's)
    assert 1 <= never_applied <= lost <= no_reply + never_applied + 7
    _check_replay(result, scenario, "afc")


def test_experiment_command_writes_log_metrics_timing_and_figure(servo, scenario, tmp_path):
    proc = payloadctl_process(
        "experiment", "--device", servo.url, "--controller", "smc", "--duration", "1", "--out", str(tmp_path),
        "--device-timeout", "2", "--max-overruns", "1000000",
    )  # fmt: skip
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert re.search(r"^experiment: \d+/1000 samples, missed \d+", out, re.M) and "Table III" in out
    log = read_log(next(tmp_path.glob("paper_vb_smc_log.*")))
    metrics = json.loads((tmp_path / "paper_vb_smc_metrics.json").read_text())
    timing = json.loads((tmp_path / "paper_vb_smc_timing.json").read_text())
    assert (tmp_path / "paper_vb_smc_figure.png").stat().st_size > 10_000
    assert len(log["t"]) == metrics["samples"] == 1001 and metrics["outcome"] == "COMPLETED"
    e = log["y_ref"] - log["y"]
    assert metrics["metrics"]["max_abs_error"] == pytest.approx(np.max(np.abs(e)), rel=1e-12)
    assert metrics["table_iii"]["control_effort"] == pytest.approx(np.sum(log["u"][:-1] ** 2) / RATE, rel=1e-9)
    for key in ("period_mean", "period_std", "period_p50", "period_p99", "period_p99.9", "period_max",
                "overruns", "overrun_rate", "read_to_write_p50", "read_to_write_p99"):  # fmt: skip
        assert key in timing
    assert timing["deadlines"] == 1001


def _experiment(url, tmp_path, *extra):
    proc = payloadctl_process(
        "experiment", "--device", url, "--controller", "afc", "--duration", "20", "--out", str(tmp_path),
        "--no-figure", "--max-overruns", "1000000", *extra,
    )  # fmt: skip
    return proc, _Lines(proc.stdout)


def _finish(proc, lines):
    proc.wait(120)
    lines.rest()
    err = proc.stderr.read()
    proc.stderr.close()
    proc.stdout.close()
    return err


def test_killed_device_gives_an_emergency_stop_and_a_complete_log(tmp_path):
    with ServoSim() as sim:
        # 2 s as in every other run here: a stall of the loaded machine does not look like a dead device
        proc, lines = _experiment(sim.url, tmp_path, "--device-timeout", "2")
        lines.wait_for(progress_at_least(500))
        sim.kill()
    err = _finish(proc, lines)
    assert proc.returncode == 2
    assert err.strip().splitlines() == [err.strip()] and err.startswith("payloadctl: error: emergency stop: no valid")
    metrics = json.loads((tmp_path / "paper_vb_afc_metrics.json").read_text())
    log = read_log(next(tmp_path.glob("paper_vb_afc_log.*")))
    assert metrics["outcome"] == "DEVICE_TIMEOUT" and metrics["emergency_stop"]
    assert len(log["t"]) == metrics["samples"] >= 500
    np.testing.assert_allclose(log["t"], np.arange(len(log["t"])) / RATE, atol=1e-12)
    worked = log["flags"][(log["flags"].astype(int) & MISSED) == 0]
    assert int(worked[-1]) & NO_REPLY  # the last sample worked on waited for an answer that never came
    assert not metrics["stop_acknowledged"]


def test_sigint_sends_zero_input_and_writes_the_log(tmp_path):
    with ServoSim("--watchdog", "60") as sim:  # so that only the experiment's STOP can zero the input
        proc, lines = _experiment(sim.url, tmp_path, "--device-timeout", "2")
        lines.wait_for(progress_at_least(500))
        assert query_state(sim.port)["input"] != 0.0
        proc.send_signal(signal.SIGINT)
        err = _finish(proc, lines)
        state = query_state(sim.port)
    assert proc.returncode == 130 and "interrupted by SIGINT" in err
    assert state["input"] == 0.0 and state["flags"] & pr.STOPPED and state["watchdog_trips"] == 0
    assert state["stops"] >= 2  # the STOP of open() and the final one
    metrics = json.loads((tmp_path / "paper_vb_afc_metrics.json").read_text())
    assert metrics["outcome"] == "INTERRUPTED" and metrics["stop_acknowledged"]
    assert len(read_log(next(tmp_path.glob("paper_vb_afc_log.*")))["t"]) == metrics["samples"] >= 500


WATCHDOG_S = 0.1
QUERIES = 1_000_000  # failsafe only (each query has its own socket timeout); the loops end on the device's state


def _device_state(port: int) -> tuple[int, dict]:
    """The device's clock (ns) and its STATE, through a READ of our own (no STOP)."""
    return device_state(port, 1_000_001)


def _driven(state: dict) -> bool:
    """A COMMAND was the last thing the device applied (neither its watchdog nor a STOP zeroed it since)."""
    return state["input"] != 0.0 and not state["flags"] & (pr.WATCHDOG | pr.STOPPED)


def test_watchdog_zeroes_the_input_when_the_controller_is_killed(tmp_path):
    """What must hold whatever the timing: once the killed experiment is reaped, no COMMAND reaches the device
    again, and the device ends with input 0 and the WATCHDOG flag (zeroed by its watchdog, no COMMAND since), by a
    trip after the last state seen driven before the kill, and no STOP but open()'s. (A stall of the loaded machine
    before the kill may trip the watchdog too: it is not counted on, and not ruled out.)"""
    with ServoSim("--watchdog", str(WATCHDOG_S)) as sim:
        # a run that neither ends nor stops itself before the kill, however slow this machine is
        proc, lines = _experiment(sim.url, tmp_path, "--duration", "600", "--device-timeout", "600")
        lines.wait_for(progress_at_least(500))
        for _ in range(QUERIES):  # until a COMMAND is the last thing the device applied: driven, not zeroed
            before = query_state(sim.port)
            if _driven(before) or proc.poll() is not None:
                break
        assert _driven(before), before
        proc.kill()
        _finish(proc, lines)
        assert proc.returncode == -signal.SIGKILL
        reaped = query_state(sim.port)  # the experiment is gone: it sends nothing more
        for _ in range(QUERIES):  # until the watchdog has fired, or the device's clock is 1 ms past its expiry
            now_ns, state = _device_state(sim.port)  # (then it must have fired: the device trips before answering)
            if state["flags"] & pr.WATCHDOG or now_ns > state["applied_ns"] + round(WATCHDOG_S * 1e9) + 10**6:
                break
        later = query_state(sim.port)
    assert later["commands"] == state["commands"] == reaped["commands"] >= before["commands"]  # none after the kill
    assert (later["input"], later["flags"], later["watchdog_trips"]) == (state["input"], state["flags"],
                                                                        state["watchdog_trips"])  # fmt: skip
    assert state["input"] == 0.0 and state["flags"] & pr.WATCHDOG, state  # its watchdog zeroed the input
    assert state["watchdog_trips"] > before["watchdog_trips"]  # so it tripped after the driven state seen
    assert state["stops"] == 1  # only the STOP of open(): nobody stopped the servo but its watchdog


def test_state_outside_the_bounds_stops(scenario):
    with ServoSim() as servo:  # at rest at x1 = 0: the set-point pi/2 rad takes it through 0.5 rad
        result = run(open_device(servo.url), scenario, "afc", _tolerant(duration=3.0, max_angle=0.5))
        state = query_state(servo.port)
    assert result.outcome is Outcome.STATE_BOUNDS and result.outcome.emergency
    assert "x1 = " in result.message and "left (-0.5000, 0.5000)" in result.message
    assert abs(result.log.y[result.log.size - 1]) >= 0.5 > np.max(np.abs(result.log.y[: result.log.size - 1]))
    assert state["input"] == 0.0 and state["flags"] & pr.STOPPED


def test_too_many_consecutive_overruns_stop(servo, scenario):
    """A progress callback that holds the loop for three periods makes every sample overrun."""

    def hold(k, N, log):
        end = time.perf_counter() + 3.0 / RATE
        while time.perf_counter() < end:
            pass

    config = LoopConfig(rate=RATE, duration=3.0, device_timeout=2.0, max_consecutive_overruns=5,
                        progress_interval=1.0 / RATE)  # fmt: skip
    result = run(open_device(servo.url), scenario, "smc", config, progress=hold)
    assert result.outcome is Outcome.OVERRUNS and "6 consecutive overruns" in result.message
    assert result.timing["overruns"] >= 6 and result.timing["missed"] >= 6
    flags = result.log.flags[: result.log.size]
    assert np.count_nonzero(flags & MISSED) == result.timing["missed"]
    assert math.isfinite(result.metrics.iae)


def test_a_host_stall_trips_the_watchdog_and_the_replay_accounts_for_it(scenario):
    """The loop held for 0.15 s, longer than servo-sim's 0.1 s watchdog: the device zeroes the input, the log
    flags it, the loop skips the deadlines it missed and goes on, and the replay (which zeroes the input at the
    watchdog's expiry) still agrees."""
    stalled: list = []

    def stall(k, N, log):
        if k >= 500 and not stalled:
            stalled.append(k)
            end = time.perf_counter() + 0.15
            while time.perf_counter() < end:
                pass

    with ServoSim("--watchdog", "0.1") as servo:
        config = LoopConfig(rate=RATE, duration=1.5, device_timeout=2.0, max_consecutive_overruns=10**6,
                            progress_interval=0.1)  # fmt: skip
        result = run(open_device(servo.url), scenario, "afc", config, progress=stall)
    assert result.outcome is Outcome.COMPLETED, result.message
    assert servo.status["watchdog_trips"] >= 1 and result.timing["missed"] >= 100
    assert np.count_nonzero(result.log.flags[: result.log.size] & DEVICE_WATCHDOG) >= 1
    _check_replay(result, scenario, "afc")


@pytest.mark.parametrize(
    "url, message",
    [("udp://127.0.0.1:9", "did not answer within"), ("serial:///dev/payloadctl-no-such-port", "cannot be opened"),
     ("http://x", "device='http://x' is not allowed")],
)  # fmt: skip
def test_a_device_that_cannot_be_opened_is_one_line(url, message, capsys, tmp_path):
    code = main(["experiment", "--device", url, "--controller", "smc", "--duration", "1", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("payloadctl: error: ") and message in err
