"""How ArduPilot stores mission items, so that a download reads back what the real one does.

The model is :mod:`ap_mission` (derived from ArduPilot's AP_Mission and held to real
ArduCopter / ArduPlane SITL by tests/sitl), the same one the ground station verifies by: the
mock and the verifier cannot disagree.  This module is the mock's side of it: the stored form
of an item, the verdict on a received one, and the altitude of home as ArduPilot reports it.
"""
from __future__ import annotations

import ap_mission
from ap_mission.cnum import f32

from ._mav import mavlink2 as m

#: Frames reported without the _INT suffix by ArduPilot on download.
NON_INT_FRAME = {m.MAV_FRAME_GLOBAL_INT: m.MAV_FRAME_GLOBAL,
                 m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: m.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                 m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: m.MAV_FRAME_GLOBAL_TERRAIN_ALT}


def _f32(v: float) -> float:
    return f32(v)


def _alt_cm(z: float) -> float:
    """Altitude as ArduPilot stores a location and reports it: whole centimetres (float32
    z * 100 truncated toward zero), read back in metres."""
    return ap_mission.stored_alt(z) if z == z else 0.0


def ardupilot_stored(it, vehicle: str):
    """``it`` as ArduPilot ``vehicle`` ("copter" / "plane") stores it and a download reads it
    back (:func:`ap_mission.stored`)."""
    return ap_mission.stored(it, vehicle)


def ardupilot_verdict(it, vehicle: str, count: int) -> int:
    """MAV_MISSION_ACCEPTED, or ArduPilot's error for a mission item ``it`` of an upload of
    ``count`` items (:func:`ap_mission.refusal`)."""
    return ap_mission.refusal(it, vehicle, count)


def fence_verdict(it) -> int:
    """MAV_MISSION_ACCEPTED, or ArduPilot's error for one fence item (:func:`ap_mission.fence_refusal`)."""
    return ap_mission.fence_refusal(it)


def fence_problem(items) -> str | None:
    """Why ArduPilot refuses a whole fence at the end of its upload, or None."""
    return ap_mission.fence_problem(items)


def fence_stored(it):
    """A fence item as ArduPilot reports it on download (:func:`ap_mission.fence_stored`)."""
    return ap_mission.fence_stored(it)


def rally_verdict(it) -> int:
    """MAV_MISSION_ACCEPTED, or ArduPilot's error for one rally item (:func:`ap_mission.rally_refusal`)."""
    return ap_mission.rally_refusal(it)


def rally_stored(it):
    """A rally item as ArduPilot reports it on download (:func:`ap_mission.rally_stored`)."""
    return ap_mission.rally_stored(it)
