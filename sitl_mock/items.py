"""What a mission item is, and which items a vehicle takes for which mission type.

:class:`Item` holds exactly the fields of MISSION_ITEM_INT; :func:`check_item` is the vehicle's
verdict on one received item (frame, command, mission type), as a MAV_MISSION_RESULT.
"""
from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass

from ._mav import mavlink2 as m

#: The mission types (pymavlink's MAV_MISSION_TYPE_*), stored separately.
MISSION = m.MAV_MISSION_TYPE_MISSION
FENCE = m.MAV_MISSION_TYPE_FENCE
RALLY = m.MAV_MISSION_TYPE_RALLY
MISSION_TYPES = (MISSION, FENCE, RALLY)

GLOBAL_FRAMES = {m.MAV_FRAME_GLOBAL, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_INT,
                 m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT}
TERRAIN_FRAMES = {m.MAV_FRAME_GLOBAL_TERRAIN_ALT, m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}

NAV_COMMANDS = {m.MAV_CMD_NAV_WAYPOINT, m.MAV_CMD_NAV_LOITER_UNLIM, m.MAV_CMD_NAV_LOITER_TURNS,
                m.MAV_CMD_NAV_LOITER_TIME, m.MAV_CMD_NAV_RETURN_TO_LAUNCH, m.MAV_CMD_NAV_LAND,
                m.MAV_CMD_NAV_TAKEOFF, m.MAV_CMD_NAV_LOITER_TO_ALT}
DO_COMMANDS = {m.MAV_CMD_DO_CHANGE_SPEED, m.MAV_CMD_DO_JUMP, m.MAV_CMD_DO_SET_HOME}
#: Commands each mission type accepts.
SUPPORTED_COMMANDS = {
    MISSION: NAV_COMMANDS | DO_COMMANDS,
    FENCE: {m.MAV_CMD_NAV_FENCE_RETURN_POINT, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
            m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION},
    RALLY: {m.MAV_CMD_NAV_RALLY_POINT},
}


@dataclass(frozen=True)
class Item:
    """One stored mission item: exactly the fields of MISSION_ITEM_INT.

    x, y: latitude and longitude in degE7 (int) for global frames, else the raw local value;
    z: altitude in metres in ``frame``; param1..4 as the command defines them.
    """

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MISSION

    def as_dict(self) -> dict:
        """The fields as a dict (the same keys as MISSION_ITEM_INT)."""
        return asdict(self)

    _crc_struct = struct.Struct("<HBHBBffffiifB")

    def crc_bytes(self) -> bytes:
        """A canonical packing of all fields, the input of the PX4-style CRC32 opaque_id."""
        return self._crc_struct.pack(self.seq, self.frame, self.command, self.current,
                                     self.autocontinue, self.param1, self.param2, self.param3,
                                     self.param4, self.x, self.y, self.z, self.mission_type)

    @classmethod
    def from_message(cls, msg, mission_type: int) -> "Item":
        """From a received MISSION_ITEM_INT (degE7) or MISSION_ITEM (float degrees)."""
        x, y = msg.x, msg.y
        if msg.get_msgId() == m.MAVLINK_MSG_ID_MISSION_ITEM:
            if msg.frame in GLOBAL_FRAMES | TERRAIN_FRAMES:
                x, y = round(x * 1e7), round(y * 1e7)
            else:
                x, y = round(x), round(y)
        return cls(int(msg.seq), int(msg.frame), int(msg.command), int(msg.current),
                   int(msg.autocontinue), float(msg.param1), float(msg.param2),
                   float(msg.param3), float(msg.param4), int(x), int(y), float(msg.z),
                   int(getattr(msg, "mission_type", mission_type)))


def items_from(items, mission_type: int) -> list[Item]:
    """Items (objects or dicts with MISSION_ITEM_INT fields) as stored Items, numbered from 0."""
    out = []
    for i, it in enumerate(items):
        d = dict(it) if isinstance(it, Mapping) else \
            {k: getattr(it, k) for k in Item.__dataclass_fields__ if hasattr(it, k)}
        d.setdefault("mission_type", mission_type)
        d["seq"] = i
        out.append(Item(**{k: d[k] for k in Item.__dataclass_fields__}))
    return out


def mission_crc32(items) -> int:
    """CRC32 over the canonical packing of ``items`` (never 0, which means "no id")."""
    crc = 0
    for it in items:
        crc = zlib.crc32(it.crc_bytes(), crc)
    return crc or 1


def check_item(item: Item, mission_type: int, terrain_frames: bool) -> int:
    """MAV_MISSION_ACCEPTED, or the error ending an upload of ``mission_type`` that sends
    ``item``: INVALID (another mission type), UNSUPPORTED_FRAME (local / body frames, terrain
    frames without ``terrain_frames``, a NAV command in MAV_FRAME_MISSION), UNSUPPORTED (a command
    the mission type does not take)."""
    if item.mission_type != mission_type:
        return m.MAV_MISSION_INVALID
    allowed = set(GLOBAL_FRAMES)
    if mission_type == MISSION:
        allowed.add(m.MAV_FRAME_MISSION)
        if terrain_frames:
            allowed |= TERRAIN_FRAMES
    if item.frame not in allowed:
        return m.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command not in SUPPORTED_COMMANDS[mission_type]:
        return m.MAV_MISSION_UNSUPPORTED
    if mission_type == MISSION and item.command in NAV_COMMANDS \
            and item.frame == m.MAV_FRAME_MISSION and item.command != m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return m.MAV_MISSION_UNSUPPORTED_FRAME
    return m.MAV_MISSION_ACCEPTED
