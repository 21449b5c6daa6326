"""DESCRIBE: the host refuses a device that is not the scenario's plant, or a rate the loop cannot keep, before any
COMMAND is sent.

The servers run in other processes (``servo-sim``) or in a thread (:class:`ServedEngine`); the tests synchronise on
printed lines, exit codes and the device's counters, never on sleeping.
"""

from __future__ import annotations

import json
import math
import socket
import threading

import pytest

from payloadctl import registry
from payloadctl.cli import main
from payloadctl.plants import ARM, ARM_FULL, GENERIC, SERVO, DCServo, DelftArm, DelftArmFull, InputAffinePlant
from payloadctl.realtime import LoopConfig, Outcome, ServoConfig, open_device, run
from payloadctl.realtime import describe as ds
from payloadctl.realtime import protocol as pr
from payloadctl.realtime.timing import MAX_RATE
from realtime_support import ServedEngine, ServoSim, payloadctl_process, query_state

SERVO_SAYS = ds.describe_plant(DCServo(), (10.0, MAX_RATE))
OPEN = 4.0  # s, open_timeout of the version-1 cases: the host waits OPEN / 2 for a DESCRIPTION before it asks in v1


def _cli(*args: str):
    proc = payloadctl_process(*args)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


def _experiment(url: str, scenario: str, out, *extra: str):
    return _cli("experiment", "--device", url, "--scenario", scenario, "--controller", "smc", "--out", str(out),
                "--no-figure", "--device-timeout", "2", "--max-overruns", "1000000", *extra)  # fmt: skip


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("payloadctl: error: "), err
    assert "Traceback" not in err
    return lines[0]


# ------------------------------------------------------------------------------------------ descriptions
def test_kind_codes_are_the_plants_and_each_plant_describes_itself():
    assert {ARM: "delft-arm", ARM_FULL: "delft-arm-full", SERVO: "dc-servo", GENERIC: "input-affine"}.items() <= (
        ds.KINDS.items()
    )
    assert ds.describe_plant(DelftArm(), (1.0, 2.0)) == (ARM, ds.METRE, 1, "DelftArm", 0.02, 0.20, 1.0, 2.0)
    assert ds.describe_plant(DelftArmFull(), (1.0, 2.0))[:2] == (ARM_FULL, ds.METRE)
    assert SERVO_SAYS == (SERVO, ds.VOLT, 1, "DCServo", -10.0, 10.0, 10.0, MAX_RATE)
    generic = InputAffinePlant(f_function=lambda x, m: 0.0, g_function=lambda x, m: 1.0)
    d = ds.describe_plant(generic, (1.0, 2.0), name="a-rather-long-name-for-16-bytes")
    assert d[:4] == (GENERIC, ds.UNSPECIFIED, 1, "a-rather-long-na") and d.input_min == -math.inf
    frame = pr.decode(pr.encode(pr.DESCRIPTION, 0, 0, *d.wire()))
    assert ds.DeviceDescription.from_frame(frame) == d  # 16 bytes of name, infinite limits: exact on the wire


def test_check_names_every_difference_and_lets_a_scenario_narrow_the_limits():
    ds.check(SERVO_SAYS, DCServo(), 1000.0)
    ds.check(SERVO_SAYS, DCServo(input_min=-5.0, input_max=5.0), MAX_RATE)  # narrower: the device never clamps
    with pytest.raises(ds.DeviceMismatch) as info:
        ds.check(SERVO_SAYS, DCServo(input_max=12.0), 5.0, "device d", "scenario 's'")
    assert str(info.value) == (
        "device d does not match scenario 's': input limits: device says [-10, 10] V, scenario needs [-10, 12] V "
        "(within the device's); sample rate: device says 10 to 10000 Hz, the run needs rate=5 Hz; refused before "
        "any COMMAND"
    )
    assert len(info.value.differences) == 2 and isinstance(info.value, ValueError)
    with pytest.raises(ds.DeviceMismatch, match="joints: device says 2, scenario needs 1"):
        ds.check(SERVO_SAYS._replace(joints=2), DCServo(), 1000.0)


def test_an_assumed_kind_must_be_a_kind(capsys, tmp_path):
    with pytest.raises(ValueError, match=r"assume='robot' is not allowed; allowed: one of delft-arm, .*dc-servo"):
        open_device("udp://127.0.0.1:9", assume="robot")
    code = main(["experiment", "--device", "udp://127.0.0.1:9", "--controller", "smc", "--assume-device", "robot",
                 "--out", str(tmp_path / "out")])  # fmt: skip
    line = _one_error_line(capsys.readouterr().err)
    assert code == 2 and "--assume-device='robot' is not allowed" in line and not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------ against a device
