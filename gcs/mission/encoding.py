"""MAVLink encoding basics shared by building and checking missions: float32 rounding, command
names, the turn radius and the ``[mission] frame`` -> MAV_FRAME table."""
from __future__ import annotations

import math

import numpy as np

from ..dialect import MAV

G_M_S2 = 9.80665  # standard gravity, m/s^2

#: ``[mission] frame`` -> the MAV_FRAME of the positional items
FRAMES = {
    "relative": MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    "amsl": MAV.MAV_FRAME_GLOBAL_INT,
    "terrain": MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}


def f32(v: float) -> float:
    """``v`` rounded to the nearest float32 (what MAVLink carries), back as a Python float."""
    return float(np.float32(v))


def command_name(command: int) -> str:
    """``16 -> "NAV_WAYPOINT"`` (the MAV_CMD name without its prefix)."""
    e = MAV.enums["MAV_CMD"].get(command)
    return e.name.removeprefix("MAV_CMD_") if e is not None else f"MAV_CMD {command}"


def turn_radius_m(speed_m_s: float, bank_deg: float) -> float:
    """Radius (m) of a level coordinated turn at ``speed_m_s`` and bank ``bank_deg``: v^2 / (g tan(bank))."""
    return speed_m_s**2 / (G_M_S2 * math.tan(math.radians(bank_deg)))


def _known(enum: str) -> frozenset[int]:
    """The values of a pymavlink enum, without its ``*_ENUM_END`` sentinel."""
    return frozenset(k for k, e in MAV.enums[enum].items() if not e.name.endswith("_ENUM_END"))


KNOWN_FRAMES = _known("MAV_FRAME")
KNOWN_COMMANDS = _known("MAV_CMD")
