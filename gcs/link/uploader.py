"""Verified multi-vehicle mission upload over MAVLink (the ground side of the mission protocol).

Layers, from pure to I/O:

* :class:`UploadOp`, :class:`DownloadOp`, :class:`ClearOp`, :class:`SetCurrentOp`: one protocol
  transfer with one vehicle, as a pure object.  ``start(now)``, ``on_message(msg, now)`` and
  ``poll(now)`` return the messages to send; ``done`` / ``result`` / ``deadline`` tell the
  rest.  Times are seconds of an injected monotonic clock.
* :class:`VehicleJob`: everything the uploader does for one vehicle, also pure: discovery by
  HEARTBEAT, download of the current mission (backup), upload, verification by download by
  what the firmware keeps (:mod:`gcs.mission.verify`), and after a failure a download of what the
  vehicle holds: the new mission (a lost final ACK) is kept, the previous one left alone, and
  only a partial or wrong mission replaced by the backup (checked by download again);
  ``UploadReport.holds`` says which.
* :func:`run_jobs`: the receive loop.  Polls the links, demultiplexes by source system,
  drops traffic addressed to another ground station, sends our HEARTBEAT at 1 Hz (first of
  all, so a vehicle behind ``udpout`` learns our address), waits on the sockets with a bound.
* :func:`upload_missions`, :func:`download_mission`, :func:`clear_mission`,
  :func:`set_current_item`: the facade.

Timeouts adapt to the measured round-trip time (RFC 6298 smoothed RTT, Karn's rule: only
replies to first transmissions are sampled); retries are bounded both in count and in
seconds without progress.
"""
from __future__ import annotations

import abc
import enum
import math
import struct
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Mapping, Sequence

from ..mission.items import Mission, MissionItem
from .connection import (GCS_COMPID, GCS_SYSID, Link, MavutilLink, frame_signed, gcs_heartbeat,
                   mavlink2, open_connection, setup_signing, wait_readable)
from ..mission.verify import Firmware, compare_exact, compare_mission, summary, wire_item

__all__ = [
    "UploadResult", "Holds", "UploadSettings", "UploadReport", "DownloadReport", "OperationReport",
    "RttEstimator", "UploadOp", "DownloadOp", "ClearOp", "SetCurrentOp", "VehicleJob",
    "compare_items", "run_jobs", "upload_missions", "download_mission", "clear_mission",
    "set_current_item",
]

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_INVALID = 8

# ArduPilot reports frames without the _INT suffix on download.
ARDUPILOT_FRAME_ALIASES = {6: 3, 5: 0, 11: 10}

# Messages that only come as an answer to us (a vehicle that ignores us sends none of them).
_ANSWERS = frozenset({"MISSION_COUNT", "MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK",
                      "MISSION_ITEM_INT", "MISSION_ITEM", "COMMAND_ACK"})  # (HOME_POSITION comes unasked)
SIGNING_GRACE_S = 1.0  # after the first rejected frame, time for a frame that verifies
UNANSWERED_SIGNED_S = 2.0  # a signing vehicle silent to our unsigned requests this long


class UploadResult(str, enum.Enum):
    """The outcome of one operation with one vehicle."""

    ACCEPTED = "accepted"
    TIMEOUT = "timeout"
    DENIED = "denied"
    NO_SPACE = "no space"
    UNSUPPORTED = "unsupported"
    UNSUPPORTED_FRAME = "unsupported frame"
    INVALID = "invalid"
    INVALID_SEQUENCE = "invalid sequence"
    PROTOCOL_ERROR = "protocol error"
    NO_VEHICLE = "no vehicle"
    VERIFY_FAILED = "verify failed"
    CANCELLED = "cancelled"
    SIGNING = "signing error"
    ERROR = "error"

    @property
    def ok(self) -> bool:
        return self is UploadResult.ACCEPTED


def result_from_ack(ack_type: int) -> UploadResult:
    """Map a MAV_MISSION_RESULT to our enum."""
    if ack_type == 0:
        return UploadResult.ACCEPTED
    if ack_type == 2:
        return UploadResult.UNSUPPORTED_FRAME
    if ack_type == 3:
        return UploadResult.UNSUPPORTED
    if ack_type == 4:
        return UploadResult.NO_SPACE
    if 5 <= ack_type <= 12:
        return UploadResult.INVALID
    if ack_type == 13:
        return UploadResult.INVALID_SEQUENCE
    if ack_type == 14:
        return UploadResult.DENIED
    if ack_type == 15:
        return UploadResult.CANCELLED
    return UploadResult.ERROR


@dataclass(frozen=True)
class UploadSettings:
    """Every tunable of the uploader, in seconds unless the name says otherwise.

    ``rto_initial_s`` is the reply timeout before any RTT was measured (the MAVLink guide's
    1500 ms); then ``srtt + 4 rttvar`` clamped to [``rto_min_s``, ``rto_max_s``], multiplied
    by ``backoff`` per consecutive retry.  A transfer gives up after ``max_retries``
    consecutive re-sends or ``stall_timeout_s`` without progress, whichever comes first.
    A mid-mission item is re-sent unasked ``fast_resends`` times at that timeout, then
    ``slow_resends`` times at least ``slow_resend_s`` apart (the vehicle's own re-request
    should come first); then the attempt ends (the vehicle forgot the transfer).
    After ``final_resends`` unanswered re-sends of the last item the attempt ends.
    A failed upload is retried up to ``upload_attempts`` times in all, plus up to
    ``final_ack_attempts`` more for attempts where every item was taken and only the final
    MISSION_ACK never came.  A download whose ``download_restart_after`` re-requests in a row
    went unanswered starts over with MISSION_REQUEST_LIST (at most ``download_restarts``
    times): the vehicle may have timed out its side.
    """

    discover_timeout_s: float = 5.0
    rto_initial_s: float = 1.5
    rto_min_s: float = 0.03
    rto_max_s: float = 1.5
    backoff: float = 1.25
    max_retries: int = 12
    min_retries: int = 4
    stall_timeout_s: float = 6.0
    upload_attempts: int = 3
    final_ack_attempts: int = 4
    fast_resends: int = 4
    slow_resends: int = 6
    final_resends: int = 6
    slow_resend_s: float = 0.75
    download_restart_after: int = 8
    download_restarts: int = 3
    no_space_retry_s: float = 8.0
    no_space_backoff_s: float = 0.5
    verify: bool = True
    backup: bool = True
    restore: bool = True
    target_component: int = 1
    heartbeat_period_s: float = 1.0
    silent_after_s: float = 3.0
    atomic: bool | None = None  # None: from the HEARTBEAT (PX4 atomic, others not)
    ardupilot: bool | None = None  # None: from the HEARTBEAT autopilot field


class Holds(str, enum.Enum):
    """What a vehicle holds after an upload (``verified``: confirmed by a download)."""

    NEW_VERIFIED = "new mission (verified)"
    NEW_UNVERIFIED = "new mission? (accepted, not verified)"
    NOT_REACHED = "unchanged (not reached)"
    PREVIOUS_KEPT = "previous mission (kept)"
    PREVIOUS_VERIFIED = "previous mission (kept, verified)"
    PREVIOUS_RESTORED = "previous mission (restored, verified)"
    PREVIOUS_RESTORED_UNVERIFIED = "previous mission? (restored, not verified)"
    NOTHING = "no mission"
    PARTIAL = "partial or wrong mission"
    UNKNOWN = "unknown (may be partial)"


