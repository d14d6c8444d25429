"""Every tunable of the uploader (:class:`UploadSettings`), with its default and its reason."""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["UploadSettings"]


@dataclass(frozen=True)
class UploadSettings:
    """Every tunable of the uploader, in seconds unless the name says otherwise.

    ``rto_initial_s`` is the reply timeout before any RTT was measured (the MAVLink guide's
    1500 ms); then ``srtt + 4 rttvar`` clamped to [``rto_min_s``, ``rto_max_s``], multiplied
    by ``backoff`` per consecutive retry.  A transfer gives up after ``max_retries``
    consecutive re-sends or ``stall_timeout_s`` without progress, whichever comes first.
    A mid-mission item is re-sent unasked ``fast_resends`` times at that timeout, then
    ``slow_resends`` times at least ``slow_resend_s`` apart (the vehicle's own re-request
    should come first); then the attempt ends (the vehicle forgot the transfer).
    After ``final_resends`` unanswered re-sends of the last item the attempt ends.
    A failed upload is retried up to ``upload_attempts`` times in all, plus up to
    ``final_ack_attempts`` more for attempts where every item was taken and only the final
    MISSION_ACK never came.  A download whose ``download_restart_after`` re-requests in a row
    went unanswered starts over with MISSION_REQUEST_LIST (at most ``download_restarts``
    times): the vehicle may have timed out its side.
    """

    discover_timeout_s: float = 5.0
    rto_initial_s: float = 1.5
    rto_min_s: float = 0.03
    rto_max_s: float = 1.5
    backoff: float = 1.25
    max_retries: int = 12
    min_retries: int = 4
    stall_timeout_s: float = 6.0
    upload_attempts: int = 3
    final_ack_attempts: int = 4
    fast_resends: int = 4
    slow_resends: int = 6
    final_resends: int = 6
    slow_resend_s: float = 0.75
    download_restart_after: int = 8
    download_restarts: int = 3
    no_space_retry_s: float = 8.0
    no_space_backoff_s: float = 0.5
    verify: bool = True
    backup: bool = True
    restore: bool = True
    target_component: int = 1
    heartbeat_period_s: float = 1.0
    silent_after_s: float = 3.0
    atomic: bool | None = None  # None: from the HEARTBEAT (PX4 atomic, others not)
    ardupilot: bool | None = None  # None: from the HEARTBEAT autopilot field
