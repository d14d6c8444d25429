"""Cooperation constraints (1)-(5): positions in time, separation d_ss(t), equal arrival times."""
from __future__ import annotations

import numpy as np


def arc_lengths_km(path_km: np.ndarray) -> np.ndarray:
    """Cumulative polyline length (km) at each vertex, starting at 0."""
    seg = np.linalg.norm(np.diff(np.asarray(path_km, float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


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
    r0, dv = r[:-1], np.diff(r, axis=0)
    den = (dv * dv).sum(axis=1)
    u = np.clip(-(r0 * dv).sum(axis=1) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    dist = np.linalg.norm(r0 + dv * u[:, None], axis=1)
    need = np.where(t[:-1] < t_lm - 1e-9, D_km, d_km)
    dk = np.linalg.norm(r, axis=1)
    needk = np.where(t <= t_lm + 1e-9, D_km, d_km)
    dd = np.concatenate([dist, dk])
    nn = np.concatenate([need, needk])
    tt = np.concatenate([t[:-1] + u * np.diff(t), t])
    w = int(np.argmin(dd - nn))
    return float(dd.min()), float(dd[w] - nn[w]), float(tt[w]), float(dd[w]), float(nn[w])
