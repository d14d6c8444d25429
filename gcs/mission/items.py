"""MissionItem and Mission: exactly the fields of MAVLink's MISSION_ITEM_INT.

``x`` and ``y`` are latitude and longitude in degE7 integers, ``z`` the altitude in metres in the
item's ``frame``.  Frozen so a mission built and checked cannot change on its way to a vehicle.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..dialect import MAV


@dataclass(frozen=True)
class MissionItem:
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
    mission_type: int = MAV.MAV_MISSION_TYPE_MISSION

    def to_message(self, mav, target_system: int, target_component: int = MAV.MAV_COMP_ID_AUTOPILOT1):
        """The pymavlink MISSION_ITEM_INT message for this item (``mav`` is a MAVLink object)."""
        return mav.mission_item_int_encode(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, self.mission_type,
        )

    @classmethod
    def from_message(cls, m) -> "MissionItem":
        """From a received MISSION_ITEM_INT (pymavlink message object)."""
        return cls(
            int(m.seq), int(m.frame), int(m.command), int(m.current), int(m.autocontinue),
            float(m.param1), float(m.param2), float(m.param3), float(m.param4),
            int(m.x), int(m.y), float(m.z), int(getattr(m, "mission_type", MAV.MAV_MISSION_TYPE_MISSION)),
        )


@dataclass(frozen=True)
class Mission:
    """The items one vehicle (``sysid``) flies, in seq order 0..n-1; ``notes``: what reading
    its file changed, in words (e.g. a gap in the sequence numbers renumbered)."""

    sysid: int
    items: tuple[MissionItem, ...] = field(default_factory=tuple)
    mission_type: int = MAV.MAV_MISSION_TYPE_MISSION
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.items)
