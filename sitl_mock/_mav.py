"""The one place sitl_mock loads pymavlink: MAVLink 2, common dialect, and pymavlink's names.

ArduPilot's WIND message is taken from pymavlink's ``all`` dialect (:data:`WindMessage`).

``MAVLINK20=1`` is set here, once, before pymavlink is imported, so that any ``mavutil`` use in
the same process also speaks MAVLink 2; the vehicles themselves use the generated v2.0 common
dialect directly (``pymavlink.dialects.v20.common``), which is MAVLink 2 whatever the environment
says.  Every MAVLink number in sitl_mock is a name from here: the dialect's enums and message
ids (``mavlink2.MAV_CMD_*``, ``MAV_MISSION_TYPE_*``, ...), and ``mavutil``'s mode mappings
(ArduPlane / ArduCopter custom modes by name, PX4's main and sub modes).

pymavlink 2.4.x's bundled common dialect predates the ``opaque_id`` extension of MISSION_COUNT
and MISSION_ACK (uint32, appended after ``mission_type``).  :class:`MissionCountOpaque` and
:class:`MissionAckOpaque` are the same messages with that extension field added; they are packed
by pymavlink's own framing (header, CRC with the unchanged CRC_EXTRA, signing).  A receiver whose
dialect lacks the field simply ignores the extra payload bytes, as MAVLink 2 requires;
:func:`opaque_id_of` reads it back from a received message's raw payload.
"""
from __future__ import annotations

import inspect
import os
import struct

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402
# ArduPilot's own messages (WIND): the dialect mavutil loads by default, so no extra import cost
from pymavlink.dialects.v20 import all as ardupilot_dialect  # noqa: E402

MAVLink = mavlink2.MAVLink
MAVError = mavlink2.MAVError
#: WIND (ardupilotmega, not in the common dialect): packed by the vehicles' common-dialect
#: MAVLink objects like any message (its own id and CRC_EXTRA); ground stations on mavutil's
#: default dialect (gcs) decode it, common-dialect parsers skip it.
WindMessage = ardupilot_dialect.MAVLink_wind_message
MAVLINK_MSG_ID_WIND: int = ardupilot_dialect.MAVLINK_MSG_ID_WIND

#: HEARTBEAT.mavlink_version: the dialect's XML version (pymavlink's heartbeat_encode default).
MAVLINK_XML_VERSION: int = inspect.signature(
    mavlink2.MAVLink.heartbeat_encode).parameters["mavlink_version"].default

#: Custom modes by name (pymavlink's mappings): ArduPlane (a fixed wing) and ArduCopter.
PLANE_MODE_NUMBERS: dict[str, int] = mavutil.mode_mapping_byname(mavlink2.MAV_TYPE_FIXED_WING)
COPTER_MODE_NUMBERS: dict[str, int] = mavutil.mode_mapping_byname(mavlink2.MAV_TYPE_QUADROTOR)
#: PX4's main modes and AUTO sub modes (px4_custom_mode.h, as pymavlink names them).
PX4_MAIN_MODES = {"MANUAL": mavutil.PX4_CUSTOM_MAIN_MODE_MANUAL,
                  "ALTCTL": mavutil.PX4_CUSTOM_MAIN_MODE_ALTCTL,
                  "POSCTL": mavutil.PX4_CUSTOM_MAIN_MODE_POSCTL,
                  "AUTO": mavutil.PX4_CUSTOM_MAIN_MODE_AUTO,
                  "ACRO": mavutil.PX4_CUSTOM_MAIN_MODE_ACRO,
                  "OFFBOARD": mavutil.PX4_CUSTOM_MAIN_MODE_OFFBOARD,
                  "STABILIZED": mavutil.PX4_CUSTOM_MAIN_MODE_STABILIZED}
PX4_AUTO_SUB_MODES = {"READY": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_READY,
                      "TAKEOFF": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_TAKEOFF,
                      "LOITER": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LOITER,
                      "MISSION": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_MISSION,
                      "RTL": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_RTL,
                      "LAND": mavutil.PX4_CUSTOM_SUB_MODE_AUTO_LAND}

#: Seconds from the Unix epoch to the MAVLink signing epoch, 2015-01-01 00:00:00 UTC.
SIGNING_EPOCH_UNIX_S = 1420070400


def signing_timestamp_now(unix_s: float) -> int:
    """A MAVLink signing timestamp (units of 10 us since 2015-01-01 UTC) for ``unix_s``."""
    return int((unix_s - SIGNING_EPOCH_UNIX_S) * 100_000)


class MissionCountOpaque(mavlink2.MAVLink_mission_count_message):
    """MISSION_COUNT with the ``opaque_id`` extension (uint32, 0 = not supported)."""

    fieldnames = ["target_system", "target_component", "count", "mission_type", "opaque_id"]
    _wire = struct.Struct("<HBBBI")

    def __init__(self, target_system: int, target_component: int, count: int,
                 mission_type: int = mavlink2.MAV_MISSION_TYPE_MISSION, opaque_id: int = 0):
        super().__init__(target_system, target_component, count, mission_type)
        self._fieldnames = MissionCountOpaque.fieldnames
        self.opaque_id = opaque_id

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self._wire.pack(
            self.count, self.target_system, self.target_component, self.mission_type,
            self.opaque_id & 0xFFFFFFFF), force_mavlink1=force_mavlink1)


class MissionAckOpaque(mavlink2.MAVLink_mission_ack_message):
    """MISSION_ACK with the ``opaque_id`` extension (uint32, 0 = not supported)."""

    fieldnames = ["target_system", "target_component", "type", "mission_type", "opaque_id"]
    _wire = struct.Struct("<BBBBI")

    def __init__(self, target_system: int, target_component: int, type: int,
                 mission_type: int = mavlink2.MAV_MISSION_TYPE_MISSION, opaque_id: int = 0):
        super().__init__(target_system, target_component, type, mission_type)
        self._fieldnames = MissionAckOpaque.fieldnames
        self.opaque_id = opaque_id

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self._wire.pack(
            self.target_system, self.target_component, self.type, self.mission_type,
            self.opaque_id & 0xFFFFFFFF), force_mavlink1=force_mavlink1)


# Offset of opaque_id in the MAVLink 2 payload of each message (after the base fields and
# mission_type).
_OPAQUE_OFFSET = {mavlink2.MAVLINK_MSG_ID_MISSION_COUNT: 5, mavlink2.MAVLINK_MSG_ID_MISSION_ACK: 4}


def opaque_id_of(msg) -> int:
    """The ``opaque_id`` extension of a received MISSION_COUNT or MISSION_ACK (0 if absent).

    Works on messages decoded by any pymavlink dialect, with or without the field: MAVLink 2
    strips trailing zero bytes, so the payload is zero-padded before reading.
    """
    if getattr(msg, "opaque_id", None) is not None:
        return int(msg.opaque_id)
    off = _OPAQUE_OFFSET.get(msg.get_msgId())
    if off is None:
        return 0
    buf = bytes(msg.get_msgbuf() or b"")
    if not buf:
        return 0
    hlen = mavlink2.HEADER_LEN_V2 if buf[0] == mavlink2.PROTOCOL_MARKER_V2 else mavlink2.HEADER_LEN_V1
    payload = buf[hlen:hlen + buf[1]]
    payload = payload + bytes(max(0, off + 4 - len(payload)))
    return struct.unpack_from("<I", payload, off)[0]
