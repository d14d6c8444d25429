"""What a mock vehicle reports and when: the telemetry messages built from its state, and the
streams (rates in simulated time, each capped in wall rate).

Units as MAVLink wants them: degE7, mm, cm/s NED, centidegrees; VFR_HUD in m/s, deg, m.
Streams: GLOBAL_POSITION_INT 4 Hz and MISSION_CURRENT 1 Hz by default (ArduPlane: both 1 Hz
from boot, its MAVn_* defaults), VFR_HUD and (ArduPilot) WIND on request; REQUEST_DATA_STREAM
sets every rate, MAV_CMD_SET_MESSAGE_INTERVAL one.  ArduCopter (``telemetry_on_request``)
streams nothing until asked.

In wind, as ArduPilot SITL reports it: GLOBAL_POSITION_INT's velocity and VFR_HUD's groundspeed
are over the ground, their heading where the nose points; VFR_HUD airspeed is a plane's
indicated (equivalent) airspeed, the gusts its motion has not taken up included, a generic
vehicle's airspeed, and a copter's ground speed (ArduCopter estimates no airspeed).  WIND is
ArduPlane's estimate (the wind it drifts with, learnt in flight with a 5 s lag: direction it
blows from in degrees, -180..180, speed m/s, speed_z 0); ArduCopter's is always (-180, 0, 0).
"""
from __future__ import annotations

import math

from . import ardupilot as ap
from ._mav import MAVLINK_MSG_ID_WIND, MAVLINK_XML_VERSION, WindMessage, mavlink2 as m
from .items import MISSION
from .wind import tas_per_eas

MSG_POS = m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
MSG_CUR = m.MAVLINK_MSG_ID_MISSION_CURRENT
MSG_HUD = m.MAVLINK_MSG_ID_VFR_HUD
MSG_WIND = MAVLINK_MSG_ID_WIND
DEFAULT_RATES_HZ = {MSG_POS: 4.0, MSG_CUR: 1.0, MSG_HUD: 0.0, MSG_WIND: 0.0}
#: ArduPlane's stream rates from boot (MAVn_POSITION / EXT_STAT default 1 Hz; the real one also
#: streams VFR_HUD, WIND and more at 1 Hz, left out here: a sped-up mock would flood the ground
#: side).
PLANE_RATES_HZ = {MSG_POS: 1.0, MSG_CUR: 1.0, MSG_HUD: 0.0, MSG_WIND: 0.0}  # on request

