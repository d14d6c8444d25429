"""What ArduPilot keeps of each mission command, command by command.

Derived from ``libraries/AP_Mission/AP_Mission.cpp`` (``mavlink_int_to_mission_cmd``: a
MISSION_ITEM_INT into the 15-byte ``Mission_Command``; ``mission_cmd_to_mavlink_int``: back
into the MISSION_ITEM_INT a download reports) and the field types of ``AP_Mission.h``'s
``Content`` structs, ArduPilot commit 2598e9d4 (the SITL builds of ``../shared/ardupilot``).
Constants are float32 (ArduPilot builds with ``-fsingle-precision-constant``: ``r * 0.1`` is a
float32 product).  Each :class:`Rule` says whether the command keeps a location (``stored_in_location``), which
builds take it, which params may be NaN, and what a download reports of params 1..4 (and, for
the few commands that use them as numbers, of x / y / z).  Nothing here is ArduPilot's code: the
rules are restated from reading it, and tests/sitl holds them to the real builds.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as AP

from .cnum import f16, f32, i8, i16, int_i16, int_u8, is_negative, mulf, u8, u16, u32

#: what a download reports of params 1..4 and x, y, z (x / y / z ignored for location commands)
Kept = tuple


def _num(conv) -> Callable[[float], float]:
    return lambda v: float(conv(v))


U8, I8, U16, I16, F32, F16 = _num(u8), _num(i8), _num(u16), _num(i16), f32, f16


@dataclass(frozen=True)
class Rule:
    """One command: ``keep(params, x, y, z, build)`` -> (p1, p2, p3, p4, x, y, z) reported;
    ``location``: x / y / z / frame stored as a Location; ``nan_ok``: param numbers (1..4) that
    may be NaN; ``refused_by``: the builds that refuse it (UNSUPPORTED)."""

    keep: Callable
    location: bool = False
    nan_ok: frozenset = frozenset()
    refused_by: frozenset = frozenset()


def _params(c1=None, c2=None, c3=None, c4=None, cx=None, cy=None, cz=None):
    """A rule body keeping each param through its C field type (None: not stored, reads 0)."""
    convs = (c1, c2, c3, c4)

    def keep(p, x, y, z, build):
        out = [0.0 if c is None else c(v) for c, v in zip(convs, p)]
        return (*out, 0 if cx is None else cx(x), 0 if cy is None else cy(y),
                0.0 if cz is None else cz(z))
    return keep


def _waypoint(p, x, y, z, build):
    if build == "plane":
        # p1 = pass-by (param3) << 8 | acceptance radius (param2), each uint16 then at most 255
        acp, passby = min(0xFF, u16(p[1])), min(0xFF, u16(p[2]))
        return (0.0, float(acp), float(passby), 0.0, 0, 0, 0.0)
    return (float(u16(p[0])), 0.0, 0.0, 0.0, 0, 0, 0.0)  # hold time (s) only


def _loiter_unlim(p, x, y, z, build):
    r = float(u16(abs(f32(p[2]))))
    return (0.0, 0.0, -r if f32(p[2]) < 0 else r, 0.0, 0, 0, 0.0)


def _loiter_turns(p, x, y, z, build):
    turns, small = f32(p[0]), False
    if 0 < turns < 1:  # fractions of a turn kept in 1/256
        turns, small = mulf(turns, 256.0), True
    low = u16(min(255.0, turns))
    r = abs(f32(p[2]))
    big = r > 255
    radius = u8(min(255.0, mulf(r, 0.1))) if big else u8(r)
    p1 = (low | (radius << 8)) & 0xFFFF
    turns_out = float(p1 & 0xFF)
    radius_out = float(p1 >> 8)
    if f32(p[2]) < 0:
        radius_out = -radius_out
    if big:
        radius_out = f32(radius_out * 10)
    if small:
        turns_out = f32(turns_out / 256.0)
    return (turns_out, 0.0, radius_out, 1.0 if f32(p[3]) > 0 else 0.0, 0, 0, 0.0)


def _loiter_time(p, x, y, z, build):
    # seconds in uint16; of param3 only its sign (direction), of param4 only > 0 (cross-track)
    return (float(u16(p[0])), 0.0, -1.0 if f32(p[2]) < 0 else 1.0,
            1.0 if f32(p[3]) > 0 else 0.0, 0, 0, 0.0)


def _land(p, x, y, z, build):
    ccw = p[3] == p[3] and is_negative(p[3])  # a NaN param4 leaves the direction clear
    return (float(u16(p[0])), 0.0, 0.0, -1.0 if ccw else 1.0, 0, 0, 0.0)


def _loiter_to_alt(p, x, y, z, build):
    r = float(u16(abs(f32(p[1]))))
    return (0.0, -r if f32(p[1]) < 0 else r, 0.0, 1.0 if f32(p[3]) > 0 else 0.0, 0, 0, 0.0)


def _engine_control(p, x, y, z, build):
    delay_cm = u16(mulf(p[2], 100.0))
    disarmed = u32(p[3]) & AP.ENGINE_CONTROL_OPTIONS_ALLOW_START_WHILE_DISARMED
    return (1.0 if f32(p[0]) > 0 else 0.0, 1.0 if f32(p[1]) > 0 else 0.0,
            mulf(float(delay_cm), 0.01), float(AP.ENGINE_CONTROL_OPTIONS_ALLOW_START_WHILE_DISARMED)
            if disarmed else 0.0, 0, 0, 0.0)


def _payload_place(p, x, y, z, build):
    return (mulf(float(u16(mulf(p[0], 100.0))), 0.01), 0.0, 0.0, 0.0, 0, 0, 0.0)  # m -> cm -> m


def _attitude_time(p, x, y, z, build):
    t, roll, pitch, yaw = (f32(v) for v in p)
    return (float(u16(min(65535.0, max(0.0, t)))), float(i16(roll if abs(roll) <= 180 else 0.0)),
            float(i8(pitch if abs(pitch) <= 90 else 0.0)),
            float(i16(yaw if -180 <= yaw <= 360 else 0.0)), int_i16(x), 0, 0.0)


def _mount_control(p, x, y, z, build):
    return (f32(p[0]), f32(p[1]), f32(p[2]), 0.0, 0, 0, float(AP.MAV_MOUNT_MODE_MAVLINK_TARGETING))


_P1_U16 = _params(U16)
_NOTHING = _params()
_LOC = True
_P4 = frozenset({4})

RULES: dict[int, Rule] = {
    AP.MAV_CMD_NAV_WAYPOINT: Rule(_waypoint, _LOC, _P4),
    AP.MAV_CMD_NAV_LOITER_UNLIM: Rule(_loiter_unlim, _LOC, _P4),
    AP.MAV_CMD_NAV_LOITER_TURNS: Rule(_loiter_turns, _LOC),
    AP.MAV_CMD_NAV_LOITER_TIME: Rule(_loiter_time, _LOC),
    AP.MAV_CMD_NAV_RETURN_TO_LAUNCH: Rule(_NOTHING),
    AP.MAV_CMD_NAV_LAND: Rule(_land, _LOC, _P4),
    AP.MAV_CMD_NAV_TAKEOFF: Rule(_P1_U16, _LOC, _P4),
    AP.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT: Rule(_P1_U16, _LOC),
    AP.MAV_CMD_NAV_LOITER_TO_ALT: Rule(_loiter_to_alt, _LOC),
    AP.MAV_CMD_NAV_SPLINE_WAYPOINT: Rule(_P1_U16, _LOC, refused_by=frozenset({"plane"})),
    AP.MAV_CMD_NAV_GUIDED_ENABLE: Rule(_P1_U16, _LOC),
    AP.MAV_CMD_NAV_DELAY: Rule(_params(F32, I8, I8, I8)),
    AP.MAV_CMD_CONDITION_DELAY: Rule(_params(F32)),
    AP.MAV_CMD_CONDITION_DISTANCE: Rule(_params(F32)),
    AP.MAV_CMD_CONDITION_YAW: Rule(_params(F32, F32, I8, U8)),
    AP.MAV_CMD_DO_JUMP: Rule(_params(U16, I16)),
    AP.MAV_CMD_DO_JUMP_TAG: Rule(_params(U16, I16)),
    AP.MAV_CMD_JUMP_TAG: Rule(_params(U16)),
    AP.MAV_CMD_DO_CHANGE_SPEED: Rule(_params(U8, F32, F32)),
    AP.MAV_CMD_DO_SET_HOME: Rule(_P1_U16, _LOC),
    AP.MAV_CMD_DO_SET_RELAY: Rule(_params(U8, U8)),
    AP.MAV_CMD_DO_REPEAT_RELAY: Rule(_params(U8, I16, F32)),
    AP.MAV_CMD_DO_SET_SERVO: Rule(_params(U8, U16)),
    AP.MAV_CMD_DO_REPEAT_SERVO: Rule(_params(U8, U16, I16, F32)),
    AP.MAV_CMD_DO_RETURN_PATH_START: Rule(_NOTHING, _LOC),
    AP.MAV_CMD_DO_LAND_START: Rule(_NOTHING, _LOC),
    AP.MAV_CMD_DO_GO_AROUND: Rule(_NOTHING, _LOC),
    AP.MAV_CMD_DO_SET_ROI_LOCATION: Rule(_P1_U16, _LOC),
    AP.MAV_CMD_DO_SET_ROI_NONE: Rule(_P1_U16),
    AP.MAV_CMD_DO_SET_ROI: Rule(_P1_U16, _LOC),
    AP.MAV_CMD_DO_DIGICAM_CONFIGURE: Rule(_params(U8, U16, U8, U16, int_u8, int_u8, F32)),
    AP.MAV_CMD_DO_DIGICAM_CONTROL: Rule(_params(U8, U8, I8, U8, int_u8, int_u8)),
    AP.MAV_CMD_DO_MOUNT_CONTROL: Rule(_mount_control),
    AP.MAV_CMD_DO_SET_CAM_TRIGG_DIST: Rule(_params(F32, None, U8)),
    AP.MAV_CMD_DO_FENCE_ENABLE: Rule(_P1_U16),
    AP.MAV_CMD_DO_AUX_FUNCTION: Rule(_params(U16, U8)),
    AP.MAV_CMD_DO_PARACHUTE: Rule(_P1_U16),
    AP.MAV_CMD_DO_INVERTED_FLIGHT: Rule(_P1_U16),
    AP.MAV_CMD_DO_GRIPPER: Rule(_params(U8, U8)),
    AP.MAV_CMD_DO_GUIDED_LIMITS: Rule(_params(U16, F32, F32, F32)),
    AP.MAV_CMD_DO_AUTOTUNE_ENABLE: Rule(_P1_U16),
    AP.MAV_CMD_NAV_ALTITUDE_WAIT: Rule(_params(F32, F32, U8)),
    AP.MAV_CMD_NAV_VTOL_TAKEOFF: Rule(_NOTHING, _LOC, _P4),
    AP.MAV_CMD_NAV_VTOL_LAND: Rule(_P1_U16, _LOC, frozenset({3, 4})),
    AP.MAV_CMD_DO_VTOL_TRANSITION: Rule(_params(U8)),
    AP.MAV_CMD_DO_SET_REVERSE: Rule(_P1_U16),
    AP.MAV_CMD_DO_ENGINE_CONTROL: Rule(_engine_control),
    AP.MAV_CMD_NAV_PAYLOAD_PLACE: Rule(_payload_place, _LOC),
    AP.MAV_CMD_NAV_SET_YAW_SPEED: Rule(_params(F32, F32, U8)),
    AP.MAV_CMD_DO_WINCH: Rule(_params(U8, U8, F32, F32)),
    AP.MAV_CMD_DO_SET_RESUME_REPEAT_DIST: Rule(_P1_U16),
    AP.MAV_CMD_DO_SPRAYER: Rule(_P1_U16),
    AP.MAV_CMD_DO_SEND_SCRIPT_MESSAGE: Rule(_params(U16, F32, F32, F32)),
    AP.MAV_CMD_NAV_SCRIPT_TIME: Rule(_params(U8, U8, F16, F16, int_i16, int_i16)),
    AP.MAV_CMD_NAV_ATTITUDE_TIME: Rule(_attitude_time),
    AP.MAV_CMD_DO_PAUSE_CONTINUE: Rule(_P1_U16),
    AP.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW: Rule(_params(I8, I16, I8, I8, int_u8, None, U8)),
    AP.MAV_CMD_IMAGE_START_CAPTURE: Rule(_params(U8, F32, U16, U16)),
    AP.MAV_CMD_IMAGE_STOP_CAPTURE: Rule(_P1_U16),
    AP.MAV_CMD_SET_CAMERA_ZOOM: Rule(_params(U8, F32)),
    AP.MAV_CMD_SET_CAMERA_FOCUS: Rule(_params(U8, F32)),
    AP.MAV_CMD_SET_CAMERA_SOURCE: Rule(_params(U8, U8, U8)),
    AP.MAV_CMD_VIDEO_START_CAPTURE: Rule(_params(U8)),
    AP.MAV_CMD_VIDEO_STOP_CAPTURE: Rule(_params(U8)),
}
