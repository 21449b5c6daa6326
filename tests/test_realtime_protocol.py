"""The wire format, the simulated servo's engine and the host's handling of bad frames (no wall clock involved)."""

from __future__ import annotations

import math
import socket
import threading
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payloadctl.plants import DCServo
from payloadctl.realtime import describe as ds
from payloadctl.realtime import protocol as pr
from payloadctl.realtime.device import UdpDevice, open_device
from payloadctl.realtime.servo_sim import ServoConfig, ServoEngine
from payloadctl.realtime.timing import MAX_RATE
from payloadctl.simulation.simulate import integrate_open_loop

SAMPLES = {
    pr.READ: (),
    pr.STOP: (),
    pr.COMMAND: (-3.25,),
    pr.STATE: (1.5, -0.25, 9.75, 123456789012, 41, pr.VELOCITY_VALID | pr.STOPPED, 40, 2, 1, 7),
    pr.DESCRIBE: (),
    pr.DESCRIPTION: (2, 2, 1, b"DCServo".ljust(16, b"\0"), -10.0, 10.0, 10.0, 10_000.0),
}


@pytest.mark.parametrize("kind", sorted(SAMPLES))
def test_round_trip_of_every_frame_type(kind):
    data = pr.encode(kind, 0xFFFFFFFF + 6, 2**64 + 99, *SAMPLES[kind])  # seq and time wrap around
    assert len(data) == pr.SIZES[kind]
    assert data[:2] == b"PC" and data[2] == pr.VERSION and data[3] == kind
    frame = pr.decode(data)
    assert frame == pr.Frame(kind, 5, 99, SAMPLES[kind])
    buf = bytearray(pr.MAX_SIZE)
    assert bytes(buf[: pr.encode_into(buf, kind, 5, 99, *SAMPLES[kind])]) == data


def test_documented_layout_little_endian():
    data = pr.encode(pr.COMMAND, 0x01020304, 0x1122334455667788, 2.0)
    assert data[4:8] == bytes([4, 3, 2, 1])
    assert data[8:16] == bytes([0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11])
    assert data[16:24] == np.float64(2.0).astype("<f8").tobytes()
    assert int.from_bytes(data[24:28], "little") == zlib.crc32(data[:24])
    assert pr.SIZES == {pr.READ: 20, pr.STOP: 20, pr.COMMAND: 28, pr.STATE: 76, pr.DESCRIBE: 20, pr.DESCRIPTION: 76}
    assert data[2] == pr.VERSION == 2


def test_documented_description_layout():
    """The offsets of the protocol docstring's DESCRIPTION table (also README.md and docs/guide/realtime.rst)."""
    data = pr.encode(pr.DESCRIPTION, 7, 8, 0x0102, 0x0304, 0x05060708, b"DelftArm", 0.02, 0.2, 10.0, 1e4)
    assert len(data) == 76 and data[2:4] == bytes([2, 6])
    assert data[16:18] == bytes([2, 1]) and data[18:20] == bytes([4, 3]) and data[20:24] == bytes([8, 7, 6, 5])
    assert data[24:40] == b"DelftArm" + bytes(8)
    for offset, value in ((40, 0.02), (48, 0.2), (56, 10.0), (64, 1e4)):
        assert data[offset : offset + 8] == np.float64(value).astype("<f8").tobytes()
    assert int.from_bytes(data[72:76], "little") == zlib.crc32(data[:72])
    assert pr.SIZES[pr.DESCRIBE] == 20 and pr.encode(pr.DESCRIBE, 1, 2)[3] == 5


@pytest.mark.parametrize("kind", sorted(SAMPLES))
def test_truncated_frames_are_refused(kind):
    data = pr.encode(kind, 1, 2, *SAMPLES[kind])
    for n in range(len(data)):
        with pytest.raises(pr.FrameError) as info:
            pr.decode(data[:n])
        assert info.value.reason in ("short", "length")


