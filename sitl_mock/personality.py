"""How ArduPilot and PX4 differ on the wire, as far as the mission protocol and flight go.

Every number here is a default that the :class:`~sitl_mock.MockFleet` API can override (tests
shorten the stall timers).  Sources: ../shared/reference/MAVLINK.md and the issue.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

from ._mav import (COPTER_MODE_NUMBERS, PLANE_MODE_NUMBERS, PX4_AUTO_SUB_MODES, PX4_MAIN_MODES,
                   mavlink2 as m)

#: ArduPlane custom modes the mock flies (HEARTBEAT custom_mode, pymavlink's numbers).
AP_MODES = {name: PLANE_MODE_NUMBERS[name] for name in
            ("MANUAL", "CIRCLE", "STABILIZE", "FBWA", "AUTO", "RTL", "LOITER", "TAKEOFF", "GUIDED",
             "QLAND")}
#: ArduCopter custom modes the mock flies.
COPTER_MODES = {name: COPTER_MODE_NUMBERS[name] for name in
                ("STABILIZE", "ALT_HOLD", "AUTO", "GUIDED", "LOITER", "RTL", "CIRCLE", "LAND", "BRAKE")}
#: Vehicle types an ArduPilot mock can be: HEARTBEAT type and custom modes of each.
VEHICLE_TYPES = ("plane", "copter")

#: PX4 main modes and AUTO sub modes.
PX4_MAIN = PX4_MAIN_MODES
PX4_AUTO_SUB = PX4_AUTO_SUB_MODES
#: PX4's custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h: a union of bytes).
PX4_MAIN_SHIFT, PX4_SUB_SHIFT = 16, 24
PX4_BYTE_MASK = 0xFF


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's 32-bit custom_mode from its main and sub mode numbers."""
    return (main << PX4_MAIN_SHIFT) | (sub << PX4_SUB_SHIFT)