@dataclass(frozen=True)
class UploadReport:
    """What happened with one vehicle.  ``seconds`` is wall time from start to the end."""

    sysid: int
    result: UploadResult
    message: str
    retries: int
    seconds: float
    opaque_id: int = 0
    items: int = 0
    verified: bool = False
    restored: bool | None = None  # None: no restore needed or possible; True/False: tried
    previous: tuple[MissionItem, ...] | None = None
    rtt_s: float | None = None
    autopilot: int | None = None
    holds: Holds = Holds.UNKNOWN
    differences: tuple[str, ...] = ()  # every difference of the last failed verification
    vehicle_type: int | None = None  # HEARTBEAT type (MAV_TYPE)

    @property
    def ok(self) -> bool:
        return self.result is UploadResult.ACCEPTED and self.verified


@dataclass(frozen=True)
class DownloadReport:
    sysid: int
    result: UploadResult
    message: str
    items: tuple[MissionItem, ...]
    retries: int
    seconds: float
    opaque_id: int = 0
    home: MissionItem | None = None  # ArduPilot's HOME_POSITION when it reported 0 items


@dataclass(frozen=True)
class OperationReport:
    sysid: int
    result: UploadResult
    message: str
    retries: int
    seconds: float


class RttEstimator:
    """Smoothed round-trip time (RFC 6298: alpha 1/8, beta 1/4), all values in seconds."""

    def __init__(self, settings: UploadSettings):
        self.s = settings
        self.srtt: float | None = None
        self.rttvar = 0.0
        self.provisional = False  # srtt so far only from upper-bound samples

    def sample(self, rtt_s: float, upper_bound: bool = False) -> None:
        """One measurement.  ``upper_bound``: the reply may have been sent on the vehicle's own
        retry timer (e.g. a MISSION_COUNT MAVSDK re-sends every 0.5 s after ours was lost, or
        a periodic HEARTBEAT), so the true RTT is at most ``rtt_s``: such a sample may lower
        the estimate but never raise it.  The first clean sample replaces an estimate made
        only of upper bounds."""
        rtt_s = max(0.0, rtt_s)
        if self.srtt is None:
            self.srtt, self.rttvar, self.provisional = rtt_s, rtt_s / 2, upper_bound
            return
        if upper_bound:
            if rtt_s >= self.srtt:
                return
            if self.provisional:
                self.srtt, self.rttvar = rtt_s, rtt_s / 2
                return
        elif self.provisional:
            self.srtt, self.rttvar, self.provisional = rtt_s, rtt_s / 2, False
            return
        self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt_s)
        self.srtt = 0.875 * self.srtt + 0.125 * rtt_s

    def rto(self, retries: int = 0) -> float:
        """Timeout before the next re-send, after ``retries`` consecutive re-sends."""
        if self.srtt is None:
            base = self.s.rto_initial_s
        else:
            base = min(self.s.rto_max_s, max(self.s.rto_min_s, self.srtt + 4 * self.rttvar))
        return min(self.s.rto_max_s if self.srtt is not None else max(self.s.rto_max_s, base),
                   base * self.s.backoff ** retries)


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
    if off is None or len(buf) < 10 or buf[0] != 0xFD:
        return 0
    payload = buf[10:10 + buf[1]]
    raw = (payload[off:off + 4] + b"\0\0\0\0")[:4]
    return struct.unpack("<I", raw)[0]


def request_heartbeat(sysid: int, comp: int):
    """MAV_CMD_REQUEST_MESSAGE(HEARTBEAT): prompts a vehicle to identify itself at once."""
    return mavlink2.MAVLink_command_long_message(sysid, comp, 512, 0, 0, 0, 0, 0, 0, 0, 0)


def _src(msg) -> tuple[int, int]:
    return msg.get_srcSystem(), msg.get_srcComponent()


def _mtype(msg) -> int:
    return int(getattr(msg, "mission_type", 0) or 0)


class _Op(abc.ABC):
    """Shared bookkeeping of one transfer (pure: no I/O, no clock of its own)."""

    name = "operation"

    def __init__(self, sysid: int, settings: UploadSettings, rtt: RttEstimator | None = None,
                 mission_type: int = 0):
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

    def _finish(self, result: UploadResult, message: str) -> list:
        self.done, self.result, self.message = True, result, message
        self.deadline = math.inf
        return []

    def _arm(self, now: float, fresh: bool) -> None:
        self._sent_at = now
        self._sent_fresh = fresh
        self.deadline = now + self.rtt.rto(self._consecutive)

    def _progress(self, now: float, upper_bound: bool = False) -> None:
        # Karn's rule, except while nothing was measured yet: then the time since the last
        # (re-)send is an upper bound, better than the 1.5 s default.
        if self._sent_fresh:
            self.rtt.sample(now - self._sent_at, upper_bound)
        elif self.rtt.srtt is None:
            self.rtt.sample(now - self._sent_at, upper_bound=True)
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

    def _mine(self, msg) -> bool:
        sysid, comp = _src(msg)
        return sysid == self.sysid and comp == self.comp and _mtype(msg) == self.mission_type

    @abc.abstractmethod
    def start(self, now: float) -> list:
        """The first messages to send (time ``now`` in s)."""

    @abc.abstractmethod
    def on_message(self, msg, now: float) -> list:
        """Feed one received message; returns the messages to send."""

    @abc.abstractmethod
    def poll(self, now: float) -> list:
        """Advance the clock to ``now``; returns re-sends due by then."""


