"""The device wire format, version 2: fixed-size little-endian frames with a CRC32, the same over UDP and serial.

Every frame is a 16-byte header, a payload whose layout depends on the frame type, and a CRC32
(``zlib.crc32``, the IEEE 802.3 polynomial) of every byte before it:

======  ======  =========  ==========================================================================
offset  size    type       field
======  ======  =========  ==========================================================================
0       2       bytes      magic ``b"PC"`` (0x50 0x43)
2       1       uint8      version, :data:`VERSION` (2; a version-1 device speaks types 1 to 4 only)
3       1       uint8      frame type: 1 READ, 2 STATE, 3 COMMAND, 4 STOP, 5 DESCRIBE, 6 DESCRIPTION
4       4       uint32     sequence number (the host counts up; a STATE or DESCRIPTION echoes the request's)
8       8       uint64     sender's time stamp, ns of its monotonic clock
16      p       payload    READ, STOP, DESCRIBE: none (p = 0); COMMAND: input f64 (plant units, SI) (p = 8);
                           STATE, DESCRIPTION: see below (p = 56)
16 + p  4       uint32     CRC32 of bytes 0 .. 16 + p - 1
======  ======  =========  ==========================================================================

STATE payload (p = 56): angle f64 (rad, at the frame's time stamp), velocity f64 (rad/s, NaN when not measured),
applied input f64 (plant units), applied_ns uint64 (device time at which the last COMMAND was applied, ns), ack
uint32 (its sequence number), flags uint32 (:data:`VELOCITY_VALID`, :data:`WATCHDOG`, :data:`STOPPED`), then
uint32 counters: commands received, STOP frames received, watchdog trips, frames dropped by the device.

DESCRIPTION payload (p = 56), the device's answer to a DESCRIBE (which changes nothing on the device):

======  ====  =======  ===============================================================================
offset  size  type     field
======  ====  =======  ===============================================================================
16      2     uint16   plant kind: 0 delft-arm, 1 delft-arm-full, 2 dc-servo, 3 input-affine, 65535 other
18      2     uint16   input unit: 0 unspecified, 1 m, 2 V, 3 A, 4 N m, 5 N, 6 rad
20      4     uint32   number of joints
24      16    bytes    name, ASCII, padded with NUL bytes (informative: never compared)
40      8     float64  input lower limit (in the input unit)
48      8     float64  input upper limit
56      8     float64  lowest sample rate the device accepts, Hz
64      8     float64  highest sample rate the device accepts, Hz
======  ====  =======  ===============================================================================

The codes are :data:`payloadctl.realtime.describe.KINDS` and :data:`~payloadctl.realtime.describe.UNITS`.
Frame sizes: READ, STOP and DESCRIBE 20 bytes, COMMAND 28, STATE and DESCRIPTION 76. Over a byte stream (serial)
the magic marks the start of a frame; a receiver that finds a bad frame skips one byte and searches for the next
magic (:class:`StreamDecoder`). :func:`decode` also reads version-1 frames (types 1 to 4, the same layouts), so
that a host can recognise a version-1 device and, when told what it is, talk to it in version 1.
"""

from __future__ import annotations

import struct
import zlib
from typing import NamedTuple

MAGIC = b"PC"
VERSION = 2
"""The version this host and ``servo-sim`` speak."""

READ, STATE, COMMAND, STOP, DESCRIBE, DESCRIPTION = 1, 2, 3, 4, 5, 6
TYPE_NAMES = {READ: "READ", STATE: "STATE", COMMAND: "COMMAND", STOP: "STOP", DESCRIBE: "DESCRIBE",
              DESCRIPTION: "DESCRIPTION"}  # fmt: skip
VERSION_TYPES = {1: (READ, STATE, COMMAND, STOP), 2: (READ, STATE, COMMAND, STOP, DESCRIBE, DESCRIPTION)}
"""The frame types of each version :func:`decode` reads."""

