"""The telemetry messages a mock vehicle sends, built from its state (a mixin of MockVehicle).

Units as MAVLink wants them: degE7, mm, cm/s NED, centidegrees; VFR_HUD in m/s, deg, m.
"""
from __future__ import annotations

import math

from . import ardupilot as ap
from ._mav import mavlink2 as m
from .mission import MISSION

CAPABILITIES = (m.MAV_PROTOCOL_CAPABILITY_MISSION_INT | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
                | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT)


class TelemetryMixin:
    """Message builders; the vehicle provides p, armed, mode, flight, mission, home, sysid."""

    def heartbeat(self):
        """The HEARTBEAT message of the current state (fixed wing; armed flag; custom mode)."""
        if self.p.is_ardupilot:
            base = ap.base_mode(self.p.vehicle, self.mode, self.armed)
        else:
            base = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            if self.armed:
                base |= m.MAV_MODE_FLAG_SAFETY_ARMED
            if self.mode == "AUTO":
                base |= m.MAV_MODE_FLAG_AUTO_ENABLED | m.MAV_MODE_FLAG_GUIDED_ENABLED \
                    | m.MAV_MODE_FLAG_STABILIZE_ENABLED
        status = m.MAV_STATE_ACTIVE if self.armed else m.MAV_STATE_STANDBY
        if self.p.is_ardupilot:  # ArduPilot: ACTIVE only in the air
            status = m.MAV_STATE_ACTIVE if self.armed and self.flight.airborne \
                else m.MAV_STATE_STANDBY
        return m.MAVLink_heartbeat_message(self.p.mav_type, self.p.autopilot, base,
                                           self.p.custom_mode(self.mode), status, 3)

    def autopilot_version(self):
        """AUTOPILOT_VERSION with MISSION_INT, MAVLINK2, FENCE, RALLY and COMMAND_INT."""
        ver = (4 << 24 | 6 << 16 | 0 << 8 | 255) if self.p.name == "ardupilot" \
            else (1 << 24 | 15 << 16 | 0 << 8 | 255)
        return m.MAVLink_autopilot_version_message(
            CAPABILITIES, ver, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x1209, 0x5741,
            0x4D4F434B00000000 | self.sysid, [0] * 18)

    def global_position_int(self):
        """GLOBAL_POSITION_INT of the current flight state (degE7, mm, cm/s NED, cdeg)."""
        f = self.flight
        lat, lon, alt = f.geodetic()
        vn = f.speed_mps * math.cos(f.heading_rad)
        ve = f.speed_mps * math.sin(f.heading_rad)
        hdg = int(round(math.degrees(f.heading_rad) * 100)) % 36000
        return m.MAVLink_global_position_int_message(
            self.time_boot_ms(), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round((alt - self.home[2]) * 1000), round(vn * 100), round(ve * 100),
            round(-f.vz_mps * 100), hdg)

    def vfr_hud(self):
        """VFR_HUD: speeds m/s (the mock has no wind: airspeed = ground speed), heading deg,
        altitude m AMSL, climb m/s."""
        f = self.flight
        _, _, alt = f.geodetic()
        hdg = int(round(math.degrees(f.heading_rad))) % 360
        thr = 0 if not self.armed else 50
        return m.MAVLink_vfr_hud_message(f.speed_mps, f.speed_mps, hdg, thr, alt, f.vz_mps)

    def mission_current(self):
        """MISSION_CURRENT: seq, total items, mission_state, mission_mode."""
        n = len(self.mission.store[MISSION])
        total = ap.mission_total(n) if self.p.is_ardupilot else n
        if n == 0:
            state = m.MISSION_STATE_NO_MISSION
        elif self.flight.complete and self.flight.items:
            state = m.MISSION_STATE_COMPLETE
        elif self.flight.active:
            state = m.MISSION_STATE_ACTIVE
        elif self.flight.items:
            state = m.MISSION_STATE_PAUSED
        else:
            state = m.MISSION_STATE_NOT_STARTED
        return m.MAVLink_mission_current_message(self.mission.current_seq, total, state,
                                                 1 if self.mode == "AUTO" else 0)

    def home_position(self):
        """HOME_POSITION (degE7, mm AMSL)."""
        lat, lon, alt = self._home_int()
        return m.MAVLink_home_position_message(lat, lon, round(alt * 1000), 0, 0, 0,
                                               [1, 0, 0, 0], 0, 0, 0, 0)