class UploadOp(_Op):
    """Upload ``items`` (seq 0..n-1) to one vehicle.

    Accepted only with MISSION_ACK ACCEPTED after every seq was requested.  Every request
    (MISSION_REQUEST or MISSION_REQUEST_INT, duplicates included) is answered with
    MISSION_ITEM_INT; MISSION_COUNT is re-sent while no request comes; the last item is re-sent
    after a stall; NO_SPACE before any request is retried for ``no_space_retry_s`` when the
    vehicle may still be booting (``boot_retry``); INVALID_SEQUENCE is not terminal on
    ArduPilot (``ardupilot``).
    """

    name = "upload"

    def __init__(self, sysid, items: Sequence[MissionItem], settings: UploadSettings,
                 rtt=None, mission_type: int = 0, boot_retry: bool = False,
                 ardupilot: bool = False, progress: Callable[[int, int], None] | None = None):
        super().__init__(sysid, settings, rtt, mission_type)
        self.items = tuple(it if it.seq == i and it.mission_type == mission_type
                           else replace(it, seq=i, mission_type=mission_type)
                           for i, it in enumerate(items))
        self.boot_retry = boot_retry
        self.ardupilot = ardupilot
        self.progress = progress
        self.requested: set[int] = set()
        self.highest = -1
        self.last_sent: int | None = None
        self.state = "idle"
        self.opaque_id = 0
        self.premature_ack = False
        self.no_space_since: float | None = None
        self.no_space_definitive = False

    @property
    def count(self) -> int:
        return len(self.items)

    def _count_msg(self):
        return mavlink2.MAVLink_mission_count_message(self.sysid, self.comp, self.count,
                                                      self.mission_type)

    def _item_msg(self, seq: int):
        it = self.items[seq]
        return mavlink2.MAVLink_mission_item_int_message(
            self.sysid, self.comp, it.seq, it.frame, it.command, it.current, it.autocontinue,
            it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type)

    def start(self, now):
        self.state = "count"
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._count_msg()]

    def on_message(self, msg, now):
        if self.done or self.state == "idle" or not self._mine(msg):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if getattr(msg, "target_system", GCS_SYSID) == 0:
                return []
            seq = int(msg.seq)
            if seq >= self.count:
                return self._finish(UploadResult.PROTOCOL_ERROR,
                                    f"vehicle requested seq {seq} of a {self.count}-item mission")
            if self.state == "no_space_wait":
                self.state = "items"
            new = seq not in self.requested
            if new and seq > self.highest:
                if seq == self.highest + 1:
                    # Samples the RTT if the last item went out once; the first request may
                    # come on the vehicle's retry timer (ours or its request lost): a bound.
                    self._progress(now, upper_bound=self.highest < 0)
                else:
                    self._consecutive, self._progress_at = 0, now
                self.highest = seq
                self.requested.add(seq)
                self.state = "items"
                self.last_sent = seq
                self._arm(now, fresh=True)
                if self.progress:
                    self.progress(seq, self.count)
            else:
                # A duplicate or an older request: answer it, keep the stall timer as it is.
                # The vehicle re-requested on its own timer, so the reply to this answer is no
                # clean RTT sample (Karn's rule for the vehicle's retransmissions).
                self.requested.add(seq)
                self.state = "items"
                if seq == self.highest:
                    self._sent_at, self._sent_fresh = now, False
            return [self._item_msg(seq)]
        if kind == "MISSION_ACK":
            if getattr(msg, "target_system", GCS_SYSID) == 0:
                return []
            ack = int(msg.type)
            if ack == 0:
                if len(self.requested) == self.count:
                    self.opaque_id = opaque_id_of(msg)
                    if self.progress:
                        self.progress(self.count, self.count)
                    return self._finish(UploadResult.ACCEPTED,
                                        f"{self.count} items accepted")
                # An ACCEPTED before every item was asked for: stale (a duplicate from an
                # earlier transfer) or a broken vehicle.  Never success; keep going.
                self.premature_ack = True
                return []
            res = result_from_ack(ack)
            if res is UploadResult.INVALID_SEQUENCE and self.ardupilot:
                return []  # ArduPilot: not terminal, it will re-request
            if (res is UploadResult.NO_SPACE and not self.requested and self.boot_retry
                    and not self.no_space_definitive):
                if self.no_space_since is None:
                    self.no_space_since = now
                if now - self.no_space_since < self.s.no_space_retry_s:
                    self.state = "no_space_wait"
                    self.deadline = now + self.s.no_space_backoff_s
                    return []
            return self._finish(res, f"vehicle answered {res.value} (MAV_MISSION_RESULT {ack})")
        if kind == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
            if text.startswith("Only ") and "items are supported" in text:
                try:
                    n = int(text.split()[1])
                except ValueError:
                    return []
                if n > 0:  # a real capacity, not a vehicle still booting
                    self.no_space_definitive = True
                    self.message = text
        return []

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if self.state == "no_space_wait":
            self.retries += 1
            self.state = "count"
            self._progress_at = now
            self._arm(now, fresh=False)
            return [self._count_msg()]
        if (self.state == "items" and len(self.requested) == self.count
                and self._consecutive >= self.s.final_resends and not self.premature_ack):
            # Every item was taken and the last one re-sent unanswered: the final ACK was
            # lost and this vehicle does not repeat it (MAVSDK).  A new attempt is faster.
            return self._finish(UploadResult.TIMEOUT,
                                f"stalled after {self.count}/{self.count} items: no final "
                                f"MISSION_ACK after {self._consecutive} re-sends of the last")
        if (self.state == "items" and self.last_sent is not None
                and self.last_sent < self.count - 1
                and self._consecutive >= self.s.fast_resends + self.s.slow_resends):
            # Neither our copies nor the vehicle's own timer moved it on: it has most likely
            # forgotten the transfer (rebooted, cancelled).  A new attempt is faster.
            if self.premature_ack:
                return self._finish(UploadResult.PROTOCOL_ERROR,
                                    "vehicle sent ACCEPTED before requesting every item")
            return self._finish(UploadResult.TIMEOUT,
                                f"stalled after {len(self.requested)}/{self.count} items "
                                f"({self._consecutive} re-sends)")
        if not self._retry_allowed(now):
            if self.premature_ack:
                return self._finish(UploadResult.PROTOCOL_ERROR,
                                    "vehicle sent ACCEPTED before requesting every item")
            if self.state == "count":
                return self._finish(UploadResult.TIMEOUT,
                                    f"no MISSION_REQUEST after {self._consecutive + 1} "
                                    f"MISSION_COUNT")
            return self._finish(UploadResult.TIMEOUT,
                                f"stalled after {len(self.requested)}/{self.count} items "
                                f"({self._consecutive} re-sends)")
        self._retry(now)
        if self.state == "count" or self.last_sent is None:
            self._arm(now, fresh=False)
            return [self._count_msg()]
        self._arm(now, fresh=False)
        if self.last_sent < self.count - 1 and self._consecutive >= self.s.fast_resends:
            # Still no request for the next item: more likely that request was lost than
            # our copies.  A vehicle that drops the duplicate and restarts its own re-request
            # timer on every item it receives (MAVSDK: 0.5 s) would never re-request while
            # we keep re-sending quickly, so give it room.  (The last item has no such risk:
            # either it is still wanted or the transfer is over.)
            self.deadline = max(self.deadline, now + self.s.slow_resend_s)
            # (the vehicle's timer plus a reply must fit in the gap)
        return [self._item_msg(self.last_sent)]


