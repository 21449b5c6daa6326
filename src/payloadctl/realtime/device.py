"""Devices the real-time loop talks to: a context manager with ``open``, ``read``, ``write`` and ``stop``.

Both devices speak the frames of :mod:`payloadctl.realtime.protocol`. ``open`` first sends a DESCRIBE and
keeps the device's DESCRIPTION in ``description`` (a version-1 device, which answers no DESCRIBE, is recognised
by its answer to a version-1 READ and then spoken to in version 1); when the caller said what it needs
(:meth:`Device.expect`, as :func:`~payloadctl.realtime.run` does) it compares the two
(:func:`~payloadctl.realtime.describe.check`) and refuses a mismatch with a
:class:`~payloadctl.realtime.describe.DeviceMismatch` before anything else is sent. Then it sends a STOP and
waits for the device's STATE (so an address where nothing answers is an error at once); ``read`` sends a READ
and waits for the STATE echoing its sequence number; ``write`` sends a COMMAND; ``stop`` sends STOP frames (zero
input), and the context manager calls it on every exit, also on an exception or Ctrl-C. Malformed, stale and
unexpected frames are dropped and counted in ``dropped`` (reasons of
:data:`~payloadctl.realtime.protocol.DROP_REASONS`).

==============================  ==========================================================================
address                         device
==============================  ==========================================================================
``udp://HOST:PORT``             :class:`UdpDevice` (e.g. ``payloadctl servo-sim --port PORT``)
``serial:///dev/ttyX?baud=B``   :class:`SerialDevice` (pyserial; baud 115200 by default)
==============================  ==========================================================================
"""

from __future__ import annotations

import contextlib
import select
import socket
import time
import urllib.parse
from typing import NamedTuple

from . import describe as ds
from . import protocol as pr


class DeviceError(OSError):
    """A device that cannot be opened or has failed (one line, for the CLI)."""


class Reading(NamedTuple):
    """One STATE from the device: ``time`` (device clock, s), ``angle`` (rad), ``velocity`` (rad/s, NaN when the
    device does not measure it), ``input`` (the input it applies, plant units), ``flags``, ``ack`` (number of the
    last command applied) and ``applied`` (device time it was applied, s); ``frame`` has the counters."""

    time: float
    angle: float
    velocity: float
    input: float
    flags: int
    ack: int
    applied: float
    frame: pr.Frame


