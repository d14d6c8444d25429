"""The oracle's own time model (written apart from ``planner/``): what each leg's commanded speed
makes over the ground in the scenario's wind, the speed limits, and the mission's lower bound.

Wind: ``scenario.environment`` (absent: still air) blows from ``wind_from_deg`` (compass) at
``wind_speed_m_s``; as a vector w = speed * (-sin a, -cos a, 0) (east, north, up), m/s.

A plane commands its airspeed A.  Holding the straight track of unit direction e, its ground
velocity is G e and its air velocity G e - w, so |G e - w| = A.  Split w into its part along the
track, w_par = e . w, and across it, w_perp = |w - w_par e|: the airplane crabs to cancel w_perp,
and G = w_par + sqrt(A^2 - w_perp^2) (no solution when w_perp > A).  A copter commands its
ground speed G itself; the air velocity it then needs is |G e - w|.  A vertical leg (a take-off
or landing on the spot) is flown at the commanded speed (the vehicle climbs where it stands).
Speeds m/s, lengths km.
"""
from __future__ import annotations

import math

import numpy as np


def wind(scenario, gusts: bool = False) -> np.ndarray:
    """The scenario's steady wind (``gusts``: at its gust speed, ``gust_m_s`` above) as (east,
    north, up) m/s."""
    env = getattr(scenario, "environment", None)
    speed = float(getattr(env, "wind_speed_m_s", 0.0) or 0.0) + (float(getattr(env, "gust_m_s", 0.0) or 0.0)
                                                                 if gusts else 0.0)
    a = math.radians(float(getattr(env, "wind_from_deg", 0.0) or 0.0))
    return np.array([-speed * math.sin(a), -speed * math.cos(a), 0.0])


def _tracks(path):
    d = np.diff(np.asarray(path, float), axis=0)
    L = np.linalg.norm(d, axis=1)
    e = d / np.where(L > 0, L, 1.0)[:, None]
    return e, L, np.hypot(e[:, 0], e[:, 1]) < 1e-9


def ground_from_air(path, airspeed_m_s, w) -> np.ndarray:
    """Per-leg ground speed of a plane flying each leg of ``path`` at its airspeed in the wind w
    (NaN where the crosswind beats the airspeed)."""
    e, _, vertical = _tracks(path)
    a = np.broadcast_to(np.asarray(airspeed_m_s, float), (len(e),))
    w_par = e @ w
    w_perp = np.linalg.norm(w[None] - w_par[:, None] * e, axis=1)
    with np.errstate(invalid="ignore"):
        g = w_par + np.sqrt(a * a - w_perp * w_perp)
    return np.where(vertical, a, g)


def air_from_ground(path, ground_m_s, w) -> np.ndarray:
    """Per-leg airspeed a vehicle needs to make ``ground_m_s`` along each leg of ``path``."""
    e, _, vertical = _tracks(path)
    g = np.broadcast_to(np.asarray(ground_m_s, float), (len(e),))
    return np.where(vertical, g, np.linalg.norm(g[:, None] * e - w[None], axis=1))


def _commands(vp, n):
    """The plan's per-leg airspeeds and ground speeds (its mean speed on every leg when it has none)."""
    air = tuple(getattr(vp, "leg_airspeed_m_s", ()) or ())
    ground = tuple(getattr(vp, "leg_ground_speed_m_s", ()) or ())
    mean = np.full(n, float(vp.speed_m_s))
    air = np.asarray(air, float) if len(air) == n else mean
    return air, (np.asarray(ground, float) if len(ground) == n else mean)


def leg_ground_speeds(scenario, vehicle, vp) -> tuple[np.ndarray, list[str]]:
    """(each leg's ground speed by this model, the speed problems): a plane's airspeeds within
    [min, max] and the ground speeds they make; a copter's ground speeds within [min, max] and the
    airspeed they need within its top speed; the plan's own ground speeds must agree."""
    path = np.asarray(vp.path_km, float)
    n = len(path) - 1
    w = wind(scenario)
    air, planned = _commands(vp, n)
    lo, hi = vehicle.min_speed_m_s - 1e-6, vehicle.max_speed_m_s + 1e-6
    out = []
    if vehicle.type == "plane":
        cmd, ground = air, ground_from_air(path, air, w)
        what = "airspeed"
    else:
        cmd, ground = planned, planned.copy()
        need = air_from_ground(path, planned, w)
        for i in np.nonzero(need > hi)[0][:1]:
            out.append(f"leg {i}: ground speed {planned[i]:.2f} m/s needs {need[i]:.2f} m/s through the air, "
                       f"more than max_speed_m_s = {vehicle.max_speed_m_s}")
        what = "ground speed"
    for i in np.nonzero((cmd < lo) | (cmd > hi))[0][:1]:
        out.append(f"leg {i}: {what} {cmd[i]:.2f} m/s outside [{vehicle.min_speed_m_s}, {vehicle.max_speed_m_s}]")
    bad = ~np.isfinite(ground) | (ground <= 0)
    for i in np.nonzero(bad)[0][:1]:
        out.append(f"leg {i}: {what} {cmd[i]:.2f} m/s makes no headway against the wind")
    e, L, vertical = _tracks(path)
    dz = np.abs(np.diff(path[:, 2]))
    rate = np.where(np.diff(path[:, 2]) > 0, vehicle.max_climb_m_s, vehicle.max_descent_m_s)
    fast = ~vertical & (L > 0) & (ground * dz / np.where(L > 0, L, 1.0) > rate + 1e-6)
    for i in np.nonzero(fast & ~bad)[0][:1]:
        out.append(f"leg {i}: at {ground[i]:.2f} m/s over the ground it climbs or sinks "
                   f"{ground[i] * dz[i] / L[i]:.2f} m/s, more than its rate {rate[i]} m/s")
    off = np.abs(ground - planned) > 1e-3 * np.maximum(1.0, planned)
    for i in np.nonzero(off & ~bad)[0][:1]:
        out.append(f"leg {i}: the plan's ground speed {planned[i]:.3f} m/s is not the {ground[i]:.3f} m/s its "
                   f"{what} {cmd[i]:.3f} m/s makes in the wind")
    return np.where(bad, planned, ground), out


def top_ground_speed(scenario, vehicle, direction) -> float:
    """The fastest ground speed (m/s) along a straight ``direction`` in the wind: a plane at its top
    airspeed, a copter at its top speed (no faster than it can make through the air)."""
    w = wind(scenario)
    p = np.array([[0.0, 0.0, 0.0], np.asarray(direction, float)])
    g = float(ground_from_air(p, vehicle.max_speed_m_s, w)[0])
    return g if vehicle.type == "plane" else min(vehicle.max_speed_m_s, g)


def mission_lower_bound(scenario) -> float:
    """The mission time no plan beats (s): the longest start-to-goal straight line at its top ground speed."""
    out = 0.0
    for v in scenario.vehicles:
        d = np.subtract(v.goal_km, v.start_km)
        out = max(out, 1000.0 * float(np.linalg.norm(d)) / top_ground_speed(scenario, v, d))
    return out
