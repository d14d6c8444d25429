"""The link tests' vehicles and network on fake time, no sockets: sitl_mock's own vehicle side of
the mission protocol (:class:`sitl_mock.mission.MissionServer`, the one the mock flies and the
contract tests hold to real ArduPilot) behind :class:`MissionVehicle`, which adds what a vehicle
around it does (HEARTBEAT at 1 Hz, HOME_POSITION on request) and the faults a test injects on its
link; :class:`FakeNet` carries the frames with a seeded loss and a latency on a :class:`FakeClock`.

Every frame is packed and parsed by pymavlink on its way, so messages carry real headers.
"""
from __future__ import annotations

import random
from dataclasses import asdict

from gcs.dialect import MAV
from gcs.link.session import Session
from gcs.mission.items import MissionItem
from sitl_mock.mission import MISSION, Item, MissionServer
from sitl_mock.personality import ARDUPILOT, PX4, Personality, with_vehicle

__all__ = ["FakeClock", "FakeNet", "MissionVehicle", "GENERIC", "personality", "session"]

#: a vehicle that is neither ArduPilot nor PX4 (MAV_AUTOPILOT_GENERIC): stores items as they come
#: and as received, asks with MISSION_REQUEST_INT, answers a late item with its final ACK again
GENERIC = Personality(
    name="generic", autopilot=MAV.MAV_AUTOPILOT_GENERIC, re_request_s=1.0, stall_s=8.0,
    request_msg_id=MAV.MAVLINK_MSG_ID_MISSION_REQUEST_INT, seq0_is_home=False,
    report_non_int_frames=False, atomic=False, crc_opaque_id=False, nak_invalid_sequence=False,
    terrain_frames=True)
_BY_AUTOPILOT = {MAV.MAV_AUTOPILOT_ARDUPILOTMEGA: ARDUPILOT.updated(boot_no_space_s=0.0),
                 MAV.MAV_AUTOPILOT_PX4: PX4, MAV.MAV_AUTOPILOT_GENERIC: GENERIC}


def personality(autopilot: int, **changes) -> Personality:
    """The mock's personality of ``autopilot`` (ArduPilot without its boot window unless a test
    opens one), with ``changes`` (None values ignored)."""
    return _BY_AUTOPILOT[autopilot].updated(**changes)


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