CAPABILITIES = (m.MAV_PROTOCOL_CAPABILITY_MISSION_INT | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
#: AUTOPILOT_VERSION.flight_sw_version: major, minor, patch and FIRMWARE_VERSION_TYPE bytes.
FIRMWARE_VERSION = {"ardupilot": (4, 6, 0), "px4": (1, 15, 0)}
#: AUTOPILOT_VERSION vendor / product ids (USB ids of the pid.codes test range) and uid base.
VENDOR_ID, PRODUCT_ID, UID_BASE = 0x1209, 0x5741, 0x4D4F434B00000000
#: VFR_HUD throttle (%) of an armed vehicle (the mock has no throttle model).
ARMED_THROTTLE_PCT = 50


def _version_word(major: int, minor: int, patch: int) -> int:
    return major << 24 | minor << 16 | patch << 8 | m.FIRMWARE_VERSION_TYPE_OFFICIAL


class Telemetry:
    """The messages of ``vehicle`` (its p, sysid, mode, armed, flight, mission, home,
    time_boot_ms, autopilot) and its streams."""

    def __init__(self, vehicle, max_wall_rate_hz: float = 25.0):
        self.v = vehicle
        self.max_wall_rate_hz = max_wall_rate_hz
        self.reset(0.0)

    def reset(self, now: float) -> None:
        """The streams of a vehicle just booted at ``now``."""
        p = self.v.p
        plane = p.is_ardupilot and p.vehicle == "plane"
        self.rates_hz = dict(PLANE_RATES_HZ if plane else DEFAULT_RATES_HZ)
        if not p.is_ardupilot:
            del self.rates_hz[MSG_WIND]  # PX4 has no WIND message
        self.streaming = not p.telemetry_on_request
        self._next_sim = {k: 0.0 for k in self.rates_hz}
        self._next_wall = {k: now for k in self.rates_hz}

    # --- messages ----------------------------------------------------------------------------
    def heartbeat(self):
        """The HEARTBEAT of the current state (type, autopilot, base_mode flags, custom mode)."""
        v, p = self.v, self.v.p
        if p.is_ardupilot:
            base = ap.base_mode(p.vehicle, v.mode, v.armed)
            # ArduPilot: ACTIVE only in the air
            status = m.MAV_STATE_ACTIVE if v.armed and v.flight.body.airborne else m.MAV_STATE_STANDBY
        else:
            base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if v.armed:
                base |= m.MAV_MODE_FLAG_SAFETY_ARMED
            if v.mode == "AUTO":
                base |= m.MAV_MODE_FLAG_AUTO_ENABLED | m.MAV_MODE_FLAG_GUIDED_ENABLED \
                    | m.MAV_MODE_FLAG_STABILIZE_ENABLED
            status = m.MAV_STATE_ACTIVE if v.armed else m.MAV_STATE_STANDBY
        return m.MAVLink_heartbeat_message(p.mav_type, p.autopilot, base, p.custom_mode(v.mode),
                                           status, MAVLINK_XML_VERSION)

    def autopilot_version(self):
        """AUTOPILOT_VERSION with MISSION_INT, MAVLINK2, FENCE, RALLY and COMMAND_INT."""
        ver = _version_word(*FIRMWARE_VERSION["ardupilot" if self.v.p.is_ardupilot else "px4"])
        return m.MAVLink_autopilot_version_message(
            CAPABILITIES, ver, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, VENDOR_ID, PRODUCT_ID,
            UID_BASE | self.v.sysid, [0] * 18)

    def global_position_int(self):
        """GLOBAL_POSITION_INT of the current flight state (degE7, mm, cm/s NED, cdeg)."""
        b = self.v.flight.body
        lat, lon, alt = b.geodetic()
        ve, vn = b.ground_velocity()
        hdg = int(round(math.degrees(b.heading_rad) * 100)) % 36000
        return m.MAVLink_global_position_int_message(
            self.v.time_boot_ms(), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((alt - self.v.home[2]) * 1000), round(vn * 100), round(ve * 100),
            round(-b.vz_m_s * 100), hdg)

    def airspeed_m_s(self) -> float:
        """What VFR_HUD reports as airspeed (m/s): a plane's indicated airspeed, a generic
        vehicle's airspeed (both with the gust not yet taken up), a copter's ground speed."""
        f = self.v.flight
        b = f.body
        if f.params.kind == "copter":
            return b.ground_speed_m_s
        ue, un = f.air.unfelt
        v = b.speed_m_s - (ue * math.sin(b.heading_rad) + un * math.cos(b.heading_rad))
        return max(v, 0.0) / (tas_per_eas(b.home[2] + b.height_m) if f.params.kind == "plane" else 1.0)

    def vfr_hud(self):
        """VFR_HUD: airspeed (:meth:`airspeed_m_s`) and ground speed m/s, heading deg,
        altitude m AMSL, climb m/s."""
        b = self.v.flight.body
        _, _, alt = b.geodetic()
        hdg = int(round(math.degrees(b.heading_rad))) % 360
        thr = ARMED_THROTTLE_PCT if self.v.armed else 0
        return m.MAVLink_vfr_hud_message(self.airspeed_m_s(), b.ground_speed_m_s, hdg, thr, alt,
                                         b.vz_m_s)

    def wind(self):
        """WIND (ArduPilot): the wind estimate, direction it blows from (deg, -180..180), speed
        m/s, speed_z m/s (down; the estimate has none).  A copter estimates none."""
        f = self.v.flight
        we, wn = (0.0, 0.0) if f.params.kind == "copter" else f.air.estimate
        return WindMessage(math.degrees(math.atan2(-we, -wn)), math.hypot(we, wn), 0.0)

    def mission_current(self):
        """MISSION_CURRENT: seq, total items, mission_state, mission_mode (after ArduPlane's RTL
        at the end of its mission still COMPLETE)."""
        v = self.v
        n = len(v.mission.store[MISSION])
        total = ap.mission_total(n) if v.p.is_ardupilot else n
        f = v.flight
        if n == 0:
            state = m.MISSION_STATE_NO_MISSION
        elif (f.complete and f.items) or v.autopilot.ended_in_rtl():
            state = m.MISSION_STATE_COMPLETE
        elif f.active:
            state = m.MISSION_STATE_ACTIVE
        elif f.items:
            state = m.MISSION_STATE_PAUSED
        else:
            state = m.MISSION_STATE_NOT_STARTED
        return m.MAVLink_mission_current_message(v.mission.current_seq, total, state,
                                                 int(v.mode == "AUTO"))

    def home_position(self):
        """HOME_POSITION (degE7, mm AMSL)."""
        lat, lon, alt = self.v.home_int()
        return m.MAVLink_home_position_message(lat, lon, round(alt * 1000), 0, 0, 0,
                                               [1, 0, 0, 0], 0, 0, 0, 0)

    def builder(self, msg_id: int):
        """The builder of message ``msg_id`` for REQUEST_MESSAGE, or None."""
        return {m.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
                m.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
                MSG_POS: self.global_position_int, MSG_CUR: self.mission_current,
                MSG_HUD: self.vfr_hud, m.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
                MSG_WIND: self.wind if self.v.p.is_ardupilot else None}.get(msg_id)

    # --- streams -----------------------------------------------------------------------------
    def request_data_stream(self, msg) -> None:
        """REQUEST_DATA_STREAM: start (at its rate, if given) or stop every stream."""
        if msg.start_stop:
            self.streaming = True
            if msg.req_message_rate > 0:
                for k in self.rates_hz:
                    self.rates_hz[k] = float(msg.req_message_rate)
        else:
            self.streaming = False

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL (-1 stops, 0 the default rate); the COMMAND_ACK result."""
        if msg_id not in self.rates_hz:
            return m.MAV_RESULT_UNSUPPORTED
        if interval_us < 0:
            self.rates_hz[msg_id] = 0.0
        elif interval_us == 0:
            self.rates_hz[msg_id] = DEFAULT_RATES_HZ[msg_id] or 1.0
        else:
            self.rates_hz[msg_id] = 1e6 / interval_us
        self.streaming = True
        return m.MAV_RESULT_ACCEPTED

    def tick(self, now: float) -> None:
        """Send what is due at the vehicle's simulated time (and allowed at ``now``)."""
        if not self.streaming:
            return
        sim_s = self.v.sim_s
        for mid, hz in self.rates_hz.items():
            if hz <= 0 or sim_s + 1e-9 < self._next_sim[mid] or now < self._next_wall[mid]:
                continue
            period = 1.0 / hz
            nxt = self._next_sim[mid] + period  # keep the average rate despite step quantisation
            self._next_sim[mid] = nxt if nxt > sim_s else sim_s + period
            self._next_wall[mid] = now + 1.0 / self.max_wall_rate_hz
            self.v.send(self.global_position_int() if mid == MSG_POS else
                        self.vfr_hud() if mid == MSG_HUD else
                        self.wind() if mid == MSG_WIND else self.mission_current())
