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
