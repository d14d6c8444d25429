"""Flights in time: where the plan puts a vehicle at t_s, the rest of its flight from its state
(with what is left of a start delay), and which remaining flights a known threat touches.  km, s, m/s."""
from __future__ import annotations

import math

import numpy as np

from ..problem.geometry import path_length_km
from ..result import PlanResult, VehiclePlan
from .space import circle_clear
from ..replan_threat import flight_of, position_at, timed_intrusion, timed_path
from .types import VehicleState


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


def state_of(states, sysid, t_s) -> VehicleState:
    if sysid not in states:
        raise ValueError(f"replan: no state for UAV {sysid} (states must hold every vehicle of the plan)")
    return states[sysid]


def remaining_flight(vp: VehiclePlan, st: VehicleState, t_s: float, vehicle=None, arrival_s=None):
    """The rest of the flight as (vertex times s, points km): the state's position at ``t_s``,
    then path_km from next_index on, with what is left of a start delay held at its hold vertex
    (the plan's own timing says how much is left).

    [choice] Given ``arrival_s`` (s after take-off: where the ground station's schedule keeper
    steers the vehicle, eqs. 3-5), the speed (m/s) is the one that still makes it, within
    ``vehicle``'s speed limits; else the planned speed.  Timing a vehicle at its planned speed
    would carry its lag (a real autopilot is seconds off its schedule mid-flight) into the
    re-plan's common arrival and its separation checks."""
    p = np.asarray(vp.path_km, float)
    if not 1 <= st.next_index <= len(p):
        raise ValueError(f"replan: UAV {vp.sysid} next_index {st.next_index} outside 1..{len(p)}")
    pts = np.concatenate([st.position_km[None], p[st.next_index:]])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    ptv, _ = flight_of(vp)
    delay, h = float(getattr(vp, "start_delay_s", 0.0) or 0.0), int(getattr(vp, "hold_vertex", 0) or 0)
    left, j = 0.0, 0
    if delay > 0 and st.next_index <= h + 1:
        left = delay if st.next_index <= h else min(delay, max(0.0, ptv[h + 1] - t_s))
        j = 0 if st.next_index == h + 1 else int(np.argmin(np.linalg.norm(pts - p[h], axis=1)))
    speed = float(vp.speed_m_s)
    if vehicle is not None and arrival_s is not None and math.isfinite(arrival_s):
        budget_s = float(arrival_s) - t_s - left
        length_m = 1000.0 * path_length_km(pts)
        speed = float(np.clip(length_m / budget_s, vehicle.min_speed_m_s, vehicle.max_speed_m_s)) \
            if budget_s > 1e-6 else float(vehicle.max_speed_m_s)
    tv = timed_path(pts, t_s, speed)
    if left > 0:
        tv = np.concatenate([tv[:j + 1], [tv[j] + left], tv[j + 1:] + left])
        pts = np.concatenate([pts[:j + 1], pts[j:]])
    return tv, pts


def touched_by(fl, threats, scenario, margin_km) -> dict:
    """{sysid: ident of the first threat} for every remaining flight ``fl[sysid]`` = (times, points)
    that comes within ``margin_km`` of a threat while it exists (exact, in space and time), or whose
    goal's loiter circle a threat takes after it arrives."""
    touched = {}
    for sysid, (tv, pts) in fl.items():
        for th in threats:
            if timed_intrusion(tv, pts, th, margin_km) is not None or goal_taken(tv, pts, th, scenario, margin_km):
                touched[sysid] = th.ident
                break
    return touched


def goal_taken(tv, pts, th, scenario, margin_km) -> bool:
    """True when the threat takes the loiter circle at the goal after the vehicle arrives."""
    r = scenario.mission.loiter_radius_m / 1000.0
    return circle_clear(pts[-1], r, tv[-1], th, margin_km) < 0


def pending_hold(tv, pts):
    """(index, seconds) of the hold (a point repeated with two times) left in a flight, or (0, 0)."""
    same = np.nonzero(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 1e-9)[0]
    return (int(same[0]), float(tv[same[0] + 1] - tv[same[0]])) if len(same) else (0, 0.0)


def dedupe(p):
    p = np.asarray(p, float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
    return p[keep]
