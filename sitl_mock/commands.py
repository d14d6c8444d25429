"""How a mock vehicle answers a command: COMMAND_LONG / COMMAND_INT in, one COMMAND_ACK out.

Each command has a handler giving the ACK's result, and for some what the vehicle does right
after the ACK (a mode change, the message asked for, a reboot), so the messages go out in the
order the real vehicle sends them.  Commands: COMPONENT_ARM_DISARM, MISSION_START, DO_SET_MODE,
REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES, SET_MESSAGE_INTERVAL, DO_CHANGE_SPEED,
DO_REPOSITION (ArduPilot), DO_SET_MISSION_CURRENT, DO_SET_HOME (in the air too, as ArduCopter
and ArduPlane SITL 4.7 accept it), PREFLIGHT_REBOOT_SHUTDOWN; any other is UNSUPPORTED.
"""
from __future__ import annotations

from typing import Callable

from ._mav import mavlink2 as m
from .items import MISSION

A = m.MAV_RESULT_ACCEPTED
#: A reboot from the ground keeps the vehicle down this long (vehicle seconds).
REBOOT_DOWNTIME_S = 0.5
#: A boolean command param (1 / 0: arm / disarm, "here" of DO_SET_HOME) counts as 1 from this.
PARAM_TRUE_FROM = 0.5


class Commands:
    """The command handlers of ``vehicle`` (its p, armed, flight, mission, telemetry,
    autopilot, send, set_home, reboot)."""

    def __init__(self, vehicle):
        self.v = vehicle
        self._handlers: dict[int, Callable] = {
            m.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            m.MAV_CMD_MISSION_START: self._mission_start,
            m.MAV_CMD_DO_SET_MODE: self._set_mode,
            m.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: self._capabilities,
            m.MAV_CMD_SET_MESSAGE_INTERVAL: self._interval,
            m.MAV_CMD_DO_CHANGE_SPEED: self._change_speed,
            m.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_current,
            m.MAV_CMD_DO_SET_HOME: self._set_home,
            m.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: self._reboot,
        }
        if vehicle.p.is_ardupilot:
            self._handlers[m.MAV_CMD_DO_REPOSITION] = self._reposition

    def on_message(self, msg, src, now: float) -> None:
        """A COMMAND_LONG or COMMAND_INT (param5/6 of COMMAND_INT: degE7 in global frames)."""
        if msg.get_msgId() == m.MAVLINK_MSG_ID_COMMAND_LONG:
            p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
        else:
            glob = msg.frame != m.MAV_FRAME_MISSION
            p = [msg.param1, msg.param2, msg.param3, msg.param4,
                 msg.x * 1e-7 if glob else float(msg.x), msg.y * 1e-7 if glob else float(msg.y), msg.z]
        self.handle(src, int(msg.command), p, now)

    def handle(self, src, cmd: int, p: list, now: float) -> None:
        """Run command ``cmd`` (params 1..7 as ``p``) from ``src`` and ACK it."""
        handler = self._handlers.get(cmd)
        answer = handler(p, now) if handler is not None else m.MAV_RESULT_UNSUPPORTED
        result, then = answer if isinstance(answer, tuple) else (answer, None)
        self.v.send(m.MAVLink_command_ack_message(cmd, result, 0, 0, src[0], src[1]))
        if then is not None:
            then()

    # --- handlers: each gives the result, or (result, what follows the ACK) ------------------
    def _arm_disarm(self, p, now):
        return self.v.autopilot.arm() if p[0] >= PARAM_TRUE_FROM else self.v.autopilot.disarm(p[1])

    def _mission_start(self, p, now):
        v = self.v
        if not v.armed or not v.mission.store[MISSION]:
            return m.MAV_RESULT_DENIED
        first = int(p[0])

        def start():
            v.mode = "AUTO"
            v.autopilot.start_mission(first if first > 0 else v.autopilot.first_nav_seq())
        return A, start

    def _set_mode(self, p, now):
        v = self.v
        name = v.p.mode_from_command(p[0], p[1], p[2])
        if name is not None and v.autopilot.mode_refused(name):
            return m.MAV_RESULT_FAILED
        if name is None:
            return m.MAV_RESULT_DENIED
        return A, lambda: v.autopilot.set_mode(name)

    def _request_message(self, p, now):
        v = self.v
        mid = int(p[0])
        build = v.telemetry.builder(mid)
        if build is None:
            return m.MAV_RESULT_UNSUPPORTED
        if mid == m.MAVLINK_MSG_ID_HOME_POSITION and not v.mission.home_valid:
            return A  # as ArduPilot: no HOME_POSITION before home is set
        return A, lambda: v.send(build())

    def _capabilities(self, p, now):
        return A, lambda: self.v.send(self.v.telemetry.autopilot_version())

    def _interval(self, p, now):
        return self.v.telemetry.set_interval(int(p[0]), p[1])

    def _change_speed(self, p, now):
        # as ArduPilot: the mission's speed rules (Copter up to its top speed, Plane an
        # airspeed within its limits); a speed it cannot take is FAILED
        return A if self.v.flight.change_speed(int(p[0]), float(p[1])) else m.MAV_RESULT_FAILED

    def _reposition(self, p, now):
        return self.v.autopilot.reposition(p)

    def _set_current(self, p, now):
        return A if self.v.mission.set_current(int(p[0])) else m.MAV_RESULT_DENIED

    def _set_home(self, p, now):
        v = self.v
        if p[0] >= PARAM_TRUE_FROM:  # param1 1: here
            lat, lon, alt = v.flight.body.geodetic()
        else:
            lat, lon, alt = p[4], p[5], p[6]
        v.set_home((lat, lon, alt))
        return A

    def _reboot(self, p, now):
        v = self.v
        if v.armed or int(p[0]) != m.REBOOT_SHUTDOWN_ACTION_REBOOT:
            return m.MAV_RESULT_DENIED
        return A, lambda: v.reboot(now, REBOOT_DOWNTIME_S)
