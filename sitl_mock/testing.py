"""A scripted ground side for tests of the mock (and of anything else that talks MAVLink).

:class:`GroundSide` is a raw UDP socket on 127.0.0.1 with a pymavlink encoder and parser.  Every
receive has a deadline; nothing sleeps for a fixed time.  Its :meth:`GroundSide.upload` and
:meth:`GroundSide.download` are deliberately small but loss-tolerant (they answer every request,
re-send the count / the last item on silence), enough to exercise the vehicle side; they are
not the project's uploader (``gcs``).
"""
from __future__ import annotations

import select
import socket
import time

from ._mav import MAVLINK_XML_VERSION, MAVLink, mavlink2 as m, signing_timestamp_now
from .items import FENCE, MISSION, RALLY, Item
from .signing import parse_key


#: The system ID a ground station takes by convention.
GCS_SYSID = 255
#: The autopilot's component (every mock vehicle is component 1).
AUTOPILOT = m.MAV_COMP_ID_AUTOPILOT1


class _Writer:
    def __init__(self, fn):
        self.fn = fn

    def write(self, buf):
        self.fn(bytes(buf))


class GroundSide:
    """A ground station at ``sysid``/``compid`` talking to 127.0.0.1:``port``.

    signing_key: sign every outgoing message (32 bytes / 64 hex digits).  ``sent`` keeps the
    raw datagrams sent (for replay tests), ``log`` every message received.
    """

    def __init__(self, port: int, sysid: int = GCS_SYSID, compid: int = m.MAV_COMP_ID_MISSIONPLANNER,
                 signing_key=None,
                 link_id: int = 0):
        self.addr = ("127.0.0.1", int(port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.mav = MAVLink(_Writer(self.send_raw), srcSystem=sysid, srcComponent=compid)
        key = parse_key(signing_key)
        if key:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            self.mav.signing.timestamp = signing_timestamp_now(time.time())
        self.parser = MAVLink(None)
        self.parser.robust_parsing = True
        self.sysid, self.compid = sysid, compid
        self.sent: list[bytes] = []
        self.log: list = []
        self._pending: list = []

    def close(self) -> None:
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- sending -------------------------------------------------------------------------
    def send_raw(self, data: bytes) -> None:
        """Send one datagram as it is."""
        self.sent.append(bytes(data))
        self.sock.sendto(data, self.addr)

    def send(self, msg) -> None:
        """Frame (and sign) a pymavlink message and send it."""
        self.mav.send(msg)

    def hello(self) -> None:
        """Send a GCS HEARTBEAT (so the mock learns our address)."""
        self.send(m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0,
                                              m.MAV_STATE_UNINIT, MAVLINK_XML_VERSION))

    # --- receiving -----------------------------------------------------------------------
    def _fill(self, timeout: float) -> None:
        r, _, _ = select.select([self.sock], [], [], max(0.0, timeout))
        if not r:
            return
        while True:
            try:
                data = self.sock.recv(65535, socket.MSG_DONTWAIT)
            except BlockingIOError:
                return
            for msg in self.parser.parse_buffer(data) or []:
                if msg.get_type() != "BAD_DATA":
                    self.log.append(msg)
                    self._pending.append(msg)

    def recv(self, types=None, timeout: float = 2.0, src: int | None = None, cond=None):
        """The next message of ``types`` (name or list) from system ``src`` satisfying
        ``cond`` within ``timeout`` seconds, else None.  Other messages are consumed."""
        if isinstance(types, str):
            types = [types]
        deadline = time.monotonic() + timeout
        while True:
            while self._pending:
                msg = self._pending.pop(0)
                if types is not None and msg.get_type() not in types:
                    continue
                if src is not None and msg.get_srcSystem() != src:
                    continue
                if cond is not None and not cond(msg):
                    continue
                return msg
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self._fill(min(left, 0.05))

    def seen(self, types, timeout: float = 2.0, src: int | None = None, cond=None):
        """Like :meth:`recv` but also searches everything already received (``log``), so a
        message consumed while waiting for something else is still found."""
        if isinstance(types, str):
            types = [types]
        deadline = time.monotonic() + timeout
        while True:
            for msg in self.log:
                if msg.get_type() in types and (src is None or msg.get_srcSystem() == src) \
                        and (cond is None or cond(msg)):
                    return msg
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self._fill(min(left, 0.05))

    def drain(self) -> None:
        """Forget everything received so far."""
        self._fill(0.0)
        self._pending.clear()

    def wait_heartbeat(self, sysid: int, timeout: float = 3.0):
        """Say hello until a HEARTBEAT of ``sysid`` arrives (or None after ``timeout`` s)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.hello()
            hb = self.recv("HEARTBEAT", timeout=min(0.3, max(0.0, deadline - time.monotonic())),
                           src=sysid)
            if hb is not None:
                return hb
        return None

    def command(self, target: int, command: int, *params: float, timeout: float = 2.0,
                retries: int = 3):
        """COMMAND_LONG to ``target`` (params 1..7, missing ones 0); the COMMAND_ACK or None."""
        p = list(params) + [0.0] * (7 - len(params))
        for attempt in range(retries):
            self.send(m.MAVLink_command_long_message(target, AUTOPILOT, command, attempt, *p))
            ack = self.recv("COMMAND_ACK", timeout=timeout / retries, src=target,
                            cond=lambda a: a.command == command)
            if ack is not None:
                return ack
        return None

    # --- mission transfers ---------------------------------------------------------------
    def upload(self, target: int, items, mission_type: int = MISSION, timeout: float = 10.0,
               resend_s: float = 0.3):
        """Upload ``items`` (objects with MISSION_ITEM_INT fields); returns
        (final MISSION_ACK or None, set of requested seqs, list of all ACKs seen)."""
        items = list(items)
        count_msg = m.MAVLink_mission_count_message(target, AUTOPILOT, len(items), mission_type)
        self.send(count_msg)
        requested: set[int] = set()
        acks = []
        deadline = time.monotonic() + timeout
        last_sent = None
        while time.monotonic() < deadline:
            msg = self.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                            timeout=resend_s, src=target,
                            cond=lambda x: x.target_system == self.sysid)
            if msg is None:
                if last_sent is None:
                    self.send(count_msg)
                else:
                    self.send(last_sent)
                continue
            if msg.get_type() == "MISSION_ACK":
                acks.append(msg)
                if msg.type == m.MAV_MISSION_INVALID_SEQUENCE:
                    continue
                return msg, requested, acks
            seq = msg.seq
            if not 0 <= seq < len(items):
                continue
            requested.add(seq)
            it = items[seq]
            last_sent = m.MAVLink_mission_item_int_message(
                target, AUTOPILOT, seq, it.frame, it.command, it.current, it.autocontinue, it.param1,
                it.param2, it.param3, it.param4, it.x, it.y, it.z, mission_type)
            self.send(last_sent)
        return None, requested, acks

    def download(self, target: int, mission_type: int = MISSION, timeout: float = 10.0,
                 resend_s: float = 0.3, use_int: bool = True):
        """Download a mission: (list of Item or None on timeout, the MISSION_COUNT message)."""
        deadline = time.monotonic() + timeout
        count = None
        while count is None and time.monotonic() < deadline:
            self.send(m.MAVLink_mission_request_list_message(target, AUTOPILOT, mission_type))
            count = self.recv("MISSION_COUNT", timeout=resend_s, src=target,
                              cond=lambda x: x.target_system == self.sysid)
        if count is None:
            return None, None
        items: list[Item] = []
        want = m.MAVLink_mission_request_int_message if use_int else m.MAVLink_mission_request_message
        rtype = "MISSION_ITEM_INT" if use_int else "MISSION_ITEM"
        while len(items) < count.count and time.monotonic() < deadline:
            seq = len(items)
            self.send(want(target, AUTOPILOT, seq, mission_type))
            it = self.recv(rtype, timeout=resend_s, src=target,
                           cond=lambda x: x.seq == seq and x.target_system == self.sysid)
            if it is not None:
                items.append(Item.from_message(it, mission_type))
        if len(items) < count.count:
            return None, count
        self.send(m.MAVLink_mission_ack_message(target, AUTOPILOT, m.MAV_MISSION_ACCEPTED, mission_type))
        return items, count


def wait_for(predicate, timeout: float, poll_s: float = 0.01):
    """Poll ``predicate()`` until true (returns its value) or ``timeout`` s pass (returns it once
    more, so a caller can assert on the last value)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = predicate()
        if v:
            return v
        time.sleep(poll_s)
    return predicate()


def waypoints(n: int, lat0: float = 47.397742, lon0: float = 8.545594, alt_m: float = 50.0,
              spacing_deg: float = 0.001, frame: int = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
              mission_type: int = MISSION) -> list[Item]:
    """``n`` NAV_WAYPOINT items heading north (test data; fence vertices of a 4-vertex polygon,
    rally points for those mission types)."""
    cmd = {MISSION: m.MAV_CMD_NAV_WAYPOINT, FENCE: m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
           RALLY: m.MAV_CMD_NAV_RALLY_POINT}[mission_type]
    return [Item(i, frame, cmd, 0, 1, 4.0 if mission_type == FENCE else 0.0, 0.0, 0.0, 0.0,
                 round((lat0 + spacing_deg * i) * 1e7), round(lon0 * 1e7), alt_m + i,
                 mission_type) for i in range(n)]