def test_wrong_crc_version_magic_and_type_are_refused():
    data = bytearray(pr.encode(pr.COMMAND, 1, 2, 1.0))
    for offset in (4, 10, 20, 26):  # header, payload and the CRC itself
        bad = bytearray(data)
        bad[offset] ^= 0x40
        with pytest.raises(pr.FrameError) as info:
            pr.decode(bad)
        assert info.value.reason == "crc"

    def resealed(index, value):
        bad = bytearray(data)
        bad[index] = value
        bad[-4:] = zlib.crc32(bad[:-4]).to_bytes(4, "little")  # a valid CRC: refused for the field itself
        return bytes(bad)

    for frame, reason in ((resealed(2, 3), "version"), (resealed(2, 0), "version"), (resealed(0, 0x51), "magic"),
                          (resealed(3, 9), "type")):  # fmt: skip
        with pytest.raises(pr.FrameError) as info:
            pr.decode(frame)
        assert info.value.reason == reason


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=120))
def test_random_bytes_are_dropped_with_a_reason(data):
    try:
        frame = pr.decode(data)
    except pr.FrameError as exc:
        assert exc.reason in pr.DROP_REASONS
    else:  # only a valid frame decodes, and it re-encodes to the same bytes
        assert pr.encode(frame.kind, frame.seq, frame.time_ns, *frame.values, version=frame.version) == data


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.binary(max_size=40), st.sampled_from(sorted(SAMPLES))), max_size=8), st.integers(1, 97))
def test_stream_decoder_recovers_every_frame_between_garbage(pieces, chunk):
    frames = [pr.encode(kind, i, 10 * i, *SAMPLES[kind]) for i, (_, kind) in enumerate(pieces)]
    stream = b"".join(garbage.replace(b"PC", b"P_") + f for (garbage, _), f in zip(pieces, frames, strict=True))
    decoder = pr.StreamDecoder()
    got = []
    for i in range(0, len(stream), chunk):  # delivered in arbitrary chunks, as a serial port does
        got += decoder.feed(stream[i : i + chunk])
    assert [pr.encode(f.kind, f.seq, f.time_ns, *f.values) for f in got] == frames
    assert decoder.skipped_bytes + sum(decoder.dropped.values()) >= (1 if any(g for g, _ in pieces) else 0)


finite_or_not = st.floats(allow_nan=True, allow_infinity=True)


@settings(max_examples=300, deadline=None)
@given(
    st.integers(0, 0xFFFF), st.integers(0, 0xFFFF), st.integers(0, 0xFFFFFFFF), st.binary(min_size=16, max_size=16),
    st.tuples(finite_or_not, finite_or_not, finite_or_not, finite_or_not),
)  # fmt: skip
def test_any_description_round_trips_and_is_checked_without_raising_anything_else(kind, unit, joints, name, floats):
    """Whatever a device puts in its DESCRIPTION (unknown codes, bytes that are not ASCII, NaN, inf, reversed
    ranges), the frame decodes to the same values and the host's check either passes or is a one-line mismatch."""
    data = pr.encode(pr.DESCRIPTION, 0, 1, kind, unit, joints, name, *floats)
    frame = pr.decode(data)
    assert pr.encode(pr.DESCRIPTION, 0, 1, *frame.values) == data
    description = ds.DeviceDescription.from_frame(frame)
    assert len(description.name) <= 16 and description.name.isprintable() and description.name.isascii()
    assert pr.decode(pr.encode(pr.DESCRIPTION, 0, 1, *description.wire())).values[:3] == (kind, unit, joints)
    try:
        ds.check(description, DCServo(), 1000.0, "device d", "scenario s")
    except ds.DeviceMismatch as exc:
        assert "\n" not in str(exc) and exc.differences and str(exc).startswith("device d does not match scenario s")
    else:  # only a description of the servo passes
        assert (kind, unit, joints) == (2, 2, 1)
    description.summary()  # never raises either


@pytest.mark.parametrize("kind", [pr.DESCRIBE, pr.DESCRIPTION])
def test_every_bit_flip_of_the_new_frames_is_refused(kind):
    data = pr.encode(kind, 3, 4, *SAMPLES[kind])
    for bit in range(8 * len(data)):
        bad = bytearray(data)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(pr.FrameError) as info:
            pr.decode(bad)
        assert info.value.reason in ("magic", "version", "type", "length", "crc")


def test_version_1_frames_decode_but_know_no_describe():
    state = pr.encode(pr.STATE, 5, 6, *SAMPLES[pr.STATE], version=1)
    assert state[2] == 1 and pr.decode(state) == pr.Frame(pr.STATE, 5, 6, SAMPLES[pr.STATE], 1)
    assert pr.StreamDecoder().feed(b"xx" + state + pr.encode(pr.DESCRIBE, 7, 8))[0].version == 1
    for kind in (pr.DESCRIBE, pr.DESCRIPTION):
        with pytest.raises(ValueError, match="not allowed in version 1"):
            pr.encode(kind, 1, 2, *SAMPLES[kind], version=1)
        bad = bytearray(pr.encode(kind, 1, 2, *SAMPLES[kind]))
        bad[2] = 1
        bad[-4:] = zlib.crc32(bad[:-4]).to_bytes(4, "little")
        with pytest.raises(pr.FrameError) as info:
            pr.decode(bad)
        assert info.value.reason == "type"


