"""The transport under the uploader: pymavlink connections, signing, bounded waits.

MAVLink 2 and the dialect come from :mod:`gcs.dialect`.  The protocol state machines in
:mod:`gcs.link.uploader` never touch a socket: they see :class:`Link` objects, which only
``send`` a message, ``poll`` the messages that arrived and expose a ``fileno`` to wait on.
Tests substitute their own links and clock.
"""
from __future__ import annotations

import os
import select
import socket
import time
from pathlib import Path
from typing import Iterable, Protocol

from .. import dialect
from ..dialect import MAV

GCS_SYSID = 255  # our system id (a ground station's customary one; not a MAVLink enum)
GCS_COMPID = MAV.MAV_COMP_ID_MISSIONPLANNER
SIGNING_KEY_BYTES = 32

__all__ = [
    "GCS_SYSID", "GCS_COMPID", "Link", "MavutilLink", "SignatureReject",
    "load_signing_key", "open_connection", "gcs_heartbeat", "wait_readable", "frame_signed",
    "setup_signing_message",
]


class Link(Protocol):
    """What the uploader needs from a transport."""

    def send(self, msg) -> None:
        """Pack (and sign, if configured) one pymavlink message and send it."""

    def poll(self) -> list:
        """Every message received since the last call, without blocking."""

    def fileno(self) -> int | None:
        """A descriptor that becomes readable when a message arrives (None: poll often)."""


def load_signing_key(key: bytes | str | os.PathLike | None) -> bytes | None:
    """A 32-byte MAVLink 2 signing secret from raw bytes, a 64-digit hex string or a file.

    A file may hold the 32 raw bytes or the hex text.  Anything else raises ``ValueError``
    with a message saying what was expected.
    """
    if key is None:
        return None
    if isinstance(key, (bytes, bytearray)):
        raw = bytes(key)
        if len(raw) == SIGNING_KEY_BYTES:
            return raw
        try:
            return load_signing_key(raw.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            raise ValueError(f"signing key must be {SIGNING_KEY_BYTES} bytes, got {len(raw)}")
    text = os.fspath(key)
    stripped = text.strip()
    if len(stripped) == 2 * SIGNING_KEY_BYTES:
        try:
            return bytes.fromhex(stripped)
        except ValueError:
            pass
    path = Path(text)
    if path.is_file():
        data = path.read_bytes()
        if len(data) == SIGNING_KEY_BYTES:
            return data
        text = data.decode("ascii", errors="replace").strip()
        if len(text) == 2 * SIGNING_KEY_BYTES:  # the hex text itself: a file naming a file is not followed
            try:
                return bytes.fromhex(text)
            except ValueError:
                pass
        raise ValueError(f"signing key file {path}: must hold {SIGNING_KEY_BYTES} raw bytes or "
                         f"{2 * SIGNING_KEY_BYTES} hex digits, got {len(data)} bytes")
    raise ValueError(
        f"signing key must be {SIGNING_KEY_BYTES} bytes as {2 * SIGNING_KEY_BYTES} hex digits "
        f"or a file holding them; got {stripped[:16]!r}..."
    )


def open_connection(url: str, *, gcs_sysid: int = GCS_SYSID, gcs_compid: int = GCS_COMPID,
                    signing_key=None):
    """A pymavlink connection (e.g. ``udpout:127.0.0.1:14550``) speaking MAVLink 2 as the GCS.

    With ``signing_key`` every outgoing message is signed and unsigned or wrongly signed
    incoming messages are dropped by pymavlink.
    """
    conn = dialect.mavutil.mavlink_connection(url, source_system=gcs_sysid, source_component=gcs_compid)
    setup_signing(conn, signing_key)
    _large_receive_buffer(conn)
    return conn


RECEIVE_BUFFER_BYTES = 1 << 20


def _large_receive_buffer(conn) -> None:
    """A UDP socket's receive buffer raised to ``RECEIVE_BUFFER_BYTES`` (the kernel caps it at
    net.core.rmem_max): the answers of many vehicles behind one port come in bursts (50 vehicles'
    PARAM_VALUEs: 300 datagrams), and Linux's default of about 200 small datagrams drops the rest,
    each drop a re-ask half a second later."""
    sock = getattr(conn, "port", None)
    if isinstance(sock, socket.socket) and sock.type == socket.SOCK_DGRAM:
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        except OSError:
            pass  # a smaller buffer still works, with re-sends under bursts


def setup_signing(conn, signing_key) -> None:
    """Sign outgoing messages of ``conn`` with the key (bytes, hex or file); no-op for None."""
    key = load_signing_key(signing_key)
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=None)


