"""Round-trip time estimate of one vehicle's link (RFC 6298 smoothed RTT, Karn's rule), and
PING probes that measure it without ambiguity while only upper bounds are known."""
from __future__ import annotations

from ..dialect import MAV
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
        self._pings: dict[int, int] = {}  # PING seq -> its time_usec (our clock, us)
        self._ping_seq = 0
        self._next_ping = -float("inf")

    def ping(self, now: float):
        """A PING request (target 0: answered by MAVSDK, PX4) while no clean sample is known
        (at most one per ``ping_period_s``), else None.  Its answer echoes our time and seq, so
        it is never ambiguous: no Karn's rule, no vehicle timer."""
        if (self.srtt is not None and not self.provisional) or now < self._next_ping:
            return None
        self._next_ping = now + self.s.ping_period_s
        self._ping_seq = (self._ping_seq + 1) % 2 ** 32
        usec = max(0, int(now * 1e6))
        self._pings[self._ping_seq] = usec
        return MAV.MAVLink_ping_message(usec, self._ping_seq, 0, 0)

    def on_ping(self, msg, now: float) -> None:
        """A PING from the vehicle: the answer to one of ours becomes a clean sample."""
        seq = int(msg.seq)
        if self._pings.get(seq) != int(msg.time_usec) or not getattr(msg, "target_system", 0):
            return  # the vehicle's own request, or not ours
        sent = self._pings.pop(seq) / 1e6
        self.sample(now - sent, echo=True)

    def sample(self, rtt_s: float, upper_bound: bool = False, echo: bool = False) -> None:
        """One measurement.  ``upper_bound``: the reply may have been sent on the vehicle's own
        retry timer (e.g. a MISSION_COUNT MAVSDK re-sends every 0.5 s after ours was lost, or
        a periodic HEARTBEAT), so the true RTT is at most ``rtt_s``: such a sample may lower
        the estimate but never raise it.  The first clean sample replaces an estimate made
        only of upper bounds.  ``echo``: the answer echoes what we sent (PING): always clean."""
        rtt_s = max(0.0, rtt_s)
        if not echo and rtt_s >= self.s.vehicle_timer_s and (self.srtt is None
                                                              or self.provisional
                                                 or self.srtt < self.s.vehicle_timer_s / 2):
            # As late as the vehicle's own re-request timer (MAVSDK 0.5 s) on a link not
            # known to be that slow: it may have answered on that timer, our message or
            # its first answer lost.  Taken as a clean sample it would raise the timeout
            # above the vehicle's timer, and every later loss would then wait for that timer.
            upper_bound = True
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

    def rto(self, retries: int = 0, floor_s: float | None = None) -> float:
        """Timeout before the next re-send, after ``retries`` consecutive re-sends;
        ``floor_s``: the floor instead of ``rto_min_s`` (a re-send that cannot confuse the
        vehicle may come sooner)."""
        if self.srtt is None:
            base = self.s.rto_initial_s
        else:
            burst = min(self.s.rto_srtt_factor * self.srtt, self.srtt + self.s.rto_burst_s)
            least = self.s.rto_min_s if floor_s is None else floor_s
            floor = least + (self.share - 1) * self.s.rto_per_vehicle_s
            base = min(self.s.rto_max_s, max(floor, self.srtt + 4 * self.rttvar, burst))
            if self.provisional and floor_s is None:
                # only upper bounds so far: the load may not show yet
                base = max(base, self.s.rto_provisional_s)
        return min(self.s.rto_max_s if self.srtt is not None else max(self.s.rto_max_s, base),
                   base * self.s.backoff ** retries)