def test_the_arm_scenario_against_the_servo_is_refused_before_any_command(tmp_path):
    """paper_va (the Delft arm: input in m, [0.02, 0.20] m) against servo-sim serving the DC servo (V)."""
    with ServoSim() as servo:
        code, out, err = _experiment(servo.url, "paper_va", tmp_path)
        state = query_state(servo.port)
    line = _one_error_line(err)
    assert code == 2 and out == ""
    assert line == (
        f"payloadctl: error: device {servo.url} does not match scenario 'paper_va': plant kind: device says "
        "dc-servo (DCServo), scenario needs delft-arm; input unit: device says V, scenario needs m; input limits: "
        "device says [-10, 10] V, scenario needs [0.02, 0.2] m; refused before any COMMAND"
    )
    assert state["commands"] == 0 and state["stops"] == 0 and state["input"] == 0.0  # not even a STOP came
    assert servo.status["commands"] == 0 and servo.status["describes"] == 1
    assert list(tmp_path.iterdir()) == []  # no log of a run that never started


def test_a_matching_device_runs_and_its_description_is_in_the_metrics(tmp_path):
    with ServoSim() as servo:
        code, out, err = _experiment(servo.url, "paper_vb", tmp_path, "--duration", "0.3")
    assert code == 0, err
    assert err == "" and "completed 300 samples" in out
    described = json.loads((tmp_path / "paper_vb_smc_metrics.json").read_text())["device_description"]
    assert described == {"kind": SERVO, "unit": ds.VOLT, "joints": 1, "name": "DCServo", "input_min": -10.0,
                         "input_max": 10.0, "rate_min": 10.0, "rate_max": MAX_RATE, "assumed": False,
                         "version": 2}  # fmt: skip
    assert servo.status["describes"] == 1 and servo.status["commands"] >= 1


def test_a_rate_outside_the_devices_range_is_refused_before_any_command():
    scenario = registry.scenario("paper_vb")
    with ServedEngine(ServoConfig(plant=scenario.plant, payload=0.03, watchdog=0.1)) as served:
        with pytest.raises(ValueError, match=r"sample rate: device says 10 to 10000 Hz, the run needs rate=5 Hz"):
            run(open_device(served.url), scenario, "smc", LoopConfig(rate=5.0, duration=1.0))
    assert served.engine.describes == 1 and served.engine.commands == served.engine.stops == 0


def test_a_device_that_answers_no_describe_is_refused():
    """A version-2 device that answers every request with a STATE, a DESCRIBE too."""
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    kinds: list = []

    def respond():
        while True:
            data, addr = server.recvfrom(256)
            frame = pr.decode(data)
            kinds.append(frame.kind)
            if frame.kind == pr.STOP and frame.seq == 99:
                return
            server.sendto(pr.encode(pr.STATE, frame.seq, 5, 0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0), addr)

    thread = threading.Thread(target=respond, daemon=True)
    thread.start()
    device = open_device(f"udp://127.0.0.1:{server.getsockname()[1]}").expect(DCServo(), 1000.0)
    try:
        with pytest.raises(ds.DeviceMismatch, match=r"answers no DESCRIBE, so it cannot say what it is; allowed"):
            device.open()
    finally:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(pr.encode(pr.STOP, 99, 0), server.getsockname())
        thread.join(10.0)
        server.close()
    assert set(kinds[:-1]) == {pr.DESCRIBE} and kinds[-1] == pr.STOP  # only DESCRIBE (resent if late), our STOP


# ------------------------------------------------------------------------------------ version-1 devices
def test_a_version_1_device_is_refused_naming_the_version():
    scenario = registry.scenario("paper_vb")
    with ServedEngine(ServoConfig(plant=scenario.plant, payload=0.03, protocol_version=1)) as served:
        with pytest.raises(ValueError, match=r"speaks wire-format version 1, so it cannot say what it is; allowed: "
                           r"a device of version 2 \(DESCRIBE\), or --assume-device KIND"):  # fmt: skip
            run(open_device(served.url, open_timeout=OPEN), scenario, "smc", LoopConfig(duration=1.0))
    engine = served.engine
    assert engine.commands == engine.stops == engine.describes == 0 and engine.dropped["version"] >= 1


