"""What a firmware keeps of a mission item: the rules that verification by download compares by.

An autopilot does not store a MISSION_ITEM_INT as it arrived.  ArduPilot packs each item into a
15-byte ``AP_Mission::Mission_Command`` and rebuilds a MISSION_ITEM_INT from it on download, so a
download differs from the upload in predictable ways.  :func:`compare_mission` compares what a
vehicle reports with what it was sent *by what that firmware keeps*: a difference it cannot
explain by storage is a :class:`Difference` (a failure); one it can is not.

ArduPilot's stored form is :mod:`ap_mission` (derived from ArduPilot's
``libraries/AP_Mission/AP_Mission.cpp`` and held to real ArduCopter / ArduPlane SITL), the same
model the mock vehicles store by (``sitl_mock.storage``), so the verifier and the mock cannot
disagree; fences (MAV_MISSION_TYPE_FENCE) by ``ap_mission.fence_stored`` (AC_PolyFence's storage,
no home item).  Every field of an ArduPilot download is compared exactly with that stored form (or
with the item exactly as sent: a vehicle that keeps more holds the mission too); item 0 (the
vehicle's own home) and ``current`` are not compared.

PX4 (``MAV_AUTOPILOT_PX4``) and any other autopilot keep the strict comparison (every field
exact after float32 rounding; ``current`` not compared).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace
from typing import Sequence

import ap_mission

from ..dialect import MAV
from .items import MissionItem

__all__ = ["Firmware", "Difference", "compare_mission", "compare_exact", "expected_item",
           "ALT_PRECISION_M", "summary", "ardupilot_wire_z", "wire_item"]

# [AP] Location.alt is an int32 in centimetres: ``alt = packet.z * 100.0f`` (truncated toward 0),
# read back as ``alt * 0.01f``.  [SITL] 100.01197 -> 100.01, 262.50897 -> 262.50, -5.55555 -> -5.55.
ALT_PRECISION_M = 0.01

# Frames a vehicle may report for the plain frame ArduPilot reports (a vehicle answering with
# the _INT twin holds the same item).
_PLAIN_FRAME = {MAV.MAV_FRAME_GLOBAL_INT: MAV.MAV_FRAME_GLOBAL,
                MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT}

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


@dataclass(frozen=True)
class Expected:
    """What the vehicle should report for one uploaded item: ``item`` (the stored form), the
    fields not compared (``ignored``, with the reason) and ``alternatives``: other forms that
    hold the item too (the item exactly as sent; ArduPilot's stored form of it without the
    wire altitude of :func:`wire_item`)."""

    item: MissionItem
    ignored: dict
    alternatives: tuple = ()


def expected_item(item: MissionItem, fw: Firmware, seq: int) -> Expected:
    """What firmware ``fw`` keeps of ``item`` uploaded at ``seq`` (see the module docstring)."""
    ignored = {"current": "the vehicle reports its own current item"}
    if not fw.ardupilot:
        return Expected(item, ignored)
    if item.mission_type == MAV.MAV_MISSION_TYPE_FENCE:  # no home item; AC_PolyFence's storage
        if ap_mission.fence_refusal(item) != MAV.MAV_MISSION_ACCEPTED:
            return Expected(item, ignored)
        return Expected(ap_mission.fence_stored(item), ignored, (item,))
    if item.mission_type == MAV.MAV_MISSION_TYPE_RALLY:  # no home item; whole metres
        if ap_mission.rally_refusal(item) != MAV.MAV_MISSION_ACCEPTED:
            return Expected(item, ignored)
        return Expected(ap_mission.rally_stored(item), ignored, (item,))
    if seq == 0:
        # [AP][SITL] item 0 is the vehicle's own home, whatever was uploaded there.
        return Expected(item, {f: "seq 0 is the vehicle's home" for f in _FIELDS})
    build = _ap_build(fw)
    if ap_mission.refusal(item, build) != MAV.MAV_MISSION_ACCEPTED:
        return Expected(item, ignored)  # the vehicle refuses it: nothing to predict
    kept = ap_mission.stored(wire_item(item, fw), build)
    return Expected(kept, ignored, (item, ap_mission.stored(item, build)))


def _ap_build(fw: Firmware) -> str:
    return ap_mission.PLANE if fw.build == "plane" else ap_mission.COPTER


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
    """``item`` as sent to firmware ``fw``: for ArduPilot commands kept with a location the
    altitude of :func:`ardupilot_wire_z`; otherwise unchanged."""
    if fw.ardupilot and ap_mission.has_location(item.command):
        z = ardupilot_wire_z(item.z)
        if z != item.z:
            return replace(item, z=z)
    return item


_FIELDS = ("seq", "command", "frame", "current", "autocontinue", "param1", "param2", "param3",
           "param4", "x", "y", "z", "mission_type")


def _frame_of(got: MissionItem, fw: Firmware) -> int:
    return _PLAIN_FRAME.get(got.frame, got.frame) if fw.ardupilot else got.frame


def compare_mission(sent: Sequence[MissionItem], got: Sequence[MissionItem],
                    fw: Firmware = Firmware(), *, compare_current: bool = False) -> list[Difference]:
    """Every difference between the uploaded ``sent`` and the downloaded ``got`` that firmware
    ``fw`` does not explain by how it stores items (empty: the vehicle holds the mission).

    A field matches when it reads back as this firmware keeps it (:func:`expected_item`) or
    exactly as sent; fields the firmware does not report are not compared."""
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
            forms = [want] + [getattr(alt, name) for alt in exp.alternatives if name != "seq"]
            if not any(_same(w, have) for w in forms):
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
