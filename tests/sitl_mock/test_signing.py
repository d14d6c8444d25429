"""SigningGuard: pymavlink-checked verdicts and counters."""
import time

import pytest

from sitl_mock._mav import MAVLink, mavlink2 as m, signing_timestamp_now
from sitl_mock.signing import SigningGuard, parse_key

KEY = bytes(range(32))


def signer(key, ts=None, link_id=0):
    mav = MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = ts if ts is not None else signing_timestamp_now(time.time())
    return mav


def decode(buf):
    return MAVLink(None).parse_buffer(buf)[0]


def hb(mav):
    return m.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav)


def test_verdicts_and_counts():
    g = SigningGuard(KEY)
    good = signer(KEY)
    first = hb(good)
    assert g.judge(decode(first))
    assert g.judge(decode(hb(good)))
    assert not g.judge(decode(first))  # replay of an older timestamp
    assert not g.judge(decode(hb(signer(None))))
    assert not g.judge(decode(hb(signer(bytes(32)))))
    assert g.counts == {"unsigned": 1, "bad_signature": 1, "replay": 1} and g.accepted == 2


def test_forged_packet_with_future_timestamp_does_not_block_the_real_stream():
    g = SigningGuard(KEY)
    now = signing_timestamp_now(time.time())
    forged = signer(bytes(32), ts=now + 10**9)
    assert not g.judge(decode(hb(forged)))
    assert g.judge(decode(hb(signer(KEY, ts=now))))


def test_new_stream_more_than_a_minute_old_is_a_replay():
    g = SigningGuard(KEY)
    old = signer(KEY, ts=signing_timestamp_now(time.time() - 120), link_id=3)
    assert g.verdict(decode(hb(old))) == "replay"


def test_parse_key():
    assert parse_key(KEY.hex()) == KEY and parse_key(None) is None
    with pytest.raises(ValueError, match="32 bytes"):
        parse_key("abcd")
