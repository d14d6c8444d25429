"""Mission items that show what ArduPilot stores of every command it takes (for the contract
tests of ap_mission on mock and real SITL, and bench/stored_form_probe.py).

Each command of ``ap_mission.RULES`` appears with params that exercise its storage: fractions,
negatives, values past the width of the field, x / y / z set on commands that have no location,
and each frame family.  No NaN or infinity (those are refusals: ``REFUSED``).
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as AP

import ap_mission
from gcs.mission.items import MissionItem

LAT, LON = -353632621, 1491652374
REL, ABS, TER = (AP.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, AP.MAV_FRAME_GLOBAL_INT,
                 AP.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
_FRAMES = (REL, ABS, TER, AP.MAV_FRAME_GLOBAL_RELATIVE_ALT, AP.MAV_FRAME_MISSION)
# param sets that show the storage (fractions, negatives, past 255 / 65535, large floats)
_PARAMS = [(2.7, 87.77, 3.3, 45.6), (-20.5, 300.25, -70.6, 1.0), (0.5, -1.5, 1000.4, -2.0),
           (70000.9, 12.5, 256.7, 0.4), (3.0, 2.0, -1.0, 7.0)]


def every_command(build: str) -> list[MissionItem]:
    """Home, then each command this build stores, each with a different param set and frame;
    the located ones a little apart; x / y / z given to the rest too (most are not kept)."""
    items = [MissionItem(0, ABS, AP.MAV_CMD_NAV_WAYPOINT, 1, 1, 0.0, 0.0, 0.0, 0.0, LAT, LON, 584.0)]
    for k, cmd in enumerate(sorted(c for c in ap_mission.RULES if ap_mission.known(c, build))):
        p = _PARAMS[k % len(_PARAMS)]
        if cmd == AP.MAV_CMD_DO_JUMP:
            p = (1.0, 2.0, 0.0, 0.0)  # a target that exists (0 or past the end: refused)
        frame = _FRAMES[k % len(_FRAMES)]
        if ap_mission.has_location(cmd) and frame == AP.MAV_FRAME_MISSION:
            frame = REL
        seq = len(items)
        items.append(MissionItem(seq, frame, cmd, 0, k % 2, *map(float, p), LAT + 1000 * seq,
                                 LON - 700 * seq - 3, 30.0 + 1.234567 * seq * (-1) ** seq))
    for cmd, p, x, y, z in _EXTRA:
        if ap_mission.known(cmd, build):
            items.append(MissionItem(len(items), REL, cmd, 0, 1, *map(float, p), x, y, z))
    return items


# the packed and converted commands again, at the edges of their storage
_W = AP
_EXTRA = [
    (_W.MAV_CMD_NAV_LOITER_TURNS, (0.5, 0, 1000.4, 1), LAT, LON, 10.0),
    (_W.MAV_CMD_NAV_LOITER_TURNS, (-3, 0, -300, 0), LAT, LON, 10.0),
    (_W.MAV_CMD_NAV_LOITER_TURNS, (300.5, 0, 255.9, 0.5), LAT, LON, 10.0),
    (_W.MAV_CMD_NAV_WAYPOINT, (65537.5, 300, -20, 0), LAT, LON, 82999.99),
    (_W.MAV_CMD_NAV_LAND, (-1, 0, 0, -1e-9), LAT, LON, -0.019),
    (_W.MAV_CMD_NAV_LAND, (0, 0, 0, -0.5), 900000001, -1800000000, 0.0),
    (_W.MAV_CMD_NAV_LOITER_UNLIM, (0, 0, -80.4, 0), LAT, LON, 60.0),
    (_W.MAV_CMD_NAV_LOITER_TO_ALT, (0, -70000, 0, 2), LAT, LON, 60.0),
    (_W.MAV_CMD_DO_ENGINE_CONTROL, (1, 0.1, 2.345, 3), 5, 6, 7.0),
    (_W.MAV_CMD_NAV_PAYLOAD_PLACE, (2.345, 0, 0, 0), LAT, LON, 5.0),
    (_W.MAV_CMD_NAV_ATTITUDE_TIME, (10, 200, -95, 400), -5, 70000, 1.0),
    (_W.MAV_CMD_NAV_ATTITUDE_TIME, (-10, -179.5, 89.9, -180), 70000, 0, 1.0),
    (_W.MAV_CMD_NAV_SCRIPT_TIME, (3, 300, 1.2345, 70000), 70000, -5, 3.0),
    (_W.MAV_CMD_DO_DIGICAM_CONFIGURE, (1, 70000, 2.5, 100), 300, -1, 2.5),
    (_W.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, (-20.5, 190, 5, -5), 513, 0, 300.7),
    (_W.MAV_CMD_DO_MOUNT_CONTROL, (1, 2, 3, 4), 5, 6, 7.0),
    (_W.MAV_CMD_CONDITION_YAW, (-90, 10, -1, 1), 0, 0, 0.0),
]


def _one(cmd, frame=REL, p=(0.0, 0.0, 0.0, 0.0), x=LAT, y=LON, z=50.0):
    return MissionItem(1, frame, cmd, 0, 1, *map(float, p), x, y, float(z))


#: (name, item at seq 1 of a 2-item upload, builds it applies to, the MAV_MISSION_RESULT)
REFUSED = [
    ("nan param1 of a waypoint", _one(AP.MAV_CMD_NAV_WAYPOINT, p=(math.nan, 0, 0, 0)),
     ("copter", "plane"), AP.MAV_MISSION_INVALID_PARAM1),
    ("nan param3 of RTL", _one(AP.MAV_CMD_NAV_RETURN_TO_LAUNCH, p=(0, 0, math.nan, 0)),
     ("copter", "plane"), AP.MAV_MISSION_INVALID_PARAM3),
    ("spline waypoint on Plane", _one(AP.MAV_CMD_NAV_SPLINE_WAYPOINT), ("plane",),
     AP.MAV_MISSION_UNSUPPORTED),
    ("a command AP_Mission does not store", _one(AP.MAV_CMD_DO_SET_MODE), ("copter", "plane"),
     AP.MAV_MISSION_UNSUPPORTED),
    ("a waypoint in a local frame", _one(AP.MAV_CMD_NAV_WAYPOINT, frame=AP.MAV_FRAME_LOCAL_NED),
     ("copter", "plane"), AP.MAV_MISSION_UNSUPPORTED_FRAME),
    ("a waypoint at 83 km", _one(AP.MAV_CMD_NAV_WAYPOINT, z=83000.0), ("copter", "plane"),
     AP.MAV_MISSION_INVALID_PARAM7),
    ("a latitude past 90 deg", _one(AP.MAV_CMD_NAV_WAYPOINT, x=900000100), ("copter", "plane"),
     AP.MAV_MISSION_INVALID_PARAM5_X),
    ("a DO_JUMP to item 0", _one(AP.MAV_CMD_DO_JUMP, p=(0, 1, 0, 0)), ("copter", "plane"),
     AP.MAV_MISSION_ERROR),
]
