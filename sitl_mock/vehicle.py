"""One mock vehicle: its life (boot, reboot, readiness, time) and the parts it is made of.

A :class:`MockVehicle` knows nothing of sockets.  The fleet hands it received datagrams
(:meth:`MockVehicle.receive`, or parsed once for many vehicles, :meth:`MockVehicle.accept`) and
calls :meth:`MockVehicle.tick`; it sends by calling ``emit(bytes)`` with each framed (and, with a
key, signed) MAVLink 2 packet.  Its parts: :class:`~sitl_mock.vehicle_link.VehicleLink`
(addressing, signing, framing), :class:`~sitl_mock.mission.MissionServer` (the mission protocol),
:class:`~sitl_mock.params.ParamServer` (ArduPilot's parameters),
:class:`~sitl_mock.commands.Commands`, :class:`~sitl_mock.autopilot.Autopilot` (modes, arming,
the mission in flight), :class:`~sitl_mock.flight.Flight` (kinematics) and
:class:`~sitl_mock.telemetry.Telemetry` (messages and streams).

Clocks: ``now`` arguments are vehicle seconds (the wall clock less the fleet's pauses,
:mod:`sitl_mock.clock`).  Protocol timers (re-request, stall, boot window) run on it; the
HEARTBEAT at 1 Hz on the wall clock (``tick``'s ``wall``), so a paused vehicle's link stays up.
Flight runs on simulated time ``sim_s = (now - boot) * speedup``, integrated in fixed
``FlightParams.step_s`` steps; every telemetry message carries ``time_boot_ms = sim_s * 1000``
of the state it reports, so positions and times in the telemetry are consistent at any
speed-up.  ArduPilot SITL boots when its first client connects: the boot window, ``ready_s``
(GPS / EKF readiness) and ``home_set_s`` count from the first message received.
"""
from __future__ import annotations

import math
from typing import Callable

from ._mav import mavlink2 as m
from .autopilot import Autopilot
from .commands import Commands
from .fence import Fence
from .flight import Flight
from .flight_faults import FlightFaults
from .flight_params import FlightParams
from .items import MISSION
from .limits import ardupilot_flight
from .mission import MissionServer
from .params import ParamServer
from .personality import Personality
from .telemetry import Telemetry
from .track import Recorder
from .vehicle_link import VehicleLink, parse_datagram
from .wind import COPTER_RESPONSE_S, RESPONSE_S, Wind, WindField

#: STATUSTEXT.text holds at most this many bytes.
STATUSTEXT_LEN = 50
#: Most simulated steps one tick integrates (a guard against a clock that jumps far).
MAX_STEPS_PER_TICK = 100_000


