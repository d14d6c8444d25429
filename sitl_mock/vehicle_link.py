"""What one vehicle takes from its link and how it sends: parsing, addressing, signing, framing.

A datagram is parsed once (:func:`parse_datagram`, a fresh pymavlink parser per datagram: UDP
never splits a frame, so a truncated frame must not eat the next datagram); in the router
topology the fleet parses it once for all its vehicles and hands each the messages.  A vehicle
keeps a message when it is addressed to it (:func:`addressed_to`: no target, target_system 0 or
its sysid, and target_component 0 or its autopilot's) and, with a signing key, signed as
:class:`~sitl_mock.signing.SigningGuard` demands.  As ArduPilot, signing is judged on every
message of the channel, addressed or not (a rejection is counted only for addressed ones), and
after SETUP_SIGNING the first port still takes unsigned messages (ArduPilot's channel 0).
"""
from __future__ import annotations

import time
from typing import Callable

from ._mav import MAVLink, mavlink2 as m, signing_timestamp_now
from .signing import SigningGuard, is_signed

#: target_component values an autopilot takes (broadcast or its own).
OUR_COMPONENTS = (m.MAV_COMP_ID_ALL, m.MAV_COMP_ID_AUTOPILOT1)
#: The largest signing timestamp a frame can carry (48 bits).
MAX_SIGNING_TIMESTAMP = 2**48 - 1


def parse_datagram(data: bytes) -> list:
    """The MAVLink messages of one datagram (bad bytes skipped), parsed without a key."""
    rx = MAVLink(None)
    rx.robust_parsing = True
    return [msg for msg in rx.parse_buffer(data) or [] if msg.get_type() != "BAD_DATA"]


def addressed_to(msg, sysid: int) -> bool:
    """True when ``msg`` is for the autopilot of vehicle ``sysid`` (or for everyone)."""
    tgt = getattr(msg, "target_system", None)
    if tgt is not None and tgt != 0 and tgt != sysid:
        return False
    tcomp = getattr(msg, "target_component", None)
    return tcomp is None or tcomp in OUR_COMPONENTS


class _Writer:
    def __init__(self, emit: Callable[[bytes], None]):
        self.emit = emit

    def write(self, buf: bytes) -> None:
        self.emit(bytes(buf))


class VehicleLink:
    """The MAVLink end of vehicle ``sysid`` (component 1): frames and (with a key) signs what it
    sends through ``emit``, and picks from received messages the ones it acts on.

    Counters: ``received`` (messages acted on), ``ignored_other_target`` (addressed elsewhere);
    ``guard`` the signing judge (None without a key), its ``counts`` the rejections.
    """

    def __init__(self, sysid: int, emit: Callable[[bytes], None], signing_key: bytes | None):
        self.sysid = sysid
        self.tx = MAVLink(_Writer(emit), srcSystem=sysid, srcComponent=m.MAV_COMP_ID_AUTOPILOT1)
        self.guard: SigningGuard | None = None
        self.unsigned_port0 = False  # after SETUP_SIGNING the first port still takes unsigned
        self.received = 0
        self.ignored_other_target = 0
        if signing_key:
            self._sign_with(signing_key, signing_timestamp_now(time.time()))

    def _sign_with(self, key: bytes, timestamp: int) -> None:
        self.guard = SigningGuard(key)
        self.tx.signing.secret_key = key
        self.tx.signing.sign_outgoing = True
        self.tx.signing.link_id = 0
        self.tx.signing.timestamp = timestamp

    def send(self, msg) -> None:
        """Frame (and sign) one message.  The signing timestamp follows the clock (never behind
        it), as a real vehicle's does."""
        if self.tx.signing.sign_outgoing:
            self.tx.signing.timestamp = max(self.tx.signing.timestamp,
                                            signing_timestamp_now(time.time()))
        self.tx.send(msg)

    def take(self, msgs, port: int = 0) -> list:
        """The messages of ``msgs`` the vehicle acts on (addressed to it, signed as required,
        not its own echo); ``port`` 0 is its first port, others SERIALn-like ones."""
        out = []
        guard = self.guard
        for msg in msgs:
            addressed = addressed_to(msg, self.sysid)
            if guard is not None and not (self.unsigned_port0 and port == 0 and not is_signed(msg)) \
                    and not guard.judge(msg, count=addressed):
                continue
            if not addressed:
                self.ignored_other_target += 1
                continue
            if msg.get_srcSystem() == self.sysid:
                continue
            self.received += 1
            out.append(msg)
        return out

    def overheard(self, n_msgs: int) -> None:
        """A datagram of ``n_msgs`` messages none of which is for us (no key: nothing to judge),
        as :meth:`take` would count it."""
        self.ignored_other_target += n_msgs

    def setup_signing(self, msg) -> None:
        """SETUP_SIGNING (ArduPilot): install the key (all zeros removes it); the first port
        still takes unsigned messages, as ArduPilot's channel 0 does."""
        key = bytes(msg.secret_key)
        if not any(key):
            self.guard = None
            self.tx.signing.sign_outgoing = False
            return
        self.unsigned_port0 = True
        # the frame carries 48 bits of timestamp: a larger initial_timestamp would overflow the packing
        self._sign_with(key, max(min(int(msg.initial_timestamp), MAX_SIGNING_TIMESTAMP),
                                 signing_timestamp_now(time.time())))
