"""Signing key loading and signed output of the uploader's connections (no network traffic
needed: we pack with the connection's MAVLink object and parse with keyed parsers)."""
from __future__ import annotations

import pytest

from gcs.link import load_signing_key, mavlink2, open_connection, gcs_heartbeat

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
    p = mavlink2.MAVLink(None)
    if key is not None:
        p.signing.secret_key = key
    try:
        return p.parse_buffer(buf) or []
    except mavlink2.MAVError:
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
