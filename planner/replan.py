"""Re-planning in flight around threats that appear (issue 10): ``planner.replan``.

API (stable; exported from ``planner``)::

    Threat(ident, x_km, y_km, radius_km, top_km, known_s, velocity_km_s=(0.0, 0.0), until_s=inf)
        .centre_at(t_s) -> (x_km, y_km)    # fixed before known_s, moving from known_s on
        .exists_at(t_s) -> bool            # known_s <= t_s <= until_s
    VehicleState(sysid, t_s, x_km, y_km, z_km, heading_rad, speed_m_s, next_index)
        heading_rad: course over ground in the planner's local frame, radians from +x (east),
        counter-clockwise (atan2(v_north, v_east)); from a compass heading (0 = north,
        clockwise, as MAVLink's hdg) use heading_from_compass_deg(deg).
        next_index: index into the vehicle's current path_km (in ``plan``) of the next vertex it
        flies to (1 .. len(path_km) - 1; len(path_km) when it has arrived).
    state_on_plan(plan, sysid, t_s) -> VehicleState     # where the plan puts it at t_s
    replan(scenario, plan, t_s, states, threats, *, rng=None, margin_km=0.1, lead_s=10.0, arrival_abs_s=None)
        -> ReplanResult
    ReplanResult(plan, replanned, holds, arrival_spread_s, message, cpu_s, success,
                 start_s, arrival_abs_s, touched, min_threat_distance_km)
        plan: a PlanResult; re-planned (and held) vehicles get a new path_km that STARTS at their
            state's position and runs to the goal (held ones: to their hold point), with the
            speed_m_s to fly it and arrival_s = start_delay_s + length / speed (time along that
            path); start_delay_s is 0 unless the vehicle was still holding out (or had yet to hold
            out) its plan's start delay: then what is left of it (possibly shortened for the
            common arrival) is held at hold_vertex (0: the start, 1: the top of a vertical take-off
            leg still being climbed).  Every other vehicle keeps its VehiclePlan object unchanged.
        replanned: sysids given a new path to the goal, ascending.
        holds: {sysid: Hold(x_km, y_km, z_km, radius_km, reason)} for vehicles that cannot
            avoid a threat (e.g. it covers the goal): a loiter circle outside every threat
            (grown by margin_km) for as long as it exists; their path_km ends at the hold centre.
        arrival_spread_s: spread (s) of the absolute arrival times of the vehicles that go to
            their goals (0 when the speed limits allow the common arrival).
        start_s: {sysid: absolute time (s) at which its path_km starts} (t_s for new paths, 0.0
            for kept ones); arrival_abs_s: {sysid: absolute arrival time (s)}.
        touched: {sysid: ident of the first threat its remaining flight would enter}.
        min_threat_distance_km: smallest horizontal distance (km, negative inside) between any
            vehicle's remaining flight and any threat's wall while both exist, below its top.
        message: one line; cpu_s: process CPU seconds of the call; success: True when every
            touched vehicle got a new path clear of every threat and all checks pass (a held
            vehicle makes it False, with the reason in message and holds).

Which vehicles: a vehicle is touched when its remaining flight (from its state at ``t_s``, at its
planned speed) comes within ``margin_km`` of a threat while the threat exists, checked in space
and time (:func:`planner.replan_threat.path_intrusion`, exact).  Only threats with
``known_s <= t_s`` are known to the ground station; the others are ignored.

How (the planner's own stages on the remaining flight): the touched vehicles are re-planned from
their current positions with MMACO-DE colonies on a lattice of the free airspace minus the
threats (grown by ``margin_km``); a moving threat excludes the points it can occupy at any time
the vehicle could be there (not before ``t_s + distance / v_max``), a conservative space-time
cover.  The route runs to where the old path is clear again (1 km past its last leg in the cover)
and follows the old path from there, or, when that cannot be flown, to the goal.  The path
leaves along the leg being flown / the current heading (its first leg keeps the course for at
least ``lead_s`` s or twice the turn radius; only when that is blocked it turns at the state
within the turn limit, or takes two or three legs that turn 0.9 of the limit each), so the turn
limit (eq. 18) and the turn radius hold from the current heading; smoothing, segment (eq. 17),
climb and clearance limits are the planner's.  Separation (eqs. 1-2) is checked exactly in time against every vehicle, re-planned or
not, each on its own timing from ``t_s``; conflicts are repaired as in ``planner.plan``.  Speeds
of the re-planned vehicles are re-timed for the common arrival (eqs. 3-5) at the kept vehicles'
arrival time, within their speed limits; else the smallest spread is reported.  Every new path is
finally checked against every threat in space-time, exactly.  Same ``rng`` (or the scenario's
seed), same result.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from .replan_threat import Threat, flight_of, path_intrusion, position_at, timed_path
from .result import PlanResult

__all__ = ["Threat", "VehicleState", "Hold", "ReplanResult", "replan", "state_on_plan", "heading_from_compass_deg",
           "path_intrusion", "timed_path"]


@dataclass(frozen=True)
class VehicleState:
    """Where a vehicle is at ``t_s`` (s after take-off): position (km, local frame), course over
    ground ``heading_rad`` (radians from +x east, counter-clockwise), ground speed (m/s) and
    ``next_index``, the index in its current ``path_km`` of the vertex it flies to next."""

    sysid: int
    t_s: float
    x_km: float
    y_km: float
    z_km: float
    heading_rad: float
    speed_m_s: float
    next_index: int

    @property
    def position_km(self) -> np.ndarray:
        return np.array([self.x_km, self.y_km, self.z_km])


def heading_from_compass_deg(deg: float) -> float:
    """A compass heading (deg, 0 = north, clockwise: MAVLink's hdg / 100) as ``heading_rad``."""
    return math.atan2(math.cos(math.radians(deg)), math.sin(math.radians(deg)))


@dataclass(frozen=True)
class Hold:
    """A loiter circle (centre km, radius km) outside every threat, and why the vehicle holds."""

    x_km: float
    y_km: float
    z_km: float
    radius_km: float
    reason: str


@dataclass(frozen=True, eq=False)
class ReplanResult:
    """The outcome of :func:`replan` (see the module docstring for every field)."""

    plan: PlanResult
    replanned: tuple[int, ...]
    holds: dict[int, Hold]
    arrival_spread_s: float
    message: str
    cpu_s: float
    success: bool
    start_s: dict[int, float] = field(default_factory=dict)
    arrival_abs_s: dict[int, float] = field(default_factory=dict)
    touched: dict[int, str] = field(default_factory=dict)
    min_threat_distance_km: float = math.inf


def state_on_plan(plan: PlanResult, sysid: int, t_s: float, start_s: float = 0.0) -> VehicleState:
    """The state the plan gives vehicle ``sysid`` at ``t_s`` (s): flying its path_km from
    ``start_s`` at its planned speed, holding its start delay (if the plan has one) at its hold
    vertex; heading along the leg it flies (or will fly next), the last leg once arrived."""
    vp = plan.vehicle(sysid)
    p = np.asarray(vp.path_km, float)
    tv, pts = flight_of(vp, start_s)
    t = min(max(t_s, tv[0]), tv[-1])
    i = int(np.clip(np.searchsorted(tv, t, side="right"), 1, len(pts) - 1))  # next flight point
    dup = len(pts) - len(p)  # 1 when the start delay repeats the hold vertex
    h = int(getattr(vp, "hold_vertex", 0) or 0)
    nxt = i if not dup or i <= h else (h + 1 if i == h + 1 else i - 1)
    if t >= tv[-1]:
        nxt = len(p)
    k = min(max(nxt, 1), len(p) - 1)
    j = next((m for m in range(k - 1, len(p) - 1) if math.hypot(*(p[m + 1] - p[m])[:2]) > 1e-9), k - 1)
    d = p[j + 1] - p[j]  # the first horizontal leg from here on (a vertical take-off has none)
    pos = position_at(tv, pts, t)
    return VehicleState(sysid, float(t_s), float(pos[0]), float(pos[1]), float(pos[2]), math.atan2(d[1], d[0]),
                        vp.speed_m_s, nxt)


def replan(scenario, plan: PlanResult, t_s: float, states: Mapping[int, VehicleState], threats: Sequence[Threat], *,
           rng=None, margin_km: float = 0.1, lead_s: float = 10.0,
           arrival_abs_s: Mapping[int, float] | None = None) -> ReplanResult:
    """Re-plan the remaining flight of the vehicles whose flight a known threat touches (see the
    module docstring).  ``states[sysid]`` for every vehicle of ``plan``; ``t_s`` s after take-off;
    ``rng`` None (the scenario's seed), an int seed or a numpy Generator; ``margin_km`` the
    distance kept from every threat's wall and top; ``lead_s`` the least time the first leg keeps
    the current heading.  ``arrival_abs_s[sysid]`` (s after take-off): the arrival a vehicle's
    schedule keeper steers it to; a vehicle that keeps its mission is timed to make it (within its
    speed limits) instead of at its planned speed, so a vehicle seconds off its schedule does not
    carry that lag into the common arrival.  Never raises for a threat it cannot avoid: that
    vehicle holds."""
    from .replan_core import run

    return run(scenario, plan, t_s, states, threats, rng=rng, margin_km=margin_km, lead_s=lead_s,
               arrival_abs_s=arrival_abs_s)
