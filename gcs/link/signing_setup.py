"""Install a MAVLink 2 signing key on a vehicle over MAVLink (SETUP_SIGNING), as MAVProxy's
``signing setup`` does, and confirm it took.

ArduPilot has no acknowledgement for SETUP_SIGNING; once it holds a key it signs everything it
sends, on every port (measured on this machine's SITL: HEARTBEATs on SERIAL0 and SERIAL1 signed
right after SETUP_SIGNING on SERIAL0).  So the key is confirmed when a HEARTBEAT from the vehicle
arrives whose signature verifies with it.  SETUP_SIGNING must itself reach the vehicle: send it
on a port that accepts our traffic (ArduPilot's SERIAL0 always accepts unsigned messages; a port
already requiring signing needs the old key with ``signing_key``).
"""
from __future__ import annotations

from ..dialect import MAV
from .connection import load_signing_key, setup_signing_message
from .job import VehicleJob
from .results import OperationReport, UploadResult
from .settings import UploadSettings
from .transfer import Transfer, src_of
from .uploader import run_single

__all__ = ["SetupSigningOp", "setup_signing_on_vehicle", "verifies_with"]


def verifies_with(buf: bytes, key: bytes) -> bool:
    """Whether the raw frame ``buf`` is signed and its signature verifies with ``key``."""
    parser = MAV.MAVLink(None)
    parser.signing.secret_key = key
    parser.robust_parsing = False
    try:
        msgs = parser.parse_buffer(bytes(buf)) or []
    except MAV.MAVError:
        return False
    return bool(msgs) and bool(msgs[0].get_signed())


class SetupSigningOp(Transfer):
    """Send SETUP_SIGNING(key) until a HEARTBEAT signed with ``key`` comes (bounded re-sends)."""

    name = "setup signing"

    def __init__(self, sysid, key: bytes, settings, rtt=None, timestamp_10us: int | None = None):
        super().__init__(sysid, settings, rtt, 0)
        self.key = key
        self.timestamp_10us = timestamp_10us

    def _msg(self):
        return setup_signing_message(self.sysid, self.key, self.timestamp_10us, self.comp)

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        self.deadline = now + max(1.5, self.s.heartbeat_period_s * 1.5)  # one HEARTBEAT period
        return [self._msg()]

    def on_message(self, msg, now):
        if self.done or src_of(msg) != (self.sysid, self.comp):
            return []
        if msg.get_type() == "SIGNATURE_REJECT":
            buf = msg.buf  # signed with the new key while we still talk with the old one
            if msg.msgid != MAV.MAVLINK_MSG_ID_HEARTBEAT:
                return []
        elif msg.get_type() == "HEARTBEAT":
            try:
                buf = bytes(msg.get_msgbuf())
            except (AttributeError, TypeError):
                return []
        else:
            return []
        if verifies_with(buf, self.key):
            return self._finish(UploadResult.ACCEPTED,
                                "signing key installed: the vehicle's HEARTBEATs are signed with it")
        return []

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if self._consecutive >= self.s.min_retries:
            return self._finish(UploadResult.TIMEOUT,
                                f"no HEARTBEAT signed with the new key after "
                                f"{self._consecutive + 1} SETUP_SIGNING")
        self._retry(now)
        self._arm(now, fresh=False)
        self.deadline = now + max(1.5, self.s.heartbeat_period_s * 1.5)
        return [self._msg()]


def setup_signing_on_vehicle(session, sysid: int, new_key, *,
                             settings: UploadSettings = UploadSettings(),
                             **connect) -> OperationReport:
    """Install ``new_key`` (32 bytes, 64 hex digits or a key file) on vehicle ``sysid``.

    ``session``: a :class:`~gcs.link.session.Session` or a URL (``connect``: for a URL; its
    ``signing_key`` is the key to talk with now, None: unsigned, e.g. ArduPilot's SERIAL0).
    ACCEPTED once a HEARTBEAT signed with the new key arrives.
    """
    key = load_signing_key(new_key)
    if key is None:
        raise ValueError("no signing key to install")
    job = VehicleJob(sysid, settings, kind="op",
                     op_factory=lambda j: SetupSigningOp(sysid, key, settings, j.rtt))
    return run_single(job, session, max_seconds=60.0, **connect)
