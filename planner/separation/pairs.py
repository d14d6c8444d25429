"""Cooperation constraints (1)-(2) in continuous time: where a vehicle is at time t (its path's legs
at their ground speeds, with a start delay held at a vertex), the required separation d_ss(t), and the
exact separation of two vehicles and of a whole fleet.  Distances km, times s, speeds m/s."""
from __future__ import annotations

import numpy as np

from ..problem.geometry import arc_lengths_km, closest_approach, path_length_km
from ..scenario import Scenario


SEPARATION_TOL_KM = 1e-6  # 1 mm of floating-point slack (goals may sit exactly d apart)


def leg_speeds(path_km, speed_m_s) -> np.ndarray:
    """Per-leg ground speeds (m/s) of ``path_km``: ``speed_m_s`` is one speed for every leg or one
    per leg (len(path) - 1)."""
    n = len(path_km) - 1
    v = np.asarray(speed_m_s, float)
    return np.full(n, float(v)) if v.ndim == 0 else v.reshape(n)


def knots_s(path_km, speed_m_s, delay_s: float = 0.0, hold_vertex: int = 0):
    """(times s, arc lengths km) of the vehicle's motion, piecewise linear between them: its legs
    flown at their ground speeds (``speed_m_s``: one, or one per leg) from t = 0, with a stop of
    ``delay_s`` at vertex ``hold_vertex`` (the hold vertex appears twice).  Before the first time
    it is at its start, after the last at its goal."""
    s = arc_lengths_km(path_km)
    t = _leg_times(s, speed_m_s)
    t[hold_vertex + 1:] += delay_s
    h = hold_vertex
    return np.insert(t, h + 1, t[h] + delay_s), np.insert(s, h + 1, s[h])


def positions_at(path_km: np.ndarray, speed_m_s, t_s, delay_s: float = 0.0, hold_vertex: int = 0) -> np.ndarray:
    """Position (km) at times ``t_s`` (s) of a vehicle flying ``path_km`` at its ground speed
    (``speed_m_s``: one for every leg, or one per leg).

    Before t = 0 it is at the start, after arrival it holds at the goal.  A start delay
    ``delay_s`` (s) is a hold at vertex ``hold_vertex`` (the top of the take-off leg, or the start
    when airborne): the vehicle reaches it, waits ``delay_s``, then flies on.  Returns (len(t), 3).
    """
    path_km = np.asarray(path_km, float)
    s = arc_lengths_km(path_km)
    return _at_distance(path_km, s, flown_km(s, speed_m_s, t_s, delay_s, hold_vertex, path_km))


def flown_km(s_km: np.ndarray, speed_m_s, t_s, delay_s: float = 0.0, hold_vertex: int = 0, path_km=None) -> np.ndarray:
    """Distance flown (km) along a path with vertex arc lengths ``s_km`` at times ``t_s`` (s):
    its legs at their ground speeds (one speed, or one per leg), less the hold of ``delay_s`` s at
    vertex ``hold_vertex``, clipped to [0, length]."""
    t = np.asarray(t_s, float)
    v = np.asarray(speed_m_s, float)
    if v.ndim == 0:
        v = v / 1000.0
        t_hold = s_km[hold_vertex] / v
        tt = np.where(t <= t_hold, t, np.maximum(t_hold, t - delay_s))
        return np.clip(tt * v, 0.0, s_km[-1])
    tk = _leg_times(s_km, v)
    tk[hold_vertex + 1:] += delay_s
    tk = np.insert(tk, hold_vertex + 1, tk[hold_vertex] + delay_s)
    return np.interp(t, tk, np.insert(s_km, hold_vertex + 1, s_km[hold_vertex]))


def flight_s(path_km, speed_m_s) -> float:
    """Time (s) to fly ``path_km`` at its ground speeds (one, or one per leg), no hold."""
    v = np.asarray(speed_m_s, float)
    if v.ndim == 0:
        return path_length_km(path_km) * 1000.0 / float(v)
    return float((1000.0 * np.linalg.norm(np.diff(np.asarray(path_km, float), axis=0), axis=1) / v).sum())


def vertex_times_s(path_km, speed_m_s, delay_s: float = 0.0, hold_vertex: int = 0) -> np.ndarray:
    """Times (s) at which a vehicle passes its vertices, and the end of its hold (knots of eqs. 1-2);
    ``speed_m_s`` one ground speed or one per leg."""
    s = arc_lengths_km(path_km)
    t = _leg_times(s, speed_m_s)
    t[hold_vertex + 1:] += delay_s
    return np.append(t, t[hold_vertex] + delay_s)


def _leg_times(s_km, speed_m_s) -> np.ndarray:
    """Times (s) at the vertices of arc lengths ``s_km`` flown from t = 0 at one speed or one per leg."""
    v = np.asarray(speed_m_s, float)
    if v.ndim == 0:
        return 1000.0 * s_km / float(v)
    return np.concatenate([[0.0], np.cumsum(1000.0 * np.diff(s_km) / v)])


def _at_distance(path_km, s, d):
    return np.stack([np.interp(d, s, path_km[:, k]) for k in range(3)], axis=-1)


def required_separation_km(t_s, horizon_s: float, D_km: float, d_km: float, fraction: float) -> np.ndarray:
    """d_ss(t), eq. (2): D while t <= T_lm = fraction * horizon, d after."""
    t = np.asarray(t_s, float)
    return np.where(t <= fraction * horizon_s, D_km, d_km)


def pair_separation(path_a, speed_a, path_b, speed_b, horizon_s: float, D_km: float, d_km: float, fraction: float,
                    timing_a=(0.0, 0), timing_b=(0.0, 0)):
    """Exact continuous-time separation of two vehicles (eqs. 1-2), each at its ground speeds (one
    speed, or one per leg).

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
    horizon = max(d + flight_s(p, v) for p, v, d in zip(paths, speeds, delays))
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
