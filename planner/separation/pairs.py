"""Cooperation constraints (1)-(2) in continuous time: where a vehicle is at time t (its path at
constant speed, with a start delay held at a vertex), the required separation d_ss(t), and the
exact separation of two vehicles and of a whole fleet.  Distances km, times s, speeds m/s."""
from __future__ import annotations

import numpy as np

from ..problem.geometry import arc_lengths_km, closest_approach, path_length_km
from ..scenario import Scenario


SEPARATION_TOL_KM = 1e-6  # 1 mm of floating-point slack (goals may sit exactly d apart)


def positions_at(path_km: np.ndarray, speed_m_s: float, t_s, delay_s: float = 0.0, hold_vertex: int = 0) -> np.ndarray:
    """Position (km) at times ``t_s`` (s) of a vehicle flying ``path_km`` at constant speed.

    Before t = 0 it is at the start, after arrival it holds at the goal.  A start delay
    ``delay_s`` (s) is a hold at vertex ``hold_vertex`` (the top of the take-off leg, or the start
    when airborne): the vehicle reaches it, waits ``delay_s``, then flies on.  Returns (len(t), 3).
    """
    path_km = np.asarray(path_km, float)
    s = arc_lengths_km(path_km)
    return _at_distance(path_km, s, flown_km(s, speed_m_s, t_s, delay_s, hold_vertex))


def flown_km(s_km: np.ndarray, speed_m_s: float, t_s, delay_s: float = 0.0, hold_vertex: int = 0) -> np.ndarray:
    """Distance flown (km) along a path with vertex arc lengths ``s_km`` at times ``t_s`` (s):
    speed x time, less the hold of ``delay_s`` s at vertex ``hold_vertex``, clipped to [0, length]."""
    t = np.asarray(t_s, float)
    v = speed_m_s / 1000.0
    t_hold = s_km[hold_vertex] / v
    tt = np.where(t <= t_hold, t, np.maximum(t_hold, t - delay_s))
    return np.clip(tt * v, 0.0, s_km[-1])


def vertex_times_s(path_km, speed_m_s: float, delay_s: float = 0.0, hold_vertex: int = 0) -> np.ndarray:
    """Times (s) at which a vehicle passes its vertices, and the end of its hold (knots of eqs. 1-2)."""
    s = arc_lengths_km(path_km)
    t = 1000.0 * s / speed_m_s
    t[hold_vertex + 1:] += delay_s
    return np.append(t, t[hold_vertex] + delay_s)


def _at_distance(path_km, s, d):
    return np.stack([np.interp(d, s, path_km[:, k]) for k in range(3)], axis=-1)


def required_separation_km(t_s, horizon_s: float, D_km: float, d_km: float, fraction: float) -> np.ndarray:
    """d_ss(t), eq. (2): D while t <= T_lm = fraction * horizon, d after."""
    t = np.asarray(t_s, float)
    return np.where(t <= fraction * horizon_s, D_km, d_km)


def pair_separation(path_a, speed_a, path_b, speed_b, horizon_s: float, D_km: float, d_km: float, fraction: float,
                    timing_a=(0.0, 0), timing_b=(0.0, 0)):
    """Exact continuous-time separation of two vehicles at constant speeds (eqs. 1-2).

    ``timing_a`` / ``timing_b``: (start delay s, hold vertex) of each (see :func:`positions_at`).
    Between consecutive knots (either vehicle's vertex times, its hold, its arrival, T_lm) both
    move on straight lines, so their distance is minimised in closed form on each interval.
    Returns (min distance km, worst margin distance - d_ss km, time s of that margin, its distance
    km, its d_ss km); an interval ending at T_lm counts as t <= T_lm (D)."""
    t_lm = fraction * horizon_s
    knots = [0.0, t_lm, horizon_s]
    for p, v, tm in ((path_a, speed_a, timing_a), (path_b, speed_b, timing_b)):
        knots.extend(vertex_times_s(p, v, *tm))
    t = np.unique(np.clip(knots, 0.0, horizon_s))
    r = positions_at(path_a, speed_a, t, *timing_a) - positions_at(path_b, speed_b, t, *timing_b)
    return closest_approach(t, r, t_lm, D_km, d_km)


def pair_rows(scenario: Scenario, paths, speeds, delays=None, holds=None):
    """(a, b, min distance, worst margin, t, dist, need) per pair, exact in continuous time."""
    n = len(paths)
    delays = np.zeros(n) if delays is None else delays
    holds = (0,) * n if holds is None else holds
    horizon = max(d + path_length_km(p) * 1000.0 / v for p, v, d in zip(paths, speeds, delays))
    c = scenario.constraints
    return [(a, b) + pair_separation(paths[a], speeds[a], paths[b], speeds[b], horizon, c.safe_distance_km,
                                     c.final_safe_distance_km, c.final_phase_fraction, (delays[a], holds[a]),
                                     (delays[b], holds[b]))
            for a in range(n) for b in range(a + 1, n)]


def separation_conflict(scenario: Scenario, paths, speeds, delays=None, holds=None):
    """The worst breach of d_ss(t) (eqs. 1-2) as (a, b, t_s, dist_km, need_km), or None."""
    if len(paths) < 2:
        return None
    a, b, _, m, t, d, need = min(pair_rows(scenario, paths, speeds, delays, holds), key=lambda r: r[3])
    return (a, b, t, d, need) if m < -SEPARATION_TOL_KM else None


def separation_summary(scenario: Scenario, paths, speeds, delays=None, holds=None):
    """(min distance km over all pairs and times, min of distance - d_ss(t) km, worst conflict)."""
    if len(paths) < 2:
        return np.inf, np.inf, None
    rows = pair_rows(scenario, paths, speeds, delays, holds)
    a, b, _, m, t, d, need = min(rows, key=lambda r: r[3])
    return min(r[2] for r in rows), m, ((a, b, t, d, need) if m < -SEPARATION_TOL_KM else None)
