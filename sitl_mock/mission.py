"""The vehicle side of the MAVLink mission protocol, as a state machine without sockets.

:class:`MissionServer` is driven by :meth:`MissionServer.handle` (one received, already
addressed-to-us message plus its source) and :meth:`MissionServer.tick` (the wall clock, in
seconds, from an injected clock).  It answers through an injected ``send(msg)`` with pymavlink
message objects, so it is tested with a fake clock and a list as the link.

Protocol (MAVLink mission microservice, vehicle side):

* upload: MISSION_COUNT -> we request each seq in order (MISSION_REQUEST_INT, or MISSION_REQUEST
  for ArduPilot) -> MISSION_ITEM_INT / MISSION_ITEM with the expected seq is checked and kept;
  any other seq is dropped (ArduPilot also answers MISSION_ACK INVALID_SEQUENCE, not terminal)
  and the expected one requested again; silence for ``re_request_s`` re-requests, silence for
  ``stall_s`` cancels (MISSION_ACK OPERATION_CANCELLED); after the last item MISSION_ACK
  ACCEPTED.  A re-sent item after the end gets the final ACK again on PX4, MISSION_ACK
  MAV_MISSION_ERROR on ArduPilot (no transfer open any more, as the real one answers).
* ArduPilot stores items in its own form (:func:`ardupilot_stored`), reports home as item 0 and
  0 items after MISSION_CLEAR_ALL; for ``boot_no_space_s`` after the first client it answers
  MISSION_COUNT with NO_SPACE ("Only 0 items are supported"), then briefly not at all.
* errors end the transfer with an error ACK: NO_SPACE (count above capacity, or ArduPilot's boot
  window), DENIED (another ground station is uploading), UNSUPPORTED_FRAME, UNSUPPORTED
  (command), INVALID (item of another mission_type).  An atomic vehicle (PX4) keeps its previous
  mission; a non-atomic one (ArduPilot) has written the items as they came.
* download: MISSION_REQUEST_LIST -> MISSION_COUNT; each MISSION_REQUEST_INT -> MISSION_ITEM_INT
  (MISSION_REQUEST -> MISSION_ITEM with float degrees).
* clear: MISSION_CLEAR_ALL -> MISSION_ACK; a MISSION_COUNT of 0 also clears.
* set current: MISSION_SET_CURRENT -> MISSION_CURRENT.
* partial write (ArduPilot only): MISSION_WRITE_PARTIAL_LIST start..end (end at most the count)
  -> those items requested and replaced in place, nothing truncated; out of range
  MAV_MISSION_ERROR.  ArduPilot's MISSION_COUNT truncates the stored mission at once and
  ``on_written`` reports each item stored, for a vehicle flying it (sitl_mock.ardupilot_vehicle).
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import asdict, dataclass, replace
from typing import Callable

from ._mav import MissionAckOpaque, MissionCountOpaque, mavlink2 as m
from .personality import Personality
from .storage import NON_INT_FRAME, _alt_cm, _f32, ardupilot_stored

MISSION, FENCE, RALLY = 0, 1, 2
MISSION_TYPES = (MISSION, FENCE, RALLY)

GLOBAL_FRAMES = {m.MAV_FRAME_GLOBAL, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_INT,
                 m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
TERRAIN_FRAMES = {m.MAV_FRAME_GLOBAL_TERRAIN_ALT, m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}

NAV_COMMANDS = {m.MAV_CMD_NAV_WAYPOINT, m.MAV_CMD_NAV_LOITER_UNLIM, m.MAV_CMD_NAV_LOITER_TURNS,
                m.MAV_CMD_NAV_LOITER_TIME, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, m.MAV_CMD_NAV_LAND,
                m.MAV_CMD_NAV_TAKEOFF, m.MAV_CMD_NAV_LOITER_TO_ALT}
DO_COMMANDS = {m.MAV_CMD_DO_CHANGE_SPEED, m.MAV_CMD_DO_JUMP, m.MAV_CMD_DO_SET_HOME}
#: Commands each mission type accepts.
SUPPORTED_COMMANDS = {
    MISSION: NAV_COMMANDS | DO_COMMANDS,
    FENCE: {m.MAV_CMD_NAV_FENCE_RETURN_POINT, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION},
    RALLY: {m.MAV_CMD_NAV_RALLY_POINT},
}


@dataclass(frozen=True)
class Item:
    """One stored mission item: exactly the fields of MISSION_ITEM_INT.

    x, y: latitude and longitude in degE7 (int) for global frames, else the raw local value;
    z: altitude in metres in ``frame``; param1..4 as the command defines them.
    """

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MISSION

    def as_dict(self) -> dict:
        """The fields as a dict (the same keys as MISSION_ITEM_INT)."""
        return asdict(self)

    _crc_struct = struct.Struct("<HBHBBffffiifB")

    def crc_bytes(self) -> bytes:
        """A canonical packing of all fields, the input of the PX4-style CRC32 opaque_id."""
        return self._crc_struct.pack(self.seq, self.frame, self.command, self.current,
                                     self.autocontinue, self.param1, self.param2, self.param3,
                                     self.param4, self.x, self.y, self.z, self.mission_type)

    @classmethod
    def from_message(cls, msg, mission_type: int) -> "Item":
        """From a received MISSION_ITEM_INT (degE7) or MISSION_ITEM (float degrees)."""
        x, y = msg.x, msg.y
        if msg.get_msgId() == m.MAVLINK_MSG_ID_MISSION_ITEM:
            if msg.frame in GLOBAL_FRAMES | TERRAIN_FRAMES:
                x, y = round(x * 1e7), round(y * 1e7)
            else:
                x, y = round(x), round(y)
        return cls(int(msg.seq), int(msg.frame), int(msg.command), int(msg.current),
                   int(msg.autocontinue), float(msg.param1), float(msg.param2),
                   float(msg.param3), float(msg.param4), int(x), int(y), float(msg.z),
                   int(getattr(msg, "mission_type", mission_type)))


def mission_crc32(items) -> int:
    """CRC32 over the canonical packing of ``items`` (never 0, which means "no id")."""
    crc = 0
    for it in items:
        crc = zlib.crc32(it.crc_bytes(), crc)
    return crc or 1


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


@dataclass
class TransferStats:
    """Counters for tests and the CLI: uploads begun / accepted / failed, requests sent
    (re-requests included), out-of-sequence items dropped, downloads served."""

    uploads_started: int = 0
    uploads_accepted: int = 0
    uploads_failed: int = 0
    requests_sent: int = 0
    re_requests: int = 0
    out_of_sequence: int = 0
    downloads: int = 0


class MissionServer:
    """Mission storage and transfer state of one vehicle.

    personality: wire behaviour (timers in wall seconds, see :class:`Personality`).
    capacity: most items per mission type.
    send: called with each pymavlink message to send to the ground station.
    home: callable returning the home position (lat_degE7, lon_degE7, alt_amsl_m) for
        ArduPilot's item 0 on download.
    statustext: called with (severity, text) for STATUSTEXT messages.
    on_change: called with (mission_type) after the stored mission changed.
    on_current: called with (seq) after MISSION_SET_CURRENT / :meth:`set_current` succeeded.
    """

    def __init__(self, personality: Personality, capacity: int, send: Callable,
                 home: Callable[[], tuple[int, int, float]],
                 statustext: Callable[[int, str], None],
                 on_change: Callable[[int], None] | None = None,
                 on_current: Callable[[int], None] | None = None,
                 on_written: Callable[[int, int], None] | None = None):
        self.p = personality
        self.capacity = int(capacity)
        self._send = send
        self._home = home
        self._statustext = statustext
        self._on_change = on_change or (lambda mt: None)
        self._on_current = on_current or (lambda seq: None)
        #: non-atomic (ArduPilot): (mission_type, seq) after each item is written to storage
        #: as it arrives, seq -1 after MISSION_COUNT truncated the stored mission
        self._on_written = on_written or (lambda mt, seq: None)
        self.store: dict[int, list[Item]] = {t: [] for t in MISSION_TYPES}
        self.current_seq = 0
        self.boot_s = 0.0
        #: wall seconds until which MISSION_COUNT gets NO_SPACE / no answer (ArduPilot boot)
        self.no_space_until = self.silent_until = float("-inf")
        self.home_valid = not personality.seq0_is_home  # ArduPilot: set once the GPS has home
        self.home_stored = False  # ArduPilot: home written as item 0 (count 1 when empty)
        #: ArduPilot vehicle type whose storage rules apply (None: stored as received)
        self.normalise_for = personality.vehicle if personality.is_ardupilot else None
        self._upload: _Upload | None = None
        self._done: _Done | None = None
        self.stats = TransferStats()

    # --- state ---------------------------------------------------------------------------
    @property
    def uploading(self) -> bool:
        """True while an upload is in progress."""
        return self._upload is not None

    def reboot(self, now_s: float) -> None:
        """Lose all transfer state (storage survives, as on a real vehicle); boot at now_s."""
        self._upload = None
        self._done = None
        self.boot_s = now_s

    def open_boot_window(self, now_s: float, no_space_s: float, silent_s: float) -> None:
        """From ``now_s`` (wall s): NO_SPACE to MISSION_COUNT for ``no_space_s``, then no
        answer for ``silent_s`` (ArduPilot just after boot)."""
        self.no_space_until = now_s + no_space_s
        self.silent_until = self.no_space_until + silent_s

    def opaque_id(self, mission_type: int) -> int:
        """The opaque_id reported for the stored mission (CRC32 on PX4, 0 on ArduPilot)."""
        if not self.p.crc_opaque_id:
            return 0
        return mission_crc32(self.store[mission_type])

    def reported(self, mission_type: int = MISSION) -> list[Item]:
        """The items as a download reports them (ArduPilot: item 0 = home, frames without
        the _INT suffix; an empty ArduPilot mission still reports home); ``current`` is 1 on
        the current item only."""
        return [self.reported_item(mission_type, i) for i in range(self.reported_count(mission_type))]

    def reported_count(self, mission_type: int = MISSION) -> int:
        """How many items a download reports.  ArduPilot: item 0 is home, so a mission of n
        uploaded items reports n; an empty mission reports 1 (home) once home has been written,
        0 after MISSION_CLEAR_ALL and at boot before home is set (as the real one)."""
        n = len(self.store[mission_type])
        if mission_type == MISSION and self.p.seq0_is_home and n == 0:
            return 1 if self.home_stored else 0
        return n

    def reported_item(self, mission_type: int, seq: int) -> Item:
        """Item ``seq`` as a download reports it (see :meth:`reported`); one item is built per
        request, so a download costs O(n), not O(n^2).  ArduPilot: item 0 is the vehicle's own
        home (zeros before home is set), frame 0, current 0."""
        if mission_type == MISSION and self.p.seq0_is_home and seq == 0:
            lat, lon, alt = self._home() if self.home_valid else (0, 0, 0.0)
            it = Item(0, m.MAV_FRAME_GLOBAL, m.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 0.0, 0.0, 0.0,
                      int(lat), int(lon), _f32(_alt_cm(float(alt))), MISSION)
        else:
            it = self.store[mission_type][seq]
            if self.normalise_for and mission_type == MISSION:
                it = ardupilot_stored(it, self.normalise_for)
        if self.p.report_non_int_frames:
            it = replace(it, frame=NON_INT_FRAME.get(it.frame, it.frame))
        cur = self.current_seq if mission_type == MISSION else -1
        if self.p.seq0_is_home and cur == 0:
            cur = -1
        # ArduPilot flags an item whose command id equals the current nav index (its
        # get_item compares cmd.id with the index, measured: all 0 flying item 2 on SITL)
        key = it.command if self.p.seq0_is_home else it.seq
        return replace(it, current=int(key == cur))

    def flown(self) -> list[Item]:
        """The stored mission as the vehicle flies it (ArduPilot: in its stored form)."""
        st = self.store[MISSION]
        if not self.normalise_for:
            return st
        return [ardupilot_stored(it, self.normalise_for) for it in st]

    def write_home(self) -> None:
        """Home was set (GPS fix, arming, DO_SET_HOME): ArduPilot writes it as item 0."""
        self.home_valid = True
        self.home_stored = True

    # --- sending -------------------------------------------------------------------------
    def _ack(self, src, result: int, mission_type: int, opaque_id: int = 0) -> None:
        self._send(MissionAckOpaque(src[0], src[1], result, mission_type, opaque_id))

    def _request(self, up: _Upload, now_s: float) -> None:
        if self.p.request_msg_id == m.MAVLINK_MSG_ID_MISSION_REQUEST:
            msg = m.MAVLink_mission_request_message(up.src[0], up.src[1], up.expected,
                                                    up.mission_type)
        else:
            msg = m.MAVLink_mission_request_int_message(up.src[0], up.src[1], up.expected,
                                                        up.mission_type)
        up.last_request_s = now_s
        self.stats.requests_sent += 1
        self._send(msg)

    def _finish(self, up: _Upload, result: int, now_s: float) -> None:
        opaque = 0
        if result == m.MAV_MISSION_ACCEPTED:
            if self.p.atomic:
                self.store[up.mission_type] = list(up.items)
            opaque = self.opaque_id(up.mission_type)
            if up.mission_type == MISSION:
                self.current_seq = 0
            self.stats.uploads_accepted += 1
        else:
            self.stats.uploads_failed += 1
        if result == m.MAV_MISSION_ACCEPTED or not self.p.atomic:
            self._on_change(up.mission_type)
        self._ack(up.src, result, up.mission_type, opaque)
        self._upload = None
        self._done = _Done(up.src, up.mission_type, up.count, result, opaque,
                           now_s + max(self.p.stall_s, 1.0))

    # --- receiving -----------------------------------------------------------------------
    def handle(self, msg, src: tuple[int, int], now_s: float) -> bool:
        """Process one message addressed to this vehicle; True if it was a mission message."""
        mid = msg.get_msgId()
        if mid == m.MAVLINK_MSG_ID_MISSION_COUNT:
            self._on_count(msg, src, now_s)
        elif mid in (m.MAVLINK_MSG_ID_MISSION_ITEM_INT, m.MAVLINK_MSG_ID_MISSION_ITEM):
            self._on_item(msg, src, now_s)
        elif mid == m.MAVLINK_MSG_ID_MISSION_REQUEST_LIST:
            self._on_request_list(msg, src)
        elif mid in (m.MAVLINK_MSG_ID_MISSION_REQUEST_INT, m.MAVLINK_MSG_ID_MISSION_REQUEST):
            self._on_request(msg, src)
        elif mid == m.MAVLINK_MSG_ID_MISSION_CLEAR_ALL:
            self._on_clear(msg, src)
        elif mid == m.MAVLINK_MSG_ID_MISSION_WRITE_PARTIAL_LIST:
            if not self.p.is_ardupilot:
                return False  # PX4 does not implement it
            self._on_partial(msg, src, now_s)
        elif mid == m.MAVLINK_MSG_ID_MISSION_SET_CURRENT:
            self.set_current(int(msg.seq))
        elif mid == m.MAVLINK_MSG_ID_MISSION_ACK:
            up = self._upload
            if up is not None and up.src == src and msg.type == m.MAV_MISSION_OPERATION_CANCELLED:
                self._upload = None
                self.stats.uploads_failed += 1
        else:
            return False
        return True

    def _other_uploader(self, src) -> bool:
        return self._upload is not None and self._upload.src != src

    def _on_partial(self, msg, src, now_s: float) -> None:
        """ArduPilot's MISSION_WRITE_PARTIAL_LIST: items start..end (end at most the count, so
        one may be appended) are requested and replaced in place; nothing is truncated."""
        mt = int(getattr(msg, "mission_type", MISSION))
        n = len(self.store[mt]) if mt in MISSION_TYPES else 0
        start, end = int(msg.start_index), int(msg.end_index)
        if mt not in MISSION_TYPES or self._other_uploader(src):
            self._ack(src, m.MAV_MISSION_DENIED, mt)
            return
        if not 0 <= start <= end <= n:
            self._statustext(m.MAV_SEVERITY_WARNING, "Flight plan update rejected")
            self._ack(src, m.MAV_MISSION_ERROR, mt)
            return
        self._done = None
        self._upload = _Upload(src, mt, end + 1, start, [], now_s, now_s)
        self.stats.uploads_started += 1
        self._request(self._upload, now_s)

    def _on_count(self, msg, src, now_s: float) -> None:
        mt = int(getattr(msg, "mission_type", MISSION))
        count = int(msg.count)
        if mt not in MISSION_TYPES:
            self._ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        if self._other_uploader(src):
            self._ack(src, m.MAV_MISSION_DENIED, mt)
            return
        self._upload = None  # the same ground station starting again restarts the upload
        self._done = None
        if self.no_space_until <= now_s < self.silent_until:
            return  # ArduPilot just after its boot window: briefly no answer at all
        cap = 0 if now_s < self.no_space_until else self.capacity
        if count > cap:
            if self.p.name == "ardupilot":
                self._statustext(m.MAV_SEVERITY_WARNING, f"Only {cap} items are supported")
            self._ack(src, m.MAV_MISSION_NO_SPACE, mt)
            return
        if count == 0:
            self._clear(mt)
            self._ack(src, m.MAV_MISSION_ACCEPTED, mt, self.opaque_id(mt))
            return
        up = _Upload(src, mt, count, 0, [], now_s, now_s)
        if not self.p.atomic:  # ArduPilot truncates the stored mission at once
            truncated = len(self.store[mt]) > count
            del self.store[mt][count:]
            if truncated:
                self._on_written(mt, -1)
        self._upload = up
        self.stats.uploads_started += 1
        self._request(up, now_s)

    def _check_item(self, item: Item, mt: int) -> int:
        if item.mission_type != mt:
            return m.MAV_MISSION_INVALID
        allowed = set(GLOBAL_FRAMES)
        if mt == MISSION:
            allowed.add(m.MAV_FRAME_MISSION)
        if self.p.terrain_frames and mt == MISSION:
            allowed |= TERRAIN_FRAMES
        if item.frame not in allowed:
            return m.MAV_MISSION_UNSUPPORTED_FRAME
        if item.command not in SUPPORTED_COMMANDS[mt]:
            return m.MAV_MISSION_UNSUPPORTED
        if mt == MISSION and item.command in NAV_COMMANDS and item.frame == m.MAV_FRAME_MISSION \
                and item.command != m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return m.MAV_MISSION_UNSUPPORTED_FRAME
        return m.MAV_MISSION_ACCEPTED

    def _on_item(self, msg, src, now_s: float) -> None:
        up = self._upload
        mt = int(getattr(msg, "mission_type", MISSION))
        if up is None:
            d = self._done
            if d is not None and d.src == src and d.mission_type == mt and now_s <= d.until_s:
                if self.p.seq0_is_home:  # ArduPilot: no transfer open, so an error
                    self._ack(src, m.MAV_MISSION_ERROR, mt)
                else:
                    self._ack(src, d.result, mt, d.opaque_id)  # our final ACK was lost
            return
        if up.src != src:
            return
        seq = int(msg.seq)
        if seq != up.expected:
            self.stats.out_of_sequence += 1
            if self.p.nak_invalid_sequence:
                self._ack(src, m.MAV_MISSION_INVALID_SEQUENCE, up.mission_type)
            self._request(up, now_s)
            return
        item = Item.from_message(msg, up.mission_type)
        result = self._check_item(item, up.mission_type)
        if result != m.MAV_MISSION_ACCEPTED:
            self._finish(up, result, now_s)
            return
        if self.p.atomic:
            up.items.append(item)
        else:
            st = self.store[up.mission_type]
            if seq < len(st):
                st[seq] = item
            else:
                st.append(item)
            self._on_written(up.mission_type, seq)
        up.expected += 1
        up.last_progress_s = now_s
        if up.expected == up.count:
            self._finish(up, m.MAV_MISSION_ACCEPTED, now_s)
        else:
            self._request(up, now_s)

    def _on_request_list(self, msg, src) -> None:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in MISSION_TYPES:
            self._ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        self.stats.downloads += 1
        self._send(MissionCountOpaque(src[0], src[1], self.reported_count(mt), mt,
                                      self.opaque_id(mt)))

    def _on_request(self, msg, src) -> None:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in MISSION_TYPES:
            self._ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        seq = int(msg.seq)
        if not 0 <= seq < self.reported_count(mt):
            self._ack(src, m.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        it = self.reported_item(mt, seq)
        cur = it.current
        if msg.get_msgId() == m.MAVLINK_MSG_ID_MISSION_REQUEST and self.p.is_ardupilot:
            self._statustext(m.MAV_SEVERITY_WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!")
        if msg.get_msgId() == m.MAVLINK_MSG_ID_MISSION_REQUEST:
            if it.frame in GLOBAL_FRAMES | TERRAIN_FRAMES:
                x, y = it.x * 1e-7, it.y * 1e-7
            else:
                x, y = float(it.x), float(it.y)
            out = m.MAVLink_mission_item_message(
                src[0], src[1], seq, it.frame, it.command, cur, it.autocontinue, it.param1,
                it.param2, it.param3, it.param4, x, y, it.z, mt)
        else:
            out = m.MAVLink_mission_item_int_message(
                src[0], src[1], seq, it.frame, it.command, cur, it.autocontinue, it.param1,
                it.param2, it.param3, it.param4, it.x, it.y, it.z, mt)
        self._send(out)

    def _clear(self, mt: int) -> None:
        types = MISSION_TYPES if mt == m.MAV_MISSION_TYPE_ALL else (mt,)
        for t in types:
            self.store[t] = []
            self._on_change(t)
        if MISSION in types:
            self.current_seq = 0
            self.home_stored = False

    def _on_clear(self, msg, src) -> None:
        mt = int(getattr(msg, "mission_type", MISSION))
        if mt not in MISSION_TYPES and mt != m.MAV_MISSION_TYPE_ALL:
            self._ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        if self._other_uploader(src):
            self._ack(src, m.MAV_MISSION_DENIED, mt)
            return
        self._upload = None
        self._clear(mt)
        self._ack(src, m.MAV_MISSION_ACCEPTED, mt, 0 if mt == m.MAV_MISSION_TYPE_ALL
                  else self.opaque_id(mt))

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current mission item; False (and a STATUSTEXT) if out of range."""
        n = len(self.store[MISSION])
        if not 0 <= seq < max(n, 1) or n == 0:
            self._statustext(m.MAV_SEVERITY_WARNING, f"Mission seq {seq} out of range")
            return False
        self.current_seq = seq
        self._on_current(seq)
        return True

    # --- time ----------------------------------------------------------------------------
    def tick(self, now_s: float) -> None:
        """Re-request or cancel a stalled upload (``now_s``: wall seconds, injected clock)."""
        up = self._upload
        if up is None:
            return
        if now_s - up.last_progress_s >= self.p.stall_s:
            self._statustext(m.MAV_SEVERITY_WARNING, "Mission upload timeout")
            self._finish(up, m.MAV_MISSION_OPERATION_CANCELLED, now_s)
        elif now_s - up.last_request_s >= self.p.re_request_s:
            self.stats.re_requests += 1
            self._request(up, now_s)