class Device:
    """Base of the devices: the protocol over ``_send`` and ``_receive`` (see the module docstring).

    Parameters
    ----------
    open_timeout : float
        How long :meth:`open` waits for the device's first answer (to its DESCRIBE), and then for its STATE, s.
    assume : str or None
        What a device without DESCRIBE (version 1) is: a kind of :data:`~payloadctl.realtime.describe.KINDS`
        (``--assume-device``); None refuses such a device when :meth:`expect` was called.
    report : callable or None
        ``report(line)`` for the one line saying that an assumed description is used (default: a
        :class:`~payloadctl.realtime.describe.DeviceWarning`).
    """

    url = ""

    def __init__(self, open_timeout: float = 1.0, assume: str | None = None, report=None) -> None:
        self.open_timeout = float(open_timeout)
        if assume is not None:
            ds.kind_code(assume)  # refused at once, naming the kinds allowed
        self.assume = assume
        self.report = report
        self.dropped = pr.new_counter()
        self._seq = 0
        self._buf = bytearray(pr.MAX_SIZE)
        self.last_state: pr.Frame | None = None
        self.version = pr.VERSION  # spoken with the device: 1 for a version-1 device
        self.description: ds.DeviceDescription | None = None  # what it said it is (or was assumed to be)
        self.assumed = False
        self._expected: tuple | None = None

    # transport: implemented by each device
    def _connect(self) -> None:  # pragma: no cover - every device defines it
        raise NotImplementedError

    def _send(self, data: bytes) -> None:  # pragma: no cover
        raise NotImplementedError

    def _frames(self, timeout: float) -> list:  # pragma: no cover
        """Frames (or FrameError) received within ``timeout`` s (empty when none)."""
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover
        raise NotImplementedError

    # protocol
    def expect(self, plant, rate: float, scenario: str = "the scenario") -> Device:
        """Make :meth:`open` check the device against ``plant`` and ``rate`` (Hz) before it sends anything else.

        Parameters
        ----------
        plant : plant object
            The scenario's plant (kind, input unit and limits, joints).
        rate : float
            The sample rate the run will use, Hz.
        scenario : str
            How a refusal names the scenario.

        Returns
        -------
        Device
            This device, for ``with device.expect(plant, rate):``.
        """
        self._expected = (plant, float(rate), scenario)
        return self

    def open(self) -> Reading:
        """Connect, identify the device (DESCRIBE; checked if :meth:`expect` was called), send a STOP (zero input,
        new command sequence) and return the device's answer.

        Raises
        ------
        DeviceError
            The device cannot be opened or does not answer.
        DeviceMismatch
            The device does not match what :meth:`expect` said, or gives no description and ``assume`` is None.
        """
        self._connect()
        self._seq = 0
        try:
            self._identify()
            if self._expected is not None:
                plant, rate, scenario = self._expected
                self.description, self.assumed = ds.accept(self.description, self.version, f"device {self.url}",
                                                           plant, rate, scenario, self.assume, self.report)  # fmt: skip
        except BaseException:
            self.close()
            raise
        reading = self._request(pr.STOP, self.open_timeout)
        if reading is None:
            self.close()
            raise DeviceError(f"device {self.url} did not answer within {self.open_timeout:g} s")
        return reading

    def _identify(self) -> None:
        """DESCRIBE, sent again at 1/4 of ``open_timeout`` (a frame lost), then a version-1 READ at 1/2: the first
        answer sets ``version`` and ``description`` (None for a device without DESCRIBE)."""
        self.version, self.description, self.assumed = pr.VERSION, None, False
        T = self.open_timeout
        sends = [(0.0, pr.DESCRIBE, pr.VERSION), (T / 4, pr.DESCRIBE, pr.VERSION), (T / 2, pr.READ, 1)]
        start = time.perf_counter()
        while True:
            elapsed = time.perf_counter() - start
            while sends and sends[0][0] <= elapsed:
                _, kind, version = sends.pop(0)
                with contextlib.suppress(OSError):
                    self._send(pr.encode(kind, 0, time.monotonic_ns(), version=version))
            if elapsed >= T:
                raise DeviceError(f"device {self.url} did not answer within {T:g} s")
            for item in self._frames((sends[0][0] if sends else T) - elapsed):
                if isinstance(item, pr.FrameError):
                    self.dropped[item.reason] += 1
                elif item.seq != 0 or item.kind not in (pr.STATE, pr.DESCRIPTION):
                    self.dropped["stale" if item.seq != 0 else "unexpected"] += 1
                else:  # a DESCRIPTION; or a STATE: of version 1, or of a device that knows no DESCRIBE
                    self.version = item.version
                    if item.kind == pr.DESCRIPTION:
                        self.description = ds.DeviceDescription.from_frame(item)
                    return

    def _request(self, kind: int, timeout: float) -> Reading | None:
        seq = self._seq
        try:
            self._send(pr.encode(kind, seq, time.monotonic_ns(), version=self.version))
        except OSError:
            return None
        end = time.perf_counter() + timeout
        while True:
            remaining = end - time.perf_counter()
            if remaining <= 0:
                return None
            for item in self._frames(remaining):
                if isinstance(item, pr.FrameError):
                    self.dropped[item.reason] += 1
                elif item.version != self.version:
                    self.dropped["version"] += 1
                elif item.kind != pr.STATE:
                    self.dropped["unexpected"] += 1
                elif item.seq != seq:
                    self.dropped["stale"] += 1  # the answer to an earlier request, arrived late
                else:
                    self.last_state = item
                    a, vel, u, applied_ns, ack, flags = item.values[:6]
                    return Reading(item.time_ns * 1e-9, a, vel, u, flags, ack, applied_ns * 1e-9, item)

    def read(self, seq: int, timeout: float) -> Reading | None:
        """Ask for the state (request number ``seq``) and wait up to ``timeout`` s; None when no valid answer."""
        self._seq = seq
        return self._request(pr.READ, timeout)

    def write(self, seq: int, u: float) -> bool:
        """Send the input ``u`` (plant units: V, m) as command number ``seq``; False when sending failed."""
        try:
            self._send(pr.encode(pr.COMMAND, seq, time.monotonic_ns(), float(u), version=self.version))
        except OSError:
            return False
        return True

    def stop(self, attempts: int = 3, timeout: float = 0.02) -> bool:
        """Zero input: send STOP until the device acknowledges (at most ``attempts``, ``timeout`` s each)."""
        for _ in range(attempts):
            self._seq += 1
            if self._request(pr.STOP, timeout) is not None:
                return True
        return False

    def __enter__(self) -> Device:
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.stop()
        finally:
            self.close()


