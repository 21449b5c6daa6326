"""A simulated servo behind the wire format: eq. (28) integrated in real time with the simulation's plant kernels.

:class:`ServoEngine` is the device's logic, transport-free: it integrates the plant from the time of the last
frame to now with the input held (the loop's own ``integrate_sample``, RK4 steps of at most ``max_step`` s, so
a 1 kHz host gets the zero-order hold of :func:`payloadctl.simulate`), answers READ and STOP with a STATE
frame and DESCRIBE with a DESCRIPTION of its plant (:func:`~payloadctl.realtime.describe.describe_plant`; it
accepts rates from ``1 / watchdog`` to :data:`~payloadctl.realtime.timing.MAX_RATE`), applies COMMAND frames,
and zeroes the input when no COMMAND arrived for ``watchdog`` s. With ``protocol_version=1`` it plays a
version-1 device: it drops every version-2 frame (DESCRIBE included) and speaks version 1, for testing hosts.
:func:`serve_udp` runs it on 127.0.0.1 (``payloadctl servo-sim``); a test or a firmware model can run the same
engine behind a serial line.
"""

from __future__ import annotations

import collections
import math
import select
import socket
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validate as v
from ..actuation import Actuator
from . import protocol as pr
from .amplifier import ActuatorStage
from .describe import describe_plant
from .held_plant import HeldPlant
from .timing import MAX_RATE


@dataclass(frozen=True)
class ServoConfig:
    """The simulated device: plant, measurement and link faults.

    Parameters
    ----------
    plant : plant object
        The simulated plant (``paper_vb``'s :class:`~payloadctl.plants.DCServo` by default at the CLI).
    payload : float
        Payload, kg (constant).
    x0 : tuple of float
        Initial state (rad, rad/s).
    latency : float
        Every received frame is processed this long after it arrived, s (a one-way delay, host to device).
    loss : float
        Probability in [0, 1) that a received frame is dropped (counted in ``dropped``).
    noise : float
        Standard deviation of Gaussian noise on the reported angle, rad (before quantisation).
    encoder_counts : int
        Counts per revolution; the angle is reported in steps of ``2 pi / encoder_counts`` rad (0: exact).
    report_velocity : bool
        Report the true velocity (flag ``VELOCITY_VALID``); otherwise the host estimates it.
    watchdog : float
        The input is zeroed when no COMMAND arrived for this long, s.
    max_step : float
        Largest RK4 step, s.
    seed : int
        Seed of the noise and the loss.
    protocol_version : int
        Wire-format version the device speaks: 2 (:data:`~payloadctl.realtime.protocol.VERSION`, with DESCRIBE)
        or 1 (a device of version 1, which knows no DESCRIBE).
    actuator : Actuator or None
        The device's own actuator between the received command and the plant (an amplifier's bandwidth and slew
        rate, ``payloadctl.realtime.amplifier.ActuatorStage``), stepped once per command at
        ``sample_time``; None: the command reaches the plant as received.
    sample_time : float
        The control rate's sample time the actuator's discrete model is computed for, s.
    """

    plant: object
    payload: float
    x0: tuple = (0.0, 0.0)
    latency: float = 0.0
    loss: float = 0.0
    noise: float = 0.0
    encoder_counts: int = 0
    report_velocity: bool = True
    watchdog: float = 0.1
    max_step: float = 1e-3
    seed: int = 0
    protocol_version: int = pr.VERSION
    actuator: Actuator | None = None
    sample_time: float = 1e-3

    def __post_init__(self) -> None:
        v.nonnegative("latency", self.latency, "s")
        if not 0.0 <= self.loss < 1.0:
            raise ValueError(f"loss={self.loss!r} is not allowed; allowed: a probability in [0, 1)")
        v.nonnegative("noise", self.noise, "rad")
        if isinstance(self.encoder_counts, bool) or not isinstance(self.encoder_counts, int) or self.encoder_counts < 0:
            raise ValueError(f"encoder_counts={self.encoder_counts!r} is not allowed; allowed: an integer >= 0")
        v.positive("watchdog", self.watchdog, "s")
        v.positive("max_step", self.max_step, "s")
        v.positive("sample_time", self.sample_time, "s")
        if self.actuator is not None and not isinstance(self.actuator, Actuator):
            raise ValueError(f"actuator={self.actuator!r} is not allowed; allowed: a payloadctl.Actuator or None")
        if self.protocol_version not in pr.VERSION_TYPES:
            raise ValueError(
                f"protocol_version={self.protocol_version!r} is not allowed; allowed: {sorted(pr.VERSION_TYPES)}"
            )
        self.plant.check_payload(self.payload)  # type: ignore[attr-defined]
        if len(self.x0) != self.plant.order:  # type: ignore[attr-defined]
            raise ValueError(f"x0={self.x0!r} is not allowed; allowed: {self.plant.order} numbers")  # type: ignore


