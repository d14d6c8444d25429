"""Watching a vehicle fly a mission started elsewhere (``gcs fly --view``: the operator starts the
uploaded missions from a transmitter or another ground station): its telemetry as the
:class:`gcs.flight.vehicle_run.FlightLog` a flight keeps, nothing commanded but its streams.

:class:`VehicleMonitor` is a :class:`gcs.link.dispatcher.Operation` of one vehicle that never
ends by itself (the dispatcher's ``until`` or a Ctrl-C ends the watch).  It asks the vehicle for
GLOBAL_POSITION_INT at ``rate_hz`` and MISSION_CURRENT at 1 Hz (MAV_CMD_SET_MESSAGE_INTERVAL,
ArduCopter streams nothing unasked) and asks again when no position has come for ``reask_s``
(a rebooted autopilot forgets what it was asked).  Each position goes to ``progress(sysid,
log)``, as a flight's do.  Times: the vehicle's boot clock (``time_boot_ms``); ``start_s`` its
last position before it was first seen armed (until then each position's own time), so times
since the start are 0 on the ground and then the seconds since the vehicle was armed, as the
plan's t (a threat's known_s).
"""
from __future__ import annotations

import math
from typing import Callable

from ..dialect import MAV, mavutil
from ..link.command_op import CommandOp, drive, feed
from ..link.dispatcher import Operation
from ..mission.items import Mission
from .commands import goal_seq, takeoff_seq, vehicle_kind
from .vehicle_run import NO_HEADING, FlightLog

REASK_S = 5.0  # wall s without a position before the streams are asked for again
REBOOT_BACK_S = 2.0  # a position this much older than the last: the vehicle rebooted (less: reordered)


class VehicleMonitor(Operation):
    """The telemetry of vehicle ``sysid`` flying ``mission`` into :attr:`log` (module docstring)."""

    def __init__(self, sysid: int, mission: Mission, progress: Callable[[int, FlightLog], None] | None = None, *,
                 rate_hz: float = 4.0, reask_s: float = REASK_S):
        self.sysid, self.progress, self.rate_hz, self.reask_s = sysid, progress, rate_hz, reask_s
        self.log = FlightLog(sysid, goal_seq(mission), takeoff_seq(mission))
        self.queue: list[CommandOp] = []
        self.refused: list[str] = []  # the stream requests the vehicle refused (it may stream anyway)
        self.last_sample_wall: float | None = None
        self.next_ask = 0.0
        self.boot_offset_s = 0.0  # added to time_boot_ms after a reboot, so the log's time goes on
        self.started = False      # seen armed once: its start time is fixed

    def _ask(self, now: float) -> list:
        self.queue = [CommandOp(self.sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                                [MAV.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 1e6 / self.rate_hz], "position stream"),
                      CommandOp(self.sysid, MAV.MAV_CMD_SET_MESSAGE_INTERVAL,
                                [MAV.MAVLINK_MSG_ID_MISSION_CURRENT, 1e6], "mission item stream", optional=True)]
        self.next_ask = now + self.reask_s
        return self._drive(now)

    def _ended(self, op: CommandOp, now: float) -> None:
        if not op.ok and op.what not in self.refused:
            self.refused.append(op.what)

    def _drive(self, now: float) -> list:
        out = drive(self.queue, now, self._ended)
        head = self.queue[0].deadline if self.queue else math.inf
        self.deadline = min(head, self.next_ask)
        return out

    def start(self, now: float) -> list:
        return self._ask(now)

    def poll(self, now: float) -> list:
        quiet = self.last_sample_wall is None or now - self.last_sample_wall >= self.reask_s
        if not self.queue and now >= self.next_ask:
            if quiet:
                return self._ask(now)
            self.next_ask = self.last_sample_wall + self.reask_s
        return self._drive(now)

    def on_message(self, msg, now: float) -> list:
        t, log = msg.get_type(), self.log
        if t == "COMMAND_ACK":
            feed(self.queue, msg, now, self._ended)
        elif t == "HEARTBEAT" and msg.type != MAV.MAV_TYPE_GCS and msg.autopilot != MAV.MAV_AUTOPILOT_INVALID:
            log.kind = vehicle_kind(msg)
            log.mode, log.armed = mavutil.mode_string_v10(msg), bool(msg.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED)
        elif t == "GLOBAL_POSITION_INT":
            ts = msg.time_boot_ms / 1000.0 + self.boot_offset_s
            last = log.last_time_s
            if last is not None and ts < last:
                if last - ts < REBOOT_BACK_S:
                    return []  # reordered: keep the track monotonic
                self.boot_offset_s += last - ts  # rebooted: its time goes on from where it was
                ts = last
            if log.start_s is None or not log.armed and not self.started:
                log.start_s = ts  # its time 0: the last position before it was first seen armed
            self.started = self.started or log.armed
            log.samples.append((ts, int(msg.lat), int(msg.lon), msg.alt / 1000.0, msg.relative_alt / 1000.0))
            log.heading_deg = None if msg.hdg == NO_HEADING else msg.hdg / 100.0
            self.last_sample_wall = now
            if self.progress is not None:
                self.progress(self.sysid, log)
        elif t == "MISSION_CURRENT":
            log.current_seq = int(msg.seq)
        elif t == "MISSION_ITEM_REACHED":
            log.reached.setdefault(int(msg.seq), log.last_time_s if log.last_time_s is not None else 0.0)
        return self._drive(now) if t == "COMMAND_ACK" else []