class UdpDevice(Device):
    """A device on a UDP port (``payloadctl servo-sim``).

    Parameters
    ----------
    host : str
    port : int
    open_timeout : float
        How long :meth:`open` waits for the first answer, s.
    assume, report : str or None, callable or None
        As for :class:`Device`: what a device without DESCRIBE is, and where the line saying so goes.
    """

    def __init__(self, host: str, port: int, open_timeout: float = 1.0, assume: str | None = None,
                 report=None) -> None:  # fmt: skip
        super().__init__(open_timeout, assume, report)
        self.host, self.port = host, int(port)
        self.url = f"udp://{host}:{port}"
        self._sock: socket.socket | None = None

    def _connect(self) -> None:
        try:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.connect((self.host, self.port))
        except OSError as exc:
            raise DeviceError(f"device {self.url} cannot be opened: {exc.strerror or exc}") from None
        sock.setblocking(False)
        self._sock = sock

    def _send(self, data: bytes) -> None:
        assert self._sock is not None
        self._sock.send(data)

    def _frames(self, timeout: float) -> list:
        assert self._sock is not None
        ready, _, _ = select.select([self._sock], [], [], timeout)
        out: list = []
        if not ready:
            return out
        while True:
            try:
                n = self._sock.recv_into(self._buf)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:  # ICMP port unreachable: nothing listens (yet or any more)
                time.sleep(min(timeout, 1e-4))  # not a synchronisation: no answer can come sooner
                return out
            try:
                out.append(pr.decode(memoryview(self._buf)[:n]))
            except pr.FrameError as exc:
                out.append(exc)

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class SerialDevice(Device):
    """A microcontroller on a serial line (pyserial), speaking the frames of the protocol as a byte stream.

    Parameters
    ----------
    port : str
        Device path, ``/dev/ttyUSB0``.
    baud : int
        Baud rate, bit/s.
    open_timeout : float
        How long :meth:`open` waits for the first answer, s.
    assume, report : str or None, callable or None
        As for :class:`Device`: what a device without DESCRIBE is, and where the line saying so goes.
    """

    def __init__(self, port: str, baud: int = 115200, open_timeout: float = 1.0, assume: str | None = None,
                 report=None) -> None:  # fmt: skip
        super().__init__(open_timeout, assume, report)
        self.port, self.baud = port, int(baud)
        self.url = f"serial://{port}?baud={baud}"
        self._serial = None
        self._decoder = pr.StreamDecoder()

    def _connect(self) -> None:
        try:
            import serial
        except ImportError:
            raise DeviceError("a serial device needs pyserial: pip install 'payloadctl[device]'") from None
        try:
            self._serial = serial.Serial(self.port, self.baud, timeout=0, write_timeout=0.1)
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(f"device {self.url} cannot be opened: {exc}") from None
        self._decoder = pr.StreamDecoder()

    def _send(self, data: bytes) -> None:
        assert self._serial is not None
        self._serial.write(data)

    def _frames(self, timeout: float) -> list:
        ser = self._serial
        assert ser is not None
        ready, _, _ = select.select([ser.fileno()], [], [], timeout)
        if not ready:
            return []
        try:
            data = ser.read(max(1, ser.in_waiting))
        except Exception:  # pyserial raises SerialException (an OSError subclass or not) on a lost port
            return []
        before = dict(self._decoder.dropped)
        frames: list = self._decoder.feed(data)
        for reason, count in self._decoder.dropped.items():
            self.dropped[reason] += count - before[reason]
        return frames

    def close(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(Exception):
                self._serial.close()
            self._serial = None


def open_device(url: str, open_timeout: float = 1.0, assume: str | None = None, report=None) -> Device:
    """The device at ``url`` (not yet opened): ``udp://HOST:PORT`` or ``serial:///dev/ttyX[?baud=B]``.

    Parameters
    ----------
    url : str
        ``udp://HOST:PORT`` (port 1..65535) or ``serial:///dev/ttyX`` with an optional ``?baud=B`` (default
        115200).
    open_timeout : float
        How long :meth:`Device.open` waits for the device's first answer, s.
    assume : str or None
        What a device that gives no description (wire-format version 1) is, a kind of
        :data:`~payloadctl.realtime.describe.KINDS` (``dc-servo``): the run then goes on with that kind, its unit
        and the scenario's limits, unchecked, and says so in one line (``report``). None (the default): such a
        device is refused.
    report : callable or None
        ``report(line)`` for that line (default: a :class:`~payloadctl.realtime.describe.DeviceWarning`).

    Returns
    -------
    Device
        A :class:`UdpDevice` or a :class:`SerialDevice`; use it as a context manager (``with``) to open it and
        stop it at the end.

    Raises
    ------
    ValueError
        Naming the address and the forms allowed, or an ``assume`` that is not a kind.
    """
    allowed = "udp://HOST:PORT or serial:///dev/ttyX[?baud=B]"
    parts = urllib.parse.urlsplit(url)
    if parts.scheme == "udp":
        try:
            port = parts.port
        except ValueError:
            port = None
        if not parts.hostname or port is None or port == 0:
            raise ValueError(f"device={url!r} is not allowed; allowed: {allowed} with a port in 1..65535")
        return UdpDevice(parts.hostname, port, open_timeout, assume, report)
    if parts.scheme == "serial":
        query = urllib.parse.parse_qs(parts.query)
        baud_text = query.get("baud", ["115200"])[0]
        if not parts.path or not baud_text.isdigit() or int(baud_text) <= 0 or set(query) - {"baud"}:
            raise ValueError(f"device={url!r} is not allowed; allowed: {allowed} (baud a positive integer)")
        return SerialDevice(parts.path, int(baud_text), open_timeout, assume, report)
    raise ValueError(f"device={url!r} is not allowed; allowed: {allowed}")