def test_engine_describes_its_plant_and_a_version_1_engine_does_not():
    engine = _engine(watchdog=0.05)
    frame = pr.decode(engine.receive(pr.encode(pr.DESCRIBE, 9, 0), 0.0))
    assert frame.kind == pr.DESCRIPTION and frame.seq == 9 and frame.version == 2
    assert ds.DeviceDescription.from_frame(frame) == (ds.SERVO, ds.VOLT, 1, "DCServo", -10.0, 10.0, 20.0, MAX_RATE)
    assert engine.describes == 1 and engine.commands == engine.stops == 0 and engine.u == 0.0
    old = _engine(protocol_version=1)
    assert old.receive(pr.encode(pr.DESCRIBE, 9, 0), 0.0) is None and old.dropped["version"] == 1
    assert old.receive(pr.encode(pr.READ, 9, 0), 0.0) is None and old.dropped["version"] == 2
    answer = pr.decode(old.receive(pr.encode(pr.READ, 10, 0, version=1), 0.0))
    assert (answer.kind, answer.seq, answer.version) == (pr.STATE, 10, 1)
    with pytest.raises(ValueError, match="protocol_version=3"):
        _engine(protocol_version=3)


def test_stream_decoder_counts_a_damaged_frame_and_finds_the_next():
    good = pr.encode(pr.COMMAND, 3, 4, 1.0)
    bad = bytearray(pr.encode(pr.COMMAND, 2, 4, 1.0))
    bad[18] ^= 1
    decoder = pr.StreamDecoder()
    assert [f.seq for f in decoder.feed(bytes(bad) + good)] == [3]
    assert decoder.dropped["crc"] == 1


def _engine(**kw) -> ServoEngine:
    return ServoEngine(ServoConfig(plant=DCServo(), payload=0.03, **kw), now=0.0)


def _state(reply: bytes) -> dict:
    frame = pr.decode(reply)
    return dict(zip(pr.FIELDS[pr.STATE], frame.values, strict=True))


def test_engine_integrates_the_simulation_plant_with_the_input_held():
    engine = _engine()
    engine.receive(pr.encode(pr.STOP, 0, 0), 0.0)
    engine.receive(pr.encode(pr.COMMAND, 1, 0, 2.0), 0.0)
    s = _state(engine.receive(pr.encode(pr.READ, 2, 0), 0.05))  # 50 ms later, within the watchdog
    x = integrate_open_loop(DCServo(), [0.0, 0.0], 2.0, 0.05, 50, payload=0.03)
    assert s["angle"] == pytest.approx(x[0], rel=1e-12) and s["velocity"] == pytest.approx(x[1], rel=1e-12)
    assert s["input"] == 2.0 and s["ack"] == 1 and s["commands"] == 1 and s["applied_ns"] == 0


def test_engine_drops_stale_out_of_order_and_malformed_frames():
    engine = _engine()
    engine.receive(pr.encode(pr.STOP, 0, 0), 0.0)
    engine.receive(pr.encode(pr.COMMAND, 5, 0, 1.0), 0.001)
    engine.receive(pr.encode(pr.COMMAND, 4, 0, 9.0), 0.002)  # older than the last applied
    engine.receive(pr.encode(pr.COMMAND, 5, 0, 9.0), 0.003)  # a repeat
    engine.receive(b"\x00" * 28, 0.004)
    engine.receive(pr.encode(pr.COMMAND, 6, 0, 1.0)[:-1], 0.005)
    assert engine.u == 1.0 and engine.dropped["stale"] == 2
    assert engine.dropped["magic"] == 1 and engine.dropped["length"] == 1
    engine.receive(pr.encode(pr.COMMAND, 6, 0, 50.0), 0.006)
    assert engine.u == DCServo().input_max  # the device clamps as well