class DownloadOp(_Op):
    """Download the mission of one vehicle: REQUEST_LIST, COUNT, REQUEST_INT each, final ACK.

    Out-of-sequence and duplicate items are dropped; the expected seq is re-requested after a
    timeout.  An empty mission (count 0) is a success with no items.
    """

    name = "download"

    def __init__(self, sysid, settings, rtt=None, mission_type=0, late_naks=frozenset()):
        super().__init__(sysid, settings, rtt, mission_type)
        self.late_naks = frozenset(late_naks) | {mavlink2.MAV_MISSION_INVALID_SEQUENCE}
        self.count: int | None = None
        self.items: list[MissionItem] = []
        self.opaque_id = 0
        self.state = "idle"
        self.restarts = 0

    def _request_list(self):
        return mavlink2.MAVLink_mission_request_list_message(self.sysid, self.comp,
                                                             self.mission_type)

    def _request(self, seq):
        return mavlink2.MAVLink_mission_request_int_message(self.sysid, self.comp, seq,
                                                            self.mission_type)

    def ack(self):
        return mavlink2.MAVLink_mission_ack_message(self.sysid, self.comp, 0, self.mission_type)

    def start(self, now):
        self.state = "list"
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._request_list()]

    def on_message(self, msg, now):
        if self.done or self.state == "idle" or not self._mine(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT" and self.state == "list":
            # The vehicle re-sends MISSION_COUNT on its own timer when ours was lost: a bound.
            self._progress(now, upper_bound=True)
            return self._take_count(msg, now)
        if kind == "MISSION_COUNT" and self.state == "items":
            if int(msg.count) != self.count:
                return self._take_count(msg, now)  # the mission changed: start over
            if not self.items:
                # Still re-sent: our first MISSION_REQUEST_INT was lost.  Ask again now
                # rather than at our timeout (the vehicle's own retries are limited).
                self._arm(now, fresh=False)
                return [self._request(0)]
            return []  # a late duplicate
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.state == "items":
            seq = int(msg.seq)
            if seq != len(self.items):
                return []  # out of sequence or duplicate: dropped, re-requested on timeout
            self._progress(now)
            if kind == "MISSION_ITEM_INT":
                item = MissionItem.from_message(msg)
            else:  # float lat/lon in degrees: to degE7
                item = MissionItem(seq, int(msg.frame), int(msg.command), int(msg.current),
                                   int(msg.autocontinue), float(msg.param1), float(msg.param2),
                                   float(msg.param3), float(msg.param4),
                                   int(round(msg.x * 1e7)), int(round(msg.y * 1e7)),
                                   float(msg.z), _mtype(msg))
            self.items.append(item)
            if len(self.items) == self.count:
                self._finish(UploadResult.ACCEPTED, f"{self.count} items downloaded")
                return [self.ack()]
            self._arm(now, fresh=True)
            return [self._request(len(self.items))]
        if kind == "MISSION_ACK" and int(msg.type) != 0 and self.state == "list" \
                and self.restarts == 0 and int(msg.type) not in self.late_naks:
            # Only an answer to the first REQUEST_LIST ends a download; once items flow (or
            # after a restart), an error ACK is a late duplicate from an earlier transfer
            # (re-requests are bounded anyway).  INVALID_SEQUENCE never answers a REQUEST_LIST:
            # it is ArduPilot's late NAK of an out-of-order item of the upload just before, as
            # MAV_MISSION_ERROR is of an item re-sent after its final ACK (``late_naks``).
            res = result_from_ack(int(msg.type))
            return self._finish(res, f"vehicle answered {res.value} to the download")
        return []

    def _take_count(self, msg, now) -> list:
        self.count = int(msg.count)
        self.opaque_id = opaque_id_of(msg)
        self.items = []
        if self.count == 0:
            self._finish(UploadResult.ACCEPTED, "vehicle has no mission")
            return [self.ack()]
        self.state = "items"
        self._arm(now, fresh=True)
        return [self._request(0)]

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if (self.state == "items" and self._consecutive >= self.s.download_restart_after
                and self.restarts < self.s.download_restarts):
            # Nothing answers the re-requests: the vehicle may have timed out its side of the
            # transfer (MAVSDK gives up after 5 x 0.5 s, or after 5 copies of one item, and
            # then ignores MISSION_REQUEST_INT).  Start over with MISSION_REQUEST_LIST.
            self.restarts += 1
            self._retry(now)
            self._consecutive = 0
            self.state = "list"
            self._arm(now, fresh=False)
            return [self._request_list()]
        if not self._retry_allowed(now):
            return self._finish(UploadResult.TIMEOUT,
                                "no MISSION_COUNT" if self.state == "list" else
                                f"download stalled at item {len(self.items)}/{self.count}"
                                + (f" after {self.restarts} restarts" if self.restarts else ""))
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._request_list() if self.state == "list" else self._request(len(self.items))]


class ClearOp(_Op):
    """MISSION_CLEAR_ALL until a MISSION_ACK comes (re-sent on timeout, bounded)."""

    name = "clear"

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        self.state = "wait"
        return [self._msg()]

    def _msg(self):
        return mavlink2.MAVLink_mission_clear_all_message(self.sysid, self.comp, self.mission_type)

    def on_message(self, msg, now):
        if self.done or not self._mine(msg) or msg.get_type() != "MISSION_ACK":
            return []
        if getattr(msg, "target_system", GCS_SYSID) == 0:
            return []
        self._progress(now)
        res = result_from_ack(int(msg.type))
        return self._finish(res, "mission cleared" if res.ok else f"clear: {res.value}")

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if not self._retry_allowed(now):
            return self._finish(UploadResult.TIMEOUT, "no MISSION_ACK to MISSION_CLEAR_ALL")
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._msg()]


class SetCurrentOp(_Op):
    """MISSION_SET_CURRENT(seq) until MISSION_CURRENT reports that seq."""

    name = "set current"

    def __init__(self, sysid, seq: int, settings, rtt=None):
        super().__init__(sysid, settings, rtt, 0)
        self.seq = seq

    def _msg(self):
        return mavlink2.MAVLink_mission_set_current_message(self.sysid, self.comp, self.seq)

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._msg()]

    def on_message(self, msg, now):
        if self.done or _src(msg) != (self.sysid, self.comp):
            return []
        kind = msg.get_type()
        if kind == "MISSION_CURRENT" and int(msg.seq) == self.seq:
            self._progress(now)
            return self._finish(UploadResult.ACCEPTED, f"current item is {self.seq}")
        if kind == "MISSION_ACK" and int(msg.type) != 0 and _mtype(msg) == 0:
            res = result_from_ack(int(msg.type))
            return self._finish(res, f"set current {self.seq}: {res.value}")
        return []

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if not self._retry_allowed(now):
            return self._finish(UploadResult.TIMEOUT, f"no MISSION_CURRENT {self.seq}")
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._msg()]


class HomeOp(_Op):
    """Ask for HOME_POSITION (MAV_CMD_REQUEST_MESSAGE, then the older MAV_CMD_GET_HOME_POSITION
    on alternate re-sends) until it comes; ``home`` is then item 0 as ArduPilot reports it
    (MAV_FRAME_GLOBAL, NAV_WAYPOINT, altitude in m AMSL)."""

    name = "home"

    def __init__(self, sysid, settings, rtt=None):
        super().__init__(sysid, settings, rtt, 0)
        self.home: MissionItem | None = None

    def _msg(self):
        if self.retries % 2:
            return mavlink2.MAVLink_command_long_message(
                self.sysid, self.comp, mavlink2.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0)
        return mavlink2.MAVLink_command_long_message(
            self.sysid, self.comp, mavlink2.MAV_CMD_REQUEST_MESSAGE, 0,
            mavlink2.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._msg()]

    def on_message(self, msg, now):
        if self.done or _src(msg) != (self.sysid, self.comp) or msg.get_type() != "HOME_POSITION":
            return []
        self._progress(now)
        self.home = MissionItem(0, mavlink2.MAV_FRAME_GLOBAL, mavlink2.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                0.0, 0.0, 0.0, 0.0, int(msg.latitude), int(msg.longitude),
                                int(msg.altitude) / 1000.0)
        return self._finish(UploadResult.ACCEPTED, "home position received")

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if self._consecutive >= self.s.min_retries:
            return self._finish(UploadResult.TIMEOUT, "no HOME_POSITION")
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._msg()]