class MissionVehicle:
    """One vehicle: the mock's :class:`MissionServer` with a HEARTBEAT every second and
    HOME_POSITION answered to MAV_CMD_REQUEST_MESSAGE, on ``net``'s fake clock.

    Faults a test sets on it: ``silent`` (sends and hears nothing), ``deaf`` (hears nothing),
    ``corrupt`` (every item it receives has its altitude 1 m off: stored wrong, ACKed
    ACCEPTED), ``drop_final_ack`` (the ACCEPTED it answers an item with never leaves),
    ``requests_to`` (its item requests addressed to that ground station instead).  Counters:
    ``received_counts`` (MISSION_COUNT heard), ``items_received`` (MISSION_ITEM(_INT) heard
    during an upload)."""

    def __init__(self, sysid, net, autopilot=MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, capacity=1000,
                 rerequest_s=None, cancel_s=None, boot_no_space_s=0.0, initial=(), home=None,
                 vehicle=None):
        self.sysid, self.net = sysid, net
        self.p = with_vehicle(personality(autopilot, re_request_s=rerequest_s, stall_s=cancel_s),
                              vehicle)  # vehicle: "copter" / "plane" (ArduPilot's build)
        self.tx = MAV.MAVLink(None, srcSystem=sysid, srcComponent=MAV.MAV_COMP_ID_AUTOPILOT1)
        self.parser = MAV.MAVLink(None)
        self.home = home  # (lat degE7, lon degE7, alt mm) answered to REQUEST_MESSAGE, or None
        self.server = MissionServer(self.p, capacity, self._out, self._home, self._statustext)
        self.server.store[MISSION] = [Item(**asdict(it)) for it in initial]
        if boot_no_space_s > 0:
            self.server.open_boot_window(net.clock.t, boot_no_space_s, 0.0)
        self.next_hb = 0.0
        self.silent = self.deaf = self.corrupt = self.drop_final_ack = False
        self.requests_to: int | None = None
        self.received_counts = self.items_received = 0
        self._in_item = False

    @property
    def stored(self) -> list[MissionItem]:
        """The mission as the vehicle holds it (as received; a download reports ArduPilot's
        stored form)."""
        return [MissionItem(**asdict(it)) for it in self.server.store[MISSION]]

    # -- out ------------------------------------------------------------------------------
    def _out(self, msg) -> None:
        if self.silent:
            return
        kind = msg.get_type()
        if self.drop_final_ack and self._in_item and kind == "MISSION_ACK" \
                and msg.type == MAV.MAV_MISSION_ACCEPTED:
            return
        if self.requests_to is not None and kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
            msg.target_system = self.requests_to
        self.net.to_gcs(msg.pack(self.tx))

    def _home(self):
        lat, lon, alt_mm = self.home or (0, 0, 0)
        return lat, lon, alt_mm / 1000.0

    def _statustext(self, severity: int, text: str) -> None:
        self._out(MAV.MAVLink_statustext_message(severity, text.encode()[:50]))

    # -- in -------------------------------------------------------------------------------
    def receive(self, buf, now):
        if self.silent or self.deaf:
            return
        for m in self.parser.parse_buffer(buf) or []:
            if getattr(m, "target_system", self.sysid) not in (0, self.sysid) or \
                    getattr(m, "target_component", 0) not in (0, MAV.MAV_COMP_ID_AUTOPILOT1):
                continue
            self._handle(m, now)

    def _handle(self, m, now) -> None:
        kind = m.get_type()
        src = (m.get_srcSystem(), m.get_srcComponent())
        if kind == "MISSION_COUNT":
            self.received_counts += 1
        item = kind in ("MISSION_ITEM_INT", "MISSION_ITEM")
        if item and self.server.uploading:
            self.items_received += 1
            if self.corrupt:
                m.z = m.z + 1.0
        self._in_item = item
        try:
            if self.server.handle(m, src, now):
                return
        finally:
            self._in_item = False
        if kind == "COMMAND_LONG" and m.command == MAV.MAV_CMD_REQUEST_MESSAGE \
                and int(m.param1) == MAV.MAVLINK_MSG_ID_HOME_POSITION and self.home:
            lat, lon, alt = self.home
            self._out(MAV.MAVLink_home_position_message(lat, lon, alt, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0))

    # -- time -----------------------------------------------------------------------------
    def tick(self, now):
        if self.silent:
            return
        if now >= self.next_hb:
            self._out(MAV.MAVLink_heartbeat_message(self.p.mav_type, self.p.autopilot, 0, 0,
                                                    MAV.MAV_STATE_ACTIVE, 3))
            self.next_hb = now + 1.0
        self.server.tick(now)

    def reboot(self, now):
        """Transfer state lost, storage kept (as after a power cycle)."""
        self.server.reboot(now)
        self.next_hb = now + 0.5


class FakeNet:
    """Links between the GCS and fake vehicles on virtual time, seeded loss per direction."""

    def __init__(self, clock, loss=0.0, seed=0, latency_s=0.002):
        self.clock, self.loss, self.rng, self.latency = clock, loss, random.Random(seed), latency_s
        self.vehicles = {}
        self.inbox = []   # (time, bytes) to the GCS
        self.outbox = []  # (time, bytes) to the vehicles
        self.gcs_mav = MAV.MAVLink(None, srcSystem=255, srcComponent=MAV.MAV_COMP_ID_MISSIONPLANNER)
        self.gcs_parser = MAV.MAVLink(None)
        self.sent = []

    def add(self, v):
        self.vehicles[v.sysid] = v

    def to_gcs(self, buf):
        if self.rng.random() >= self.loss:
            self.inbox.append((self.clock.t + self.latency, buf))

    # Link interface (the GCS side)
    def send(self, msg):
        self.sent.append(msg.get_type())
        buf = msg.pack(self.gcs_mav)
        if self.rng.random() >= self.loss:
            self.outbox.append((self.clock.t + self.latency, buf))

    def poll(self):
        now = self.clock.t
        due = [b for t, b in self.inbox if t <= now]
        self.inbox = [(t, b) for t, b in self.inbox if t > now]
        out = []
        for b in due:
            out += self.gcs_parser.parse_buffer(b) or []
        return out

    def fileno(self):
        return None

    def wait(self, links, timeout_s):
        """Advance virtual time to the next delivery, or by ``timeout_s``."""
        pending = [t for t, _ in self.inbox + self.outbox]
        target = self.clock.t + max(timeout_s, 0.001)
        if pending:
            target = min(target, max(min(pending), self.clock.t + 1e-4))
        self.clock.t = target
        now = self.clock.t
        due = [b for t, b in self.outbox if t <= now]
        self.outbox = [(t, b) for t, b in self.outbox if t > now]
        for b in due:
            for v in self.vehicles.values():
                v.receive(b, now)
        for v in self.vehicles.values():
            v.tick(now)


def session(net, wait=None) -> Session:
    """A session of the ground side over the fake net, on its fake clock."""
    return Session(others=(net,), clock=net.clock, wait=wait or net.wait)
