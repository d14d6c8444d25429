"""One protocol transfer with one vehicle as a pure object: the shared bookkeeping.

``start(now)``, ``on_message(msg, now)`` and ``poll(now)`` return the messages to send;
``done`` / ``result`` / ``deadline`` tell the rest.  Times are seconds of an injected
monotonic clock; the reply timeout comes from the link's :class:`~gcs.link.rtt.RttEstimator`.
"""
from __future__ import annotations

import math
import struct

from ..dialect import MAV
from .connection import GCS_SYSID
from .dispatcher import Operation
from .results import UploadResult
from .rtt import RttEstimator
from .settings import UploadSettings

__all__ = ["Transfer", "opaque_id_of", "request_heartbeat", "src_of", "mission_type_of",
           "to_us"]


def to_us(msg) -> bool:
    """Addressed to us (not a broadcast with target_system 0, which answers no request)."""
    return getattr(msg, "target_system", GCS_SYSID) != 0


_OPAQUE_OFFSET = {"MISSION_ACK": 4, "MISSION_COUNT": 5}  # payload byte of the uint32 extension


def opaque_id_of(msg) -> int:
    """The ``opaque_id`` extension of MISSION_ACK / MISSION_COUNT (0: absent or unsupported).

    pymavlink 2.4's common dialect predates the field, so it is read from the raw payload
    (MAVLink 2 truncates trailing zero bytes: missing bytes are zeros).
    """
    val = getattr(msg, "opaque_id", None)
    if val is not None:
        return int(val)
    off = _OPAQUE_OFFSET.get(msg.get_type())
    try:
        buf = bytes(msg.get_msgbuf())
    except (AttributeError, TypeError):
        return 0
    if off is None or len(buf) < 10 or buf[0] != MAV.PROTOCOL_MARKER_V2:
        return 0
    payload = buf[10:10 + buf[1]]
    raw = (payload[off:off + 4] + b"\0\0\0\0")[:4]
    return struct.unpack("<I", raw)[0]


def request_heartbeat(sysid: int, comp: int):
    """MAV_CMD_REQUEST_MESSAGE(HEARTBEAT): prompts a vehicle to identify itself at once."""
    return MAV.MAVLink_command_long_message(
        sysid, comp, MAV.MAV_CMD_REQUEST_MESSAGE, 0, MAV.MAVLINK_MSG_ID_HEARTBEAT,
        0, 0, 0, 0, 0, 0)


def src_of(msg) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()


def mission_type_of(msg) -> int:
    return int(getattr(msg, "mission_type", MAV.MAV_MISSION_TYPE_MISSION) or MAV.MAV_MISSION_TYPE_MISSION)


class Transfer(Operation):
    """Shared bookkeeping of one transfer (pure: no I/O, no clock of its own)."""

    name = "operation"

    def __init__(self, sysid: int, settings: UploadSettings, rtt: RttEstimator | None = None,
                 mission_type: int = MAV.MAV_MISSION_TYPE_MISSION):
        self.sysid = sysid
        self.s = settings
        self.comp = settings.target_component
        self.rtt = rtt or RttEstimator(settings)
        self.mission_type = mission_type
        self.done = False
        self.result: UploadResult | None = None
        self.message = ""
        self.retries = 0  # total re-sends
        self._consecutive = 0
        self._sent_at = 0.0
        self._sent_fresh = True  # Karn: may the next reply be sampled?
        self._progress_at = 0.0
        self.deadline = math.inf

    def expire(self, now: float, why: str) -> None:
        self._finish(UploadResult.TIMEOUT, why)

    def _finish(self, result: UploadResult, message: str) -> list:
        self.done, self.result, self.message = True, result, message
        self.deadline = math.inf
        return []

    def _arm(self, now: float, fresh: bool) -> None:
        self._sent_at = now
        self._sent_fresh = fresh
        self.deadline = now + self.rtt.rto(self._consecutive, self._rto_floor())

    def _opener_soon(self, now: float) -> None:
        """While no clean RTT is known, bring the deadline of an opening message
        (MISSION_REQUEST_LIST, MISSION_COUNT) forward to ``list_retry_s`` (at least
        ``rto_min_s``, more on a shared link), x ``backoff`` per retry: a copy of it changes
        nothing, and a timeout made of upper bounds (or the 1.5 s default) would wait long."""
        if self.rtt.srtt is not None and not self.rtt.provisional:
            return
        soon = (max(self.s.rto_min_s, self.s.list_retry_s)
                + (self.rtt.share - 1) * self.s.rto_per_vehicle_s)
        self.deadline = min(self.deadline, now + soon * self.s.backoff ** self._consecutive)

    def _rto_floor(self) -> float | None:
        """The timeout's floor (s) for this transfer's next re-send (None: ``rto_min_s``)."""
        return None

    def _progress(self, now: float, upper_bound: bool = False) -> None:
        # Karn's rule, except while nothing was measured yet: then the time since the last
        # (re-)send is an upper bound, better than the 1.5 s default.
        if self._sent_fresh:
            self.rtt.sample(now - self._sent_at, upper_bound)
        elif self.rtt.srtt is None:
            self.rtt.sample(now - self._sent_at, upper_bound=True)
        if self._sent_fresh:
            self.rtt.note_exchange(lost=False)
        self._consecutive = 0
        self._progress_at = now

    def _retry_allowed(self, now: float) -> bool:
        """Bounded: at most ``max_retries`` re-sends in a row, and no more once
        ``stall_timeout_s`` passed without progress (but at least ``min_retries`` re-sends)."""
        if self._consecutive >= self.s.max_retries:
            return False
        return (now - self._progress_at < self.s.stall_timeout_s
                or self._consecutive < self.s.min_retries)

    def _retry(self, now: float) -> None:
        self.retries += 1
        self._consecutive += 1
        self.rtt.note_exchange(lost=True)

    def _mine(self, msg) -> bool:
        sysid, comp = src_of(msg)
        return (sysid == self.sysid and comp == self.comp
                and mission_type_of(msg) == self.mission_type)
