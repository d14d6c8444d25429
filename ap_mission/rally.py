"""What ArduPilot keeps of a rally point (MAV_MISSION_TYPE_RALLY): accepted or refused, and what a
download then reports.

Derived from ``libraries/GCS_MAVLink/MissionItemProtocol_Rally.cpp`` (commit 2598e9d4): each item
becomes a ``RallyLocation`` (latitude / longitude degE7, the altitude a whole ``int16_t`` of
metres, its frame: absolute, above home or above terrain) and is rebuilt from it on download as
NAV_RALLY_POINT in the frame without ``_INT``, params 0, autocontinue 0.  Refused: another command
(UNSUPPORTED), a latitude / longitude off the globe (INVALID_PARAM5_X / PARAM6_Y), an altitude
outside int16 (INVALID_PARAM7), a frame that is not global (UNSUPPORTED_FRAME).  Item 0 is a
rally point like any other (no home).
"""
from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as AP

from .cnum import i16

#: the frame a download reports, by the frame uploaded
FRAME_KEPT = {AP.MAV_FRAME_GLOBAL: AP.MAV_FRAME_GLOBAL, AP.MAV_FRAME_GLOBAL_INT: AP.MAV_FRAME_GLOBAL,
              AP.MAV_FRAME_GLOBAL_RELATIVE_ALT: AP.MAV_FRAME_GLOBAL_RELATIVE_ALT,
              AP.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: AP.MAV_FRAME_GLOBAL_RELATIVE_ALT,
              AP.MAV_FRAME_GLOBAL_TERRAIN_ALT: AP.MAV_FRAME_GLOBAL_TERRAIN_ALT,
              AP.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: AP.MAV_FRAME_GLOBAL_TERRAIN_ALT}
_LAT_E7, _LON_E7 = 90 * 10**7, 180 * 10**7
_I16 = (-32768, 32767)


def rally_refusal(item) -> int:
    """``MAV_MISSION_ACCEPTED`` or ArduPilot's answer to one rally item."""
    if item.command != AP.MAV_CMD_NAV_RALLY_POINT:
        return AP.MAV_MISSION_UNSUPPORTED
    if abs(int(item.x)) > _LAT_E7:
        return AP.MAV_MISSION_INVALID_PARAM5_X
    if abs(int(item.y)) > _LON_E7:
        return AP.MAV_MISSION_INVALID_PARAM6_Y
    if not (item.z == item.z and _I16[0] <= item.z <= _I16[1]):
        return AP.MAV_MISSION_INVALID_PARAM7
    if item.frame not in FRAME_KEPT:
        return AP.MAV_MISSION_UNSUPPORTED_FRAME
    return AP.MAV_MISSION_ACCEPTED


def rally_stored(item):
    """A rally item as a download from ArduPilot reports it (the item must be accepted): the
    altitude truncated to whole metres."""
    return replace(item, frame=FRAME_KEPT[item.frame], param1=0.0, param2=0.0, param3=0.0, param4=0.0,
                   z=float(i16(item.z)), autocontinue=0, current=0)
