"""MAVLink 2 signing on the vehicle side, with every check done by pymavlink.

Incoming messages are first decoded without a key (so the mock can see what was sent and to
whom), then judged:

1. not signed                                            -> rejected as ``unsigned``;
2. signature wrong for our key (checked by pymavlink's ``check_signature`` on a fresh signing
   state, so only the SHA-256 signature decides)        -> rejected as ``bad_signature``;
3. signature right but timestamp not newer than the last one of its (link_id, sysid, compid)
   stream, or a new stream more than one minute behind our clock (pymavlink's
   ``check_signature`` on the vehicle's persistent signing state)  -> rejected as ``replay``;
4. otherwise accepted.

Checking the signature before the timestamp means a forged packet with a huge timestamp cannot
poison a stream's timestamp (pymavlink records the timestamp before it compares signatures).
Outgoing messages are signed by pymavlink (``MAVLink.signing.sign_outgoing``).
"""
from __future__ import annotations

import time

from ._mav import MAVLink, mavlink2, signing_timestamp_now


def parse_key(key) -> bytes | None:
    """A 32-byte secret key from bytes or a 64-digit hex string (None stays None)."""
    if key is None:
        return None
    if isinstance(key, str):
        key = bytes.fromhex(key.strip())
    key = bytes(key)
    if len(key) != 32:
        raise ValueError(f"a MAVLink signing key is 32 bytes, got {len(key)}")
    return key


def is_signed(msg) -> bool:
    """True when the received message carries a signature trailer (incompat flag 0x01)."""
    hdr = getattr(msg, "_header", None)
    return bool(hdr is not None and hdr.incompat_flags & mavlink2.MAVLINK_IFLAG_SIGNED)


class SigningGuard:
    """Accepts or rejects received messages for one vehicle, counting each kind of rejection.

    ``counts`` holds ``unsigned``, ``bad_signature`` and ``replay``; ``accepted`` counts the
    signed messages let through.
    """

    def __init__(self, key: bytes, link_id: int = 0):
        self.key = key
        self._state = MAVLink(None)
        self._state.signing.secret_key = key
        self._state.signing.link_id = link_id
        self._state.signing.timestamp = signing_timestamp_now(time.time())
        self.counts = {"unsigned": 0, "bad_signature": 0, "replay": 0}
        self.accepted = 0

    def verdict(self, msg) -> str:
        """``"ok"``, ``"unsigned"``, ``"bad_signature"`` or ``"replay"`` for a decoded message.

        Does not count; :meth:`judge` does.
        """
        if not is_signed(msg):
            return "unsigned"
        buf = bytearray(msg.get_msgbuf())
        hdr = msg._header
        fresh = MAVLink(None)
        fresh.signing.secret_key = self.key
        fresh.signing.timestamp = 0
        if not fresh.check_signature(bytearray(buf), hdr.srcSystem, hdr.srcComponent):
            return "bad_signature"
        self._state.signing.timestamp = max(self._state.signing.timestamp,
                                            signing_timestamp_now(time.time()))
        if not self._state.check_signature(buf, hdr.srcSystem, hdr.srcComponent):
            return "replay"
        return "ok"

    def judge(self, msg, count: bool = True) -> bool:
        """True if the message may be processed; a rejection is counted when ``count``."""
        v = self.verdict(msg)
        if v == "ok":
            self.accepted += 1
            return True
        if count:
            self.counts[v] += 1
        return False