class MockVehicle:
    """A vehicle with system ID ``sysid`` (component 1).

    personality: ArduPilot or PX4 wire behaviour; capacity: items per mission type;
    home: (lat_deg, lon_deg, alt_amsl_m); speedup: simulated seconds per vehicle second;
    signing_key: 32 bytes or None; flight: performance limits (None: from an ArduPilot
    vehicle's parameters, else :class:`FlightParams` defaults); emit: sends one packet; now: the
    vehicle clock at boot; max_wall_rate_hz: cap on each telemetry stream's rate; params:
    ArduPilot parameter values at boot {name: value}; ready_s: ArduPilot, simulated seconds after
    the first client until the GPS / EKF allow arming; home_set_s: ArduPilot, simulated seconds
    after the first client until home is set (item 0, count 1 of an empty mission); wind: its
    air (:class:`~sitl_mock.wind.Wind` or its text; None: calm), seeded by ``seed``.
    """

    def __init__(self, sysid: int, personality: Personality, capacity: int,
                 home: tuple[float, float, float], speedup: float, signing_key: bytes | None,
                 flight: FlightParams | None, emit: Callable[[bytes], None], now: float,
                 max_wall_rate_hz: float = 25.0, params=None, ready_s: float = 0.0,
                 home_set_s: float = 0.0, wind=None, seed=0):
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
        self.home = tuple(float(v) for v in home)
        self.link = VehicleLink(sysid, emit, signing_key)
        self.autopilot = Autopilot(self)
        self.mission = MissionServer(personality, capacity, self.send, self.home_int,
                                     self.statustext, self.autopilot.on_mission_change,
                                     self.autopilot.on_set_current,
                                     self.autopilot.on_item_written)
        self.telemetry = Telemetry(self, max_wall_rate_hz)
        self.commands = Commands(self)
        self.fence = Fence(self)
        if self.params is not None:
            self.params.live("MIS_TOTAL", lambda: self.mission.reported_count(MISSION))
        self.track = Recorder()
        lag = COPTER_RESPONSE_S if flight.kind == "copter" else RESPONSE_S
        self.air = WindField(Wind.of(wind), f"{seed}/{sysid}/wind", lag)  # kept over reboots
        self.flight_faults = FlightFaults(self)
        self._down_until: float | None = None
        self._boot(now)

    # --- life cycle ----------------------------------------------------------------------
    def _boot(self, now: float) -> None:
        self.boot_wall = now
        self.sim_s = 0.0
        self.armed = False
        self.contact_sim_s: float | None = None  # simulated time of the first client message
        if self.p.is_ardupilot:
            self.mode = "STABILIZE" if self.p.is_copter else "MANUAL"
        else:
            self.mode = "READY"
        self._new_flight()
        self.flight_faults.reset()
        self.autopilot.reset()
        self.mission.reboot(now)
        self.telemetry.reset(now)
        self._next_hb: float | None = None  # wall time of the next HEARTBEAT (None: at once)
        self.track.clear()
        self._record()

    def _new_flight(self) -> None:
        self.flight = Flight(self.flight_params, self.home)
        self.flight.air = self.air

    def reboot(self, now: float, downtime_s: float = 0.0) -> None:
        """Lose all volatile state (transfers, arming, flight, streams); stored missions stay.

        For ``downtime_s`` seconds the vehicle neither sends nor receives."""
        self._down_until = now + downtime_s
        self._boot(now + downtime_s)

    @property
    def down(self) -> bool:
        """True while rebooting."""
        return self._down_until is not None

    @property
    def track_samples(self) -> list[tuple]:
        """The raw flown samples since boot (:class:`~sitl_mock.track.Recorder`)."""
        return self.track.samples

    def _first_contact(self, now: float) -> None:
        """The first client message: ArduPilot SITL boots then, so its boot window starts."""
        self.contact_sim_s = self.sim_s
        if self.p.is_ardupilot and self.p.boot_no_space_s > 0:
            self.mission.open_boot_window(now, self.p.boot_no_space_s / self.speedup,
                                          self.p.boot_silent_s / self.speedup)

    def _since_contact(self) -> float:
        return -1.0 if self.contact_sim_s is None else self.sim_s - self.contact_sim_s

    @property
    def ready(self) -> bool:
        """ArduPilot: the simulated GPS / EKF allow arming (``ready_s`` after first contact)."""
        return not self.p.is_ardupilot or self._since_contact() >= self.ready_s

    def _on_param(self, name: str, value: float) -> None:
        """A PARAM_SET changed ``name``: limits derived from the parameters and the fence follow
        at once."""
        self.fence.on_param(name, value)
        if self._derive_flight:
            self.flight_params = ardupilot_flight(self.p.vehicle, self.params,
                                                  self.flight_params.step_s)
            self.flight.params = self.flight_params

    def set_home(self, home: tuple[float, float, float]) -> None:
        """Move home (deg, deg, m AMSL); on the ground the vehicle moves there too."""
        self.home = tuple(float(v) for v in home)
        if not self.flight.body.airborne:
            self._new_flight()
        if self.p.is_ardupilot and self.contact_sim_s is not None:
            self.mission.write_home()
        self._record()

    def snapshot(self) -> dict:
        """The state :meth:`sitl_mock.MockFleet.state` reports (see there)."""
        f = self.flight
        body = f.body
        lat, lon, alt = body.geodetic()
        return {"armed": self.armed, "mode": self.mode, "seq": self.mission.current_seq,
                "lat": lat, "lon": lon, "alt_amsl_m": alt, "rel_alt_m": alt - self.home[2],
                "speed_m_s": body.ground_speed_m_s, "speed_mps": body.ground_speed_m_s,
                "airspeed_m_s": self.telemetry.airspeed_m_s(),
                "heading_deg": math.degrees(body.heading_rad) % 360.0,
                "time_boot_ms": self.time_boot_ms(), "airborne": body.airborne,
                "mission_complete": f.complete, "uploading": self.mission.uploading,
                "home": self.home, "down": self.down, "wind": self.air.wind,
                "speed_cap_m_s": f.speeds.cap_m_s, "held_s": f.hold[5] if f.hold else 0.0}

    # --- sending -------------------------------------------------------------------------
    def send(self, msg) -> None:
        """Frame (and sign) one message with our sysid/compid and emit it, unless rebooting."""
        if self._down_until is not None:
            return
        self.link.send(msg)

    def statustext(self, severity: int, text: str) -> None:
        """Send a STATUSTEXT (text cut to 50 characters)."""
        self.send(m.MAVLink_statustext_message(severity, text.encode()[:STATUSTEXT_LEN]))

    def home_int(self) -> tuple[int, int, float]:
        """Home as (lat degE7, lon degE7, alt m AMSL)."""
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
        mid = msg.get_msgId()
        if mid == m.MAVLINK_MSG_ID_SETUP_SIGNING and self.p.is_ardupilot:
            self.link.setup_signing(msg)
        elif mid in (m.MAVLINK_MSG_ID_COMMAND_LONG, m.MAVLINK_MSG_ID_COMMAND_INT):
            self.commands.on_message(msg, src, now)
        elif mid == m.MAVLINK_MSG_ID_REQUEST_DATA_STREAM:
            self.telemetry.request_data_stream(msg)
        elif mid == m.MAVLINK_MSG_ID_SET_MODE:
            name = self.p.mode_name(int(msg.custom_mode))
            if name is not None:
                self.autopilot.set_mode(name)

    # --- time ----------------------------------------------------------------------------
    def _record(self) -> None:
        self.track.record(self.sim_s, self.flight.body, self.mission.current_seq, self.armed,
                          self.mode, self.home)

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
        target = max(0.0, (now - self.boot_wall) * self.speedup)
        dt = self.flight_params.step_s
        steps = 0
        while self.sim_s + dt <= target + 1e-9 and steps < MAX_STEPS_PER_TICK:
            moving = self.flight.active or self.flight.body.airborne
            self.sim_s += dt
            steps += 1
            self.flight_faults.step(dt)
            if moving:
                self.autopilot.handle_events(self.flight.step(dt))
                self.autopilot.mission_end()
                self.fence.step(self.sim_s)
                self._record()
            self.telemetry.tick(now)
        wall = now if wall is None else wall
        if self._next_hb is None or wall >= self._next_hb:
            self.send(self.telemetry.heartbeat())
            self._next_hb = wall + 1.0 if self._next_hb is None \
                else max(self._next_hb + 1.0, wall + 0.5)
