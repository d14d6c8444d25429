"""The vehicle side of the MAVLink mission protocol, as a state machine without sockets.

:class:`MissionServer` is driven by :meth:`MissionServer.handle` (one received, already
addressed-to-us message plus its source) and :meth:`MissionServer.tick` (the vehicle clock, in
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

from dataclasses import dataclass, replace
from typing import Callable

from ._mav import MissionAckOpaque, MissionCountOpaque, mavlink2 as m
from .items import (DO_COMMANDS, FENCE, GLOBAL_FRAMES, MISSION, MISSION_TYPES, NAV_COMMANDS,  # noqa: F401
                    RALLY, SUPPORTED_COMMANDS, TERRAIN_FRAMES, Item, mission_crc32)
from .mission_upload import Uploads, mission_type_of
from .personality import Personality
from .storage import NON_INT_FRAME, _alt_cm, _f32, ardupilot_stored, fence_stored, rally_stored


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

    personality: wire behaviour (timers in seconds of the injected clock, see
    :class:`Personality`).  capacity: most items per mission type.
    send: called with each pymavlink message to send to the ground station.
    home: callable returning the home position (lat_degE7, lon_degE7, alt_amsl_m) for
        ArduPilot's item 0 on download.
    statustext: called with (severity, text) for STATUSTEXT messages.
    on_change: called with (mission_type) after the stored mission changed.
    on_current: called with (seq) after MISSION_SET_CURRENT / :meth:`set_current` succeeded.
    on_written: non-atomic (ArduPilot): called with (mission_type, seq) after each item is
        written to storage as it arrives, seq -1 after MISSION_COUNT truncated the mission.
    """

    def __init__(self, personality: Personality, capacity: int, send: Callable,
                 home: Callable[[], tuple[int, int, float]],
                 statustext: Callable[[int, str], None],
                 on_change: Callable[[int], None] | None = None,
                 on_current: Callable[[int], None] | None = None,
                 on_written: Callable[[int, int], None] | None = None):
        self.p = personality
        self.capacity = int(capacity)
        self.send = send
        self._home = home
        self.statustext = statustext
        self.on_change = on_change or (lambda mt: None)
        self._on_current = on_current or (lambda seq: None)
        self.on_written = on_written or (lambda mt, seq: None)
        self.store: dict[int, list[Item]] = {t: [] for t in MISSION_TYPES}
        self.current_seq = 0
        self.boot_s = 0.0
        #: seconds until which MISSION_COUNT gets NO_SPACE / no answer (ArduPilot boot)
        self.no_space_until = self.silent_until = float("-inf")
        self.home_valid = not personality.seq0_is_home  # ArduPilot: set once the GPS has home
        self.home_stored = False  # ArduPilot: home written as item 0 (count 1 when empty)
        #: ArduPilot vehicle type whose storage rules apply (None: stored as received)
        self.normalise_for = personality.vehicle if personality.is_ardupilot else None
        self.uploads = Uploads(self)
        self.stats = TransferStats()

    # --- state ---------------------------------------------------------------------------
    @property
    def uploading(self) -> bool:
        """True while an upload is in progress."""
        return self.uploads.active is not None

    def reboot(self, now_s: float) -> None:
        """Lose all transfer state (storage survives, as on a real vehicle); boot at now_s."""
        self.uploads.reset()
        self.boot_s = now_s

    def open_boot_window(self, now_s: float, no_space_s: float, silent_s: float) -> None:
        """From ``now_s``: NO_SPACE to MISSION_COUNT for ``no_space_s``, then no answer for
        ``silent_s`` (ArduPilot just after boot)."""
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
            elif self.normalise_for and mission_type == FENCE:
                it = fence_stored(it)
            elif self.normalise_for and mission_type == RALLY:
                it = rally_stored(it)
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

    def ack(self, src, result: int, mission_type: int, opaque_id: int = 0) -> None:
        """MISSION_ACK ``result`` to ``src`` (sysid, compid), with the opaque_id extension."""
        self.send(MissionAckOpaque(src[0], src[1], result, mission_type, opaque_id))

    # --- receiving -----------------------------------------------------------------------
    def handle(self, msg, src: tuple[int, int], now_s: float) -> bool:
        """Process one message addressed to this vehicle; True if it was a mission message."""
        mid = msg.get_msgId()
        if mid == m.MAVLINK_MSG_ID_MISSION_COUNT:
            self.uploads.on_count(msg, src, now_s)
        elif mid in (m.MAVLINK_MSG_ID_MISSION_ITEM_INT, m.MAVLINK_MSG_ID_MISSION_ITEM):
            self.uploads.on_item(msg, src, now_s)
        elif mid == m.MAVLINK_MSG_ID_MISSION_REQUEST_LIST:
            self._on_request_list(msg, src)
        elif mid in (m.MAVLINK_MSG_ID_MISSION_REQUEST_INT, m.MAVLINK_MSG_ID_MISSION_REQUEST):
            self._on_request(msg, src)
        elif mid == m.MAVLINK_MSG_ID_MISSION_CLEAR_ALL:
            self._on_clear(msg, src)
        elif mid == m.MAVLINK_MSG_ID_MISSION_WRITE_PARTIAL_LIST:
            if not self.p.is_ardupilot:
                return False  # PX4 does not implement it
            self.uploads.on_partial(msg, src, now_s)
        elif mid == m.MAVLINK_MSG_ID_MISSION_SET_CURRENT:
            self.set_current(int(msg.seq))
        elif mid == m.MAVLINK_MSG_ID_MISSION_ACK:
            self.uploads.on_cancel(msg, src)
        else:
            return False
        return True

    def _on_request_list(self, msg, src) -> None:
        mt = mission_type_of(msg)
        if mt not in MISSION_TYPES:
            self.ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        self.stats.downloads += 1
        self.send(MissionCountOpaque(src[0], src[1], self.reported_count(mt), mt,
                                     self.opaque_id(mt)))

    def _on_request(self, msg, src) -> None:
        mt = mission_type_of(msg)
        if mt not in MISSION_TYPES:
            self.ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        seq = int(msg.seq)
        if not 0 <= seq < self.reported_count(mt):
            self.ack(src, m.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        it = self.reported_item(mt, seq)
        legacy = msg.get_msgId() == m.MAVLINK_MSG_ID_MISSION_REQUEST
        if legacy and self.p.is_ardupilot:
            self.statustext(m.MAV_SEVERITY_WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!")
        if legacy:
            if it.frame in GLOBAL_FRAMES | TERRAIN_FRAMES:
                x, y = it.x * 1e-7, it.y * 1e-7
            else:
                x, y = float(it.x), float(it.y)
            out = m.MAVLink_mission_item_message(
                src[0], src[1], seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                it.param2, it.param3, it.param4, x, y, it.z, mt)
        else:
            out = m.MAVLink_mission_item_int_message(
                src[0], src[1], seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                it.param2, it.param3, it.param4, it.x, it.y, it.z, mt)
        self.send(out)

    def clear(self, mt: int) -> None:
        """Empty mission type ``mt`` (MAV_MISSION_TYPE_ALL: every type)."""
        types = MISSION_TYPES if mt == m.MAV_MISSION_TYPE_ALL else (mt,)
        for t in types:
            self.store[t] = []
            self.on_change(t)
        if MISSION in types:
            self.current_seq = 0
            self.home_stored = False

    def _on_clear(self, msg, src) -> None:
        mt = mission_type_of(msg)
        if mt not in MISSION_TYPES and mt != m.MAV_MISSION_TYPE_ALL:
            self.ack(src, m.MAV_MISSION_UNSUPPORTED, mt)
            return
        if self.uploads.other_uploader(src):
            self.ack(src, m.MAV_MISSION_DENIED, mt)
            return
        self.uploads.active = None
        self.clear(mt)
        self.ack(src, m.MAV_MISSION_ACCEPTED, mt, 0 if mt == m.MAV_MISSION_TYPE_ALL
                 else self.opaque_id(mt))

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current mission item; False (and a STATUSTEXT) if out of range."""
        n = len(self.store[MISSION])
        if not 0 <= seq < max(n, 1) or n == 0:
            self.statustext(m.MAV_SEVERITY_WARNING, f"Mission seq {seq} out of range")
            return False
        self.current_seq = seq
        self._on_current(seq)
        return True

    # --- time ----------------------------------------------------------------------------
    def tick(self, now_s: float) -> None:
        """Re-request or cancel a stalled upload (``now_s``: seconds, injected clock)."""
        self.uploads.tick(now_s)
