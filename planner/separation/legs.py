"""Each leg's speeds in the wind (planner.wind): what a vehicle commands and what it makes over the
ground, the range of ground speeds its limits allow on each leg, and the mission's lower bound.

A plane commands an airspeed in [min_speed_m_s, max_speed_m_s]; on leg i its ground speed is
G_i(A) (planner.wind.ground_speed_m_s), so its ground speeds lie in [G_i(A_lo), G_i(max_speed)],
A_lo the least airspeed at or above its minimum that still makes 1 m/s of headway.  A copter
commands its ground speed in [min, max] and cannot fly faster than max_speed_m_s through the air:
on leg i at most G_i(max_speed) in the gusts.  Either way a climbing (sinking) leg is flown no
faster over the ground than its climb (descent) rate allows: G dz / L <= max_climb_m_s.  A leg
with no ground speed in range cannot be flown in this wind: refused with the reason.  Vertical
legs (a take-off or a landing on the spot) are timed in still air within the speed limits.
Speeds m/s, lengths km.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..wind import MIN_GROUND_M_S, airspeed_m_s, compass_deg, ground_speed_m_s, scenario_wind


@dataclass(frozen=True, eq=False)
class LegSpeeds:
    """One vehicle on one path in one wind: per leg its direction (unit, 3-D), length (m), the
    ground speeds its limits allow [``lo``, ``hi``] (m/s) and ``why`` a leg cannot be flown ('' when
    every leg can)."""

    vehicle: object
    direction: np.ndarray
    length_m: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    wind: np.ndarray
    why: str

    @property
    def plane(self) -> bool:
        return self.vehicle.type == "plane"

    @property
    def vertical(self) -> np.ndarray:
        return np.hypot(self.direction[:, 0], self.direction[:, 1]) < 1e-9

    def ground(self, command_m_s) -> np.ndarray:
        """Per-leg ground speed (m/s) when the vehicle commands ``command_m_s`` (one, or one per
        leg): a plane's airspeed through the wind, a copter's ground speed itself."""
        c = np.broadcast_to(np.asarray(command_m_s, float), self.length_m.shape)
        return ground_speed_m_s(c, self.direction, self.wind) if self.plane else c.copy()

    def air(self, ground_m_s) -> np.ndarray:
        """Per-leg airspeed (m/s) of per-leg ground speeds ``ground_m_s``."""
        return airspeed_m_s(ground_m_s, self.direction, self.wind)

    def command(self, ground_m_s) -> np.ndarray:
        """What the mission commands on each leg for ``ground_m_s``: airspeed (plane) or ground speed."""
        return self.air(ground_m_s) if self.plane else np.asarray(ground_m_s, float)

    def min_flight_s(self) -> float:
        return float((self.length_m / self.hi).sum())

    def max_flight_s(self) -> float:
        return float((self.length_m / self.lo).sum())


def leg_speeds(scenario, vehicle, path_km) -> LegSpeeds:
    """The legs of ``path_km`` for ``vehicle`` in ``scenario``'s wind (see the module)."""
    p = np.asarray(path_km, float)
    d = np.diff(p, axis=0)
    L = np.linalg.norm(d, axis=1)
    e = d / np.where(L > 0, L, 1.0)[:, None]
    w, wg = scenario_wind(scenario), scenario_wind(scenario, gusts=True)
    vmin, vmax = vehicle.min_speed_m_s, vehicle.max_speed_m_s
    vertical = np.hypot(e[:, 0], e[:, 1]) < 1e-9
    if vehicle.type == "plane":
        a_lo = np.maximum(vmin, np.linalg.norm(MIN_GROUND_M_S * e - w, axis=1))  # the least airspeed with headway
        lo, hi = ground_speed_m_s(a_lo, e, w), ground_speed_m_s(vmax, e, w)
        no_way = ~(a_lo <= vmax) | ~(ground_speed_m_s(vmax, e, wg) >= MIN_GROUND_M_S)
    else:
        lo = np.full(len(L), float(vmin))
        hi = np.minimum(vmax, ground_speed_m_s(vmax, e, wg))
        no_way = ~(hi >= lo)
    rate = np.where(d[:, 2] > 0, vehicle.max_climb_m_s, vehicle.max_descent_m_s)
    dz = np.abs(d[:, 2])
    cap = np.where(dz > 1e-12, rate * L / np.maximum(dz, 1e-12), np.inf)  # G dz / L <= the climb (descent) rate
    lo = np.where(vertical, vmin, lo)
    hi = np.where(vertical, vmax, np.minimum(hi, cap))
    no_way &= ~vertical
    steep = ~no_way & ~vertical & (cap < lo - 1e-9)
    bad = no_way | steep
    why = _why(vehicle, e, lo, cap, no_way, steep, scenario) if bad.any() else ""
    return LegSpeeds(vehicle, e, 1000.0 * L, np.where(bad, np.nan, lo), np.where(bad, np.nan, np.maximum(hi, lo)), w,
                     why)


def _why(vehicle, e, lo, cap, no_way, steep, scenario) -> str:
    """The reason the first unflyable leg is refused, in the wind's and the vehicle's terms."""
    i = int(np.argmax(no_way | steep))
    env = scenario.environment
    wind = f"{env.wind_speed_m_s:g} m/s from {env.wind_from_deg:g} deg" + (
        f" gusting {env.wind_speed_m_s + env.gust_m_s:g}" if env.gust_m_s > 0 else "")
    head = f"leg {i} (heading {compass_deg(e[i]):.0f} deg) cannot be flown in the wind ({wind})"
    if steep[i]:
        return (f"{head}: its slowest ground speed {lo[i]:.1f} m/s climbs or sinks faster than the vehicle's rate "
                f"allows ({cap[i]:.1f} m/s at most); raise max_climb_m_s / max_descent_m_s or plan in less wind")
    if vehicle.type == "plane":
        return (f"{head}: at its top airspeed max_speed_m_s = {vehicle.max_speed_m_s:g} it makes less than "
                f"{MIN_GROUND_M_S:g} m/s over the ground; raise max_speed_m_s or plan in less wind")
    return (f"{head}: at its top speed max_speed_m_s = {vehicle.max_speed_m_s:g} through the air it cannot make its "
            f"least ground speed min_speed_m_s = {vehicle.min_speed_m_s:g}; lower min_speed_m_s or plan in less wind")


def top_ground_speed_m_s(scenario, vehicle, direction) -> float:
    """The fastest a vehicle makes over the ground along ``direction`` in the steady wind (m/s)."""
    g = float(ground_speed_m_s(vehicle.max_speed_m_s, direction, scenario_wind(scenario))[0])
    return g if vehicle.type == "plane" else min(vehicle.max_speed_m_s, g)


def mission_lower_bound_s(scenario) -> float:
    """The lower bound of the mission time (s): the longest straight line, start to goal, flown at
    the vehicle's top ground speed along it."""
    out = 0.0
    for v in scenario.vehicles:
        d = np.subtract(v.goal_km, v.start_km)
        out = max(out, 1000.0 * float(np.linalg.norm(d)) / top_ground_speed_m_s(scenario, v, d))
    return out
