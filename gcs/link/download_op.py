"""Download the mission of one vehicle (REQUEST_LIST, COUNT, a request per item, final ACK).

Pure: fed messages and times (seconds of an injected clock), returns the messages to send.
"""
from __future__ import annotations

import enum
from ..mission.items import MissionItem
from ..dialect import MAV
from .results import UploadResult, result_from_ack
from .transfer import Transfer, mission_type_of, opaque_id_of

__all__ = ["DownloadOp", "DownloadState", "item_from_message"]


class DownloadState(enum.Enum):
    """Where a :class:`DownloadOp` is: not started, MISSION_REQUEST_LIST sent (no count yet),
    items requested."""

    IDLE = "idle"
    LIST = "list"
    ITEMS = "items"


def item_from_message(msg) -> MissionItem:
    """A MISSION_ITEM_INT, or a MISSION_ITEM (float lat/lon in degrees: to degE7)."""
    if msg.get_type() == "MISSION_ITEM_INT":
        return MissionItem.from_message(msg)
    return MissionItem(int(msg.seq), int(msg.frame), int(msg.command), int(msg.current),
                       int(msg.autocontinue), float(msg.param1), float(msg.param2),
                       float(msg.param3), float(msg.param4), int(round(msg.x * 1e7)),
                       int(round(msg.y * 1e7)), float(msg.z), mission_type_of(msg))


