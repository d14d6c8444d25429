"""Keeping a flying vehicle on the plan's schedule, so the fleet arrives together (eq. 3-5, f_t).

The plan gives each vehicle one commanded speed so that all arrive at the common time T.  A real
vehicle does not fly exactly what it is told: ArduPlane holds an *equivalent* airspeed, so in
SITL its ground speed at 1.0-1.75 km AMSL is 13-19 % above the commanded value (measured:
20.7 m/s airspeed, 24.6 m/s ground speed at 1750 m, still air), and not by the same factor for
every vehicle; L1 / S-curve navigation cuts corners; a take-off takes its own time.  Open loop,
three planes arrived 31 s apart.  :class:`ScheduleKeeper` closes the loop as a time-coordinating
ground station does: every ``update_s`` of the vehicle's time it compares the distance still to
fly with the time left to T and asks for the speed that meets T (MAV_CMD_DO_CHANGE_SPEED),
divided by the measured ratio of ground speed to commanded speed, within the vehicle's limits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

RATIO_ALPHA = 0.05  # weight of one telemetry sample in the ground / commanded speed ratio


@dataclass
class ScheduleKeeper:
    """Speed commands for one vehicle; pure (no clock, no link), driven by telemetry samples.

    arrival_s: the planned flight time from the vehicle's start to its goal (vehicle s).
    speed_m_s: the speed its mission commands (DO_CHANGE_SPEED param2, m/s).
    min_speed_m_s / max_speed_m_s: the vehicle's limits (the scenario's, checked against its
    parameters before upload).  final_m: no new command within this many metres of the goal
    (the approach and the loiter are the vehicle's own).  update_s: vehicle seconds between
    commands; min_change_m_s: smaller corrections are not sent.
    """

    arrival_s: float
    speed_m_s: float
    min_speed_m_s: float
    max_speed_m_s: float
    final_m: float = 300.0
    update_s: float = 5.0
    min_change_m_s: float = 0.2
    cmd_m_s: float = field(init=False)
    ratio: float = field(init=False, default=1.0)
    last_s: float | None = field(init=False, default=None)
    history: list[tuple[float, float]] = field(init=False, default_factory=list)

    def __post_init__(self):
        self.cmd_m_s = self.speed_m_s

    def retime(self, arrival_s: float | None, speed_m_s: float) -> None:
        """A new mission was swapped in (gcs.flight.dynamic): its planned arrival (vehicle s since
        the start; None or not finite: no schedule any more, e.g. a hold) and commanded speed.
        The measured ground / commanded ratio is kept: it is the vehicle's, not the mission's."""
        self.arrival_s = arrival_s if arrival_s is not None and math.isfinite(arrival_s) else math.nan
        self.speed_m_s = self.cmd_m_s = speed_m_s
        self.last_s = None

    def sample(self, ground_speed_m_s: float) -> None:
        """One telemetry sample of the horizontal ground speed (m/s) while cruising."""
        if self.cmd_m_s > 0.5 and ground_speed_m_s > 0.5:
            r = ground_speed_m_s / self.cmd_m_s
            self.ratio += RATIO_ALPHA * (r - self.ratio)

    def wanted(self, flown_s: float, remaining_m: float) -> float | None:
        """The speed (m/s) :meth:`update` would ask for now, without sending or remembering it
        (None: none, near or past the goal)."""
        if not (math.isfinite(remaining_m) and math.isfinite(flown_s) and math.isfinite(self.arrival_s)) \
                or remaining_m < self.final_m:
            return None
        left_s = self.arrival_s - flown_s
        need = remaining_m / left_s if left_s > 1.0 else math.inf
        return min(max(need / max(self.ratio, 0.2), self.min_speed_m_s), self.max_speed_m_s)

    def update(self, flown_s: float, remaining_m: float) -> float | None:
        """The speed to command now (m/s), or None to leave the current one.

        flown_s: vehicle seconds since the start; remaining_m: horizontal metres still to fly
        along the route to the goal.
        """
        if self.last_s is not None and flown_s - self.last_s < self.update_s:
            return None
        cmd = self.wanted(flown_s, remaining_m)
        if cmd is None:
            return None
        self.last_s = flown_s
        if abs(cmd - self.cmd_m_s) < self.min_change_m_s:
            return None
        self.cmd_m_s = cmd
        self.history.append((flown_s, cmd))
        return cmd