def compare_items(sent: Sequence[MissionItem], got: Sequence[MissionItem], *,
                  ardupilot: bool = False, compare_current: bool = False) -> list[str]:
    """Differences between an uploaded and a downloaded mission (empty list: equal), strictly:
    every field exact after float32 rounding (``current`` only with ``compare_current``).
    With ``ardupilot``: seq 0 is the vehicle's home and not compared, frames 6/5/11 read back
    as 3/0/10 count as equal.  Verification uses :func:`gcs.mission.verify.compare_mission`, which
    knows what each firmware keeps; this is the strict test oracle."""
    if not ardupilot:
        return [str(d) for d in compare_exact(sent, got, compare_current=compare_current)]
    diffs = []
    if len(sent) != len(got):
        return [f"{len(got)} items downloaded, {len(sent)} uploaded"]
    for i, (a, b) in enumerate(zip(sent, got)):
        if i == 0:
            continue
        a = replace(a, seq=0, frame=ARDUPILOT_FRAME_ALIASES.get(a.frame, a.frame))
        b = replace(b, seq=0, frame=ARDUPILOT_FRAME_ALIASES.get(b.frame, b.frame))
        diffs += [str(replace(d, seq=i)) for d in compare_exact([a], [b],
                                                               compare_current=compare_current)]
    return diffs


_RETRYABLE = {UploadResult.TIMEOUT, UploadResult.ERROR, UploadResult.INVALID_SEQUENCE,
              UploadResult.PROTOCOL_ERROR, UploadResult.VERIFY_FAILED, UploadResult.CANCELLED}