class ServoEngine:
    """The device's state machine over the wire format (see the module docstring).

    Parameters
    ----------
    config : ServoConfig
    now : float
        Device time at start, s (monotonic clock).
    """

    def __init__(self, config: ServoConfig, now: float) -> None:
        self.config = config
        plant = config.plant
        self.plant = HeldPlant(plant, config.payload, config.x0, now, config.watchdog, config.max_step)
        self._ulo, self._uhi = float(plant.input_min), float(plant.input_max)  # type: ignore[attr-defined]
        self._stage = (
            None
            if config.actuator is None
            else ActuatorStage(config.actuator, config.sample_time, plant.order, (self._ulo, self._uhi))  # type: ignore[attr-defined]
        )
        self.ack = 0
        self.flags = 0
        self.commands = self.stops = self.watchdog_trips = 0
        self.dropped = pr.new_counter()
        self.injected_loss = 0
        self.describes = 0
        self.version = config.protocol_version
        self.description = describe_plant(plant, (1.0 / config.watchdog, MAX_RATE))
        """What a DESCRIBE is answered with: the plant's kind, unit and limits; rates from 1 / watchdog Hz."""
        self._last_command = now
        self._rng = np.random.default_rng(config.seed)

    @property
    def u(self) -> float:
        """The input applied now, plant units."""
        return self.plant.u

    def advance(self, now: float) -> None:
        """Bring the plant to ``now`` (s): the watchdog fires at its exact expiry time."""
        self.plant.advance(now)
        if self.plant.trips > self.watchdog_trips:
            self.watchdog_trips = self.plant.trips
            self.flags |= pr.WATCHDOG
            if self._stage is not None:
                self._stage.reset()  # the input was zeroed: the next command settles the actuator again

    def watchdog_deadline(self) -> float:
        """Device time at which the watchdog fires (inf when it is not armed), s."""
        return self.plant.expiry

    def measure(self, now: float) -> tuple[float, float]:
        """The reported angle (rad, noisy and quantised) and velocity (rad/s, NaN when not reported) at ``now``."""
        x = self.plant.state_at(now)
        angle = float(x[0])
        if self.config.noise > 0.0:
            angle += float(self._rng.normal(0.0, self.config.noise))
        if self.config.encoder_counts > 0:
            step = 2.0 * math.pi / self.config.encoder_counts
            angle = step * math.floor(angle / step + 0.5)
        velocity = float(x[1]) if self.config.report_velocity else math.nan
        return angle, velocity

    def state_frame(self, seq: int, now: float) -> bytes:
        """A STATE frame answering the request ``seq`` at device time ``now`` (s)."""
        angle, velocity = self.measure(now)
        flags = self.flags | (pr.VELOCITY_VALID if self.config.report_velocity else 0)
        dropped = sum(self.dropped.values()) + self.injected_loss
        return pr.encode(
            pr.STATE, seq, round(now * 1e9), angle, velocity, self.u, round(self._last_command * 1e9), self.ack, flags,
            self.commands, self.stops, self.watchdog_trips, dropped, version=self.version,
        )  # fmt: skip

    def handle(self, frame: pr.Frame, now: float) -> bytes | None:
        """Act on a decoded frame at device time ``now`` (s); returns the reply or None."""
        if frame.version != self.version:
            self.dropped["version"] += 1  # as a device of the other version would: it cannot read the frame
            return None
        self.advance(now)
        if frame.kind == pr.DESCRIBE:
            self.describes += 1
            return pr.encode(pr.DESCRIPTION, frame.seq, round(now * 1e9), *self.description.wire())
        if frame.kind == pr.READ:
            return self.state_frame(frame.seq, now)
        if frame.kind == pr.STOP:
            self.plant.stop(now)
            if self._stage is not None:
                self._stage.reset()
            self.stops += 1
            self.flags = pr.STOPPED
            self.ack = frame.seq  # a STOP starts a new sequence of commands
            self._last_command = now
            return self.state_frame(frame.seq, now)
        if frame.kind == pr.COMMAND:
            if ((frame.seq - self.ack) & 0xFFFFFFFF) >= 0x80000000 or frame.seq == self.ack:
                self.dropped["stale"] += 1  # older than (or a repeat of) the last command applied
                return None
            u = float(frame.values[0])
            if not math.isfinite(u):
                self.dropped["unexpected"] += 1
                return None
            u = min(max(u, self._ulo), self._uhi)
            self.plant.apply(now, u if self._stage is None else self._stage.step(u))
            self.ack = frame.seq
            self.commands += 1
            self.flags = 0
            self._last_command = now
            return None
        self.dropped["unexpected"] += 1  # a STATE or DESCRIPTION sent to the device
        return None

    def receive(self, data, now: float) -> bytes | None:
        """Decode and handle received bytes (one datagram) at ``now`` (s); bad frames are counted, not raised."""
        if self.config.loss > 0.0 and self._rng.random() < self.config.loss:
            self.injected_loss += 1
            return None
        try:
            frame = pr.decode(data)
        except pr.FrameError as exc:
            self.dropped[exc.reason] += 1
            return None
        return self.handle(frame, now)

    def status(self) -> dict:
        """Counters, the last input (plant units) and the description, for the exit report."""
        return {
            "last_input": self.u,
            "commands": self.commands,
            "stops": self.stops,
            "describes": self.describes,
            "protocol_version": self.version,
            "description": self.description.summary(),
            "watchdog_trips": self.watchdog_trips,
            "dropped": dict(self.dropped),
            "injected_loss": self.injected_loss,
            "state": [float(s) for s in self.plant.x],
            "state_time": self.plant.t,
        }


