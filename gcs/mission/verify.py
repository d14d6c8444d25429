"""What a firmware keeps of a mission item: the rules that verification by download compares by.

An autopilot does not store a MISSION_ITEM_INT as it arrived.  ArduPilot packs each item into a
15-byte ``AP_Mission::Mission_Command`` and rebuilds a MISSION_ITEM_INT from it on download, so a
download differs from the upload in predictable ways.  :func:`compare_mission` compares what a
vehicle reports with what it was sent *by what that firmware keeps*: a difference it cannot
explain by storage is a :class:`Difference` (a failure); one it can is not.

Sources of the ArduPilot rules (each rule below names its own):

* [AP] ArduPilot ``libraries/AP_Mission/AP_Mission.cpp``: ``mavlink_int_to_mission_cmd`` (upload
  -> storage) and ``mission_cmd_to_mavlink_int`` (storage -> download), and ``AP_Mission.h``
  (``Change_Speed_Command``: uint8 speed_type, float target_ms, float throttle_pct).
* [SITL] Experiments on this machine's ArduCopter V4.7.0-dev and ArduPlane SITL (commit
  2598e9d4, ``../shared/ardupilot``): every command and frame our missions use uploaded with a
  raw pymavlink script and downloaded again (``tests/sitl/test_sitl_upload.py`` repeats the
  relevant ones).

PX4 (``MAV_AUTOPILOT_PX4``) and any other autopilot keep the strict comparison the uploader
always had (every field exact after float32 rounding; ``current`` not compared): PX4's dataman
``mission_item_s`` keeps the four params and the altitude as floats and we had no PX4 SITL to
learn otherwise.
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Sequence

from ..dialect import MAV
from .items import MissionItem

__all__ = ["Firmware", "Difference", "compare_mission", "compare_exact", "expected_item",
           "ALT_PRECISION_M", "ARDUPILOT_FRAME_CLASS", "summary", "ardupilot_wire_z", "wire_item"]

# [AP] Location.alt is an int32 in centimetres: ``alt = packet.z * 100.0f`` (truncated toward 0),
# read back as ``alt / 100.0f``.  [SITL] 100.01197 -> 100.01, 262.50897 -> 262.50, -5.55555 -> -5.55.
ALT_PRECISION_M = 0.01

# [AP] frames of location commands: MISSION / GLOBAL / GLOBAL_INT -> relative_alt 0, reported as
# GLOBAL (0); RELATIVE_ALT(_INT) -> 3; TERRAIN_ALT(_INT) -> 10.  [SITL] 5 -> 0, 6 -> 3, 11 -> 10.
ARDUPILOT_FRAME_CLASS = {
    MAV.MAV_FRAME_MISSION: MAV.MAV_FRAME_GLOBAL, MAV.MAV_FRAME_GLOBAL: MAV.MAV_FRAME_GLOBAL,
    MAV.MAV_FRAME_GLOBAL_INT: MAV.MAV_FRAME_GLOBAL,
    MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}

# [AP] ``stored_in_location``: commands whose x / y / z / frame are kept (the ones of this
# project's missions and the usual NAV commands).  Any other command's x, y, z and frame are not
# stored and read back as 0 [SITL: DO_CHANGE_SPEED frame 2 -> 0].
_LOCATION_COMMANDS = frozenset({
    MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_LOITER_UNLIM, MAV.MAV_CMD_NAV_LOITER_TURNS,
    MAV.MAV_CMD_NAV_LOITER_TIME, MAV.MAV_CMD_NAV_LAND, MAV.MAV_CMD_NAV_TAKEOFF,
    MAV.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT, MAV.MAV_CMD_NAV_LOITER_TO_ALT,
    MAV.MAV_CMD_NAV_SPLINE_WAYPOINT, MAV.MAV_CMD_NAV_VTOL_TAKEOFF, MAV.MAV_CMD_NAV_VTOL_LAND,
    MAV.MAV_CMD_DO_SET_HOME, MAV.MAV_CMD_DO_LAND_START, MAV.MAV_CMD_DO_SET_ROI,
})
_NO_LOCATION_COMMANDS = frozenset({MAV.MAV_CMD_DO_CHANGE_SPEED, MAV.MAV_CMD_DO_JUMP,
                                   MAV.MAV_CMD_CONDITION_DELAY, MAV.MAV_CMD_DO_SET_SERVO})

# HEARTBEAT types of the ArduCopter build (multirotors, helicopters) and of the ArduPlane build
# (fixed wing and QuadPlane VTOLs, which ArduPlane reports as MAV_TYPE_VTOL_*).
_COPTER_TYPES = frozenset({
    MAV.MAV_TYPE_QUADROTOR, MAV.MAV_TYPE_COAXIAL, MAV.MAV_TYPE_HELICOPTER, MAV.MAV_TYPE_HEXAROTOR,
    MAV.MAV_TYPE_OCTOROTOR, MAV.MAV_TYPE_TRICOPTER, MAV.MAV_TYPE_DODECAROTOR, MAV.MAV_TYPE_DECAROTOR,
    MAV.MAV_TYPE_GENERIC_MULTIROTOR})
_PLANE_TYPES = frozenset({
    MAV.MAV_TYPE_FIXED_WING, MAV.MAV_TYPE_VTOL_DUOROTOR, MAV.MAV_TYPE_VTOL_QUADROTOR,
    MAV.MAV_TYPE_VTOL_TILTROTOR, MAV.MAV_TYPE_VTOL_RESERVED2, MAV.MAV_TYPE_VTOL_RESERVED3,
    MAV.MAV_TYPE_VTOL_RESERVED4, MAV.MAV_TYPE_VTOL_RESERVED5})


@dataclass(frozen=True)
class Firmware:
    """The autopilot (HEARTBEAT ``autopilot``, MAV_AUTOPILOT) and vehicle type (HEARTBEAT
    ``type``, MAV_TYPE) of a vehicle; None where unknown."""

    autopilot: int | None = None
    vehicle_type: int | None = None

    @property
    def ardupilot(self) -> bool:
        return self.autopilot == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def build(self) -> str:
        """ArduPilot build from the vehicle type: "copter", "plane" or "other"."""
        if self.vehicle_type in _COPTER_TYPES:
            return "copter"
        if self.vehicle_type in _PLANE_TYPES:
            return "plane"
        return "other"

    @property
    def name(self) -> str:
        if self.ardupilot:
            return {"copter": "ArduCopter", "plane": "ArduPlane"}.get(self.build, "ArduPilot")
        if self.autopilot == MAV.MAV_AUTOPILOT_PX4:
            return "PX4"
        return "generic"


@dataclass(frozen=True)
class Difference:
    """One field that matters and differs: ``sent`` was uploaded, the vehicle reports ``got``
    and this firmware would have kept ``kept`` (same as ``sent`` for an exact field)."""

    seq: int
    field: str
    sent: object
    got: object
    kept: object = None

    def __str__(self) -> str:
        if self.seq < 0:
            return f"vehicle holds {self.got} items, {self.sent} uploaded"
        if isinstance(self.kept, str):
            extra = f" ({self.kept})"
        elif self.kept is None or _same(self.kept, self.sent):
            extra = ""
        else:
            extra = f" (keeps {_fmt(self.kept)})"
        return f"seq {self.seq}: {self.field} {_fmt(self.sent)} != {_fmt(self.got)}{extra}"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.7g}"
    return repr(v)


def _f32(v: float) -> float:
    if math.isnan(v):
        return math.nan
    return struct.unpack("<f", struct.pack("<f", float(v)))[0]


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        fa, fb = _f32(float(a)), _f32(float(b))
        return fa == fb or (math.isnan(fa) and math.isnan(fb))
    return a == b


def _u16(v: float) -> int:
    """C's float -> uint16 conversion as ArduPilot's x86-64 SITL does it: truncation toward zero,
    wrapped modulo 2^16 (a negative value is undefined in C; [SITL] -20 -> 65516)."""
    if not math.isfinite(v):
        return 0
    return int(math.trunc(v)) & 0xFFFF


def _u8(v: float) -> int:
    return _u16(v) & 0xFF


def _ardupilot_params(cmd: int, p: tuple, build: str) -> tuple | None:
    """(param1..4) an ArduPilot ``build`` reports after storing ``p``; None: command not modelled."""
    p1, p2, p3, p4 = p
    if cmd == MAV.MAV_CMD_NAV_WAYPOINT:
        if build == "plane":
            # [AP] Plane: p1 = min(255, passby) << 8 | min(255, acceptance radius); no delay, no yaw.
            # [SITL] (2.5, 87.77, 3.3, 45.6) -> (0, 87, 3, 0); passby -20 -> 255.
            return (0.0, float(min(0xFF, _u16(p2))), float(min(0xFF, _u16(p3))), 0.0)
        # [AP] Copter (and every non-Plane build): p1 = delay (uint16 s); radius, pass-by and yaw
        # are not stored.  [SITL] (2.5, 87.77, 3.3, 45.6) -> (2, 0, 0, 0).
        return (float(_u16(p1)), 0.0, 0.0, 0.0)
    if cmd == MAV.MAV_CMD_NAV_LOITER_UNLIM:
        # [AP] p1 = |radius| (uint16 m), loiter_ccw = radius < 0.  [SITL] -80.4 -> -80, yaw -> 0.
        r = float(_u16(abs(p3)))
        return (0.0, 0.0, -r if p3 < 0 else r, 0.0)
    if cmd == MAV.MAV_CMD_NAV_LAND:
        # [AP] p1 = abort altitude (uint16 m), param4 only as its sign (yaw direction, -1 / 1).
        # [SITL] (3, 1, 0, 33) -> (3, 0, 0, 1).
        return (float(_u16(p1)), 0.0, 0.0, -1.0 if p4 < 0 else 1.0)
    if cmd == MAV.MAV_CMD_NAV_TAKEOFF:
        # [AP] p1 = minimum pitch (uint16 deg); nothing else.  [SITL] 15 -> 15.
        return (float(_u16(p1)), 0.0, 0.0, 0.0)
    if cmd == MAV.MAV_CMD_DO_CHANGE_SPEED:
        # [AP] Change_Speed_Command: uint8 speed_type, float target_ms, float throttle_pct; no
        # param4.  [SITL] (1, 22.292814, -1, 0) -> same; (0, 12.5, 50, 1) -> (0, 12.5, 50, 0).
        return (float(_u8(p1)), _f32(p2), _f32(p3), 0.0)
    return None


@dataclass(frozen=True)
class Expected:
    """What the vehicle should report for one uploaded item: ``item`` with the kept values, the
    fields not compared (``ignored``, with the reason) and the altitude tolerance in metres."""

    item: MissionItem
    ignored: dict
    z_tol_m: float


def expected_item(item: MissionItem, fw: Firmware, seq: int) -> Expected:
    """What firmware ``fw`` keeps of ``item`` uploaded at ``seq`` (see the module docstring)."""
    ignored = {"current": "the vehicle reports its own current item"}
    if not fw.ardupilot:
        return Expected(item, ignored, 0.0)
    if seq == 0:
        # [AP][SITL] item 0 is the vehicle's own home, whatever was uploaded there.
        return Expected(item, {f: "seq 0 is the vehicle's home" for f in _FIELDS}, 0.0)
    # [AP] packet.autocontinue = 1 on every download: not stored.
    ignored["autocontinue"] = "not stored (always reported as 1)"
    cmd = item.command
    params = _ardupilot_params(cmd, (item.param1, item.param2, item.param3, item.param4), fw.build)
    kept = item
    if params is not None:
        kept = MissionItem(**{**item.__dict__, "param1": params[0], "param2": params[1],
                              "param3": params[2], "param4": params[3]})
    if cmd in _LOCATION_COMMANDS:
        kept = MissionItem(**{**kept.__dict__,
                              "frame": ARDUPILOT_FRAME_CLASS.get(item.frame, item.frame)})
        # float32 z times 100 truncated to int32 cm: under 1 cm plus the float32 rounding.
        tol = ALT_PRECISION_M + 4 * _ulp32(item.z)
        return Expected(kept, ignored, tol)
    if cmd in _NO_LOCATION_COMMANDS:
        for f in ("frame", "x", "y", "z"):
            ignored[f] = "not stored for this command (reported as 0)"
        return Expected(kept, ignored, 0.0)
    # A command not modelled here: strict, except the frame names ArduPilot reports.
    kept = MissionItem(**{**kept.__dict__, "frame": ARDUPILOT_FRAME_CLASS.get(item.frame, item.frame)})
    return Expected(kept, ignored, 0.0)


def ardupilot_wire_z(z: float) -> float:
    """The altitude (m) to send so that ArduPilot, which truncates ``z * 100`` toward zero to
    whole cm [AP], stores the *nearest* centimetre: that centimetre plus half a centimetre away
    from zero.  Without it, a downloaded 100.01 m (float32 100.0099945) is stored as 100.00 when
    uploaded again, and each download / re-upload loses up to 1 cm more."""
    if not math.isfinite(z):
        return z
    cm = round(_f32(z) * 100.0)
    if math.trunc(_f32(_f32(z) * 100.0)) == cm:
        return z  # already stored as its nearest centimetre
    wire = (cm + (0.5 if cm >= 0 else -0.5)) / 100.0
    # keep the original where float32 cannot carry the half centimetre (above ~80 km)
    return wire if math.trunc(_f32(_f32(wire) * 100.0)) == cm else z


def wire_item(item: MissionItem, fw: Firmware) -> MissionItem:
    """``item`` as sent to firmware ``fw``: for ArduPilot location commands the altitude of
    :func:`ardupilot_wire_z`; otherwise unchanged."""
    if fw.ardupilot and item.command in _LOCATION_COMMANDS:
        z = ardupilot_wire_z(item.z)
        if z != item.z:
            return MissionItem(**{**item.__dict__, "z": z})
    return item


def _ulp32(v: float) -> float:
    if not math.isfinite(v) or v == 0:
        return 0.0
    return 2.0 ** (math.frexp(abs(v))[1] - 24)


_FIELDS = ("seq", "command", "frame", "current", "autocontinue", "param1", "param2", "param3",
           "param4", "x", "y", "z", "mission_type")


def _frame_of(got: MissionItem, fw: Firmware) -> int:
    return ARDUPILOT_FRAME_CLASS.get(got.frame, got.frame) if fw.ardupilot else got.frame


def compare_mission(sent: Sequence[MissionItem], got: Sequence[MissionItem],
                    fw: Firmware = Firmware(), *, compare_current: bool = False) -> list[Difference]:
    """Every difference between the uploaded ``sent`` and the downloaded ``got`` that firmware
    ``fw`` does not explain by how it stores items (empty: the vehicle holds the mission).

    A field matches when it reads back as this firmware keeps it or exactly as sent; an
    altitude of a location command within :data:`ALT_PRECISION_M`; fields the firmware does
    not store are not compared (see :func:`expected_item`)."""
    if len(sent) != len(got):
        return [Difference(-1, "item count", len(sent), len(got))]
    out: list[Difference] = []
    for i, (a, b) in enumerate(zip(sent, got)):
        exp = expected_item(a, fw, i)
        for name in _FIELDS:
            if name in exp.ignored and not (name == "current" and compare_current):
                continue
            want, have = getattr(exp.item, name), getattr(b, name)
            if name == "seq":
                want = i
            if name == "frame":
                have = _frame_of(b, fw)
            if name == "z" and exp.z_tol_m > 0:
                if not (abs(_f32(want) - _f32(have)) <= exp.z_tol_m):
                    out.append(Difference(i, name, getattr(a, name), have, f"kept within {exp.z_tol_m:.3g} m"))
                continue
            # A vehicle that kept more than this firmware stores (exactly what was sent) holds
            # the mission too (e.g. a simulator).
            if not (_same(want, have) or _same(getattr(a, name), getattr(b, name))):
                out.append(Difference(i, name, getattr(a, name), have, want))
    return out


def compare_exact(sent: Sequence[MissionItem], got: Sequence[MissionItem], *,
                  compare_current: bool = False) -> list[Difference]:
    """The strict comparison: every field exact after float32 rounding (``current`` optional)."""
    return compare_mission(sent, got, Firmware(), compare_current=compare_current)


def summary(diffs: Sequence[Difference], first: int = 3) -> str:
    """One line: the number of differences and the first ``first`` of them."""
    if not diffs:
        return "no differences"
    head = "; ".join(str(d) for d in diffs[:first])
    more = f" (+{len(diffs) - first} more)" if len(diffs) > first else ""
    return f"{len(diffs)} difference{'s' if len(diffs) != 1 else ''}: {head}{more}"
