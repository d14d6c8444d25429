"""What ArduPilot keeps of a fence item (MAV_MISSION_TYPE_FENCE): accepted or refused, and what a
download then reports.

Derived from ``libraries/GCS_MAVLink/MissionItemProtocol_Fence.cpp`` (each item converted into an
``AC_PolyFenceItem``, and rebuilt from it on download) and ``libraries/AC_Fence/
AC_PolyFence_loader.cpp`` (``validate_fence`` when the upload completes, the storage of circles
and polygons), commit 2598e9d4.  A fence item keeps its command, its latitude / longitude
(degE7) and one number: a circle's radius (float, metres) or a polygon vertex's vertex count
(a byte); a download reports frame 0, z 0, params 2-4 0 and autocontinue 0.  Item 0 is an item
like any other (no home).
"""
from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as AP

from .cnum import f32, u8

_GLOBAL = frozenset({AP.MAV_FRAME_GLOBAL, AP.MAV_FRAME_GLOBAL_INT, AP.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                     AP.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, AP.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                     AP.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})
POLYGONS = frozenset({AP.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                      AP.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION})
CIRCLES = frozenset({AP.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, AP.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION})
FENCE_COMMANDS = POLYGONS | CIRCLES | {AP.MAV_CMD_NAV_FENCE_RETURN_POINT}
_LAT_MAX_E7, _LON_MAX_E7 = f32(90 * 1e7), f32(180 * 1e7)


def fence_refusal(item) -> int:
    """``MAV_MISSION_ACCEPTED`` or ArduPilot's answer to one fence item: a frame that is not a
    global one (UNSUPPORTED_FRAME), not a fence command (UNSUPPORTED), a polygon's vertex count
    above 255 (INVALID_PARAM1)."""
    if item.frame not in _GLOBAL:
        return AP.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command not in FENCE_COMMANDS:
        return AP.MAV_MISSION_UNSUPPORTED
    if item.command in POLYGONS and f32(item.param1) > 255:
        return AP.MAV_MISSION_INVALID_PARAM1
    return AP.MAV_MISSION_ACCEPTED


def fence_problem(items) -> str | None:
    """Why ArduPilot refuses a whole fence when its upload completes (MAV_MISSION_ERROR, with its
    STATUSTEXT), or None: a polygon of fewer than 3 vertices or whose run of vertices is broken,
    a circle of radius not above zero, two return points, a position outside the globe."""
    want, left, returns = None, 0, 0
    for it in items:
        cmd = it.command
        if cmd in POLYGONS:
            n = u8(it.param1)
            if n < 3:
                return f"item {it.seq}: invalid vertex count ({n})"
            if left == 0:
                want, left = (cmd, n), n
            elif (cmd, n) != want:
                return f"item {it.seq}: a vertex of another polygon before polygon {want} ends"
            left -= 1
        elif left:
            return f"item {it.seq}: polygon ends after {want[1] - left} of its {want[1]} vertices"
        elif cmd in CIRCLES and not f32(it.param1) >= 2.0 ** -23:
            return f"item {it.seq}: non-positive circle radius"
        elif cmd == AP.MAV_CMD_NAV_FENCE_RETURN_POINT:
            returns += 1
            if returns > 1:
                return f"item {it.seq}: multiple return points"
        if f32(abs(int(it.x))) > _LAT_MAX_E7 or f32(abs(int(it.y))) > _LON_MAX_E7:
            return f"item {it.seq}: position outside the globe"
    if left:
        return f"the last polygon ends after {want[1] - left} of its {want[1]} vertices"
    return None


def fence_stored(item):
    """A fence item as a download from ArduPilot reports it (the item must be accepted)."""
    if item.command in POLYGONS:
        p1 = float(u8(item.param1))
    elif item.command in CIRCLES:
        p1 = f32(item.param1)
    else:
        p1 = 0.0
    return replace(item, frame=AP.MAV_FRAME_GLOBAL, param1=p1, param2=0.0, param3=0.0, param4=0.0,
                   z=0.0, autocontinue=0, current=0)