class VehicleJob:
    """Everything for one vehicle, as a pure state machine (same interface as the ops).

    ``kind`` is ``"upload"`` (discover, back up, upload, verify, restore on failure),
    ``"download"``, ``"clear"`` or ``"set_current"``.  ``report`` is set when ``done``.
    """

    def __init__(self, sysid: int, settings: UploadSettings, *, kind: str = "upload",
                 mission: Mission | None = None, seq: int = 0, mission_type: int = 0,
                 progress: Callable[[int, int, int], None] | None = None,
                 signing: bool = False, op_factory: Callable[["VehicleJob"], "_Op"] | None = None):
        self.sysid = sysid
        self.op_factory = op_factory  # kind "op": this one operation after discovery
        self.signing = signing  # do we sign (and require signatures)?
        self.s = settings
        self.kind = kind
        self.mission = mission
        self.seq = seq
        self.mission_type = mission.mission_type if mission is not None else mission_type
        self.progress = progress
        self.rtt = RttEstimator(settings)
        self.op: _Op | None = None
        self.phase = "discover"
        self.done = False
        self.report = None
        self.deadline = math.inf
        self.started_at = 0.0
        self.last_heard = -math.inf
        self.autopilot: int | None = None
        self.vehicle_type: int | None = None
        self.vehicle_signs = False  # its HEARTBEATs carry a signature
        self.answered = False  # any answer to our requests (not just periodic traffic)
        self.discovered_at: float | None = None
        self.sig_rejects = {True: 0, False: 0}  # frames dropped: signed (bad key) / unsigned
        self.sig_first: float | None = None
        self.holds = Holds.UNKNOWN
        self.differences: tuple[str, ...] = ()
        self.home: MissionItem | None = None
        self.retries = 0
        self.attempts = 0
        self.backup: tuple[MissionItem, ...] | None = None
        self.backup_note = ""
        self.upload_result: UploadOp | None = None
        self.failure: tuple[UploadResult, str] | None = None
        self.restored: bool | None = None
        self.verified = False
        self.downloaded: DownloadOp | None = None
        self.last_upload: UploadOp | None = None
        self.last_download_ack = None
        self.touched = False  # did any upload attempt get past MISSION_COUNT?
        self.backup_attempts = 0
        self.verify_attempts = 1
        self.ack_lost = 0  # upload attempts that ended with every item taken but no ACK

    # -- vehicle traits -------------------------------------------------------------------
    @property
    def ardupilot(self) -> bool:
        if self.s.ardupilot is not None:
            return self.s.ardupilot
        return self.autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def firmware(self) -> Firmware:
        """Autopilot and vehicle type for :mod:`gcs.mission.verify` (settings may force ArduPilot)."""
        ap = self.autopilot
        if self.s.ardupilot is True:
            ap = MAV_AUTOPILOT_ARDUPILOTMEGA
        elif self.s.ardupilot is False and ap == MAV_AUTOPILOT_ARDUPILOTMEGA:
            ap = None
        return Firmware(ap, self.vehicle_type)

    @property
    def atomic(self) -> bool:
        if self.s.atomic is not None:
            return self.s.atomic
        return self.autopilot == MAV_AUTOPILOT_PX4

    # -- driving --------------------------------------------------------------------------
    def start(self, now: float) -> list:
        self.started_at = now
        self.deadline = now + self.s.discover_timeout_s
        return [request_heartbeat(self.sysid, self.s.target_component)]

    def _elapsed(self, now):
        return now - self.started_at

    def _begin(self, op: _Op, phase: str, now: float) -> list:
        self.op, self.phase = op, phase
        out = op.start(now)
        self.deadline = op.deadline
        return out

    def on_message(self, msg, now: float) -> list:
        if self.done:
            return []
        if msg.get_srcSystem() != self.sysid:
            return []
        kind = msg.get_type()
        if kind == "SIGNATURE_REJECT":
            self.sig_rejects[bool(msg.signed)] += 1
            if self.sig_first is None:
                self.sig_first = now
            if self.phase == "discover":
                self.deadline = min(self.deadline, now + SIGNING_GRACE_S)
                return []
            # an operation may expect frames signed with another key (signing set-up)
            return self.op.on_message(msg, now) + self._advance(now) if self.op else []
        self.last_heard = now
        if kind in _ANSWERS:
            self.answered = True
        if kind == "HEARTBEAT":
            if msg.get_srcComponent() == self.s.target_component \
                    and int(msg.autopilot) != MAV_AUTOPILOT_INVALID:
                self.autopilot = int(msg.autopilot)
                self.vehicle_type = int(msg.type)
                try:
                    self.vehicle_signs = frame_signed(bytes(msg.get_msgbuf()))
                except (AttributeError, TypeError):
                    self.vehicle_signs = False
                if self.phase == "discover":
                    self.discovered_at = now
                    # We asked for this HEARTBEAT at start: a first (upper-bound) RTT sample.
                    # An upper bound only: a vehicle that does not answer the request (MAVSDK)
                    # is heard on its 1 Hz HEARTBEAT instead.
                    if now - self.started_at < self.s.rto_initial_s and self.rtt.srtt is None:
                        self.rtt.sample(now - self.started_at, upper_bound=True)
                    return self._after_discovery(now)
            if self.op is None or self.op.done:
                return []
            return list(self.op.on_message(msg, now)) + self._advance(now)  # e.g. SetupSigningOp
        if self.op is None:
            return []
        out = list(self.op.on_message(msg, now))
        if not out and not self.op.done:
            out = self._answer_stray(msg)
        return out + self._advance(now)

    def _answer_stray(self, msg) -> list:
        """Answer a late duplicate of an earlier transfer's traffic (harmless if unneeded)."""
        kind = msg.get_type()
        up = self.last_upload
        if up is not None and up is not self.op and up.result is not UploadResult.ACCEPTED \
                and kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            # (after the final ACK a re-sent item only draws ArduPilot's MAV_MISSION_ERROR)
            if _mtype(msg) == up.mission_type and 0 <= int(msg.seq) < up.count \
                    and getattr(msg, "target_system", GCS_SYSID) != 0:
                return [up._item_msg(int(msg.seq))]
        dl = self.last_download_ack
        if dl is not None and dl is not self.op and kind == "MISSION_ITEM_INT" \
                and _mtype(msg) == dl.mission_type and dl.count and int(msg.seq) == dl.count - 1:
            return [dl.ack()]
        if dl is not None and dl.done and not isinstance(self.op, DownloadOp) \
                and kind == "MISSION_COUNT" and _mtype(msg) == dl.mission_type \
                and int(msg.count) == dl.count:
            # The vehicle re-sends the MISSION_COUNT of a download we finished: our final ACK
            # was lost and it is still waiting (MAVSDK: busy for 2.5 s, holding back our
            # upload).  ACK again.
            return [dl.ack()]
        return []

    def poll(self, now: float) -> list:
        if self.done:
            return []
        if self.phase == "discover":
            if now >= self.deadline:
                self._end(*self._not_discovered(), now)
            return []
        if self.op is None:
            return []
        if self._ignored_unsigned() and now - self.discovered_at >= UNANSWERED_SIGNED_S:
            self.op.done = True
            return self._end(UploadResult.ERROR, "no answer", now)  # named by _end
        out = list(self.op.poll(now))
        return out + self._advance(now)

    def _ignored_unsigned(self) -> bool:
        """A vehicle that signs, heard, and not one answer to our unsigned messages."""
        return (self.vehicle_signs and not self.signing and not self.answered
                and self.discovered_at is not None)

    def _not_discovered(self) -> tuple[UploadResult, str]:
        """Why discovery failed: named signing problems, else no HEARTBEAT."""
        bad, unsigned = self.sig_rejects[True], self.sig_rejects[False]
        if bad:
            return (UploadResult.SIGNING,
                    f"bad signature: the vehicle signs with another key (the signed frames of "
                    f"system {self.sysid} do not verify with our key)")
        if unsigned:
            return (UploadResult.SIGNING,
                    f"system {self.sysid} does not sign its messages: it has no signing key set "
                    f"up; drop --signing-key or install the key with 'gcs setup-signing'")
        return (UploadResult.NO_VEHICLE,
                f"no HEARTBEAT from system {self.sysid} within {self.s.discover_timeout_s:g} s")

    def _advance(self, now) -> list:
        op = self.op
        if op is None:
            return []
        if not op.done:
            self.deadline = op.deadline
            return []
        self.retries += op.retries
        return self._next(op, now)

    # -- sequencing -----------------------------------------------------------------------
    def _after_discovery(self, now) -> list:
        s = self.s
        if self.kind == "download":
            return self._begin(DownloadOp(self.sysid, s, self.rtt, self.mission_type),
                               "download", now)
        if self.kind == "clear":
            return self._begin(ClearOp(self.sysid, s, self.rtt, self.mission_type), "clear", now)
        if self.kind == "set_current":
            return self._begin(SetCurrentOp(self.sysid, self.seq, s, self.rtt), "set_current",
                               now)
        if self.kind == "op" and self.op_factory is not None:
            return self._begin(self.op_factory(self), "op", now)
        if s.backup:
            return self._begin(DownloadOp(self.sysid, s, self.rtt, self.mission_type),
                               "backup", now)
        return self._start_upload(now)

    def _upload_op(self, items) -> UploadOp:
        prog = None
        if self.progress is not None and items is self.mission.items:
            sysid, cb = self.sysid, self.progress
            prog = lambda done, total: cb(sysid, done, total)  # noqa: E731
        fw = self.firmware
        if fw.ardupilot:  # altitudes it stores to the nearest cm, not truncated
            items = tuple(wire_item(it, fw) for it in items)
        op = UploadOp(self.sysid, items, self.s, self.rtt, self.mission_type,
                      boot_retry=self.ardupilot, ardupilot=self.ardupilot, progress=prog)
        self.last_upload = op
        return op

    def _start_upload(self, now) -> list:
        self.attempts += 1
        if self.attempts > 1:
            self.retries += 1
        return self._begin(self._upload_op(self.mission.items), "upload", now)

    def _silent(self, now) -> bool:
        return now - self.last_heard > self.s.silent_after_s

    def _next(self, op: _Op, now) -> list:
        phase = self.phase
        if phase == "download" and isinstance(op, DownloadOp):
            self.downloaded = op
            self.last_download_ack = op
            if op.result.ok and not op.items and self.ardupilot:
                # A cleared ArduPilot reports 0 items, not even its home (item 0 of a file).
                return self._begin(HomeOp(self.sysid, self.s, self.rtt), "home", now)
            return self._end(op.result, op.message, now)
        if phase == "home":
            assert isinstance(op, HomeOp)
            self.home = op.home
            dl = self.downloaded
            note = "" if op.home else f" ({op.message}: the file has no home line)"
            return self._end(dl.result, dl.message + note, now)
        if phase in ("download", "clear", "set_current", "op"):
            return self._end(op.result, op.message, now)
        if phase == "backup":
            return self._after_backup(op, now)
        if phase == "upload":
            assert isinstance(op, UploadOp)
            self.upload_result = op
            self.touched = self.touched or bool(op.requested)
            if op.result.ok:
                if not self.s.verify:
                    self.holds = Holds.NEW_UNVERIFIED
                    return self._end(UploadResult.ACCEPTED, op.message + " (not verified)", now)
                return self._begin(self._download(), "verify", now)
            return self._upload_failed(op.result, op.message, op, now)
        if phase == "verify":
            return self._after_verify(op, now)
        if phase == "inspect":
            assert isinstance(op, DownloadOp)
            self.last_download_ack = op
            return self._decide(tuple(op.items) if op.result.ok else None, now)
        if phase == "restore":
            self.restored = bool(op.result.ok)
            if not self.restored:
                self.holds = Holds.UNKNOWN
                return self._fail(f"restoring the previous mission failed ({op.message}); "
                                  f"the vehicle may hold a partial mission", now)
            return self._begin(self._download(), "restore_check", now)
        if phase == "restore_check":
            assert isinstance(op, DownloadOp)
            self.last_download_ack = op
            if not op.result.ok:
                self.holds = Holds.PREVIOUS_RESTORED_UNVERIFIED
                return self._fail(f"previous mission restored (not verified: {op.message})", now)
            if self._is_backup(op.items):
                self.holds = Holds.NOTHING if not self.backup else Holds.PREVIOUS_RESTORED
                return self._fail("previous mission restored and verified by download"
                                  + (" (it had no mission)" if not self.backup else ""), now)
            self.holds = Holds.PARTIAL
            return self._fail("previous mission restored but the download differs: "
                              + summary(compare_mission(self.backup, op.items, self.firmware)),
                              now)
        return self._end(UploadResult.ERROR, f"internal: unknown phase {phase}", now)

    def _download(self) -> DownloadOp:
        naks = ({mavlink2.MAV_MISSION_ERROR} if self.ardupilot and self.last_upload is not None
                else ())
        return DownloadOp(self.sysid, self.s, self.rtt, self.mission_type, late_naks=naks)

    def _after_backup(self, op, now) -> list:
        assert isinstance(op, DownloadOp)
        self.last_download_ack = op
        if op.result.ok:
            self.backup = tuple(op.items)
        elif op.result is UploadResult.TIMEOUT:
            self.backup_attempts += 1
            if self.backup_attempts < self.s.upload_attempts and not self._silent(now):
                self.retries += 1
                return self._begin(self._download(), "backup", now)
            self.holds = Holds.PREVIOUS_KEPT
            return self._end(UploadResult.TIMEOUT,
                             f"could not read the current mission first ({op.message}); "
                             f"nothing was changed", now)
        else:
            self.backup_note = f"no backup: vehicle answered {op.result.value}"
        return self._start_upload(now)

    def _after_verify(self, op, now) -> list:
        assert isinstance(op, DownloadOp)
        self.last_download_ack = op
        self.downloaded = op
        if op.result.ok:
            diffs = compare_mission(self.mission.items, op.items, self.firmware)
            if not diffs:
                return self._verified(now, "")
            self.differences = tuple(str(d) for d in diffs)
            return self._upload_failed(UploadResult.VERIFY_FAILED,
                                       f"download differs: {summary(diffs)}", None, now,
                                       held=tuple(op.items))
        if op.result in _RETRYABLE and not self._silent(now) \
                and self.verify_attempts < self.s.upload_attempts:
            self.verify_attempts += 1
            self.retries += 1
            return self._begin(self._download(), "verify", now)
        # Accepted, so never wiped: it most likely holds the new mission, unconfirmed.
        self.holds = Holds.NEW_UNVERIFIED
        return self._end(UploadResult.VERIFY_FAILED if op.result is not UploadResult.TIMEOUT
                         else UploadResult.TIMEOUT,
                         f"accepted but not verified: {op.message}", now)

    def _verified(self, now, how: str) -> list:
        self.verified = True
        n = len(self.mission)
        if n == 0:
            self.holds = Holds.NOTHING
            return self._end(UploadResult.ACCEPTED, "0 items: the vehicle's mission was cleared "
                             "(verified by download)" + how, now)
        self.holds = Holds.NEW_VERIFIED
        fw = self.firmware
        rules = (f" ({fw.name}: seq 0 is its home, items compared as it stores them)"
                 if fw.ardupilot else "")
        return self._end(UploadResult.ACCEPTED,
                         f"{n} items accepted and verified by download{how}{rules}", now)

    def _is_backup(self, items) -> bool:
        return self.backup is not None and not compare_mission(self.backup, items, self.firmware)

    def _fail(self, note: str, now) -> list:
        res, msg = self.failure
        return self._end(res, f"{msg}; {note}", now)

    def _upload_failed(self, result, message, op: UploadOp | None, now, held=None) -> list:
        if (op is not None and result is UploadResult.ERROR and self.ardupilot and op.count
                and len(op.requested) == op.count and held is None and not self._silent(now)):
            # ArduPilot answers a re-sent last item with MAV_MISSION_ERROR once it has stored the
            # whole mission and its final ACK was lost: look at what it holds before uploading
            # again (a second upload over a lossy link can leave it partial).
            self.failure = (result, message)
            self.touched = True
            return self._begin(self._download(), "inspect", now)
        if (op is not None and result is UploadResult.TIMEOUT and op.count
                and len(op.requested) == op.count):
            # Every item was taken, only the final MISSION_ACK is missing: lost on the way
            # (MAVSDK sends it once and answers no re-sent item after it).  Only a new
            # upload can get one; these attempts have their own budget.
            self.ack_lost += 1
        budget = self.s.upload_attempts + min(self.ack_lost, self.s.final_ack_attempts)
        if result in _RETRYABLE and self.attempts < budget and not self._silent(now):
            return self._start_upload(now)
        self.failure = (result, message)
        if not self.touched and held is None:
            self.holds = Holds.NOTHING if self.backup == () else Holds.PREVIOUS_KEPT
            return self._fail("the vehicle kept its previous mission", now)
        if self.atomic and held is None:  # (an accepted wrong mission replaced it all the same)
            self.holds = Holds.NOTHING if self.backup == () else Holds.PREVIOUS_KEPT
            return self._fail("atomic vehicle: previous mission kept", now)
        if self._silent(now):
            self.restored = False
            self.holds = Holds.UNKNOWN
            return self._fail("vehicle silent, previous mission not restored: it may hold a "
                              "partial mission", now)
        if held is None:
            # What does it hold now?  A lost final ACK may hide a complete, correct mission.
            return self._begin(self._download(), "inspect", now)
        return self._decide(held, now)

    def _decide(self, held, now) -> list:
        """After a failed upload: keep what is right, restore only a partial or wrong mission.
        ``held``: what a download found (None: the download failed)."""
        if held is not None and not compare_mission(self.mission.items, held, self.firmware):
            res, msg = self.failure
            return self._verified(now, f" (after: {res.value}: {msg})")
        if held is not None and self._is_backup(held):
            self.holds = Holds.NOTHING if not self.backup else Holds.PREVIOUS_VERIFIED
            return self._fail("the vehicle still holds its previous mission (checked by "
                              "download)", now)
        if not self.s.restore or self.backup is None:
            why = self.backup_note or "no backup taken"
            self.holds = Holds.PARTIAL if held is not None else Holds.UNKNOWN
            return self._fail(f"not restored ({why})", now)
        if not self.backup:
            return self._begin(ClearOp(self.sysid, self.s, self.rtt, self.mission_type),
                               "restore", now)
        return self._begin(self._upload_op(self.backup), "restore", now)

    def _end(self, result: UploadResult, message: str, now: float) -> list:
        if self.phase == "discover" and self.kind == "upload":
            self.holds = Holds.NOT_REACHED  # nothing was sent that changes a mission
        if not result.ok and self._ignored_unsigned():
            # Not a timeout: the port requires signing and we sent unsigned messages.
            result = UploadResult.SIGNING
            message = (f"system {self.sysid} signs its messages and ignores our unsigned ones "
                       f"on this port: give its key with --signing-key")
            self.holds = Holds.NOT_REACHED
        self.done = True
        self.deadline = math.inf
        secs = self._elapsed(now)
        if self.kind == "upload":
            up = self.upload_result
            self.report = UploadReport(
                sysid=self.sysid, result=result, message=message, retries=self.retries,
                seconds=secs, opaque_id=up.opaque_id if up is not None else 0,
                items=len(self.mission), verified=self.verified, restored=self.restored,
                previous=self.backup, rtt_s=self.rtt.srtt, autopilot=self.autopilot,
                holds=self.holds, differences=self.differences, vehicle_type=self.vehicle_type)
        elif self.kind == "download":
            dl = self.downloaded
            self.report = DownloadReport(
                self.sysid, result, message, tuple(dl.items) if dl and result.ok else (),
                self.retries, secs, dl.opaque_id if dl else 0, home=self.home)
        else:
            self.report = OperationReport(self.sysid, result, message, self.retries, secs)
        return []


