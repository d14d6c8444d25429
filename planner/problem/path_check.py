"""Is a whole path flyable?  Every constraint of a vehicle's final path, sampled every 10 m: its
ends, the airspace (clearance above the terrain, ceiling, box, no-fly cylinders), segment length
(eq. 17), climb and descent slopes, turns (eq. 18) and the room its turns need on each leg.

Take-off and landing legs (vertical, through the clearance band) are exempt from the clearance
check and from the turn limit at their top corner.
"""
from __future__ import annotations

import numpy as np

from ..scenario import Scenario
from .geometry import fillet_shortfalls_km, turn_angles_deg
from .space import SAMPLE_KM, TOL_KM, Space
from .vehicle import Ends, slope_limits, slopes, vehicle_ends


def check_path(space: Space, scenario: Scenario, ends: Ends, path: np.ndarray) -> list[str]:
    """Every constraint of the final path, sampled every 10 m; returns the violations (empty = ok)."""
    c = scenario.constraints
    out = []
    path = np.asarray(path, float)
    if len(path) < 2:
        return ["path has fewer than two points"]
    if np.linalg.norm(path[0] - ends.start) > TOL_KM or np.linalg.norm(path[-1] - ends.goal) > TOL_KM:
        out.append("path does not run from the start to the goal")
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    if (seg < 1e-6).any():
        out.append(f"zero-length leg at vertex {int(np.argmax(seg < 1e-6)) + 1}")
    if (seg > c.max_segment_km + 1e-9).any():
        i = int(np.argmax(seg))
        out.append(f"leg {i + 1} is {seg[i]:.3f} km, longer than max_segment_km {c.max_segment_km}")
    # vertical take-off / landing legs are exempt from clearance and from the turn limit at their top
    first = 1 if ends.takeoff else 0
    last = len(path) - 2 if ends.landing else len(path) - 1
    out += _airspace(space, path, first, last)
    out += _slopes(path, ends, first, last)
    return out + _turns(path, seg, c.max_turn_deg, ends, first, last)


def path_violations(scenario: Scenario, vehicle, path_km) -> list[str]:
    """:func:`check_path` for ``vehicle`` of ``scenario`` on its own (a path read from a file)."""
    space = Space(scenario)
    return check_path(space, scenario, vehicle_ends(space, vehicle), np.asarray(path_km, float))


def _airspace(space: Space, path, first: int, last: int) -> list[str]:
    """Legs outside the free airspace (sampled every 10 m), and take-off / landing legs that are not vertical."""
    out = []
    for i in range(len(path) - 1):
        a, b = path[i], path[i + 1]
        if i < first or i >= last:
            if np.hypot(*(b - a)[:2]) > TOL_KM:
                out.append(f"leg {i + 1}: take-off / landing leg is not vertical")
            if max(a[2], b[2]) > space.z_max_km + TOL_KM:
                out.append(f"leg {i + 1}: above z_max {space.z_max_km} km")
            continue
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / SAMPLE_KM)) + 1)
        pts = a + (b - a) * np.linspace(0, 1, n)[:, None]
        m = space.margin_km(pts)
        if (m < -TOL_KM).any():
            j = int(np.argmin(m))
            q = pts[j]
            ground = float(space.ground_km(q[0], q[1]))
            why = "in a no-fly zone or outside the airspace"
            if q[2] > space.z_max_km + TOL_KM:
                why = f"above z_max {space.z_max_km} km"
            elif q[2] < ground + space.clearance_km - TOL_KM:
                why = f"{1000 * (q[2] - ground):.1f} m above terrain, clearance is {1000 * space.clearance_km:.0f} m"
            out.append(f"leg {i + 1} at ({q[0]:.3f}, {q[1]:.3f}, {q[2]:.3f}) km: {why}")
    return out


def _slopes(path, ends: Ends, first: int, last: int) -> list[str]:
    """Legs steeper than the vehicle climbs or sinks at its top speed."""
    out = []
    a, b = path[first:last], path[first + 1 : last + 1]
    sl = slopes(a, b)
    lim = slope_limits(a, b, ends.max_slope, ends.max_descent_slope) if len(a) else sl
    for i in np.nonzero(sl > lim + 1e-6)[0]:
        what = "sinks" if b[i][2] < a[i][2] else "climbs"
        which = "descent" if what == "sinks" else "climb"
        out.append(f"leg {first + i + 1} {what} at {np.degrees(np.arctan(sl[i])):.1f} deg; the vehicle's {which} "
                   f"limit allows {np.degrees(np.arctan(lim[i])):.1f} deg at its top speed")
    return out


def _turns(path, seg, max_turn_deg: float, ends: Ends, first: int, last: int) -> list[str]:
    """Turns over the limit (eq. 18), legs too short for the turns at their ends, and legs no
    longer than the turn radius (a waypoint the autopilot would skip)."""
    out = []
    ang = turn_angles_deg(path)
    exempt = []
    for j, a in enumerate(ang):
        v = j + 1  # vertex index
        if (ends.takeoff and v == 1) or (ends.landing and v == len(path) - 2):
            exempt.append(v)
            continue
        if a > max_turn_deg + 1e-6:
            out.append(f"turn of {a:.1f} deg at vertex {v}, limit {max_turn_deg} deg")
    if ends.turn_radius_km > 0:
        short = fillet_shortfalls_km(path, ends.turn_radius_km, exempt)
        for i in np.nonzero(short > 1e-6)[0][:3]:
            out.append(f"leg {i + 1} is {1000 * seg[i]:.0f} m long; the turns at its ends need "
                       f"{1000 * (seg[i] + short[i]):.0f} m at turn radius {1000 * ends.turn_radius_km:.0f} m")
        # a leg no longer than the acceptance radius (= turn radius) would be skipped in flight
        for i in range(first, last):
            if 1e-6 < seg[i] <= ends.turn_radius_km:
                out.append(f"leg {i + 1} is {1000 * seg[i]:.0f} m long, not longer than the turn radius "
                           f"{1000 * ends.turn_radius_km:.0f} m (the waypoint would be skipped)")
                break
    return out
