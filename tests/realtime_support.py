"""Helpers of the real-time tests: servo-sim and experiment as subprocesses, synchronised on their output lines."""

from __future__ import annotations

import json
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path

import payloadctl
from payloadctl.realtime import protocol as pr

TIMEOUT = 120.0  # s: a failsafe against a hung subprocess, never a synchronisation


def _env() -> dict:
    env = dict(os.environ)
    src = str(Path(payloadctl.__file__).resolve().parents[1])  # the package under test, also in a worktree
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def payloadctl_process(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "payloadctl", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )


class Lines:
    """The stdout lines of a process, read by a thread; :meth:`wait_for` blocks until one matches."""

    def __init__(self, stream) -> None:
        self._queue: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self._thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self._queue.put(line.rstrip("\n"))
        self._queue.put(None)

    def wait_for(self, predicate) -> str:
        while True:
            line = self._queue.get(timeout=TIMEOUT)
            if line is None:
                raise AssertionError(f"the process ended before the expected line; it printed {self.seen!r}")
            self.seen.append(line)
            if predicate(line):
                return line

    def rest(self) -> list[str]:
        self._thread.join(TIMEOUT)
        out = []
        while not self._queue.empty():
            line = self._queue.get()
            if line is not None:
                out.append(line)
        self.seen += out
        return out


class ServoSim:
    """``payloadctl servo-sim --port 0 ARGS`` as a context manager: ``url`` once ready, ``status`` after exit."""

    def __init__(self, *args: str) -> None:
        self.args = args
        self.status: dict | None = None

    def __enter__(self) -> ServoSim:
        self.process = payloadctl_process("servo-sim", "--port", "0", *self.args)
        self.lines = Lines(self.process.stdout)
        ready = self.lines.wait_for(lambda line: line.startswith("servo-sim ready"))
        self.url = ready.split()[-1]
        self.port = int(self.url.rsplit(":", 1)[1])
        return self

    def kill(self) -> None:
        self.process.kill()
        self.process.wait(TIMEOUT)

    def __exit__(self, *exc) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
        self.process.wait(TIMEOUT)
        for line in self.lines.rest():
            if line.startswith("servo-sim status "):
                self.status = json.loads(line[len("servo-sim status ") :])
        for stream in (self.process.stderr, self.process.stdout):
            if stream is not None:
                stream.close()


class ServedEngine:
    """A :class:`ServoEngine` served by ``serve_udp`` in a thread of this process (no loop runs against it here):
    ``url`` and ``port`` while it runs, ``engine`` (its counters) after exit."""

    def __init__(self, config) -> None:
        self.config = config
        self.engine = None

    def __enter__(self) -> ServedEngine:
        from payloadctl.realtime.servo_sim import ServoEngine, serve_udp

        ServoEngine(self.config, 0.0).measure(1e-3)  # compile the plant kernel before serving
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.url = f"udp://127.0.0.1:{self.port}"
        self._stop = threading.Event()

        def serve() -> None:
            self.engine = serve_udp(self.config, self.sock, stop=self._stop.is_set)

        self._thread = threading.Thread(target=serve, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(TIMEOUT)
        self.sock.close()


def device_state(port: int, seq: int = 1_000_000) -> tuple[int, dict]:
    """The servo's clock (ns, the STATE's time stamp) and its STATE, through a READ of our own (no STOP, so the
    servo is not disturbed)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(5.0)
        sock.connect(("127.0.0.1", port))
        sock.send(pr.encode(pr.READ, seq, 0))
        while True:
            frame = pr.decode(sock.recv(256))
            if frame.seq == seq:
                return frame.time_ns, dict(zip(pr.FIELDS[pr.STATE], frame.values, strict=True))


def query_state(port: int, seq: int = 1_000_000) -> dict:
    """The servo's STATE through a READ of our own (no STOP, so the servo is not disturbed)."""
    return device_state(port, seq)[1]


PROGRESS = re.compile(r"experiment: (\d+)/(\d+) samples")


def progress_at_least(k: int):
    def predicate(line: str) -> bool:
        m = PROGRESS.match(line)
        return m is not None and int(m.group(1)) >= k

    return predicate