# ---------------------------------------------------------------------------------------------
# The receive loop
# ---------------------------------------------------------------------------------------------

def _addressed_elsewhere(msg, gcs_sysid: int, gcs_compid: int) -> bool:
    ts = getattr(msg, "target_system", None)
    if ts is not None and ts not in (0, gcs_sysid):
        return True
    tc = getattr(msg, "target_component", None)
    if ts not in (None, 0) and tc is not None and tc not in (0, gcs_compid):
        return True
    return False


def run_jobs(links: Mapping[int, Link], jobs: Mapping[int, VehicleJob], *,
             gcs_sysid: int = GCS_SYSID, gcs_compid: int = GCS_COMPID,
             heartbeat_period_s: float = 1.0, clock: Callable[[], float] = time.monotonic,
             wait: Callable[[Sequence[Link], float], None] = wait_readable,
             max_seconds: float = 600.0) -> None:
    """Drive ``jobs`` (by sysid) to completion over ``links`` (the link of each sysid).

    All vehicles run in parallel; messages are routed by source system, and those addressed
    to another ground station are dropped.  Our HEARTBEAT goes out on every link first and
    then every ``heartbeat_period_s``.  ``max_seconds`` bounds the whole run.
    """
    unique: list[Link] = []
    for link in links.values():
        if all(link is not u for u in unique):
            unique.append(link)
    now = clock()
    t_end = now + max_seconds
    for link in unique:
        link.send(gcs_heartbeat())
    next_hb = now + heartbeat_period_s

    def send(sysid, msgs):
        for m in msgs:
            links[sysid].send(m)

    for sysid, job in jobs.items():
        send(sysid, job.start(now))
    while True:
        now = clock()
        if now >= next_hb:
            for link in unique:
                link.send(gcs_heartbeat())
            next_hb = now + heartbeat_period_s
        for link in unique:
            for msg in link.poll():
                if _addressed_elsewhere(msg, gcs_sysid, gcs_compid):
                    continue
                src = msg.get_srcSystem()
                job = jobs.get(src)
                if job is None or links[src] is not link:
                    continue
                send(src, job.on_message(msg, now))
        now = clock()
        for sysid, job in jobs.items():
            send(sysid, job.poll(now))
        if all(job.done for job in jobs.values()):
            return
        if now >= t_end:
            for job in jobs.values():
                if not job.done:
                    job._end(UploadResult.TIMEOUT, f"gave up after {max_seconds:g} s", now)
            return
        nxt = min([next_hb] + [job.deadline for job in jobs.values()])
        wait(unique, min(max(0.0, nxt - clock()), 0.05))