# STATE flags
VELOCITY_VALID = 1
"""The STATE's velocity is measured by the device (else the host estimates it from the angle)."""
WATCHDOG = 2
"""The device's watchdog has zeroed the input (no COMMAND for its timeout) and no COMMAND came since."""
STOPPED = 4
"""A STOP frame zeroed the input and no COMMAND came since."""

HEADER = struct.Struct("<2sBBIQ")
CRC = struct.Struct("<I")
PAYLOADS = {
    READ: struct.Struct("<"),
    STOP: struct.Struct("<"),
    COMMAND: struct.Struct("<d"),
    STATE: struct.Struct("<dddQIIIIII"),
    DESCRIBE: struct.Struct("<"),
    DESCRIPTION: struct.Struct("<HHI16sdddd"),
}
"""Payload layout per frame type (``struct`` format, little-endian)."""

FIELDS = {
    READ: (),
    STOP: (),
    COMMAND: ("input",),
    STATE: (
        "angle",
        "velocity",
        "input",
        "applied_ns",
        "ack",
        "flags",
        "commands",
        "stops",
        "watchdog_trips",
        "dropped",
    ),
    DESCRIBE: (),
    DESCRIPTION: ("kind", "unit", "joints", "name", "input_min", "input_max", "rate_min", "rate_max"),
}
"""Names of the payload values per frame type, in wire order."""

SIZES = {kind: HEADER.size + s.size + CRC.size for kind, s in PAYLOADS.items()}
"""Total frame size per type, bytes."""
MAX_SIZE = max(SIZES.values())

DROP_REASONS = ("short", "magic", "version", "type", "length", "crc", "stale", "unexpected")
"""Why a received frame was dropped (the keys of every drop counter)."""


