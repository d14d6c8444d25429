"""sitl_mock.relay.LossyRelay against a fake TCP vehicle: whole frames only, seeded loss per
direction, signatures intact, bounded and stoppable."""
from __future__ import annotations

import os
import socket
import threading

os.environ.setdefault("MAVLINK20", "1")

import pytest  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from sitl_mock.relay import FrameCutter, LossyRelay  # noqa: E402

KEY = bytes(range(32))


class _Sink:
    def __init__(self):
        self.data = bytearray()

    def write(self, b):
        self.data += b


def frames(n, sysid=1, key=None):
    """n HEARTBEATs from ``sysid``, seq 0..n-1 (mod 256) with the index in custom_mode."""
    sink = _Sink()
    mav = mavlink2.MAVLink(sink, srcSystem=sysid, srcComponent=1)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = 1
    out = []
    for i in range(n):
        start = len(sink.data)
        mav.heartbeat_send(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, i, 0)
        out.append(bytes(sink.data[start:]))
    return out


def parse_all(data, key=None):
    p = mavlink2.MAVLink(None)
    if key is not None:
        p.signing.secret_key = key
    msgs = p.parse_buffer(bytes(data)) or []
    return [m for m in msgs if m.get_type() != "BAD_DATA"], [m for m in msgs if m.get_type() == "BAD_DATA"]


class FakeVehicle:
    """A TCP server on an ephemeral 127.0.0.1 port: sends ``payload`` to the first client, then
    records what the client sends until it closes."""

    def __init__(self, payload: bytes):
        self.payload = payload
        self.got = bytearray()
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(1)
        self.sock.settimeout(10)
        self.port = self.sock.getsockname()[1]
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        conn.settimeout(10)
        conn.sendall(self.payload)
        try:
            while True:
                b = conn.recv(65536)
                if not b:
                    break
                self.got += b
        except OSError:
            pass
        conn.close()

    def close(self):
        self.thread.join(timeout=10)
        self.sock.close()


def read_until(sock, nbytes, limit_s=10.0):
    """Read from ``sock`` until ``nbytes`` arrived or the stream goes quiet (bounded)."""
    sock.settimeout(1.0)
    buf = bytearray()
    quiet = 0
    while len(buf) < nbytes and quiet < limit_s:
        try:
            b = sock.recv(65536)
        except socket.timeout:
            quiet += 1.0
            continue
        if not b:
            break
        buf += b
    return buf


def session(n, loss_up, loss_down, seed, key=None, garbage=b""):
    down = frames(n, sysid=1, key=key)
    up = frames(n, sysid=255, key=key)
    vehicle = FakeVehicle(b"".join(down) + garbage)
    try:
        with LossyRelay(("127.0.0.1", vehicle.port), loss_up=loss_up, loss_down=loss_down,
                        seed=seed) as relay:
            c = socket.create_connection(("127.0.0.1", relay.port), timeout=10)
            c.sendall(b"".join(up))
            seen = threading.Event()
            deadline = 200  # x 0.05 s: bounded wait for the relay to have cut every frame
            while relay.stats.forwarded["down"] + relay.stats.dropped["down"] < n and deadline:
                seen.wait(0.05)
                deadline -= 1
            # every HEARTBEAT frame has the same length: what was forwarded is what arrives
            expect = relay.stats.forwarded["down"] * len(down[0]) + len(garbage)
            got = read_until(c, expect)
            c.close()
            vehicle.thread.join(timeout=10)
            stats = relay.stats
    finally:
        vehicle.close()
    return down, up, bytes(got), bytes(vehicle.got), stats


def indices(msgs):
    return [m.custom_mode for m in msgs]


def test_no_loss_is_byte_exact_both_ways():
    down, up, got, vgot, stats = session(200, 0.0, 0.0, seed=1, garbage=b"\x01\x02junk")
    assert got == b"".join(down) + b"\x01\x02junk"  # non-frame bytes pass unchanged
    assert vgot == b"".join(up)
    assert stats.forwarded == {"up": 200, "down": 200} and stats.dropped == {"up": 0, "down": 0}


def test_seeded_loss_drops_whole_frames_in_order_and_is_reproducible():
    n = 600
    down, up, got, vgot, stats = session(n, 0.2, 0.3, seed=7)
    msgs, bad = parse_all(got)
    vmsgs, vbad = parse_all(vgot)
    assert bad == [] and vbad == []  # every frame that arrives is whole, CRC intact
    di, ui = indices(msgs), indices(vmsgs)
    assert di == sorted(di) and ui == sorted(ui)  # order kept, no duplicates
    assert len(di) == stats.forwarded["down"] and n - len(di) == stats.dropped["down"]
    assert len(ui) == stats.forwarded["up"] and n - len(ui) == stats.dropped["up"]
    # binomial(600, p): within 5 standard deviations
    assert abs(stats.dropped["up"] - 0.2 * n) < 5 * (n * 0.2 * 0.8) ** 0.5
    assert abs(stats.dropped["down"] - 0.3 * n) < 5 * (n * 0.3 * 0.7) ** 0.5
    again = session(n, 0.2, 0.3, seed=7)
    assert indices(parse_all(again[2])[0]) == di and indices(parse_all(again[3])[0]) == ui
    other = session(n, 0.2, 0.3, seed=8)
    assert indices(parse_all(other[2])[0]) != di


def test_signed_frames_pass_with_their_signature():
    down, up, got, vgot, stats = session(50, 0.0, 0.5, seed=3, key=KEY)
    msgs, bad = parse_all(got, key=KEY)
    assert bad == [] and 0 < len(msgs) < 50 and all(m.get_signed() for m in msgs)
    assert parse_all(vgot, key=KEY)[0] and all(m.get_signed() for m in parse_all(vgot, key=KEY)[0])


def test_frame_cutter_splits_a_stream_fed_byte_by_byte():
    raw = b"".join(frames(5))
    cut = FrameCutter()
    pieces = []
    for b in raw:
        pieces += cut.feed(bytes([b]))
    assert [p for ok, p in pieces if ok] == frames(5)


def test_bad_arguments_and_stop():
    with pytest.raises(ValueError, match="loss_up must be within 0..1"):
        LossyRelay(("127.0.0.1", 1), loss_up=1.5)
    relay = LossyRelay("tcp:127.0.0.1:1").start()  # nothing listens upstream
    c = socket.create_connection(("127.0.0.1", relay.port), timeout=10)
    c.settimeout(10)
    assert c.recv(10) == b""  # the relay closes a client it cannot connect upstream for
    c.close()
    assert relay.error and "cannot connect to 127.0.0.1:1" in relay.error
    relay.stop()
    assert relay._thread is None