# ---------------------------------------------------------------------------------------------
# Facade
# ---------------------------------------------------------------------------------------------

class _Links:
    """Turns the accepted forms of ``connection`` into one Link per sysid (and closes what
    it opened)."""

    def __init__(self, connection, sysids: Iterable[int], gcs_sysid, gcs_compid, signing_key):
        self.opened: list[MavutilLink] = []
        sysids = list(sysids)

        def as_link(c):
            if isinstance(c, str):
                link = MavutilLink(open_connection(c, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                                                   signing_key=signing_key))
                self.opened.append(link)
                return link
            if hasattr(c, "poll") and hasattr(c, "send") and not hasattr(c, "mav"):
                return c
            setup_signing(c, signing_key)
            return MavutilLink(c)

        if isinstance(connection, Mapping):
            missing = [s for s in sysids if s not in connection]
            if missing:
                raise ValueError(f"no connection given for system(s) {missing}")
            made: dict[int, Link] = {}
            cache: dict[int, Link] = {}
            for s in sysids:
                c = connection[s]
                key = id(c) if not isinstance(c, str) else hash(c)
                if key not in cache:
                    cache[key] = as_link(c)
                made[s] = cache[key]
            self.by_sysid = made
        elif isinstance(connection, (list, tuple)):
            if len(connection) != len(sysids):
                raise ValueError(f"{len(connection)} connections for {len(sysids)} vehicles")
            self.by_sysid = {s: as_link(c) for s, c in zip(sysids, connection)}
        else:
            link = as_link(connection)
            self.by_sysid = {s: link for s in sysids}

    def close(self):
        for link in self.opened:
            link.close()


def upload_missions(connection, missions: Mapping[int, Mission], *,
                    settings: UploadSettings = UploadSettings(),
                    gcs_sysid: int = GCS_SYSID, gcs_compid: int = GCS_COMPID,
                    signing_key=None,
                    progress: Callable[[int, int, int], None] | None = None,
                    clock: Callable[[], float] = time.monotonic,
                    max_seconds: float = 600.0) -> dict[int, UploadReport]:
    """Upload each mission to its vehicle, all in parallel; one verified report per sysid.

    ``connection``: a pymavlink connection or URL shared by all vehicles (routed by
    target_system), or a dict ``{sysid: connection or URL}`` / a list in the order of
    ``missions``.  ``signing_key``: 32 bytes, 64 hex digits or a key file; signs all
    outgoing messages.  ``progress(sysid, items_done, items_total)`` is called as items are
    taken.  A report is ``ok`` only when the vehicle ACKed ACCEPTED after requesting every seq
    and a download then matched item by item.
    """
    sysids = list(missions)
    for s, m in missions.items():
        if m.sysid != s:
            raise ValueError(f"mission for system {m.sysid} given under key {s}")
    links = _Links(connection, sysids, gcs_sysid, gcs_compid, signing_key)
    try:
        jobs = {s: VehicleJob(s, settings, kind="upload", mission=missions[s], progress=progress,
                              signing=signing_key is not None)
                for s in sysids}
        run_jobs(links.by_sysid, jobs, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                 heartbeat_period_s=settings.heartbeat_period_s, clock=clock,
                 max_seconds=max_seconds)
        return {s: jobs[s].report for s in sysids}
    finally:
        links.close()


def _single(kind, connection, sysid, settings, gcs_sysid, gcs_compid, signing_key, clock,
            **kw):
    links = _Links(connection, [sysid], gcs_sysid, gcs_compid, signing_key)
    try:
        job = VehicleJob(sysid, settings, kind=kind, signing=signing_key is not None, **kw)
        run_jobs(links.by_sysid, {sysid: job}, gcs_sysid=gcs_sysid, gcs_compid=gcs_compid,
                 heartbeat_period_s=settings.heartbeat_period_s, clock=clock)
        return job.report
    finally:
        links.close()


def download_mission(connection, sysid: int, *, mission_type: int = 0,
                     settings: UploadSettings = UploadSettings(), gcs_sysid: int = GCS_SYSID,
                     gcs_compid: int = GCS_COMPID, signing_key=None,
                     clock: Callable[[], float] = time.monotonic) -> DownloadReport:
    """Download the mission (or fence / rally with ``mission_type``) of one vehicle."""
    return _single("download", connection, sysid, settings, gcs_sysid, gcs_compid, signing_key,
                   clock, mission_type=mission_type)


def clear_mission(connection, sysid: int, *, mission_type: int = 0,
                  settings: UploadSettings = UploadSettings(), gcs_sysid: int = GCS_SYSID,
                  gcs_compid: int = GCS_COMPID, signing_key=None,
                  clock: Callable[[], float] = time.monotonic) -> OperationReport:
    """MISSION_CLEAR_ALL on one vehicle; ACCEPTED when it ACKs so."""
    return _single("clear", connection, sysid, settings, gcs_sysid, gcs_compid, signing_key,
                   clock, mission_type=mission_type)


def set_current_item(connection, sysid: int, seq: int, *,
                     settings: UploadSettings = UploadSettings(), gcs_sysid: int = GCS_SYSID,
                     gcs_compid: int = GCS_COMPID, signing_key=None,
                     clock: Callable[[], float] = time.monotonic) -> OperationReport:
    """Make ``seq`` the current mission item; ACCEPTED when MISSION_CURRENT reports it."""
    return _single("set_current", connection, sysid, settings, gcs_sysid, gcs_compid,
                   signing_key, clock, seq=seq)
