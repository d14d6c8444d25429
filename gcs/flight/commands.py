"""MAVLink commands of a flight (:mod:`gcs.link.command_op` ops), the start sequence by
autopilot and vehicle type, and the small helpers on missions and homes that
:mod:`gcs.flight.vehicle_run` uses."""
from __future__ import annotations

import math

from ..mission.items import Mission
from ..dialect import MAV
from ..link.command_op import CommandOp, ModeOp, result_name
from ..link.vehicle_state import COPTER_TYPES, kind_of as vehicle_kind  # noqa: F401 (part of this API)


def goal_seq(mission: Mission) -> int:
    """The seq of the mission's last NAV_WAYPOINT (the goal), -1 when there is none."""
    seqs = [it.seq for it in mission.items if it.command == MAV.MAV_CMD_NAV_WAYPOINT]
    return max(seqs) if len(seqs) > 1 or (seqs and seqs[0] != 0) else -1


def takeoff_seq(mission: Mission) -> int:
    """The seq of the mission's NAV_TAKEOFF, -1 when there is none."""
    return next((it.seq for it in mission.items if it.command == MAV.MAV_CMD_NAV_TAKEOFF), -1)


def home_distance_m(a, b) -> tuple[float, float]:
    """(horizontal m, vertical m) between two (lat deg, lon deg, alt m) points (equirectangular:
    centimetre-exact over the few kilometres of a home mismatch)."""
    r = 6378137.0
    dn = math.radians(b[0] - a[0]) * r
    de = math.radians(b[1] - a[1]) * r * math.cos(math.radians(0.5 * (a[0] + b[0])))
    return math.hypot(dn, de), abs(b[2] - a[2])


_Cmd = CommandOp  # one COMMAND_LONG waiting for its ACK (gcs.link.command_op)


def _mode_cmd(sysid, hb, name, confirm=True) -> ModeOp:
    return ModeOp(sysid, hb.type, name, confirm=confirm)


def start_sequence(sysid: int, heartbeat) -> tuple[list[_Cmd], list[_Cmd]]:
    """(commands before the common start, the start itself) for a vehicle by its HEARTBEAT.

    Observed on ArduPilot SITL 4.7: Copter refuses to arm in AUTO and, armed in GUIDED on the
    ground, disarms after DISARM_DELAY (10 s of its time), so GUIDED first, then arm, AUTO and
    MISSION_START back to back at the common start.  Plane arms in AUTO and launches on its
    NAV_TAKEOFF by itself.  Other autopilots (and the mock): arm, MISSION_START.
    """
    arm = _Cmd(sysid, MAV.MAV_CMD_COMPONENT_ARM_DISARM, [1], "arm")
    go = _Cmd(sysid, MAV.MAV_CMD_MISSION_START, [0, 0], "mission start")
    if heartbeat.autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
        kind = vehicle_kind(heartbeat)
        if kind == "copter":
            # the start's AUTO on its ACK alone: a HEARTBEAT wait there eats into DISARM_DELAY
            return [_mode_cmd(sysid, heartbeat, "GUIDED")], [arm, _mode_cmd(sysid, heartbeat, "AUTO", False), go]
        if kind == "plane":
            return [_mode_cmd(sysid, heartbeat, "AUTO")], [arm]
    return [], [arm, go]


_result_name = result_name