def test_a_version_1_device_is_spoken_to_in_version_1_when_its_kind_is_stated():
    scenario = registry.scenario("paper_vb")
    with ServedEngine(ServoConfig(plant=scenario.plant, payload=0.03, protocol_version=1, watchdog=60.0)) as served:
        device = open_device(served.url, open_timeout=OPEN, assume="dc-servo").expect(scenario.plant, 1000.0)
        warned = pytest.warns(ds.DeviceWarning, match=r"speaks wire-format version 1: assuming it is a dc-servo "
                              r"with input \[-10, 10\] V as --assume-device says")  # fmt: skip
        with warned, device:  # opened (DESCRIBE unanswered, a READ of version 1 answered), stopped on exit
            assert device.version == 1 and device.assumed and device.description.name == "assumed"
            assert device.write(1, 2.0)
            reading = device.read(2, timeout=30.0)  # a failsafe: the answer is awaited, not a time
            assert reading is not None and reading.frame.version == 1 and reading.input == 2.0
    engine = served.engine
    assert engine.commands == 1 and engine.stops >= 2 and engine.u == 0.0 and engine.describes == 0


def test_a_stated_kind_that_is_not_the_scenarios_is_refused():
    scenario = registry.scenario("paper_vb")
    with ServedEngine(ServoConfig(plant=scenario.plant, payload=0.03, protocol_version=1)) as served:
        device = open_device(served.url, open_timeout=OPEN, assume="delft-arm")
        with pytest.raises(ds.DeviceMismatch, match=r"\(assumed delft-arm\) does not match scenario 'paper_vb': "
                           r"plant kind: device says delft-arm \(assumed\), scenario needs dc-servo"):  # fmt: skip
            run(device, scenario, "smc", LoopConfig(duration=1.0))
    assert served.engine.commands == served.engine.stops == 0


def test_version_1_servo_sim_on_the_command_line_refused_then_run_with_the_override(tmp_path):
    with ServoSim("--protocol-version", "1") as old:
        code, out, err = _experiment(old.url, "paper_vb", tmp_path / "refused")
        assert code == 2 and out == ""
        assert f"payloadctl: error: device {old.url} speaks wire-format version 1" in _one_error_line(err)
        code, out, err = _experiment(old.url, "paper_vb", tmp_path / "run", "--duration", "0.3",
                                     "--assume-device", "dc-servo")  # fmt: skip
    assert code == 0, err
    assert err.splitlines() == [
        f"payloadctl: warning: device {old.url} speaks wire-format version 1: assuming it is a dc-servo with input "
        "[-10, 10] V as --assume-device says; its plant, limits and rates are not checked"
    ]
    assert "completed 300 samples" in out
    record = json.loads((tmp_path / "run" / "paper_vb_smc_metrics.json").read_text())
    assert record["outcome"] == Outcome.COMPLETED.name
    assert record["device_description"]["assumed"] and record["device_description"]["version"] == 1
    assert old.status["protocol_version"] == 1 and old.status["commands"] >= 1 and old.status["describes"] == 0


# ------------------------------------------------------------------------------------ rates the loop cannot keep
@pytest.mark.parametrize("rate", ["1e9", "10001", "0", "-5", "nan", "inf"])
def test_a_rate_the_loop_cannot_keep_is_one_line_before_any_work(rate, capsys, tmp_path):
    code = main(["experiment", "--device", "udp://127.0.0.1:9", "--controller", "smc", "--rate", rate,
                 "--out", str(tmp_path / "out")])  # fmt: skip
    line = _one_error_line(capsys.readouterr().err)
    assert code == 2 and line.startswith(f"payloadctl: error: --rate={float(rate)!r} is not allowed; allowed: ")
    assert "a number in (0, 10000] Hz" in line and "BENCHMARKS.md" in line
    assert not (tmp_path / "out").exists()  # refused before the output folder, the kernels or the device


@pytest.mark.parametrize("rate", [1e9, MAX_RATE * (1 + 1e-12), 0.0, -1.0, math.nan, math.inf, "fast"])
def test_loop_config_refuses_the_same_rates(rate):
    with pytest.raises(ValueError, match=r"^rate=.* allowed: a number in \(0, 10000\] Hz"):
        LoopConfig(rate=rate)
    assert LoopConfig(rate=MAX_RATE).rate == MAX_RATE == 10_000.0
