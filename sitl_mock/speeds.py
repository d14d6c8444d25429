"""What speed a mock vehicle flies: DO_CHANGE_SPEED's rules, the wind, and a slowing fault.

As ArduPilot does (measured on SITL, bench/results/wind_bench.txt):

* a plane ("plane" kind) flies an airspeed: AIRSPEED_CRUISE or the last DO_CHANGE_SPEED
  airspeed (type 0, only within [AIRSPEED_MIN, AIRSPEED_MAX], else ignored); a ground speed
  (type 1) is a minimum ground speed (ArduPlane's MIN_GROUNDSPEED): the airspeed is raised,
  up to AIRSPEED_MAX, until the ground speed along the course reaches it, wind included.  The
  airspeed is indicated (equivalent) airspeed; it moves through the air at the true airspeed,
  :func:`sitl_mock.wind.tas_per_eas` times more;
* a copter holds a ground speed (WPNAV_SPEED or DO_CHANGE_SPEED) along its track, at most its
  top speed (ANGLE_MAX), and in wind at most what its lean can hold against the air
  (:func:`sitl_mock.limits.copter_air_limit_m_s`): a headwind slows it, a crosswind a little;
* a "generic" vehicle flies the speed asked through the air.

A slowing fault (:meth:`SpeedRules.slow`) caps it all: a plane's airspeed, a copter's speed over
the ground and through the air.
"""
from __future__ import annotations

import math

from ._mav import mavlink2 as m
from .limits import copter_air_limit_m_s
from .wind import tas_per_eas


def wind_along_across(course_rad: float, we: float, wn: float) -> tuple[float, float]:
    """The wind (east, north m/s) along the course and across it (to its right), m/s."""
    s, c = math.sin(course_rad), math.cos(course_rad)
    return we * s + wn * c, we * c - wn * s


class SpeedRules:
    """The speeds of one vehicle's flight: what was commanded and what a fault allows."""

    def __init__(self):
        self.commanded_m_s: float | None = None  # plane: airspeed; copter / generic: speed
        self.min_ground_m_s = 0.0  # plane: DO_CHANGE_SPEED ground speed (MIN_GROUNDSPEED)
        self.cap_m_s: float | None = None  # a slowing fault

    def change(self, p, speed_type: int, v: float) -> bool:
        """DO_CHANGE_SPEED (v m/s) for limits ``p`` (FlightParams): generic takes it as is; a
        copter up to its top speed; a plane an airspeed (type 0) only within [min, max] (else
        ignored, as ArduPlane does), a ground speed (type 1) as a minimum.  False when the
        speed was not taken."""
        if v <= 0:
            return False
        if p.kind == "copter":
            self.commanded_m_s = min(v, p.max_speed_m_s)
        elif p.kind == "plane":
            if speed_type == m.SPEED_TYPE_GROUNDSPEED:
                self.min_ground_m_s = v
            elif p.min_speed_m_s <= v <= p.max_speed_m_s:
                self.commanded_m_s = v
            else:
                return False
        else:
            self.commanded_m_s = v
        return True

    @staticmethod
    def check_cap(p, cap_m_s: float) -> None:
        """ValueError (one line) unless ``cap_m_s`` can slow a vehicle of limits ``p``."""
        if not (math.isfinite(cap_m_s) and cap_m_s > 0):
            raise ValueError(f"a slowed vehicle's top speed must be a finite number > 0 m/s, got {cap_m_s!r}")
        if p.kind == "plane" and cap_m_s < p.min_speed_m_s:
            raise ValueError(f"a plane cannot fly slower than its minimum airspeed "
                             f"{p.min_speed_m_s:g} m/s (AIRSPEED_MIN), asked {cap_m_s:g}")

    def slow(self, p, cap_m_s: float | None) -> None:
        """Cap the speed at ``cap_m_s`` (None lifts the cap); a plane not below its minimum."""
        if cap_m_s is not None:
            self.check_cap(p, cap_m_s)
        self.cap_m_s = cap_m_s

    def top_m_s(self, p) -> float:
        """The top speed of limits ``p``, or the slowing fault's cap when lower."""
        return p.max_speed_m_s if self.cap_m_s is None else min(p.max_speed_m_s, self.cap_m_s)

    def nominal_m_s(self, p) -> float:
        """The speed in calm air (a plane's indicated airspeed): what radii are reckoned with."""
        v = self.commanded_m_s or p.cruise_speed_m_s
        if p.kind == "plane":
            v = max(v, self.min_ground_m_s)
        v = min(max(v, p.min_speed_m_s), p.max_speed_m_s)
        return v if self.cap_m_s is None else min(v, self.cap_m_s)

    def plane_eas_m_s(self, p, tas: float, along: float, across: float) -> float:
        """A plane's indicated airspeed on a course with wind ``along`` / ``across`` it."""
        v = self.commanded_m_s or p.cruise_speed_m_s
        if self.min_ground_m_s > 0:  # raised until the ground speed reaches the minimum
            v = max(v, math.hypot(self.min_ground_m_s - along, across) / tas)
        v = min(max(v, p.min_speed_m_s), p.max_speed_m_s)
        return v if self.cap_m_s is None else min(v, self.cap_m_s)

    def flown_m_s(self, p, course_rad: float, drift: tuple[float, float],
                  alt_amsl_m: float) -> tuple[float, float]:
        """(speed, uncompensated cross drift m/s) for a leg on ``course_rad`` in the wind
        ``drift`` (east, north m/s): a plane's true airspeed, a generic vehicle's airspeed, a
        copter's ground speed along the track (and, when the crosswind is beyond its lean, the
        part of it it cannot hold, to the right of the course)."""
        we, wn = drift
        if p.kind == "plane":
            tas = tas_per_eas(alt_amsl_m)
            along, across = wind_along_across(course_rad, we, wn) if (we or wn) else (0.0, 0.0)
            return self.plane_eas_m_s(p, tas, along, across) * tas, 0.0
        v = self.nominal_m_s(p)
        if p.kind != "copter" or not (we or wn):
            return v, 0.0
        along, across = wind_along_across(course_rad, we, wn)
        top = self.top_m_s(p)
        room = copter_air_limit_m_s(top, across)
        if room is None:  # the crosswind alone takes all its lean: blown off the track
            return along, across - math.copysign(top, across)
        return min(v, along + room), 0.0
