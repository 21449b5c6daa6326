"""The serial device against a pseudo-terminal pair: a firmware model on the master side runs the servo engine."""

from __future__ import annotations

import os
import select
import threading
import time
import tty

import numpy as np
import pytest

pytest.importorskip("serial")

from payloadctl import registry  # noqa: E402
from payloadctl.realtime import LoopConfig, Outcome, SerialDevice, open_device, run  # noqa: E402
from payloadctl.realtime import protocol as pr  # noqa: E402
from payloadctl.realtime.offline import replay  # noqa: E402
from payloadctl.realtime.servo_sim import ServoConfig, ServoEngine  # noqa: E402


class Firmware:
    """A microcontroller's side of the line: frames in, the engine's answers out; every 50th answer is preceded
    by noise bytes (a line glitch) that the host must skip."""

    def __init__(self, master: int, config: ServoConfig) -> None:
        self.master = master
        self.engine = ServoEngine(config, time.monotonic_ns() * 1e-9)
        self.decoder = pr.StreamDecoder()
        self.done = threading.Event()
        self.replies = 0
        self.thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self) -> None:
        while not self.done.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            for frame in self.decoder.feed(data):
                reply = self.engine.handle(frame, time.monotonic_ns() * 1e-9)
                if reply is not None:
                    self.replies += 1
                    false_start = b"\x00PC" + bytes([pr.VERSION, pr.COMMAND]) + bytes(10)  # a false frame start
                    noise = false_start if self.replies % 50 == 0 else b""
                    os.write(self.master, noise + reply)


@pytest.fixture
def pty_servo():
    master, slave = os.openpty()
    tty.setraw(master)
    firmware = Firmware(master, ServoConfig(plant=registry.scenario("paper_vb").plant, payload=0.03))
    firmware.thread.start()
    try:
        yield os.ttyname(slave), firmware
    finally:
        firmware.done.set()
        firmware.thread.join(10.0)
        os.close(slave)
        os.close(master)


def test_serial_url_is_a_serial_device():
    device = open_device("serial:///dev/ttyACM0?baud=921600")
    assert isinstance(device, SerialDevice) and (device.port, device.baud) == ("/dev/ttyACM0", 921600)


def test_experiment_over_a_serial_line(pty_servo):
    """1 s at 1 kHz through the pty: completes, the glitches are skipped and counted, the replay agrees."""
    path, firmware = pty_servo
    scenario = registry.scenario("paper_vb")
    config = LoopConfig(duration=1.0, device_timeout=2.0, max_consecutive_overruns=10**6)
    result = run(open_device(f"serial://{path}"), scenario, "afc", config)
    assert result.outcome is Outcome.COMPLETED, result.message
    assert result.log.size == 1001 and result.stop_acknowledged
    assert firmware.engine.commands >= 1 and firmware.engine.u == 0.0 and firmware.engine.stops >= 2
    assert firmware.replies >= 50 and result.dropped["crc"] >= 1  # the false frame before every 50th answer
    assert firmware.engine.describes == 1 and result.device_description["name"] == "DCServo"  # over the stream too
    assert result.device_description["version"] == pr.VERSION and not result.device_description["assumed"]
    rep = replay(result.log, scenario, "afc", result.sample_time)
    np.testing.assert_array_equal(result.log.y[: result.log.size], rep.y)  # bitwise: see test_realtime_loop
    assert result.metrics == rep.metrics
