"""What one vehicle reported while flying (:class:`FlightLog`): the record a replay's tracks and
checks are made of (:mod:`gcs.app.tracks`), kept by :class:`gcs.flight.vehicle_run.VehicleRun`
in flight and rebuilt from a ``.tlog`` by :mod:`gcs.app.recorded`."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class FlightLog:
    """What one vehicle reported while flying.

    ``samples``: GLOBAL_POSITION_INT as (time_s, lat_e7, lon_e7, alt_amsl_m, rel_alt_m), in the
    order received.  ``reached``: {seq: time_s of the last position before the
    MISSION_ITEM_REACHED}.  ``start_s``: the vehicle's time of the last position received before
    its start was acknowledged (None: no position yet).  ``takeoff_end_s``: its time when it
    left its NAV_TAKEOFF item (None: none, or never left).  ``kind``: "copter", "plane" or
    "other" (HEARTBEAT).  ``speedup``: vehicle seconds per wall second measured in flight.
    """

    sysid: int
    goal_seq: int
    takeoff_seq: int = -1
    kind: str = "other"
    samples: list[tuple[float, int, int, float, float]] = field(default_factory=list)
    reached: dict[int, float] = field(default_factory=dict)
    current_seq: int = -1
    start_s: float | None = None
    takeoff_end_s: float | None = None
    started_wall: float | None = None
    finished_wall: float | None = None
    speed_commands: list[tuple[float, float]] = field(default_factory=list)  # (s since start, m/s)
    hold_seq: int = -1                # its start-delay NAV_LOITER_TIME item (-1: none)
    hold_end_s: float | None = None   # its time when it reached the item after it (back on its path)
    swaps: list[tuple] = field(default_factory=list)  # (s since start, resume seq, old goal seq, sample)
    speedup: float | None = None
    message: str = ""
    heading_deg: float | None = None  # its last GLOBAL_POSITION_INT's hdg (None: not reported)
    mode: str = ""                    # its last HEARTBEAT's mode, by pymavlink's names
    armed: bool = False               # ... and whether it was armed
    lost_link: bool = False  # its telemetry stopped in flight (TELEMETRY_LOSS_S)
    joined_s: float | None = None  # flying already when the replay began: its time when joined

    @property
    def last_time_s(self) -> float | None:
        return self.samples[-1][0] if self.samples else None

    @property
    def arrived(self) -> bool:
        return self.goal_seq in self.reached or self.current_seq > self.goal_seq

    def add_position(self, m) -> bool:
        """A GLOBAL_POSITION_INT appended as a sample, unless it is older than the last one
        (reordered, or from before a reboot: the track stays monotonic); True if appended."""
        ts = m.time_boot_ms / 1000.0
        if self.samples and ts < self.samples[-1][0]:
            return False
        self.samples.append((ts, int(m.lat), int(m.lon), m.alt / 1000.0, m.relative_alt / 1000.0))
        return True

    def passed_item(self, seq: int) -> None:
        """MISSION_CURRENT of a started flight at ``seq``: the end of the take-off and of the start
        hold noted (at the last sample's time) as the vehicle goes past them."""
        if 0 <= self.takeoff_seq < seq and self.takeoff_end_s is None:
            self.takeoff_end_s = self.last_time_s
        if 0 <= self.hold_seq and seq > self.hold_seq + 1 and self.hold_end_s is None:
            self.hold_end_s = self.last_time_s
        self.current_seq = max(self.current_seq, seq)
