"""One mock vehicle: MAVLink in, MAVLink out, mission storage, commands, flight and telemetry.

A :class:`MockVehicle` knows nothing of sockets.  The fleet hands it received datagrams
(:meth:`MockVehicle.receive`) and calls :meth:`MockVehicle.tick` with the wall clock; it sends
by calling ``emit(bytes)`` with each framed (and, with a key, signed) MAVLink 2 packet.

Clocks: ``now`` arguments are vehicle seconds (the wall clock less the fleet's pauses,
:mod:`sitl_mock.clock`).  Protocol timers (re-request, stall, boot window) run on it; the
HEARTBEAT at 1 Hz on the wall clock (``tick``'s ``wall``), so a paused vehicle's link stays up.  Flight runs on simulated time
``sim_s = (now - boot) * speedup``, integrated in fixed ``FlightParams.step_s`` steps; every
telemetry message carries ``time_boot_ms = sim_s * 1000`` of the state it reports, so positions
and times in the telemetry are consistent at any speed-up.  Telemetry rates are in simulated
time (GLOBAL_POSITION_INT 4 Hz, MISSION_CURRENT 1 Hz by default, changeable with
MAV_CMD_SET_MESSAGE_INTERVAL), capped at ``max_wall_rate_hz`` of wall time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from . import ardupilot as ap
from ._mav import mavlink2 as m
from .ardupilot_vehicle import ArduPilotMixin
from .flight import Flight, FlightParams
from .limits import ardupilot_flight
from .mission import MISSION, Item, MissionServer
from .params import ParamServer
from .personality import Personality
from .telemetry import TelemetryMixin
from .vehicle_link import VehicleLink, parse_datagram

MSG_POS = m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
MSG_CUR = m.MAVLINK_MSG_ID_MISSION_CURRENT
MSG_HUD = m.MAVLINK_MSG_ID_VFR_HUD
DEFAULT_RATES_HZ = {MSG_POS: 4.0, MSG_CUR: 1.0, MSG_HUD: 0.0}
#: ArduPlane's stream rates from boot (MAVn_POSITION / EXT_STAT default 1 Hz; the real one also
#: streams VFR_HUD and more, left out here: a sped-up mock would flood the ground side).
PLANE_RATES_HZ = {MSG_POS: 1.0, MSG_CUR: 1.0, MSG_HUD: 0.0}  # VFR_HUD: on request only

FORCE_DISARM_MAGIC = 21196


@dataclass(frozen=True)
class TrackSample:
    """One flown state.  time_s: simulated seconds since boot (= time_boot_ms / 1000);
    lat/lon in degrees, altitudes in metres (AMSL and above home), speed m/s (horizontal),
    heading degrees clockwise from north, climb m/s (up), seq the current item, armed, mode."""

    time_s: float
    lat: float
    lon: float
    alt_amsl_m: float
    rel_alt_m: float
    speed_mps: float
    heading_deg: float
    climb_mps: float
    seq: int
    armed: bool
    mode: str


class MockVehicle(TelemetryMixin, ArduPilotMixin):
    """A vehicle with system ID ``sysid`` (component 1).

    personality: ArduPilot or PX4 wire behaviour; capacity: items per mission type;
    home: (lat_deg, lon_deg, alt_amsl_m); speedup: simulated seconds per wall second;
    signing_key: 32 bytes or None; flight: performance limits (None: from an ArduPilot
    vehicle's parameters, else :class:`FlightParams` defaults); emit: sends one packet;
    max_wall_rate_hz: cap on each telemetry stream's wall-clock rate; params: ArduPilot
    parameter values at boot {name: value}; ready_s: ArduPilot, simulated seconds after the
    first client until the GPS / EKF allow arming; home_set_s: ArduPilot, simulated seconds
    after the first client until home is set (item 0, count 1 of an empty mission).
    """

    def __init__(self, sysid: int, personality: Personality, capacity: int,
                 home: tuple[float, float, float], speedup: float, signing_key: bytes | None,
                 flight: FlightParams | None, emit: Callable[[bytes], None], now: float,
                 max_wall_rate_hz: float = 25.0, params=None, ready_s: float = 0.0,
                 home_set_s: float = 0.0):
        self.sysid = sysid
        self.p = personality
        self.speedup = float(speedup)
        self.ready_s, self.home_set_s = float(ready_s), float(home_set_s)
        self.params = None
        if personality.is_ardupilot:
            self.params = ParamServer(personality.vehicle, sysid, self.send, params,
                                      self._on_param)
        elif params:
            raise ValueError("parameters are served by ArduPilot mock vehicles only")
        self._derive_flight = flight is None and self.params is not None
        if flight is None:
            flight = ardupilot_flight(personality.vehicle, self.params) if self.params \
                else FlightParams()
        self.flight_params = flight
        self.max_wall_rate_hz = max_wall_rate_hz
        self.home = tuple(float(v) for v in home)
        self.link = VehicleLink(sysid, emit, signing_key)
        self.mission = MissionServer(personality, capacity, self.send, self._home_int,
                                     self.statustext, self._on_mission_change,
                                     self._on_set_current, self._on_item_written)
        self.track_samples: list[tuple] = []
        self._down_until: float | None = None
        self._boot(now)

    # --- life cycle ----------------------------------------------------------------------
    def _boot(self, now: float) -> None:
        self.boot_wall = now
        self.sim_s = 0.0
        self.armed = False
        self.contact_sim_s: float | None = None  # simulated time of the first client message
        if self.p.is_ardupilot:
            self.mode = "STABILIZE" if self.p.vehicle == "copter" else "MANUAL"
        else:
            self.mode = "READY"
        self.flight = Flight(self.flight_params, self.home)
        self._flown_items = None
        self.mission.reboot(now)
        plane = self.p.is_ardupilot and self.p.vehicle == "plane"
        self.rates_hz = dict(PLANE_RATES_HZ if plane else DEFAULT_RATES_HZ)
        self.streaming = not self.p.telemetry_on_request
        self._next_hb: float | None = None  # wall time of the next HEARTBEAT (None: at once)
        self._next_sim = {k: 0.0 for k in self.rates_hz}
        self._next_wall = {k: now for k in self.rates_hz}
        self.track_samples = []
        self._record()

    def reboot(self, now: float, downtime_s: float = 0.0) -> None:
        """Lose all volatile state (transfers, arming, flight, streams); stored missions stay.

        For ``downtime_s`` wall seconds the vehicle neither sends nor receives."""
        self._down_until = now + downtime_s
        self._boot(now + downtime_s)

    @property
    def down(self) -> bool:
        """True while rebooting."""
        return self._down_until is not None

    # --- sending -------------------------------------------------------------------------
    def send(self, msg) -> None:
        """Frame (and sign) one message with our sysid/compid and emit it, unless rebooting."""
        if self._down_until is not None:
            return
        self.link.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        """Send a STATUSTEXT (text cut to 50 characters)."""
        self.send(m.MAVLink_statustext_message(severity, text.encode()[:50]))

    def _home_int(self) -> tuple[int, int, float]:
        return round(self.home[0] * 1e7), round(self.home[1] * 1e7), self.home[2]

    def time_boot_ms(self) -> int:
        """Simulated milliseconds since boot of the current flight state."""
        return int(round(self.sim_s * 1000.0))

    # --- receiving -----------------------------------------------------------------------
    def receive(self, data: bytes, now: float, port: int = 0) -> None:
        """Handle one datagram from the ground side (after the from_gcs faults); ``port`` 0 is
        the first port (SERIAL0-like), others are further ports (SERIAL1-like)."""
        self.accept(parse_datagram(data), now, port)

    def accept(self, msgs, now: float, port: int = 0) -> None:
        """Handle the parsed messages of one datagram (:func:`~sitl_mock.vehicle_link.parse_datagram`)."""
        if self._down_until is not None:
            return
        if self.contact_sim_s is None:
            self._first_contact(now)
        for msg in self.link.take(msgs, port):
            self._dispatch(msg, now)

    def overhear(self, n_msgs: int, now: float) -> None:
        """A datagram on our port with nothing for us (and no signing to judge): the same
        effect as :meth:`accept` of it, without looking at the messages."""
        if self._down_until is not None:
            return
        if self.contact_sim_s is None:
            self._first_contact(now)
        self.link.overheard(n_msgs)

    @property
    def guard(self):
        """The signing judge (None without a key)."""
        return self.link.guard

    def _dispatch(self, msg, now: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.mission.handle(msg, src, now):
            return
        if self.params is not None and self.params.handle(msg):
            return
        t = msg.get_type()
        if t == "SETUP_SIGNING" and self.p.is_ardupilot:
            self.link.setup_signing(msg)
            return
        if t == "COMMAND_LONG":
            self._command(src, msg.command, [msg.param1, msg.param2, msg.param3, msg.param4,
                                             msg.param5, msg.param6, msg.param7], now)
        elif t == "COMMAND_INT":
            glob = msg.frame not in (m.MAV_FRAME_MISSION,)
            p5 = msg.x * 1e-7 if glob else float(msg.x)
            p6 = msg.y * 1e-7 if glob else float(msg.y)
            self._command(src, msg.command, [msg.param1, msg.param2, msg.param3, msg.param4,
                                             p5, p6, msg.z], now)
        elif t == "REQUEST_DATA_STREAM":
            if msg.start_stop:
                self.streaming = True
                if msg.req_message_rate > 0:
                    for k in self.rates_hz:
                        self.rates_hz[k] = float(msg.req_message_rate)
            else:
                self.streaming = False
        elif t == "SET_MODE":
            name = self.p.mode_name(int(msg.custom_mode))
            if name is not None:
                self._set_mode(name)

    def _ack(self, src, command: int, result: int) -> None:
        self.send(m.MAVLink_command_ack_message(command, result, 0, 0, src[0], src[1]))

    def _arm_disarm(self, src, p: list) -> None:
        """MAV_CMD_COMPONENT_ARM_DISARM: ArduPilot refuses arming until ready and (Copter) in
        modes that may not arm; disarming in the air needs the force magic (param2)."""
        cmd = m.MAV_CMD_COMPONENT_ARM_DISARM
        if p[0] >= 0.5:
            why = ap.arm_refusal(self.p.vehicle, self.mode, self.ready) \
                if self.p.is_ardupilot and not self.armed else None
            if why is not None:
                self.statustext(m.MAV_SEVERITY_CRITICAL, why)
                self._ack(src, cmd, m.MAV_RESULT_FAILED)
                return
            self.armed = True
            self._ack(src, cmd, m.MAV_RESULT_ACCEPTED)
            if self.p.is_ardupilot:
                self.mission.write_home()
            if self.mode == "AUTO" and not self._copter:
                self._start_mission(None)
        else:
            if self.flight.airborne and int(p[1]) != FORCE_DISARM_MAGIC:
                self._ack(src, cmd, m.MAV_RESULT_DENIED)
                return
            self.armed = False
            self.flight.stop()
            self.flight.airborne = False
            self.flight.speed_mps = 0.0
            self._ack(src, cmd, m.MAV_RESULT_ACCEPTED)

    def _command(self, src, cmd: int, p: list, now: float) -> None:
        A = m.MAV_RESULT_ACCEPTED
        if cmd == m.MAV_CMD_COMPONENT_ARM_DISARM:
            self._arm_disarm(src, p)
        elif cmd == m.MAV_CMD_MISSION_START:
            if not self.armed or not self.mission.store[MISSION]:
                self._ack(src, cmd, m.MAV_RESULT_DENIED)
                return
            self._ack(src, cmd, A)
            self.mode = "AUTO"
            first = int(p[0])
            self._start_mission(first if first > 0 else self._first_nav_seq())
        elif cmd == m.MAV_CMD_DO_SET_MODE:
            name = self.p.mode_from_command(p[0], p[1], p[2])
            if name is not None and self.p.is_ardupilot and self.armed \
                    and ap.mode_refusal(self.p.vehicle, name, self.ready):
                self._ack(src, cmd, m.MAV_RESULT_FAILED)
                return
            if name is None:
                self._ack(src, cmd, m.MAV_RESULT_DENIED)
                return
            self._ack(src, cmd, A)
            self._set_mode(name)
        elif cmd == m.MAV_CMD_REQUEST_MESSAGE:
            mid = int(p[0])
            out = {m.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
                   m.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
                   MSG_POS: self.global_position_int, MSG_CUR: self.mission_current,
                   MSG_HUD: self.vfr_hud,
                   m.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat}.get(mid)
            if out is None:
                self._ack(src, cmd, m.MAV_RESULT_UNSUPPORTED)
                return
            self._ack(src, cmd, A)
            if mid == m.MAVLINK_MSG_ID_HOME_POSITION and not self.mission.home_valid:
                return  # as ArduPilot: no HOME_POSITION before home is set
            self.send(out())
        elif cmd == m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._ack(src, cmd, A)
            self.send(self.autopilot_version())
        elif cmd == m.MAV_CMD_SET_MESSAGE_INTERVAL:
            mid, us = int(p[0]), p[1]
            if mid not in self.rates_hz:
                self._ack(src, cmd, m.MAV_RESULT_UNSUPPORTED)
                return
            if us < 0:
                self.rates_hz[mid] = 0.0
            elif us == 0:
                self.rates_hz[mid] = DEFAULT_RATES_HZ[mid] or 1.0
            else:
                self.rates_hz[mid] = 1e6 / us
            self.streaming = True
            self._ack(src, cmd, A)
        elif cmd == m.MAV_CMD_DO_CHANGE_SPEED:
            # as ArduPilot: the mission's speed rules (Copter up to its top speed, Plane an
            # airspeed within its limits); a speed it cannot take is FAILED
            changed = self.flight.change_speed(int(p[0]), float(p[1]))
            self._ack(src, cmd, A if changed else m.MAV_RESULT_FAILED)
        elif cmd == m.MAV_CMD_DO_REPOSITION and self.p.is_ardupilot:
            self._ack(src, cmd, self._reposition(p))
        elif cmd == m.MAV_CMD_DO_SET_MISSION_CURRENT:
            ok = self.mission.set_current(int(p[0]))
            self._ack(src, cmd, A if ok else m.MAV_RESULT_DENIED)
        elif cmd == m.MAV_CMD_DO_SET_HOME:  # in the air too: ArduCopter / ArduPlane SITL 4.7 accept it
            if p[0] >= 0.5:
                lat, lon, alt = self.flight.geodetic()
            else:
                lat, lon, alt = p[4], p[5], p[6]
            self.set_home((lat, lon, alt))
            self._ack(src, cmd, A)
        elif cmd == m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN:
            if self.armed or int(p[0]) != 1:
                self._ack(src, cmd, m.MAV_RESULT_DENIED)
                return
            self._ack(src, cmd, A)
            self.reboot(now, 0.5)
        else:
            self._ack(src, cmd, m.MAV_RESULT_UNSUPPORTED)

    # --- flight glue ---------------------------------------------------------------------
    def set_home(self, home: tuple[float, float, float]) -> None:
        """Move home (deg, deg, m AMSL); on the ground the vehicle moves there too."""
        self.home = tuple(float(v) for v in home)
        if not self.flight.airborne:
            self.flight = Flight(self.flight_params, self.home)
        if self.p.is_ardupilot and self.contact_sim_s is not None:
            self.mission.write_home()
        self._record()

    def _first_nav_seq(self) -> int:
        return 1 if (self.p.seq0_is_home and len(self.mission.store[MISSION]) > 1) else 0

    def mission_current(self):
        """MISSION_CURRENT; after ArduPlane's RTL at the end of its mission still COMPLETE."""
        msg = super().mission_current()
        if getattr(self, "_mission_ended", False) and self.flight.items is not self._flown_items:
            msg.mission_state = m.MISSION_STATE_COMPLETE
        return msg

    def _start_mission(self, first: int | None) -> None:
        self._mission_ended = False
        items = self.mission.flown()
        if not items or not self.armed:
            return
        if first is None:
            first = self.mission.current_seq
            if first == 0:
                first = self._first_nav_seq()
        events = self.flight.start(items, first)
        self._flown_items = self.flight.items
        self._handle_events(events)

    def _set_mode(self, name: str) -> None:
        prev = self.mode
        self.mode = name
        if name == "AUTO":
            # a copter on the ground waits for MISSION_START (its throttle is at zero)
            if self._copter and not self.flight.airborne:
                return
            if self.armed and (prev != "AUTO" or not self.flight.active):
                self._start_mission(None)
            return
        self.flight.stop()
        if not self.armed:
            return
        here_lat, here_lon, _ = self.flight.geodetic()
        if name == "RTL":
            rtl = Item(0, m.MAV_FRAME_MISSION, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, 0, 1, 0, 0, 0, 0,
                       0, 0, 0.0)
            self.flight.start([rtl], 0)
        elif name == "LAND" and self.flight.airborne:
            land = Item(0, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_CMD_NAV_LAND, 0, 1, 0, 0,
                        0, 0, round(here_lat * 1e7), round(here_lon * 1e7), 0.0)
            self.flight.start([land], 0)

    def _on_mission_change(self, mission_type: int) -> None:
        if mission_type == MISSION and self.flight.active and self.mode == "AUTO" \
                and self.flight.items is self._flown_items:
            if not self.p.atomic:  # ArduPilot: items were taken as they came; current kept
                self.mission.current_seq = self.flight.seq
                return
            # PX4 (source, not measured): the item uploaded with current=1 becomes current
            # (mavlink_mission.cpp _transfer_current_seq), else it keeps its seq, clamped
            new = list(self.mission.flown())
            if not new:
                return
            marked = [it.seq for it in new if it.current]
            seq = marked[-1] if marked else min(self.flight.seq, len(new) - 1)
            self.flight.items = self._flown_items = new
            if marked or seq != self.flight.seq:
                self._handle_events(self.flight.set_seq(seq))
            self.mission.current_seq = self.flight.seq

    def _on_set_current(self, seq: int) -> None:
        if self.flight.active and self.mode == "AUTO":
            if not self.p.atomic and self.flight.items is self._flown_items:
                # ArduPilot reads the new current item from storage, not its cached one
                self.flight.items = self._flown_items = list(self.mission.flown())
            self._handle_events(self.flight.set_seq(seq))
        self.send(self.mission_current())

    def _handle_events(self, events) -> None:
        on_stored = self.flight.items is self._flown_items
        for ev in events:
            if ev.kind == "current" and on_stored:
                if ev.seq != self.mission.current_seq:
                    self.mission.current_seq = ev.seq
                    if self.streaming:
                        self.send(self.mission_current())
            elif ev.kind in ("reached", "do") and on_stored:
                if self._reached_sent(ev):
                    self.send(m.MAVLink_mission_item_reached_message(ev.seq))
            elif ev.kind == "landed":
                self.armed = False
                self.statustext(m.MAV_SEVERITY_INFO, "Landed, disarmed")

    def _record(self) -> None:
        f = self.flight
        self.track_samples.append((self.sim_s, f.e, f.n, f.u, f.speed_mps,
                                   math.degrees(f.heading_rad) % 360.0, f.vz_mps,
                                   self.mission.current_seq, self.armed, self.mode, self.home))

    # --- time ----------------------------------------------------------------------------
    def tick(self, now: float, wall: float | None = None) -> None:
        """Advance protocol timers, simulated flight and telemetry to vehicle time ``now``
        (:class:`~sitl_mock.clock.VehicleClock`; it stands still while the fleet is paused) and
        the HEARTBEAT to wall time ``wall`` (default ``now``)."""
        if self._down_until is not None:
            if now < self._down_until:
                return
            self._down_until = None
        self.mission.tick(now)
        if not self.mission.home_valid and 0 <= self.home_set_s <= self._since_contact():
            self.mission.write_home()  # the simulated GPS has set home
        if self.params is not None:
            self.params.set_local("MIS_TOTAL", self.mission.reported_count(MISSION))
        target = max(0.0, (now - self.boot_wall) * self.speedup)
        dt = self.flight_params.step_s
        steps = 0
        while self.sim_s + dt <= target + 1e-9 and steps < 100_000:
            moving = self.flight.active or self.flight.airborne
            self.sim_s += dt
            steps += 1
            if moving:
                self._handle_events(self.flight.step(dt))
                self._mission_end()
                self._record()
            self._telemetry(now)
        wall = now if wall is None else wall
        if self._next_hb is None or wall >= self._next_hb:
            self.send(self.heartbeat())
            self._next_hb = wall + 1.0 if self._next_hb is None \
                else max(self._next_hb + 1.0, wall + 0.5)

    def _telemetry(self, now: float) -> None:
        if not self.streaming:
            return
        for mid, hz in self.rates_hz.items():
            if hz <= 0 or self.sim_s + 1e-9 < self._next_sim[mid] or now < self._next_wall[mid]:
                continue
            period = 1.0 / hz
            nxt = self._next_sim[mid] + period  # keep the average rate despite step quantisation
            self._next_sim[mid] = nxt if nxt > self.sim_s else self.sim_s + period
            self._next_wall[mid] = now + 1.0 / self.max_wall_rate_hz
            self.send(self.global_position_int() if mid == MSG_POS else
                      self.vfr_hud() if mid == MSG_HUD else self.mission_current())