class DownloadOp(Transfer):
    """Download the mission of one vehicle: REQUEST_LIST, COUNT, REQUEST_INT each, final ACK.

    Out-of-sequence and duplicate items are dropped; the expected seq is re-requested after a
    timeout.  An empty mission (count 0) is a success with no items.  The final ACK goes out
    twice: a vehicle whose ACK was lost stays busy (MAVSDK: 2.5 s, holding back the upload
    after a backup) and a second copy is cheaper than its re-sent MISSION_COUNT.

    With ``lookahead`` on a lossy link the download is windowed: up to ``window`` requests
    in flight, always in order from the first missing item (MAVSDK serves a request for its
    next item and ignores one beyond it); an item past a gap shows the gap's item was lost
    and the window is asked again from the gap at once (and on a timeout).  A window that
    starts below the vehicle's next item also renews MAVSDK's limit of 5 copies per item
    (its count restarts with every request for its next item), so lost copies no longer end
    its side of the transfer.  Items past a gap are dropped: a window always starts at or
    below the vehicle's next item (MAVSDK ignores a request above it).
    """

    name = "download"

    def __init__(self, sysid, settings, rtt=None, mission_type=MAV.MAV_MISSION_TYPE_MISSION,
                 late_naks=frozenset(),
                 lookahead: bool = False):
        super().__init__(sysid, settings, rtt, mission_type)
        self.late_naks = frozenset(late_naks) | {MAV.MAV_MISSION_INVALID_SEQUENCE}
        self.count: int | None = None
        self.items: list[MissionItem] = []
        self.opaque_id = 0
        self.state = DownloadState.IDLE
        self.restarts = 0
        self.lookahead = lookahead  # the vehicle answers a repeated request (not PX4)
        self.req_hi = -1  # highest seq requested since the window last started over
        self.req_sends: dict[int, int] = {}  # seq -> requests sent
        self.req_at: dict[int, float] = {}  # seq -> when last requested (s)
        self._gap_asked = False
        self._window_start = 0  # where the latest window started over
        self._passed = 0  # the start of the latest window we have passed since

    def _request_list(self):
        return MAV.MAVLink_mission_request_list_message(self.sysid, self.comp,
                                                             self.mission_type)

    def _request(self, seq):
        return MAV.MAVLink_mission_request_int_message(self.sysid, self.comp, seq,
                                                            self.mission_type)

    def _arm(self, now: float, fresh: bool) -> None:
        super()._arm(now, fresh)
        if self.state is DownloadState.LIST:
            self._opener_soon(now)  # a vehicle busy with the download ignores a copy

    def _rto_floor(self) -> float | None:
        # windowed, a re-send early is harmless (a duplicate the vehicle drops or answers)
        return self.s.window_rto_min_s if self._windowed() else None

    def _windowed(self) -> bool:
        return self.lookahead and self.rtt.lossy

    def _requests(self, seqs, now) -> list:
        out = []
        for seq in seqs:
            out.append(self._request(seq))
            self.req_sends[seq] = self.req_sends.get(seq, 0) + 1
            self.req_at[seq] = now
            self.req_hi = seq
        return out

    def _ask(self, now, again: bool) -> list:
        """Requests for the next item (and, windowed, the window after it).  ``again``: start
        the window over from the first missing item, else only extend it."""
        first = len(self.items)
        if not self._windowed():
            return self._requests([first], now)
        end = min(self.count - 1, first + self.s.window - 1)
        if again:
            # From one item earlier when only the last is missing: a request for the item
            # after one already sent renews MAVSDK's copy limit.
            start = min(first, max(0, self.count - 2))
            if self._consecutive >= self.s.download_rewind_after and self._consecutive % 2:
                # Every other time after several silent windows: from where an earlier
                # window started.  A window sent while items were still in flight (a timeout
                # that came early) that lost a request on the way leaves MAVSDK's next item
                # below ours, and it ignores every request above its next item.
                start = min(start, self._passed)
            self._window_start = start
        else:
            start = max(first, self.req_hi + 1)
        return self._requests(range(start, end + 1), now)

    def ack(self):
        return MAV.MAVLink_mission_ack_message(self.sysid, self.comp,
                                                    MAV.MAV_MISSION_ACCEPTED,
                                                    self.mission_type)

    def start(self, now):
        self.state = DownloadState.LIST
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._request_list()]

    def on_message(self, msg, now):
        if self.done or self.state is DownloadState.IDLE or not self._mine(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            return self._on_count(msg, now)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.state is DownloadState.ITEMS:
            return self._on_item(msg, now)
        if kind == "MISSION_ACK" and int(msg.type) != MAV.MAV_MISSION_ACCEPTED \
                and self.state is DownloadState.LIST and self.restarts == 0 \
                and int(msg.type) not in self.late_naks:
            # Only an answer to the first REQUEST_LIST ends a download; once items flow (or
            # after a restart), an error ACK is a late duplicate from an earlier transfer
            # (re-requests are bounded anyway).  INVALID_SEQUENCE never answers a REQUEST_LIST:
            # it is ArduPilot's late NAK of an out-of-order item of the upload just before, as
            # MAV_MISSION_ERROR is of an item re-sent after its final ACK (``late_naks``).
            res = result_from_ack(int(msg.type))
            return self._finish(res, f"vehicle answered {res.value} to the download")
        return []

    def _on_count(self, msg, now) -> list:
        if self.state is DownloadState.LIST:
            # The vehicle re-sends MISSION_COUNT on its own timer when ours was lost: a bound.
            self._progress(now, upper_bound=True)
            return self._take_count(msg, now)
        if self.state is not DownloadState.ITEMS:
            return []
        if int(msg.count) != self.count:
            return self._take_count(msg, now)  # the mission changed: start over
        if not self.items:
            # Still re-sent: our first MISSION_REQUEST_INT was lost.  Ask again now
            # rather than at our timeout (the vehicle's own retries are limited).
            self._arm(now, fresh=False)
            return self._ask(now, again=True)
        return []  # a late duplicate

    def _on_item(self, msg, now) -> list:
        seq, first = int(msg.seq), len(self.items)
        if seq != first:
            # Out of sequence or a duplicate: dropped.  Keeping an item past a gap could start
            # a later window above MAVSDK's next item (it may have served it before going
            # back), and MAVSDK ignores a request above its next item.
            if seq < first or seq >= self.count or not self._windowed() or self._gap_asked:
                return []
            self._gap_asked = True  # items come in order: the one at the gap was lost
            self._arm(now, fresh=False)
            return self._ask(now, again=True)
        self._sent_at = self.req_at.get(seq, self._sent_at)
        self._sent_fresh = self.req_sends.get(seq) == 1  # Karn: a request sent once
        self._progress(now)
        self.items.append(item_from_message(msg))
        if self._window_start < len(self.items):
            self._passed = self._window_start  # the vehicle may have gone back there
        self._gap_asked = False
        if len(self.items) == self.count:
            self._finish(UploadResult.ACCEPTED, f"{self.count} items downloaded")
            return [self.ack(), self.ack()]
        self._arm(now, fresh=True)
        return self._ask(now, again=False)

    def _take_count(self, msg, now) -> list:
        self.count = int(msg.count)
        self.opaque_id = opaque_id_of(msg)
        self.items, self._gap_asked = [], False
        self._window_start = self._passed = 0  # a new transfer: the vehicle starts at 0
        if self.count == 0:
            self._finish(UploadResult.ACCEPTED, "vehicle has no mission")
            return [self.ack(), self.ack()]
        self.state = DownloadState.ITEMS
        self._arm(now, fresh=True)
        return self._ask(now, again=True)

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if (self.state is DownloadState.ITEMS and self._consecutive >= self.s.download_restart_after
                and self.restarts < self.s.download_restarts
                and (not self._windowed()
                     or now - self._progress_at >= self.s.download_restart_s)):
            # Nothing answers the re-requests: the vehicle may have timed out its side of the
            # transfer (MAVSDK gives up after 5 x 0.5 s, or after 5 copies of one item, and
            # then ignores MISSION_REQUEST_INT).  Start over with MISSION_REQUEST_LIST.
            # Windowed, the copies are renewed and the re-requests come quickly: only a
            # silence of ``download_restart_s`` says so (MAVSDK, still busy with the
            # transfer, would ignore the REQUEST_LIST until its side timed out).
            self.restarts += 1
            self._retry(now)
            self._consecutive, self._progress_at = 0, now  # MAVSDK may stay busy 2.5 s
            self.state = DownloadState.LIST
            self._arm(now, fresh=False)
            return [self._request_list()]
        if not self._retry_allowed(now):
            return self._finish(UploadResult.TIMEOUT,
                                "no MISSION_COUNT" if self.state is DownloadState.LIST else
                                f"download stalled at item {len(self.items)}/{self.count}"
                                + (f" after {self.restarts} restarts" if self.restarts else ""))
        self._retry(now)
        self._arm(now, fresh=False)
        if self.state is DownloadState.LIST:
            return [self._request_list()]
        self._gap_asked = False
        return self._ask(now, again=True)
