"""Cooperation constraints (1)-(5): positions in time, separation d_ss(t), equal arrival times."""
from __future__ import annotations

import numpy as np


def arc_lengths_km(path_km: np.ndarray) -> np.ndarray:
    """Cumulative polyline length (km) at each vertex, starting at 0."""
    seg = np.linalg.norm(np.diff(np.asarray(path_km, float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def positions_at(path_km: np.ndarray, speed_m_s: float, t_s) -> np.ndarray:
    """Position (km) at times ``t_s`` (s) of a vehicle flying ``path_km`` at constant speed.

    Before t = 0 it is at the start, after arrival it holds at the goal.  Returns (len(t), 3).
    """
    path_km = np.asarray(path_km, float)
    s = arc_lengths_km(path_km)
    d = np.clip(np.asarray(t_s, float) * speed_m_s / 1000.0, 0.0, s[-1])
    return np.stack([np.interp(d, s, path_km[:, k]) for k in range(3)], axis=-1)


def required_separation_km(t_s, horizon_s: float, D_km: float, d_km: float, fraction: float) -> np.ndarray:
    """d_ss(t), eq. (2): D while t <= T_lm = fraction * horizon, d after."""
    t = np.asarray(t_s, float)
    return np.where(t <= fraction * horizon_s, D_km, d_km)


def pair_separation(path_a, speed_a, path_b, speed_b, horizon_s: float, D_km: float, d_km: float, fraction: float):
    """Exact continuous-time separation of two vehicles at constant speeds (eqs. 1-2).

    Between consecutive knots (either vehicle's vertex times, its arrival, T_lm) both move on
    straight lines, so their distance is minimised in closed form on each interval.  Returns
    (min distance km, worst margin distance - d_ss km, time s of that margin, its distance km, its
    d_ss km); an interval ending at T_lm counts as t <= T_lm (D)."""
    t_lm = fraction * horizon_s
    knots = [0.0, t_lm, horizon_s]
    for p, v in ((path_a, speed_a), (path_b, speed_b)):
        knots.extend(1000.0 * arc_lengths_km(p) / v)
    t = np.unique(np.clip(knots, 0.0, horizon_s))
    r = positions_at(path_a, speed_a, t) - positions_at(path_b, speed_b, t)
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