def serve_udp(config: ServoConfig, sock: socket.socket, stop=lambda: False) -> ServoEngine:
    """Serve ``config``'s servo on the bound UDP socket ``sock`` until ``stop()`` is true; returns the engine.

    Frames are processed ``config.latency`` s after they arrive; the watchdog is applied even while no frame
    arrives (the loop wakes at its expiry).
    """

    def clock() -> float:  # whole ns, so that the time stamps sent (ns) are exactly the instants integrated to
        return time.monotonic_ns() * 1e-9

    engine = ServoEngine(config, clock())
    pending: collections.deque = collections.deque()  # (release time, data, address)
    buf = bytearray(2048)
    sock.setblocking(False)
    while not stop():
        now = clock()
        while pending and pending[0][0] <= now:
            _, data, addr = pending.popleft()
            reply = engine.receive(data, now)
            if reply is not None:
                try:
                    sock.sendto(reply, addr)
                except OSError:
                    pass  # the host has gone; the watchdog takes over
            now = clock()
        engine.advance(now)
        wake = min(engine.watchdog_deadline(), pending[0][0] if pending else math.inf, now + 0.05)
        ready, _, _ = select.select([sock], [], [], max(0.0, wake - clock()))
        if ready:
            while True:
                try:
                    n, addr = sock.recvfrom_into(buf)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break  # e.g. an ICMP error from an earlier reply
                if config.latency > 0.0:
                    pending.append((clock() + config.latency, bytes(buf[:n]), addr))
                    continue
                reply = engine.receive(memoryview(buf)[:n], clock())  # no delay: at once
                if reply is not None:
                    try:
                        sock.sendto(reply, addr)
                    except OSError:
                        pass
    engine.advance(clock())
    return engine


def _serve_process(config: ServoConfig, host: str, port: int, conn, stop_event) -> None:
    """Body of :class:`SimulatedServo`'s process: bind, compile, say ready, serve until ``stop_event``."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops it (Ctrl-C reaches the whole process group)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        conn.send(("error", f"port={port!r} cannot be bound on {host}: {exc.strerror or exc}"))
        sock.close()
        return
    ServoEngine(config, 0.0).measure(1e-3)  # compile (or load) the plant kernel before answering
    conn.send(("ready", sock.getsockname()[1]))
    try:
        engine = serve_udp(config, sock, stop=stop_event.is_set)
    finally:
        sock.close()
    conn.send(("status", engine.status()))


class SimulatedServo:
    """A :class:`ServoEngine` served over UDP by another process on this machine, as a context manager.

    ``with SimulatedServo(config) as servo:`` starts the process and waits until it listens; ``servo.url`` is its
    address (``udp://127.0.0.1:PORT``) and ``servo.device()`` a :class:`~payloadctl.realtime.device.UdpDevice` for
    it; on exit the process is stopped and ``servo.status`` holds its counters (:meth:`ServoEngine.status`).
    ``payloadctl servo-sim`` is the same server as a command. The process is started by multiprocessing's
    ``spawn``: a script that uses this needs the usual ``if __name__ == "__main__":`` guard.

    Parameters
    ----------
    config : ServoConfig
    port : int
        UDP port (0: a free one).
    host : str
        Address to bind.
    """

    def __init__(self, config: ServoConfig, port: int = 0, host: str = "127.0.0.1") -> None:
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ValueError(f"port={port!r} is not allowed; allowed: an integer in 0..65535")
        self.config, self.host, self.port = config, host, port
        self.url = ""
        self.status: dict | None = None
        self._process: Any = None

    def __enter__(self) -> SimulatedServo:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no state shared with this one
        self._conn, child = ctx.Pipe()
        self._stop = ctx.Event()
        self._process = ctx.Process(
            target=_serve_process, args=(self.config, self.host, self.port, child, self._stop), daemon=True
        )
        self._process.start()
        child.close()
        try:
            kind, value = self._conn.recv()
        except EOFError:
            self._process.join()
            code = self._process.exitcode
            raise OSError(f"the simulated servo's process ended before it listened (exit code {code})") from None
        if kind == "error":
            self._process.join()
            raise OSError(value)
        self.port = int(value)
        self.url = f"udp://{self.host}:{self.port}"
        return self

    def device(self, open_timeout: float = 1.0):
        """A (not yet opened) device for this servo."""
        from .device import UdpDevice

        return UdpDevice(self.host, self.port, open_timeout)

    def __exit__(self, *exc) -> None:
        if self._process is None:
            return
        self._stop.set()
        try:
            kind, value = self._conn.recv()
            if kind == "status":
                self.status = value
        except EOFError:
            pass  # the process was killed
        self._process.join()
        self._conn.close()
        self._process = None
