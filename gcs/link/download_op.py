"""Download the mission of one vehicle (REQUEST_LIST, COUNT, a request per item, final ACK).

Pure: fed messages and times (seconds of an injected clock), returns the messages to send.
"""
from __future__ import annotations

from ..mission.items import MissionItem
from .connection import mavlink2
from .results import UploadResult, result_from_ack
from .transfer import Transfer, mission_type_of, opaque_id_of

__all__ = ["DownloadOp", "item_from_message"]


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
    timeout.  An empty mission (count 0) is a success with no items.
    """

    name = "download"

    def __init__(self, sysid, settings, rtt=None, mission_type=0, late_naks=frozenset(),
                 lookahead: bool = False):
        super().__init__(sysid, settings, rtt, mission_type)
        self.late_naks = frozenset(late_naks) | {mavlink2.MAV_MISSION_INVALID_SEQUENCE}
        self.count: int | None = None
        self.items: list[MissionItem] = []
        self.opaque_id = 0
        self.state = "idle"
        self.restarts = 0
        self.lookahead = lookahead  # the vehicle answers a repeated request (not PX4)

    def _request_list(self):
        return mavlink2.MAVLink_mission_request_list_message(self.sysid, self.comp,
                                                             self.mission_type)

    def _request(self, seq):
        return mavlink2.MAVLink_mission_request_int_message(self.sysid, self.comp, seq,
                                                            self.mission_type)

    def _first_request(self, seq) -> list:
        """The request for the next item: twice on a lossy link (see UploadSettings)."""
        msg = self._request(seq)
        return [msg, msg] if self.lookahead and self.rtt.lossy else [msg]

    def ack(self):
        return mavlink2.MAVLink_mission_ack_message(self.sysid, self.comp,
                                                    mavlink2.MAV_MISSION_ACCEPTED,
                                                    self.mission_type)

    def start(self, now):
        self.state = "list"
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._request_list()]

    def on_message(self, msg, now):
        if self.done or self.state == "idle" or not self._mine(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            return self._on_count(msg, now)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self.state == "items":
            return self._on_item(msg, now)
        if kind == "MISSION_ACK" and int(msg.type) != mavlink2.MAV_MISSION_ACCEPTED \
                and self.state == "list" and self.restarts == 0 \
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
        if self.state == "list":
            # The vehicle re-sends MISSION_COUNT on its own timer when ours was lost: a bound.
            self._progress(now, upper_bound=True)
            return self._take_count(msg, now)
        if self.state != "items":
            return []
        if int(msg.count) != self.count:
            return self._take_count(msg, now)  # the mission changed: start over
        if not self.items:
            # Still re-sent: our first MISSION_REQUEST_INT was lost.  Ask again now
            # rather than at our timeout (the vehicle's own retries are limited).
            self._arm(now, fresh=False)
            return [self._request(0)]
        return []  # a late duplicate

    def _on_item(self, msg, now) -> list:
        if int(msg.seq) != len(self.items):
            return []  # out of sequence or duplicate: dropped, re-requested on timeout
        self._progress(now)
        self.items.append(item_from_message(msg))
        if len(self.items) == self.count:
            self._finish(UploadResult.ACCEPTED, f"{self.count} items downloaded")
            return [self.ack()]
        self._arm(now, fresh=True)
        return self._first_request(len(self.items))

    def _take_count(self, msg, now) -> list:
        self.count = int(msg.count)
        self.opaque_id = opaque_id_of(msg)
        self.items = []
        if self.count == 0:
            self._finish(UploadResult.ACCEPTED, "vehicle has no mission")
            return [self.ack()]
        self.state = "items"
        self._arm(now, fresh=True)
        return self._first_request(0)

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
