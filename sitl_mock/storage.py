"""How ArduPilot stores mission items, so that a download reads back what the real one does.

Measured on real ArduCopter / ArduPlane SITL (every command and frame our missions use uploaded
with a raw pymavlink client and downloaded again; re-checked by tests/sitl/test_contract_mission.py)
and explained by AP_Mission's 15-byte command storage.
"""
from __future__ import annotations

import struct
from dataclasses import replace

from ._mav import mavlink2 as m

#: Frames reported without the _INT suffix by ArduPilot on download.
NON_INT_FRAME = {m.MAV_FRAME_GLOBAL_INT: m.MAV_FRAME_GLOBAL,
                 m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: m.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: m.MAV_FRAME_GLOBAL_TERRAIN_ALT}


def _int16(v: float) -> float:
    return float(max(-32768, min(32767, int(v)))) if v == v else 0.0


def _clip_u8(v: float) -> int:
    return max(0, min(255, int(v))) if v == v else 0


def _alt_cm(z: float) -> float:
    """Altitude as ArduPilot stores a location: whole centimetres (float32 z * 100 truncated
    toward zero), read back in metres."""
    return int(float(_f32(z)) * 100.0) / 100.0 if z == z else 0.0


def _f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


def ardupilot_stored(it, vehicle: str):
    """``it`` as ArduPilot stores it and a download reads it back (measured on SITL, as in
    AP_Mission's 15-byte storage): frames without _INT (frame 0 for commands without a
    location), altitudes in whole cm, per-command parameters kept in their stored width:

    * NAV_WAYPOINT: Copter keeps param1 (hold, whole s), drops param2..4; Plane keeps param2
      (acceptance) and param3 (pass-by) as whole metres 0..255, drops param1 and param4;
    * LOITER_UNLIM: param3 radius as whole metres (sign = direction); LOITER_TURNS: whole turns and
      radius 0..255 m; LOITER_TIME: param1 whole s, param3 only its direction (+-1);
    * NAV_LAND: param4 reads back 1; DO_CHANGE_SPEED: param1..3 kept, param4 0; DO_JUMP: param1/2
      as int16; RTL: nothing.
    """
    c = it.command
    p = [it.param1, it.param2, it.param3, it.param4]
    location = c not in (m.MAV_CMD_DO_CHANGE_SPEED, m.MAV_CMD_DO_JUMP,
                         m.MAV_CMD_NAV_RETURN_TO_LAUNCH)
    if c == m.MAV_CMD_NAV_WAYPOINT:
        if vehicle == "copter":
            p = [float(max(0, min(65535, int(p[0])))) if p[0] == p[0] else 0.0, 0.0, 0.0, 0.0]
        else:
            p = [0.0, float(_clip_u8(p[1])), float(_clip_u8(p[2])), 0.0]
    elif c == m.MAV_CMD_NAV_TAKEOFF:
        p = [_int16(p[0]), 0.0, 0.0, 0.0]
    elif c == m.MAV_CMD_NAV_LOITER_UNLIM:
        r = min(65535, int(abs(p[2]))) if p[2] == p[2] else 0
        p = [0.0, 0.0, float(-r if p[2] < 0 else r), 0.0]
    elif c == m.MAV_CMD_NAV_LOITER_TURNS:
        r = min(255, int(abs(p[2]))) if p[2] == p[2] else 0
        p = [float(_clip_u8(p[0])), 0.0, float(-r if p[2] < 0 else r), 1.0 if p[3] > 0 else 0.0]
    elif c == m.MAV_CMD_NAV_LOITER_TIME:
        p = [float(max(0, min(65535, int(p[0])))) if p[0] == p[0] else 0.0, 0.0,
             -1.0 if p[2] < 0 else 1.0, 1.0 if p[3] > 0 else 0.0]
    elif c == m.MAV_CMD_NAV_LAND:
        p = [_int16(p[0]), 0.0, 0.0, 1.0]
    elif c == m.MAV_CMD_DO_CHANGE_SPEED:
        p = [_int16(p[0]), _f32(p[1]), _f32(p[2]), 0.0]
    elif c == m.MAV_CMD_DO_JUMP:
        p = [_int16(p[0]), _int16(p[1]), 0.0, 0.0]
    elif c == m.MAV_CMD_DO_SET_HOME:
        p = [_int16(p[0]), 0.0, 0.0, 0.0]
    elif c == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        p = [0.0, 0.0, 0.0, 0.0]
    frame = NON_INT_FRAME.get(it.frame, it.frame) if location else m.MAV_FRAME_GLOBAL
    if location:
        x, y, z = it.x, it.y, _alt_cm(it.z)
    else:
        x, y, z = 0, 0, 0.0
    return replace(it, frame=frame, param1=_f32(p[0]), param2=_f32(p[1]), param3=_f32(p[2]),
                   param4=_f32(p[3]), x=x, y=y, z=_f32(z), autocontinue=1)