def frame_signed(buf) -> bool:
    """Whether a raw MAVLink frame carries a signature (MAVLink 2 incompat flag 0x01)."""
    return len(buf) >= 10 and buf[0] == MAV.PROTOCOL_MARKER_V2 and bool(buf[2] & MAV.MAVLINK_IFLAG_SIGNED)


class SignatureReject:
    """A frame our parser dropped for its signature: ``signed`` with a signature that does not
    verify with our key, or unsigned while we require signing.  Looks like a message to the
    uploader (``get_type() == "SIGNATURE_REJECT"``) so it can name the problem."""

    def __init__(self, buf):
        self.buf = bytes(buf)
        self.signed = frame_signed(buf)
        self.sysid = buf[5] if len(buf) > 7 else 0
        self.compid = buf[6] if len(buf) > 7 else 0
        self.msgid = (buf[7] | buf[8] << 8 | buf[9] << 16) if len(buf) >= 10 else -1

    def get_type(self) -> str:
        return "SIGNATURE_REJECT"

    def get_srcSystem(self) -> int:
        return self.sysid

    def get_srcComponent(self) -> int:
        return self.compid


def setup_signing_message(target_system: int, key: bytes, timestamp_10us: int | None = None,
                          target_component: int = MAV.MAV_COMP_ID_AUTOPILOT1):
    """SETUP_SIGNING installing ``key`` (32 bytes) on a vehicle; ``timestamp_10us``: MAVLink
    signing time (10 us units since 2015-01-01 00:00 UTC), default now."""
    if timestamp_10us is None:
        timestamp_10us = int((time.time() - 1420070400) * 100_000)
    return MAV.MAVLink_setup_signing_message(target_system, target_component, list(key),
                                                  timestamp_10us)


class MavutilLink:
    """A :class:`Link` over one pymavlink (mavutil) connection."""

    def __init__(self, conn):
        self.conn = conn

    def send(self, msg) -> None:
        self.conn.mav.send(msg)

    def poll(self) -> list:
        out = []
        for _ in range(10000):  # bounded: never spin forever on a flood
            try:
                msg = self.conn.recv_msg()
            except (ConnectionError, OSError):
                break
            if msg is None:
                break
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    out.append(SignatureReject(bytes(msg.data)))
                continue
            out.append(msg)
        return out

    def fileno(self) -> int | None:
        port = getattr(self.conn, "port", None)
        try:
            return port.fileno() if port is not None else self.conn.fd
        except (AttributeError, OSError, ValueError):
            return None

    def close(self) -> None:
        self.conn.close()


def gcs_heartbeat():
    """Our HEARTBEAT: a ground station (MAV_TYPE_GCS), no autopilot, active."""
    return MAV.MAVLink_heartbeat_message(
        MAV.MAV_TYPE_GCS, MAV.MAV_AUTOPILOT_INVALID, 0, 0, MAV.MAV_STATE_ACTIVE, 3)


def wait_readable(links: Iterable[Link], timeout_s: float) -> None:
    """Block until one of the links has data or ``timeout_s`` seconds pass (bounded wait)."""
    timeout_s = max(0.0, timeout_s)
    fds = [fd for fd in (link.fileno() for link in links) if fd is not None]
    if fds:
        try:
            select.select(fds, [], [], timeout_s)
            return
        except (OSError, ValueError):
            pass
    time.sleep(min(timeout_s, 0.005))
