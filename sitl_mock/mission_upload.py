"""The upload half of a vehicle's mission protocol: MISSION_COUNT (or ArduPilot's
MISSION_WRITE_PARTIAL_LIST) in, a request per seq out, each item checked and stored, the final
MISSION_ACK; re-requests on silence and the cancel after a stall, on the injected clock.

Rules (see :mod:`sitl_mock.mission` for the whole protocol): items are taken in order, any other
seq is dropped (ArduPilot also answers MISSION_ACK INVALID_SEQUENCE, not terminal) and the
expected one requested again; silence for ``re_request_s`` re-requests, for ``stall_s`` cancels
(OPERATION_CANCELLED).  A second ground station is DENIED while one uploads; NO_SPACE above the
capacity or in ArduPilot's boot window.  An atomic vehicle (PX4) stores the mission once complete;
ArduPilot truncates the stored mission at MISSION_COUNT and writes each item as it arrives
(``on_written`` reports it, for a vehicle flying the mission).  A re-sent last item after the end
gets the final ACK again (PX4) or MAV_MISSION_ERROR (ArduPilot: no transfer open any more).
"""
from __future__ import annotations

from dataclasses import dataclass

from ._mav import mavlink2 as m
from .items import FENCE, MISSION, MISSION_TYPES, RALLY, Item, check_item
from .storage import ardupilot_verdict, fence_problem, fence_verdict, rally_verdict


@dataclass
class _Upload:
    src: tuple[int, int]
    mission_type: int
    count: int
    expected: int = 0
    items: list | None = None
    last_progress_s: float = 0.0
    last_request_s: float = 0.0


@dataclass
class _Done:
    src: tuple[int, int]
    mission_type: int
    count: int
    result: int
    opaque_id: int
    until_s: float


def mission_type_of(msg) -> int:
    """The mission_type of a received message (MISSION when it has no such field)."""
    return int(getattr(msg, "mission_type", MISSION))


