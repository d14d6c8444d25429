"""The short transfers: clear the mission, set the current item, ask for the home position.

Pure: fed messages and times (seconds of an injected clock), returns the messages to send.
"""
from __future__ import annotations

from ..mission.items import MissionItem
from ..dialect import MAV
from .results import UploadResult, result_from_ack
from .transfer import Transfer, mission_type_of, src_of, to_us

__all__ = ["ClearOp", "SetCurrentOp", "HomeOp"]


class ClearOp(Transfer):
    """MISSION_CLEAR_ALL until a MISSION_ACK comes (re-sent on timeout, bounded)."""

    name = "clear"

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._msg()]

    def _msg(self):
        return MAV.MAVLink_mission_clear_all_message(self.sysid, self.comp, self.mission_type)

    def on_message(self, msg, now):
        if self.done or not self._mine(msg) or msg.get_type() != "MISSION_ACK":
            return []
        if not to_us(msg):
            return []
        self._progress(now)
        res = result_from_ack(int(msg.type))
        return self._finish(res, "mission cleared" if res.ok else f"clear: {res.value}")

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if not self._retry_allowed(now):
            return self._finish(UploadResult.TIMEOUT, "no MISSION_ACK to MISSION_CLEAR_ALL")
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._msg()]


class SetCurrentOp(Transfer):
    """MISSION_SET_CURRENT(seq) until MISSION_CURRENT reports that seq."""

    name = "set current"

    def __init__(self, sysid, seq: int, settings, rtt=None):
        super().__init__(sysid, settings, rtt, MAV.MAV_MISSION_TYPE_MISSION)
        self.seq = seq

    def _msg(self):
        return MAV.MAVLink_mission_set_current_message(self.sysid, self.comp, self.seq)

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._msg()]

    def on_message(self, msg, now):
        if self.done or src_of(msg) != (self.sysid, self.comp):
            return []
        kind = msg.get_type()
        if kind == "MISSION_CURRENT" and int(msg.seq) == self.seq:
            self._progress(now)
            return self._finish(UploadResult.ACCEPTED, f"current item is {self.seq}")
        if kind == "MISSION_ACK" and int(msg.type) != MAV.MAV_MISSION_ACCEPTED \
                and mission_type_of(msg) == MAV.MAV_MISSION_TYPE_MISSION:
            res = result_from_ack(int(msg.type))
            return self._finish(res, f"set current {self.seq}: {res.value}")
        return []

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if not self._retry_allowed(now):
            return self._finish(UploadResult.TIMEOUT, f"no MISSION_CURRENT {self.seq}")
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._msg()]


class HomeOp(Transfer):
    """Ask for HOME_POSITION (MAV_CMD_REQUEST_MESSAGE, then the older MAV_CMD_GET_HOME_POSITION
    on alternate re-sends) until it comes; ``home`` is then item 0 as ArduPilot reports it
    (MAV_FRAME_GLOBAL, NAV_WAYPOINT, altitude in m AMSL)."""

    name = "home"

    def __init__(self, sysid, settings, rtt=None):
        super().__init__(sysid, settings, rtt, MAV.MAV_MISSION_TYPE_MISSION)
        self.home: MissionItem | None = None

    def _msg(self):
        if self.retries % 2:
            return MAV.MAVLink_command_long_message(
                self.sysid, self.comp, MAV.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0)
        return MAV.MAVLink_command_long_message(
            self.sysid, self.comp, MAV.MAV_CMD_REQUEST_MESSAGE, 0,
            MAV.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)

    def start(self, now):
        self._progress_at = now
        self._arm(now, fresh=True)
        return [self._msg()]

    def on_message(self, msg, now):
        if self.done or src_of(msg) != (self.sysid, self.comp) or msg.get_type() != "HOME_POSITION":
            return []
        self._progress(now)
        self.home = MissionItem(0, MAV.MAV_FRAME_GLOBAL, MAV.MAV_CMD_NAV_WAYPOINT, 0, 1,
                                0.0, 0.0, 0.0, 0.0, int(msg.latitude), int(msg.longitude),
                                int(msg.altitude) / 1000.0)
        return self._finish(UploadResult.ACCEPTED, "home position received")

    def poll(self, now):
        if self.done or now < self.deadline:
            return []
        if self._consecutive >= self.s.min_retries:
            return self._finish(UploadResult.TIMEOUT, "no HOME_POSITION")
        self._retry(now)
        self._arm(now, fresh=False)
        return [self._msg()]