class FrameError(ValueError):
    """A received frame that cannot be used; ``reason`` is one of :data:`DROP_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class Frame(NamedTuple):
    """One decoded frame: ``kind`` (:data:`READ` ...), ``seq``, ``time_ns``, the payload ``values``
    (in the order of :data:`FIELDS`) and the ``version`` it came in."""

    kind: int
    seq: int
    time_ns: int
    values: tuple
    version: int = VERSION

    def field(self, name: str):
        """The payload value called ``name`` (see :data:`FIELDS`)."""
        return self.values[FIELDS[self.kind].index(name)]


def _check_kind(kind: int, version: int) -> None:
    if version not in VERSION_TYPES:
        raise ValueError(f"version={version!r} is not allowed; allowed: {sorted(VERSION_TYPES)}")
    if kind not in VERSION_TYPES[version]:
        raise ValueError(f"kind={kind!r} is not allowed in version {version}; allowed: {list(VERSION_TYPES[version])}")


def encode(kind: int, seq: int, time_ns: int, *values, version: int = VERSION) -> bytes:
    """The frame's bytes.

    Parameters
    ----------
    kind : int
        :data:`READ`, :data:`STATE`, :data:`COMMAND`, :data:`STOP`, :data:`DESCRIBE` or :data:`DESCRIPTION`.
    seq : int
        Sequence number, taken modulo 2**32.
    time_ns : int
        Sender's time stamp, ns (modulo 2**64).
    *values
        Payload values in the order of :data:`FIELDS` (SI units: rad, rad/s, the plant's input unit, Hz).
    version : int
        Wire-format version of the frame (1 only for a version-1 device: types 1 to 4).

    Returns
    -------
    bytes, length ``SIZES[kind]``
    """
    _check_kind(kind, version)
    body = HEADER.pack(MAGIC, version, kind, seq & 0xFFFFFFFF, time_ns & 0xFFFFFFFFFFFFFFFF)
    body += PAYLOADS[kind].pack(*values)
    return body + CRC.pack(zlib.crc32(body))


def encode_into(buffer, kind: int, seq: int, time_ns: int, *values, version: int = VERSION) -> int:
    """Write the frame into ``buffer`` (a writable bytes-like object) from offset 0; returns its size."""
    _check_kind(kind, version)
    payload = PAYLOADS[kind]
    HEADER.pack_into(buffer, 0, MAGIC, version, kind, seq & 0xFFFFFFFF, time_ns & 0xFFFFFFFFFFFFFFFF)
    payload.pack_into(buffer, HEADER.size, *values)
    end = HEADER.size + payload.size
    CRC.pack_into(buffer, end, zlib.crc32(memoryview(buffer)[:end]))
    return end + CRC.size


def decode(data) -> Frame:
    """The frame in ``data`` (bytes-like, exactly one frame).

    Raises
    ------
    FrameError
        With ``reason`` ``short``, ``magic``, ``version``, ``type``, ``length`` or ``crc``.
    """
    view = memoryview(data)
    if len(view) < HEADER.size + CRC.size:
        raise FrameError("short", f"frame of {len(view)} bytes; allowed: at least {HEADER.size + CRC.size}")
    magic, version, kind, seq, time_ns = HEADER.unpack_from(view, 0)
    if magic != MAGIC:
        raise FrameError("magic", f"magic {bytes(magic)!r}; allowed: {MAGIC!r}")
    if version not in VERSION_TYPES:
        raise FrameError("version", f"version {version}; allowed: {sorted(VERSION_TYPES)}")
    if kind not in VERSION_TYPES[version]:
        raise FrameError("type", f"frame type {kind} in version {version}; allowed: {list(VERSION_TYPES[version])}")
    if len(view) != SIZES[kind]:
        raise FrameError("length", f"{TYPE_NAMES[kind]} frame of {len(view)} bytes; allowed: {SIZES[kind]}")
    end = SIZES[kind] - CRC.size
    (crc,) = CRC.unpack_from(view, end)
    if crc != zlib.crc32(view[:end]):
        raise FrameError("crc", f"CRC32 {crc:#010x} does not match the frame's {zlib.crc32(view[:end]):#010x}")
    return Frame(kind, seq, time_ns, PAYLOADS[kind].unpack_from(view, HEADER.size), version)


def new_counter() -> dict[str, int]:
    """A drop counter: zero for every reason of :data:`DROP_REASONS`."""
    return dict.fromkeys(DROP_REASONS, 0)


class StreamDecoder:
    """Frames from a byte stream (serial): resynchronises on the magic after any bad byte.

    ``feed(data)`` returns the complete valid frames found so far; bad frames are counted in ``dropped``
    (reasons of :data:`DROP_REASONS`), and the bytes skipped while searching for a magic in ``skipped_bytes``.
    At most :data:`MAX_SIZE` bytes are buffered between calls.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.dropped = new_counter()
        self.skipped_bytes = 0

    def feed(self, data) -> list[Frame]:
        """Append ``data`` (bytes-like) and return the frames it completes."""
        self._buf += data
        out: list[Frame] = []
        buf = self._buf
        while True:
            start = buf.find(MAGIC)
            if start < 0:
                keep = 1 if buf.endswith(MAGIC[:1]) else 0  # half a magic may be completed by the next bytes
                self.skipped_bytes += len(buf) - keep
                del buf[: len(buf) - keep]
                return out
            if start:
                self.skipped_bytes += start
                del buf[:start]
            if len(buf) < HEADER.size:
                return out
            version, kind = buf[2], buf[3]
            if version not in VERSION_TYPES or kind not in VERSION_TYPES[version]:
                self.dropped["version" if version not in VERSION_TYPES else "type"] += 1
                del buf[:1]
                continue
            size = SIZES[kind]
            if len(buf) < size:
                return out
            try:
                out.append(decode(buf[:size]))
            except FrameError as exc:
                self.dropped[exc.reason] += 1
                del buf[:1]  # a false magic or a damaged frame: search again one byte on
                continue
            del buf[:size]
