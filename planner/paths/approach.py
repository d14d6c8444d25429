"""Final approaches that stay clear of the other goals: a vehicle may arrive while a neighbour is
already at its goal (a schedule tolerance lets either one be early or late), so the last part of
every path keeps d (``final_safe_distance_km``) from every other vehicle's goal.  km.

[choice] Only the tail matters: the arc a vehicle flies within the schedule tolerance of its
arrival (``schedule_tolerance_s`` at its top ground speed, at least d) plus the leg that leads
into it.  A path whose tail already keeps d is left as it is.  Otherwise its tail is replaced by
an approach fix F and a straight final leg F -> goal: F on a circle round the goal (every
``AZIMUTH_STEP_DEG``, a few heights within the vehicle's slope), reached from one of the path's
last vertices; the shortest such path whose whole new tail keeps d from the other goals and
that keeps every flight limit (planner.problem.path_check) wins; none: the path as it was (the
schedule then reports the pair that time alone cannot part).
"""
from __future__ import annotations

import numpy as np

from ..problem.geometry import path_length_km, split_long, turn_angles_deg
from ..problem.path_check import check_path
from ..problem.vehicle import Ends
from ..wind import scenario_wind

AZIMUTH_STEP_DEG = 5.0
REACH_FACTORS = (1.0, 1.5, 2.2)  # the final leg's length, as multiples of the tail
BACK = 6  # how many of the path's last vertices may lead into the fix
TRIES = 40  # most whole-path checks spent per vehicle
TOL_KM = 1e-6  # goals may sit exactly d apart (planner.separation.pairs.SEPARATION_TOL_KM)


def tail_km(scenario, vehicle) -> float:
    """The arc (km) a vehicle flies within the schedule tolerance of its arrival, at least d."""
    top = vehicle.max_speed_m_s + float(np.linalg.norm(scenario_wind(scenario, gusts=True)))
    c = scenario.constraints
    return max(c.final_safe_distance_km, c.schedule_tolerance_s * top / 1000.0)


def _last(ends: Ends, path) -> int:
    """Index of the vertex the final approach ends at (the goal, or the top of a landing leg)."""
    return len(path) - 2 if ends.landing else len(path) - 1


def _clearance(points, goals) -> np.ndarray:
    """Least distance (km) of each point (n, 3) to any of ``goals`` (m, 3)."""
    if not len(goals):
        return np.full(len(points), np.inf)
    return np.min(np.linalg.norm(points[:, None, :] - goals[None], axis=2), axis=1)


def _sample(path, step_km: float = 0.01) -> np.ndarray:
    pts = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step_km)))
        pts.append(a + (b - a) * np.linspace(0, 1, n + 1)[1:, None])
    return np.concatenate(pts)


def tail_clear(path, ends: Ends, goals, reach_km: float, d_km: float) -> bool:
    """True when the path's last ``reach_km`` of arc before its approach point keeps ``d_km``
    from every one of ``goals``."""
    last = _last(ends, path)
    p = np.asarray(path[:last + 1], float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    i = max(0, int(np.searchsorted(s, s[-1] - reach_km, side="right")) - 1)
    return bool(np.all(_clearance(_sample(p[i:]), goals) >= d_km - 1e-9))


def clear_approach(space, scenario, vehicle, ends: Ends, path, goals) -> np.ndarray:
    """``vehicle``'s ``path`` with its final approach moved clear of the other vehicles' ``goals``
    (see the module), or ``path`` itself when it already is or no approach fix keeps every limit."""
    path = np.asarray(path, float)
    goals = np.asarray(goals, float).reshape(-1, 3)
    c = scenario.constraints
    vehicle_reach = tail_km(scenario, vehicle)
    near = goals[np.linalg.norm(goals - ends.approach, axis=1) < vehicle_reach + c.final_safe_distance_km + 1.0]
    d = c.final_safe_distance_km - TOL_KM
    if not len(near) or tail_clear(path, ends, near, vehicle_reach, d):
        return path
    for cand in _candidates(space, scenario, ends, path, near, vehicle_reach, d):
        if not check_path(space, scenario, ends, cand):
            return cand
    return path


def _fixes(ends: Ends, reach_km: float) -> np.ndarray:
    """Candidate approach fixes round the approach point: every azimuth, three distances, a few
    heights within the vehicle's slope."""
    g = ends.approach
    az = np.radians(np.arange(0.0, 360.0, AZIMUTH_STEP_DEG))
    out = []
    for f in REACH_FACTORS:
        r = f * reach_km
        for dz in np.array([0.0, -0.5, 0.5]) * min(ends.min_slope, 0.2) * r:
            out.append(np.stack([g[0] + r * np.sin(az), g[1] + r * np.cos(az), np.full(len(az), g[2] + dz)], axis=1))
    return np.concatenate(out)


def _candidates(space, scenario, ends: Ends, path, goals, reach_km: float, d_km: float):
    """New paths, shortest first, whose tail (the leg into the fix and the final leg) keeps
    ``d_km`` from ``goals`` and whose two new turns are within the limit; at most TRIES."""
    last = _last(ends, path)
    g = path[last]
    c = scenario.constraints
    fixes = _fixes(ends, reach_km)
    fixes = fixes[space.margin_km(fixes) >= -1e-9]
    fixes = np.array([f for f in fixes if np.all(_clearance(_sample(np.stack([f, g])), goals) >= d_km)])
    if not len(fixes):
        return []
    first = 1 if ends.takeoff else 0
    rows = []
    for i in range(max(first + 1, last - BACK), last):
        head = path[:i + 1]
        for f in fixes:
            lead = np.stack([head[-1], f])
            if np.any(_clearance(_sample(lead), goals) < d_km):
                continue
            new = np.concatenate([head, f[None], path[last:]])
            ang = turn_angles_deg(new[i - 1:i + 3]) if i >= 1 else np.zeros(1)
            if np.max(ang) > c.max_turn_deg:
                continue
            rows.append((path_length_km(new), new))
    rows.sort(key=lambda r: r[0])
    return [split_long(new, c.max_segment_km) for _, new in rows[:TRIES]]


def clear_approaches(space, scenario, ends, paths) -> list:
    """Every path with its final approach clear of the other goals (:func:`clear_approach`); with
    no schedule tolerance the vehicles arrive together and none sits at its goal early: as they are."""
    if scenario.constraints.schedule_tolerance_s <= 0:
        return list(paths)
    goals = np.array([e.goal for e in ends], float)
    return [clear_approach(space, scenario, scenario.vehicles[k], ends[k], p, np.delete(goals, k, axis=0))
            for k, p in enumerate(paths)]
