"""Signing key loading and signed output of the uploader's connections (no network traffic
needed: we pack with the connection's MAVLink object and parse with keyed parsers)."""
from __future__ import annotations

import pytest

from gcs.dialect import MAV
from gcs.link.connection import load_signing_key, open_connection, gcs_heartbeat

KEY = bytes(range(32))


def test_key_from_bytes_hex_and_file(tmp_path):
    assert load_signing_key(KEY) == KEY
    assert load_signing_key(KEY.hex()) == KEY
    assert load_signing_key(KEY.hex().upper() + "\n") == KEY
    raw = tmp_path / "k.bin"
    raw.write_bytes(KEY)
    txt = tmp_path / "k.hex"
    txt.write_text(KEY.hex() + "\n")
    assert load_signing_key(raw) == KEY and load_signing_key(str(txt)) == KEY
    assert load_signing_key(None) is None
    for bad in (b"short", "abcd", "zz" * 32, str(tmp_path / "missing")):
        with pytest.raises(ValueError):
            load_signing_key(bad)


def parsed_by(buf, key):
    p = MAV.MAVLink(None)
    if key is not None:
        p.signing.secret_key = key
    try:
        return p.parse_buffer(buf) or []
    except MAV.MAVError:
        return []


def test_signed_connection_only_readable_with_the_same_key():
    conn = open_connection("udpout:127.0.0.1:9", signing_key=KEY.hex())
    try:
        sent = []
        conn.mav.file = type("F", (), {"write": lambda self, b: sent.append(bytes(b))})()
        conn.mav.send(gcs_heartbeat())
        buf = sent[0]
        assert buf[0] == 0xFD and buf[2] & 0x01  # MAVLink 2, signed flag
        assert [m.get_type() for m in parsed_by(buf, KEY)] == ["HEARTBEAT"]
        assert parsed_by(buf, bytes(32)) == []  # wrong key: rejected
        assert parsed_by(buf, KEY)[0].get_srcSystem() == 255
    finally:
        conn.close()


class _FakeConn:
    """A mavutil-like connection whose recv_msg replays what a keyed parser made of frames."""

    def __init__(self, frames, key):
        self.mav = MAV.MAVLink(None)
        self.mav.signing.secret_key = key
        self.mav.robust_parsing = True
        self.queue = []
        for f in frames:
            self.queue += self.mav.parse_buffer(f) or []

    def recv_msg(self):
        return self.queue.pop(0) if self.queue else None


def packed(msg, sysid=7, key=None, stamp=1):
    mav = MAV.MAVLink(None, srcSystem=sysid, srcComponent=1)
    if key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing, mav.signing.timestamp = key, True, stamp
    return bytes(msg.pack(mav))


def test_link_turns_signature_failures_into_named_rejects():
    from gcs.link.connection import MavutilLink, frame_signed

    hb = gcs_heartbeat()
    wrong = packed(hb, key=bytes(32))
    unsigned = packed(hb)
    good = packed(hb, key=KEY, stamp=5)  # a later timestamp: the parser remembers the stream
    assert frame_signed(wrong) and not frame_signed(unsigned)
    out = MavutilLink(_FakeConn([wrong, unsigned, good], KEY)).poll()
    assert [m.get_type() for m in out] == ["SIGNATURE_REJECT", "SIGNATURE_REJECT", "HEARTBEAT"]
    assert (out[0].signed, out[0].get_srcSystem(), out[0].msgid) == (True, 7, 0)
    assert out[1].signed is False and out[1].buf == unsigned


def test_setup_signing_message_and_confirmation_by_signed_heartbeat():
    from gcs.link.connection import setup_signing_message
    from gcs.link.signing_setup import SetupSigningOp, verifies_with
    from gcs.link.uploader import UploadResult, UploadSettings

    m = setup_signing_message(3, KEY, timestamp_10us=12345)
    assert (m.target_system, bytes(m.secret_key), m.initial_timestamp) == (3, KEY, 12345)
    assert setup_signing_message(3, KEY).initial_timestamp > 3 * 365 * 86400 * 100_000  # after 2018
    assert verifies_with(packed(gcs_heartbeat(), key=KEY), KEY)
    assert not verifies_with(packed(gcs_heartbeat(), key=bytes(32)), KEY)
    assert not verifies_with(packed(gcs_heartbeat()), KEY)

    op = SetupSigningOp(7, KEY, UploadSettings(min_retries=2))
    out = op.start(0.0)
    assert [x.get_type() for x in out] == ["SETUP_SIGNING"]
    parser = MAV.MAVLink(None)
    unsigned_hb = parser.parse_buffer(packed(gcs_heartbeat()))[0]
    assert op.on_message(unsigned_hb, 0.5) == [] and not op.done  # the old, unsigned vehicle
    signed_hb = parser.parse_buffer(packed(gcs_heartbeat(), key=KEY))[0]
    op.on_message(signed_hb, 1.0)
    assert op.done and op.result is UploadResult.ACCEPTED
    never = SetupSigningOp(7, KEY, UploadSettings(min_retries=2))
    t = 0.0
    never.start(t)
    while not never.done and t < 60:
        t += 0.5
        never.poll(t)
    assert never.result is UploadResult.TIMEOUT and "3 SETUP_SIGNING" in never.message
