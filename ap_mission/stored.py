"""A mission item as ArduPilot stores it: accepted or refused (with ArduPilot's own
MAV_MISSION_RESULT), and what a download then reports.

The items are any frozen dataclass with MISSION_ITEM_INT's field names (``frame``,
``command``, ``param1``..``param4``, ``x``, ``y``, ``z``, ``autocontinue``...): the ground
station's ``gcs.mission.items.MissionItem`` and the mock's ``sitl_mock.items.Item`` both are.
"""
from __future__ import annotations

import math
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as AP

from .cnum import f32, mulf
from .commands import RULES

COPTER, PLANE = "copter", "plane"

#: LOCATION_ALT_MAX_M (AP_Common/Location.h): |z| must stay below it
ALT_MAX_M = 83000.0
# check_lat / check_lng (AP_Math/location.cpp): |lat| <= 90 * 1e7, compared in float32 (ArduPilot
# builds with -fsingle-precision-constant), so a degE7 latitude up to 90.0000032 deg passes [SITL]
_LAT_MAX_E7, _LON_MAX_E7 = f32(90 * 1e7), f32(180 * 1e7)

_ABSOLUTE = frozenset({AP.MAV_FRAME_MISSION, AP.MAV_FRAME_GLOBAL, AP.MAV_FRAME_GLOBAL_INT})
_RELATIVE = frozenset({AP.MAV_FRAME_GLOBAL_RELATIVE_ALT, AP.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
_TERRAIN = frozenset({AP.MAV_FRAME_GLOBAL_TERRAIN_ALT, AP.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
_INVALID_PARAM = (AP.MAV_MISSION_INVALID_PARAM1, AP.MAV_MISSION_INVALID_PARAM2,
                  AP.MAV_MISSION_INVALID_PARAM3, AP.MAV_MISSION_INVALID_PARAM4)
#: command ids 0 and 1 mark 16-bit command ids in storage: refused as INVALID
_RESERVED = frozenset({0, 1})


def has_location(command: int) -> bool:
    """Does ArduPilot keep this command's x / y / z / frame as a location
    (``AP_Mission::stored_in_location``)?  Any other command's frame reads back 0."""
    rule = RULES.get(command)
    return rule is not None and rule.location


def known(command: int, build: str = COPTER) -> bool:
    """Does this ArduPilot build store ``command`` in a mission at all?"""
    rule = RULES.get(command)
    return rule is not None and build not in rule.refused_by


def refusal(item, build: str = COPTER, count: int | None = None) -> int:
    """``MAV_MISSION_ACCEPTED``, or the MAV_MISSION_RESULT ArduPilot answers an upload that
    sends ``item`` with (the upload then ends): a NaN or infinite param where the command takes
    none (INVALID_PARAM1..4), a reserved id (INVALID), a command this build does not store
    (UNSUPPORTED), a location outside the globe or above 83 km (INVALID_PARAM5_X / 6_Y / 7), a
    frame a location cannot have (UNSUPPORTED_FRAME); with ``count`` (items in the upload) a
    DO_JUMP to item 0 or past the end (ERROR, from the mission protocol's own check)."""
    rule = RULES.get(item.command)
    params = (item.param1, item.param2, item.param3, item.param4)
    for k, v in enumerate(params, start=1):
        v = f32(v)
        if math.isinf(v) or (math.isnan(v) and not (rule is not None and k in rule.nan_ok)):
            return _INVALID_PARAM[k - 1]
    if item.command in _RESERVED:
        return AP.MAV_MISSION_INVALID
    if rule is None or build in rule.refused_by:
        return AP.MAV_MISSION_UNSUPPORTED
    if rule.location:
        if f32(abs(int(item.x))) > _LAT_MAX_E7:
            return AP.MAV_MISSION_INVALID_PARAM5_X
        if f32(abs(int(item.y))) > _LON_MAX_E7:
            return AP.MAV_MISSION_INVALID_PARAM6_Y
        z = f32(item.z)
        if math.isnan(z) or abs(z) >= ALT_MAX_M:
            return AP.MAV_MISSION_INVALID_PARAM7
        if item.frame not in _ABSOLUTE | _RELATIVE | _TERRAIN:
            return AP.MAV_MISSION_UNSUPPORTED_FRAME
    if count is not None and item.command == AP.MAV_CMD_DO_JUMP:
        target = rule.keep(params, item.x, item.y, item.z, build)[0]
        if target == 0 or target >= count:
            return AP.MAV_MISSION_ERROR
    return AP.MAV_MISSION_ACCEPTED


def _alt_cm(z: float) -> int:
    """``alt = packet.z * 100.0f`` into Location's int32 centimetres (toward zero)."""
    return math.trunc(mulf(z, 100.0))


def stored_alt(z: float) -> float:
    """An altitude (m) as a location keeps it and a download reports it: whole centimetres
    toward zero, times 0.01f."""
    return mulf(float(_alt_cm(z)), 0.01)


def stored(item, build: str = COPTER):
    """``item`` as a download from ArduPilot ``build`` reports it after storing it (the item
    must be accepted: see :func:`refusal`): params through their storage types, x / y / z and
    the frame kept as a location (frame 0 absolute, 3 relative, 10 above terrain; the altitude
    in whole centimetres) or reported as 0 (frame 0), autocontinue 1.  ``seq``, ``current`` and
    ``mission_type`` are left as they are: ArduPilot reports item 0 as its own home and flags
    the current item itself."""
    rule = RULES[item.command]
    params = (item.param1, item.param2, item.param3, item.param4)
    p1, p2, p3, p4, x, y, z = rule.keep(params, item.x, item.y, item.z, build)
    frame = AP.MAV_FRAME_GLOBAL
    if rule.location:
        x, y = int(item.x), int(item.y)
        z = stored_alt(item.z)
        if item.frame in _TERRAIN:
            frame = AP.MAV_FRAME_GLOBAL_TERRAIN_ALT
        elif item.frame in _RELATIVE:
            frame = AP.MAV_FRAME_GLOBAL_RELATIVE_ALT
    return replace(item, frame=frame, param1=f32(p1), param2=f32(p2), param3=f32(p3),
                   param4=f32(p4), x=int(x), y=int(y), z=f32(z), autocontinue=1)


def result_name(result: int) -> str:
    """``MAV_MISSION_UNSUPPORTED`` for 3 (pymavlink's name of a MAV_MISSION_RESULT)."""
    e = AP.enums["MAV_MISSION_RESULT"].get(result)
    return e.name if e is not None else f"MAV_MISSION_RESULT {result}"
