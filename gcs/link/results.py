"""What an operation with one vehicle ends in: results, what the vehicle holds, the reports.

Pure data: :class:`UploadResult` (one per operation), :class:`Holds` (what a vehicle holds after
an upload), :class:`UploadReport` / :class:`DownloadReport` / :class:`OperationReport`.
Seconds are wall seconds from the operation's start to its end.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass

from ..mission.items import MissionItem
from ..dialect import MAV

__all__ = ["UploadResult", "Holds", "UploadReport", "DownloadReport", "OperationReport",
           "result_from_ack"]


class UploadResult(str, enum.Enum):
    """The outcome of one operation with one vehicle."""

    ACCEPTED = "accepted"
    TIMEOUT = "timeout"
    DENIED = "denied"
    NO_SPACE = "no space"
    UNSUPPORTED = "unsupported"
    UNSUPPORTED_FRAME = "unsupported frame"
    INVALID = "invalid"
    INVALID_SEQUENCE = "invalid sequence"
    PROTOCOL_ERROR = "protocol error"
    NO_VEHICLE = "no vehicle"
    VERIFY_FAILED = "verify failed"
    CANCELLED = "cancelled"
    SIGNING = "signing error"
    ERROR = "error"

    @property
    def ok(self) -> bool:
        return self is UploadResult.ACCEPTED


_ACK_RESULTS = {
    MAV.MAV_MISSION_ACCEPTED: UploadResult.ACCEPTED,
    MAV.MAV_MISSION_UNSUPPORTED_FRAME: UploadResult.UNSUPPORTED_FRAME,
    MAV.MAV_MISSION_UNSUPPORTED: UploadResult.UNSUPPORTED,
    MAV.MAV_MISSION_NO_SPACE: UploadResult.NO_SPACE,
    MAV.MAV_MISSION_INVALID_SEQUENCE: UploadResult.INVALID_SEQUENCE,
    MAV.MAV_MISSION_DENIED: UploadResult.DENIED,
    MAV.MAV_MISSION_OPERATION_CANCELLED: UploadResult.CANCELLED,
}


def result_from_ack(ack_type: int) -> UploadResult:
    """Map a MAV_MISSION_RESULT to our enum (MAV_MISSION_INVALID .. _INVALID_PARAM7: INVALID)."""
    if MAV.MAV_MISSION_INVALID <= ack_type <= MAV.MAV_MISSION_INVALID_PARAM7:
        return UploadResult.INVALID
    return _ACK_RESULTS.get(ack_type, UploadResult.ERROR)


class Holds(str, enum.Enum):
    """What a vehicle holds after an upload (``verified``: confirmed by a download)."""

    NEW_VERIFIED = "new mission (verified)"
    NEW_UNVERIFIED = "new mission? (accepted, not verified)"
    NOT_REACHED = "unchanged (not reached)"
    PREVIOUS_KEPT = "previous mission (kept)"
    PREVIOUS_VERIFIED = "previous mission (kept, verified)"
    PREVIOUS_RESTORED = "previous mission (restored, verified)"
    PREVIOUS_RESTORED_UNVERIFIED = "previous mission? (restored, not verified)"
    NOTHING = "no mission"
    PARTIAL = "partial or wrong mission"
    UNKNOWN = "unknown (may be partial)"


@dataclass(frozen=True)
class UploadReport:
    """What happened with one vehicle.  ``seconds`` is wall time from start to the end."""

    sysid: int
    result: UploadResult
    message: str
    retries: int
    seconds: float
    opaque_id: int = 0
    items: int = 0
    verified: bool = False
    restored: bool | None = None  # None: no restore needed or possible; True/False: tried
    previous: tuple[MissionItem, ...] | None = None
    rtt_s: float | None = None
    autopilot: int | None = None
    holds: Holds = Holds.UNKNOWN
    differences: tuple[str, ...] = ()  # every difference of the last failed verification
    vehicle_type: int | None = None  # HEARTBEAT type (MAV_TYPE)

    @property
    def ok(self) -> bool:
        return self.result is UploadResult.ACCEPTED and self.verified


@dataclass(frozen=True)
class DownloadReport:
    sysid: int
    result: UploadResult
    message: str
    items: tuple[MissionItem, ...]
    retries: int
    seconds: float
    opaque_id: int = 0
    home: MissionItem | None = None  # ArduPilot's HOME_POSITION when it reported 0 items


@dataclass(frozen=True)
class OperationReport:
    sysid: int
    result: UploadResult
    message: str
    retries: int
    seconds: float