class Uploads:
    """The upload in progress (at most one) and the last one finished, of the
    :class:`~sitl_mock.mission.MissionServer` ``server`` (whose storage, counters, timers and
    callbacks it uses)."""

    def __init__(self, server):
        self.server = server
        self.active: _Upload | None = None
        self.done: _Done | None = None

    def reset(self) -> None:
        """Forget every transfer (a reboot)."""
        self.active = None
        self.done = None

    def other_uploader(self, src) -> bool:
        """True while another ground station (sysid, compid) is uploading."""
        return self.active is not None and self.active.src != src

    # --- starting ------------------------------------------------------------------------
    def on_count(self, msg, src, now_s: float) -> None:
        """MISSION_COUNT: start (or restart) an upload, clear on a count of 0."""
        sv = self.server
        mt, count = mission_type_of(msg), int(msg.count)
        if mt not in MISSION_TYPES:
            sv.ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        if self.other_uploader(src):
            sv.ack(src, m.MAV_MISSION_DENIED, mt)
            return
        self.reset()  # the same ground station starting again restarts the upload
        if sv.no_space_until <= now_s < sv.silent_until:
            return  # ArduPilot just after its boot window: briefly no answer at all
        cap = 0 if now_s < sv.no_space_until else sv.capacity
        if count > cap:
            if sv.p.is_ardupilot:
                sv.statustext(m.MAV_SEVERITY_WARNING, f"Only {cap} items are supported")
            sv.ack(src, m.MAV_MISSION_NO_SPACE, mt)
            return
        if count == 0:
            sv.clear(mt)
            sv.ack(src, m.MAV_MISSION_ACCEPTED, mt, sv.opaque_id(mt))
            return
        if not sv.p.atomic:  # ArduPilot truncates the stored mission at once
            truncated = len(sv.store[mt]) > count
            del sv.store[mt][count:]
            if truncated:
                sv.on_written(mt, -1)
        self._begin(_Upload(src, mt, count, 0, [], now_s, now_s), now_s)

    def on_partial(self, msg, src, now_s: float) -> None:
        """ArduPilot's MISSION_WRITE_PARTIAL_LIST: items start..end (end at most the count, so
        one may be appended) are requested and replaced in place; nothing is truncated."""
        sv = self.server
        mt = mission_type_of(msg)
        n = len(sv.store[mt]) if mt in MISSION_TYPES else 0
        start, end = int(msg.start_index), int(msg.end_index)
        if mt not in MISSION_TYPES or self.other_uploader(src):
            sv.ack(src, m.MAV_MISSION_DENIED, mt)
            return
        if not 0 <= start <= end <= n:
            sv.statustext(m.MAV_SEVERITY_WARNING, "Flight plan update rejected")
            sv.ack(src, m.MAV_MISSION_ERROR, mt)
            return
        self.done = None
        self._begin(_Upload(src, mt, end + 1, start, [], now_s, now_s), now_s)

    def _begin(self, up: _Upload, now_s: float) -> None:
        self.active = up
        self.server.stats.uploads_started += 1
        self._request(up, now_s)

    # --- items -----------------------------------------------------------------------------
    def on_item(self, msg, src, now_s: float) -> None:
        """MISSION_ITEM_INT / MISSION_ITEM: the expected seq is checked and stored."""
        sv, up = self.server, self.active
        if up is None:
            self._after_end(mission_type_of(msg), src, now_s)
            return
        if up.src != src:
            return
        seq = int(msg.seq)
        if seq != up.expected:
            sv.stats.out_of_sequence += 1
            if sv.p.nak_invalid_sequence:
                sv.ack(src, m.MAV_MISSION_INVALID_SEQUENCE, up.mission_type)
            self._request(up, now_s)
            return
        item = Item.from_message(msg, up.mission_type)
        if sv.normalise_for and up.mission_type == MISSION:  # ArduPilot's own verdict
            result = ardupilot_verdict(item, sv.normalise_for, up.count)
        elif sv.normalise_for and up.mission_type == FENCE:
            result = fence_verdict(item)
        elif sv.normalise_for and up.mission_type == RALLY:
            result = rally_verdict(item)
        else:
            result = check_item(item, up.mission_type, sv.p.terrain_frames)
        if result != m.MAV_MISSION_ACCEPTED:
            self._finish(up, result, now_s)
            return
        self._store(up, item, seq)
        up.expected += 1
        up.last_progress_s = now_s
        if up.expected == up.count:
            self._finish(up, m.MAV_MISSION_ACCEPTED, now_s)
        else:
            self._request(up, now_s)

    def _after_end(self, mt: int, src, now_s: float) -> None:
        """An item with no upload open: our final ACK was probably lost."""
        d, sv = self.done, self.server
        if d is not None and d.src == src and d.mission_type == mt and now_s <= d.until_s:
            if sv.p.seq0_is_home:  # ArduPilot: no transfer open, so an error
                sv.ack(src, m.MAV_MISSION_ERROR, mt)
            else:
                sv.ack(src, d.result, mt, d.opaque_id)

    def _atomic(self, up: _Upload) -> bool:
        """Items kept aside until the upload completes: PX4, and ArduPilot's fence (written
        whole by AC_PolyFence_loader::write_fence once valid)."""
        sv = self.server
        return sv.p.atomic or bool(sv.normalise_for and up.mission_type == FENCE)

    def _store(self, up: _Upload, item: Item, seq: int) -> None:
        sv = self.server
        if self._atomic(up):
            up.items.append(item)
            return
        st = sv.store[up.mission_type]
        if seq < len(st):
            st[seq] = item
        else:
            st.append(item)
        sv.on_written(up.mission_type, seq)

    def on_cancel(self, msg, src) -> None:
        """MISSION_ACK OPERATION_CANCELLED from the uploading ground station ends its upload."""
        up = self.active
        if up is not None and up.src == src and msg.type == m.MAV_MISSION_OPERATION_CANCELLED:
            self.active = None
            self.server.stats.uploads_failed += 1

    # --- requests, the end, time -----------------------------------------------------------
    def _request(self, up: _Upload, now_s: float) -> None:
        sv = self.server
        if sv.p.request_msg_id == m.MAVLINK_MSG_ID_MISSION_REQUEST:
            msg = m.MAVLink_mission_request_message(up.src[0], up.src[1], up.expected,
                                                    up.mission_type)
        else:
            msg = m.MAVLink_mission_request_int_message(up.src[0], up.src[1], up.expected,
                                                        up.mission_type)
        up.last_request_s = now_s
        sv.stats.requests_sent += 1
        sv.send(msg)

    def _finish(self, up: _Upload, result: int, now_s: float) -> None:
        sv = self.server
        opaque = 0
        problem = (fence_problem(up.items) if result == m.MAV_MISSION_ACCEPTED and sv.normalise_for
                   and up.mission_type == FENCE else None)
        if problem:  # ArduPilot checks the whole fence at the end: MAV_MISSION_ERROR, old one kept
            sv.statustext(m.MAV_SEVERITY_WARNING, problem[:50])
            result = m.MAV_MISSION_ERROR
        if result == m.MAV_MISSION_ACCEPTED:
            if self._atomic(up):
                sv.store[up.mission_type] = list(up.items)
            opaque = sv.opaque_id(up.mission_type)
            if up.mission_type == MISSION:
                sv.current_seq = 0
            sv.stats.uploads_accepted += 1
        else:
            sv.stats.uploads_failed += 1
        if result == m.MAV_MISSION_ACCEPTED or not self._atomic(up):
            sv.on_change(up.mission_type)
        sv.ack(up.src, result, up.mission_type, opaque)
        self.active = None
        self.done = _Done(up.src, up.mission_type, up.count, result, opaque,
                          now_s + max(sv.p.stall_s, 1.0))

    def tick(self, now_s: float) -> None:
        """Re-request or cancel a stalled upload (``now_s``: the injected clock, s)."""
        up, sv = self.active, self.server
        if up is None:
            return
        if now_s - up.last_progress_s >= sv.p.stall_s:
            sv.statustext(m.MAV_SEVERITY_WARNING, "Mission upload timeout")
            self._finish(up, m.MAV_MISSION_OPERATION_CANCELLED, now_s)
        elif now_s - up.last_request_s >= sv.p.re_request_s:
            sv.stats.re_requests += 1
            self._request(up, now_s)