@dataclass(frozen=True)
class Personality:
    """Wire behaviour of one autopilot family.

    re_request_s: seconds (of the vehicle clock: wall time outside pauses) of silence before the
        vehicle asks again for the item it waits for.
    stall_s: seconds (vehicle clock) without progress after which an upload is cancelled.
    request_msg_id: message the vehicle uses to ask for items during an upload
        (MISSION_REQUEST or MISSION_REQUEST_INT).
    seq0_is_home: download reports the vehicle's home as item 0 (ArduPilot).
    report_non_int_frames: download reports frames without the ``_INT`` suffix (ArduPilot).
    atomic: a new mission replaces the old only once complete (PX4); otherwise items are
        written as they arrive (ArduPilot), so a failed upload leaves a mixed mission.
    crc_opaque_id: MISSION_COUNT / MISSION_ACK carry a CRC32 of the stored mission (PX4).
    nak_invalid_sequence: an out-of-sequence item is answered with MISSION_ACK
        INVALID_SEQUENCE, which does not end the transfer (ArduPilot), before re-requesting.
    terrain_frames: MAV_FRAME_GLOBAL_TERRAIN_ALT(_INT) accepted (ArduPilot) or refused with
        UNSUPPORTED_FRAME (PX4).
    boot_no_space_s: simulated seconds after the first client's first message during which
        MISSION_COUNT is answered with NO_SPACE and STATUSTEXT "Only 0 items are supported",
        followed by ``boot_silent_s`` in which it is not answered at all (ArduPilot, measured on
        SITL: 1.5-2.4 s; 0 disables).
    telemetry_on_request: position / mission telemetry is streamed only after the ground station
        asks (REQUEST_DATA_STREAM or MAV_CMD_SET_MESSAGE_INTERVAL), as ArduCopter does (ArduPlane
        streams at 1 Hz from boot: its MAVn_* stream rates default to 1).
    vehicle: "plane" (fixed wing, ArduPlane modes) or "copter" (quadrotor, ArduCopter modes).
    """

    name: str
    autopilot: int
    re_request_s: float
    stall_s: float
    request_msg_id: int
    seq0_is_home: bool
    report_non_int_frames: bool
    atomic: bool
    crc_opaque_id: bool
    nak_invalid_sequence: bool
    terrain_frames: bool
    boot_no_space_s: float = 0.0
    boot_silent_s: float = 0.5
    telemetry_on_request: bool = False
    vehicle: str = "plane"

    @property
    def is_ardupilot(self) -> bool:
        """True for the ArduPilot family (Plane or Copter)."""
        return self.name == "ardupilot"

    @property
    def mav_type(self) -> int:
        """HEARTBEAT type: MAV_TYPE_QUADROTOR for an ArduCopter, else MAV_TYPE_FIXED_WING."""
        if self.is_copter:
            return m.MAV_TYPE_QUADROTOR
        return m.MAV_TYPE_FIXED_WING

    @property
    def is_copter(self) -> bool:
        """True for an ArduCopter."""
        return self.is_ardupilot and self.vehicle == "copter"

    def _ap_modes(self) -> dict:
        return COPTER_MODES if self.vehicle == "copter" else AP_MODES

    def updated(self, **changes) -> "Personality":
        """A copy with ``changes`` applied."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    # --- modes -------------------------------------------------------------------------
    def custom_mode(self, name: str) -> int:
        """custom_mode value of the named mode (AUTO, LOITER, RTL, LAND, GUIDED, TAKEOFF, MANUAL)."""
        if self.name == "ardupilot":
            if self.vehicle == "copter":
                return COPTER_MODES[name]
            return AP_MODES["QLAND" if name == "LAND" else name]
        if name in PX4_AUTO_SUB:
            return px4_custom_mode(PX4_MAIN["AUTO"], PX4_AUTO_SUB[name])
        if name == "GUIDED":
            return px4_custom_mode(PX4_MAIN["AUTO"], PX4_AUTO_SUB["LOITER"])
        return px4_custom_mode(PX4_MAIN.get(name, PX4_MAIN["MANUAL"]))

    def mode_name(self, custom_mode: int) -> str | None:
        """The mode name of a custom_mode value, or None if this autopilot has no such mode."""
        if self.name == "ardupilot":
            for k, v in self._ap_modes().items():
                if v == custom_mode:
                    return "LAND" if k == "QLAND" else k
            return None
        main = (custom_mode >> PX4_MAIN_SHIFT) & PX4_BYTE_MASK
        sub = (custom_mode >> PX4_SUB_SHIFT) & PX4_BYTE_MASK
        if main == PX4_MAIN["AUTO"]:
            for k, v in PX4_AUTO_SUB.items():
                if v == sub:
                    return k if k != "MISSION" else "AUTO"
            return None
        for k, v in PX4_MAIN.items():
            if v == main:
                return k
        return None

    def mode_from_command(self, param1: float, param2: float, param3: float) -> str | None:
        """Mode name asked for by MAV_CMD_DO_SET_MODE (param1 base mode, param2 custom mode,
        param3 PX4 sub mode), or None if not a known mode."""
        if self.name == "ardupilot":
            return self.mode_name(int(param2))
        return self.mode_name(px4_custom_mode(int(param2), int(param3)))


ARDUPILOT = Personality(
    name="ardupilot", autopilot=m.MAV_AUTOPILOT_ARDUPILOTMEGA, re_request_s=1.0, stall_s=8.0,
    request_msg_id=m.MAVLINK_MSG_ID_MISSION_REQUEST, seq0_is_home=True,
    report_non_int_frames=True, atomic=False, crc_opaque_id=False, nak_invalid_sequence=True,
    terrain_frames=True, boot_no_space_s=1.6, telemetry_on_request=False, vehicle="plane")

PX4 = Personality(
    name="px4", autopilot=m.MAV_AUTOPILOT_PX4, re_request_s=0.25, stall_s=5.0,
    request_msg_id=m.MAVLINK_MSG_ID_MISSION_REQUEST_INT, seq0_is_home=False,
    report_non_int_frames=False, atomic=True, crc_opaque_id=True, nak_invalid_sequence=False,
    terrain_frames=False, boot_no_space_s=0.0, telemetry_on_request=False)

PERSONALITIES = {"ardupilot": ARDUPILOT, "px4": PX4}


def get_personality(name: str, vehicle: str | None = None) -> Personality:
    """The named personality (``ardupilot`` or ``px4``), for ArduPilot of ``vehicle`` type
    ("plane", the default, or "copter"); a clear ValueError otherwise."""
    try:
        p = PERSONALITIES[name.lower()]
    except KeyError:
        raise ValueError(f"unknown personality {name!r}; choose one of "
                         f"{', '.join(PERSONALITIES)}") from None
    return with_vehicle(p, vehicle)


def with_vehicle(p: Personality, vehicle: str | None) -> Personality:
    """``p`` as a ``vehicle`` ("plane" / "copter"); ArduCopter asks for telemetry first,
    ArduPlane streams from boot.  None keeps ``p``; PX4 only flies as today's fixed wing."""
    if vehicle is None:
        return p
    if vehicle not in VEHICLE_TYPES:
        raise ValueError(f"unknown vehicle type {vehicle!r}; choose plane or copter")
    if not p.is_ardupilot:
        if vehicle != "plane":
            raise ValueError("vehicle type copter is for the ardupilot personality only")
        return p
    return replace(p, vehicle=vehicle, telemetry_on_request=(vehicle == "copter"))
