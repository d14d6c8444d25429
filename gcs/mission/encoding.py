"""MAVLink encoding basics shared by building and checking missions: float32 rounding, command
names, the turn radius and the ``[mission] frame`` -> MAV_FRAME table.

The commands a mission file may hold are MAVLink's common ones and ArduPilot's own
(pymavlink's ``ardupilotmega`` dialect: DO_AUX_FUNCTION 218, NAV_ALTITUDE_WAIT 83, NAV_SCRIPT_TIME
...), which ArduPilot vehicles take and others refuse with their own error; the ArduPilot
dialect is loaded only when a command is not a common one."""
from __future__ import annotations

import functools
import math
from decimal import ROUND_HALF_EVEN, Decimal

import numpy as np

from .. import dialect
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
    """``16 -> "NAV_WAYPOINT"``, ``218 -> "DO_AUX_FUNCTION"`` (the MAV_CMD name without its
    prefix, from the common dialect or ArduPilot's)."""
    e = MAV.enums["MAV_CMD"].get(command)
    if e is None and command in ardupilot_commands():
        e = dialect.ARDUPILOT.enums["MAV_CMD"][command]
    return e.name.removeprefix("MAV_CMD_") if e is not None else f"MAV_CMD {command}"


def parse_e7(s: str) -> int:
    """Decimal degrees text -> degE7 integer, rounded half-even from the exact decimal value."""
    d = Decimal(s)
    if not d.is_finite():
        raise ValueError(f"{s!r} is not finite")
    return int(d.scaleb(7).to_integral_value(rounding=ROUND_HALF_EVEN))


def turn_radius_m(speed_m_s: float, bank_deg: float) -> float:
    """Radius (m) of a level coordinated turn at ``speed_m_s`` and bank ``bank_deg``: v^2 / (g tan(bank))."""
    return speed_m_s**2 / (G_M_S2 * math.tan(math.radians(bank_deg)))


def _known(enum: str) -> frozenset[int]:
    """The values of a pymavlink enum, without its ``*_ENUM_END`` sentinel."""
    return frozenset(k for k, e in MAV.enums[enum].items() if not e.name.endswith("_ENUM_END"))


KNOWN_FRAMES = _known("MAV_FRAME")
KNOWN_COMMANDS = _known("MAV_CMD")  # the common dialect's


@functools.cache
def ardupilot_commands() -> frozenset[int]:
    """The commands of ArduPilot's own dialect that the common one lacks (218 DO_AUX_FUNCTION,
    83 NAV_ALTITUDE_WAIT, ...): ``gcs.dialect.ARDUPILOT``, loaded on first use."""
    ap = dialect.ARDUPILOT.enums["MAV_CMD"]
    return frozenset(k for k, e in ap.items() if not e.name.endswith("_ENUM_END")) - KNOWN_COMMANDS


def known_command(command: int) -> bool:
    """A MAV_CMD of the common dialect or of ArduPilot's own."""
    return command in KNOWN_COMMANDS or command in ardupilot_commands()
