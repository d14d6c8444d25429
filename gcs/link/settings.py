"""Every tunable of the uploader (:class:`UploadSettings`), with its default and its reason."""
from __future__ import annotations

from dataclasses import dataclass

from ..dialect import MAV

__all__ = ["UploadSettings"]


@dataclass(frozen=True)
class UploadSettings:
    """Every tunable of the uploader, in seconds unless the name says otherwise.

    ``rto_initial_s`` is the reply timeout before any RTT was measured (the MAVLink guide's
    1500 ms); then ``max(srtt + 4 rttvar, min(rto_srtt_factor * srtt, srtt + rto_burst_s))``
    clamped to [``rto_min_s``, ``rto_max_s``], multiplied by ``backoff`` per consecutive retry
    (the second term matters where queueing makes the RTT long and bursty: many vehicles on
    one port, where every vehicle's reply waits behind the others' in the same burst).  On a
    link shared by N vehicles the floor is ``rto_min_s + (N - 1) * rto_per_vehicle_s``: each
    has one exchange in flight and a stall of either side delays all of them at once.  A
    transfer gives up after ``max_retries`` consecutive re-sends or ``stall_timeout_s``
    without progress, whichever comes first.
    Without ``lookahead``, a mid-mission item is re-sent unasked ``fast_resends`` times at
    that timeout, then ``slow_resends`` times at least ``slow_resend_s`` apart (the vehicle's
    own re-request should come first); then the attempt ends (the vehicle forgot the
    transfer).  After ``final_resends`` unanswered re-sends of the last item the attempt ends,
    and a download shows whether the vehicle holds the mission (its final ACK lost) before
    any new attempt.  A failed upload is retried up to ``upload_attempts`` times in all, plus
    up to ``final_ack_attempts`` more for attempts where every item was taken and only the
    final MISSION_ACK never came.  A download whose ``download_restart_after`` re-requests in a
    row went unanswered starts over with MISSION_REQUEST_LIST (at most ``download_restarts``
    times): the vehicle may have timed out its side.

    While the RTT estimate rests only on upper-bound samples (replies that may have come on the
    vehicle's own timer), the timeout is at least ``rto_provisional_s``: on a link shared by
    many vehicles the first clean samples come under the full load.  A sample at least
    ``vehicle_timer_s`` long on a link not known to be that slow counts as an upper bound (the
    vehicle may have answered on its own re-request timer, MAVSDK 0.5 s); a PING, every
    ``ping_period_s`` with other traffic while only upper bounds are known, measures the RTT
    without ambiguity (MAVSDK and PX4 answer it).  Before any RTT is known, MISSION_REQUEST_LIST
    and MISSION_COUNT are re-sent after ``list_retry_s`` (at least ``rto_min_s``), not
    ``rto_initial_s``: a copy changes nothing.  A request for the item
    last sent that comes within ``min(duplicate_window_s, srtt / 2)`` of sending it answers a
    duplicate (the vehicle saw our item twice), not a loss: it is not answered again, so one
    spurious re-send cannot start an endless chain of duplicates.  With ``lookahead`` (the
    vehicle takes items in order and serves requests out of order: ArduPilot, MAVSDK; not
    PX4), a mid-mission re-send carries the items from k on, one more for each re-send in a
    row (at most ``lookahead_max``): whichever of our item or the vehicle's request was lost,
    the vehicle goes on at once instead of on its own timer (MAVSDK 0.5 s, restarted by every
    item it receives, duplicates too; ArduPilot 1 s).  On a lossy link (more than
    ``lossy_above`` of recent exchanges needed a re-send) with ``lookahead`` both transfers
    are windowed, with a timeout floor of ``window_rto_min_s`` (an early re-send is a
    duplicate the vehicle drops): the upload keeps ``window`` items in flight past the
    vehicle's latest request (its requests are cumulative ACKs) and a re-send goes back to that
    request, through one past the highest item sent; the download keeps ``window`` requests in
    flight, always in order from the first missing item (MAVSDK serves a request for its next
    item and ignores one above it; a request for the item after one it sent renews its limit of
    5 copies per item), and asks again at once when an item past a gap arrives; after
    ``download_rewind_after`` silent windows in a row, every other one starts where an
    earlier window started (one sent while items were in flight may have taken MAVSDK's next
    item below ours).  Windowed, a download restarts only after ``download_restart_s``
    without an item.
    """

    discover_timeout_s: float = 5.0
    rto_initial_s: float = 1.5
    rto_min_s: float = 0.01
    rto_max_s: float = 1.5
    backoff: float = 1.25
    max_retries: int = 20
    min_retries: int = 4
    stall_timeout_s: float = 6.0
    upload_attempts: int = 3
    final_ack_attempts: int = 4
    fast_resends: int = 4
    slow_resends: int = 4
    final_resends: int = 6
    slow_resend_s: float = 1.2
    download_restart_after: int = 8
    download_restarts: int = 3
    download_restart_s: float = 1.0
    download_rewind_after: int = 4
    no_space_retry_s: float = 8.0
    no_space_backoff_s: float = 0.5
    verify: bool = True
    backup: bool = True
    restore: bool = True
    target_component: int = MAV.MAV_COMP_ID_AUTOPILOT1
    heartbeat_period_s: float = 1.0
    silent_after_s: float = 3.0
    rto_srtt_factor: float = 3.0
    rto_burst_s: float = 0.1
    rto_per_vehicle_s: float = 0.005
    rto_provisional_s: float = 0.25
    duplicate_window_s: float = 0.1
    lookahead: bool | None = None  # None: from the HEARTBEAT (all but PX4)
    lookahead_max: int = 4
    window: int = 8
    window_rto_min_s: float = 0.003
    list_retry_s: float = 0.25
    vehicle_timer_s: float = 0.45
    ping_period_s: float = 0.2
    lossy_above: float = 0.05
    atomic: bool | None = None  # None: from the HEARTBEAT (PX4 atomic, others not)
    ardupilot: bool | None = None  # None: from the HEARTBEAT autopilot field
