"""What a :class:`gcs.link.job.VehicleJob` does (:class:`JobKind`) and where it is
(:class:`JobPhase`), as enums."""
from __future__ import annotations

import enum

__all__ = ["JobKind", "JobPhase"]


class JobKind(enum.Enum):
    """The operation a job runs after discovery: the verified upload (back up, upload, verify,
    restore on failure), a download, a clear, a set-current, or a caller's own (``op``)."""

    UPLOAD = "upload"
    DOWNLOAD = "download"
    CLEAR = "clear"
    SET_CURRENT = "set_current"
    OP = "op"


class JobPhase(enum.Enum):
    """The phase a job is in: discovery, then its kind's transfers (an upload's backup,
    upload, verify, inspect, restore and restore check; a download and its home request)."""

    DISCOVER = "discover"
    BACKUP = "backup"
    UPLOAD = "upload"
    VERIFY = "verify"
    INSPECT = "inspect"
    RESTORE = "restore"
    RESTORE_CHECK = "restore_check"
    DOWNLOAD = "download"
    HOME = "home"
    CLEAR = "clear"
    SET_CURRENT = "set_current"
    OP = "op"