def test_watchdog_zeroes_the_input_at_its_expiry():
    engine = _engine(watchdog=0.1)
    engine.receive(pr.encode(pr.STOP, 0, 0), 0.0)
    engine.receive(pr.encode(pr.COMMAND, 1, 0, 4.0), 0.01)
    assert engine.watchdog_deadline() == pytest.approx(0.11)
    s = _state(engine.receive(pr.encode(pr.READ, 2, 0), 0.3))
    assert s["input"] == 0.0 and s["flags"] & pr.WATCHDOG and s["watchdog_trips"] == 1
    # the input was held from 0.01 s up to the expiry (0.11 s), then zero: RK4 steps of 1 ms on the same grid
    x = integrate_open_loop(DCServo(), [0.0, 0.0], 4.0, 0.1, 100, payload=0.03)
    x = integrate_open_loop(DCServo(), x, 0.0, 0.19, 190, payload=0.03)
    assert [s["angle"], s["velocity"]] == pytest.approx(x, rel=1e-12)


def test_held_plant_commits_only_at_events_and_checkpoints():
    """Readings do not change the integration: the same events give bitwise the same states."""
    a = _engine().plant
    b = _engine().plant
    for t, u in ((0.0, 3.0), (0.0123, -2.0), (0.0891, 5.0)):
        a.apply(t, u)
        b.apply(t, u)
    for t in np.linspace(0.09, 0.4, 97):
        a.state_at(float(t))  # a reads often, b never
    assert a.state_at(0.41).tolist() == b.state_at(0.41).tolist()
    assert a.t == b.t and 0.41 - 0.05 < a.t <= 0.41  # the same commits: the watchdog's expiry, then every 50 ms
    assert a.trips == b.trips == 1 and a.u == 0.0  # the watchdog fired at 0.1891 s


@settings(max_examples=200, deadline=None)
@given(st.lists(st.binary(max_size=90), max_size=20))
def test_engine_counts_every_bad_datagram_and_never_raises(datagrams):
    engine = _engine()
    bad = other_version = 0
    for i, data in enumerate(datagrams):
        try:
            other_version += pr.decode(data).version != engine.version
        except pr.FrameError:
            bad += 1
        engine.receive(data, 1e-3 * i)
    assert sum(engine.dropped.values()) >= bad  # (a valid frame may still be stale or unexpected)
    valid_dropped = engine.dropped["stale"] + engine.dropped["unexpected"] + other_version
    assert valid_dropped == sum(engine.dropped.values()) - bad


def test_servo_config_refuses_bad_values():
    with pytest.raises(ValueError, match="loss=1.5"):
        ServoConfig(plant=DCServo(), payload=0.03, loss=1.5)
    with pytest.raises(ValueError, match="encoder_counts"):
        ServoConfig(plant=DCServo(), payload=0.03, encoder_counts=-1)


@pytest.mark.parametrize(
    "url", ["tcp://127.0.0.1:5", "udp://127.0.0.1", "udp://:80", "serial://", "serial:///x?baud=z"]
)
def test_bad_device_addresses_are_refused(url):
    with pytest.raises(ValueError, match="device="):
        open_device(url)


def test_host_drops_malformed_stale_and_unexpected_answers():
    """A responder that answers every READ with garbage, a bad CRC, a stale STATE and a COMMAND before the
    right STATE: the read returns the right one and counts each of the others."""
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    done = threading.Event()

    def respond():
        while not done.is_set():
            data, addr = server.recvfrom(256)
            frame = pr.decode(data)
            if frame.kind == pr.STOP and frame.seq == 99:
                break
            if frame.kind == pr.DESCRIBE:  # describes itself as the servo it claims to be, then the noisy answers
                server.sendto(pr.encode(pr.DESCRIPTION, frame.seq, 5, *SAMPLES[pr.DESCRIPTION]), addr)
                continue
            good = pr.encode(pr.STATE, frame.seq, 5, *SAMPLES[pr.STATE])
            bad = bytearray(good)
            bad[20] ^= 1
            for reply in (b"junk", bytes(bad), pr.encode(pr.STATE, frame.seq - 1, 5, *SAMPLES[pr.STATE]),
                          pr.encode(pr.COMMAND, frame.seq, 5, 1.0), good):  # fmt: skip
                server.sendto(reply, addr)

    thread = threading.Thread(target=respond, daemon=True)
    thread.start()
    device = UdpDevice("127.0.0.1", server.getsockname()[1], open_timeout=5.0)
    try:
        device.open()
        reading = device.read(7, timeout=5.0)
        assert reading is not None and reading.frame.seq == 7 and reading.angle == 1.5
        assert device.dropped["short"] == 2 and device.dropped["crc"] == 2
        assert device.dropped["stale"] == 2 and device.dropped["unexpected"] == 2
        assert not math.isnan(reading.applied)
    finally:
        done.set()
        device._send(pr.encode(pr.STOP, 99, 0))
        thread.join(5.0)
        device.close()
        server.close()
