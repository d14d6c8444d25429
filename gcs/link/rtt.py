"""Round-trip time estimate of one vehicle's link (RFC 6298 smoothed RTT, Karn's rule)."""
from __future__ import annotations

from .settings import UploadSettings

__all__ = ["RttEstimator"]


class RttEstimator:
    """Smoothed round-trip time (RFC 6298: alpha 1/8, beta 1/4), all values in seconds."""

    def __init__(self, settings: UploadSettings):
        self.s = settings
        self.srtt: float | None = None
        self.rttvar = 0.0
        self.provisional = False  # srtt so far only from upper-bound samples
        self.share = 1  # vehicles in transfer on this link (their exchanges queue together)
        self.loss = 0.0  # moving fraction of exchanges that needed a re-send (1/16 per step)

    def sample(self, rtt_s: float, upper_bound: bool = False) -> None:
        """One measurement.  ``upper_bound``: the reply may have been sent on the vehicle's own
        retry timer (e.g. a MISSION_COUNT MAVSDK re-sends every 0.5 s after ours was lost, or
        a periodic HEARTBEAT), so the true RTT is at most ``rtt_s``: such a sample may lower
        the estimate but never raise it.  The first clean sample replaces an estimate made
        only of upper bounds."""
        rtt_s = max(0.0, rtt_s)
        if self.srtt is None:
            self.srtt, self.rttvar, self.provisional = rtt_s, rtt_s / 2, upper_bound
            return
        if upper_bound:
            if rtt_s >= self.srtt:
                return
            if self.provisional:
                self.srtt, self.rttvar = rtt_s, rtt_s / 2
                return
        elif self.provisional:
            self.srtt, self.rttvar, self.provisional = rtt_s, rtt_s / 2, False
            return
        self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt_s)
        self.srtt = 0.875 * self.srtt + 0.125 * rtt_s

    def note_exchange(self, lost: bool) -> None:
        """One exchange answered at once (``lost`` False) or a re-send (True)."""
        self.loss += (float(lost) - self.loss) / 16

    @property
    def lossy(self) -> bool:
        """Re-sends are frequent on this link (more than ``lossy_above`` of exchanges)."""
        return self.loss > self.s.lossy_above

    def rto(self, retries: int = 0) -> float:
        """Timeout before the next re-send, after ``retries`` consecutive re-sends."""
        if self.srtt is None:
            base = self.s.rto_initial_s
        else:
            burst = min(self.s.rto_srtt_factor * self.srtt, self.srtt + self.s.rto_burst_s)
            floor = self.s.rto_min_s + (self.share - 1) * self.s.rto_per_vehicle_s
            base = min(self.s.rto_max_s, max(floor, self.srtt + 4 * self.rttvar, burst))
            if self.provisional:  # only upper bounds so far: the load may not show yet
                base = max(base, self.s.rto_provisional_s)
        return min(self.s.rto_max_s if self.srtt is not None else max(self.s.rto_max_s, base),
                   base * self.s.backoff ** retries)
