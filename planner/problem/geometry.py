"""Polyline geometry of a path (N, 3) km: lengths, arc lengths, turn angles (eq. 18), the turns'
room on each leg, legs split to L_max (eq. 17), and the closest approach of two vehicles whose
relative motion is piecewise linear (eqs. 1-2).  numpy only: planner.replan_threat uses it too."""
from __future__ import annotations

import numpy as np


def path_length_km(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def arc_lengths_km(path_km: np.ndarray) -> np.ndarray:
    """Cumulative polyline length (km) at each vertex, starting at 0."""
    seg = np.linalg.norm(np.diff(np.asarray(path_km, float), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def arc_fraction(p: np.ndarray) -> np.ndarray:
    """Fraction (0..1) of the path length at each vertex."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return s / s[-1] if s[-1] > 0 else s


def turn_angles_deg(path: np.ndarray) -> np.ndarray:
    """Eq. (18): angle (deg) between consecutive segments a_i, a_(i+1) at each interior vertex."""
    a = np.diff(path, axis=0)
    n = np.linalg.norm(a, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = (a[:-1] * a[1:]).sum(axis=1) / (n[:-1] * n[1:])
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def fillet_shortfalls_km(path: np.ndarray, radius_km: float, exempt=()) -> np.ndarray:
    """For each leg: the length the turns at its two ends need (r tan(theta/2) each, a coordinated
    turn of radius r) minus the leg's length; > 0 means the turns do not fit.  Corners in
    ``exempt`` (vertex indices) need nothing (take-off / landing corners)."""
    p = np.asarray(path, float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    ang = np.radians(turn_angles_deg(p)) if len(p) > 2 else np.zeros(0)
    need_v = np.zeros(len(p))
    need_v[1:-1] = radius_km * np.tan(np.minimum(ang, np.radians(179.0)) / 2.0)
    for v in exempt:
        need_v[v] = 0.0
    return need_v[:-1] + need_v[1:] - seg


def split_long(pts: np.ndarray, max_km: float) -> np.ndarray:
    """Eq. (17): split each leg longer than L_max into equal collinear pieces."""
    out = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:]):
        L = float(np.linalg.norm(b - a))
        n = max(1, int(np.ceil(L / max_km - 1e-9)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * (k / n))
    return np.array(out)


def closest_approach(t, r, t_lm_s: float, D_km: float, d_km: float):
    """Exact separation of two vehicles whose relative position ``r[i]`` (km) at knot times ``t[i]``
    (s) is linear between knots: on each piece the least distance in closed form, and at every
    knot, against d_ss = D until ``t_lm_s``, d after (a piece ending at t_lm counts as before it).
    Returns (min distance km, worst margin distance - d_ss km, its time s, its distance km, its d_ss km)."""
    r0, dv = r[:-1], np.diff(r, axis=0)
    den = (dv * dv).sum(axis=1)
    u = np.clip(-(r0 * dv).sum(axis=1) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    dist = np.linalg.norm(r0 + dv * u[:, None], axis=1)
    need = np.where(t[:-1] < t_lm_s - 1e-9, D_km, d_km)
    dk = np.linalg.norm(r, axis=1)
    needk = np.where(t <= t_lm_s + 1e-9, D_km, d_km)
    dd, nn = np.concatenate([dist, dk]), np.concatenate([need, needk])
    tt = np.concatenate([t[:-1] + u * np.diff(t), t])
    w = int(np.argmin(dd - nn))
    return float(dd.min()), float(dd[w] - nn[w]), float(tt[w]), float(dd[w]), float(nn[w])
