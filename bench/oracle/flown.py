"""Independent check of the separation actually flown (written apart from ``gcs`` and ``planner``):
the vehicles' own tracks (the mock's simulated states, or any (time, lat, lon, alt) log) put in
one east/north/up frame by pymap3d and compared pair by pair against d_ss(t) on a fine grid of
simulated time.  d_ss(t) (eq. 2): D until ``t_lm_s`` after the start, d after.  km, s.
"""
from __future__ import annotations

import math

import numpy as np
import pymap3d


def enu_km(track, origin) -> np.ndarray:
    """(n, 4) t_s, east, north, up km of ``track`` [(t_s, lat deg, lon deg, alt m AMSL)] around
    ``origin`` (lat deg, lon deg, alt m)."""
    a = np.asarray(track, float).reshape(-1, 4)
    e, n, u = pymap3d.geodetic2enu(a[:, 1], a[:, 2], a[:, 3], *origin)
    return np.column_stack([a[:, 0], np.asarray(e) / 1e3, np.asarray(n) / 1e3, np.asarray(u) / 1e3])


def flown_separation(tracks: dict, t0_s: float, t1_s: float, t_lm_s: float, D_km: float, d_km: float,
                     step_s: float = 0.1) -> tuple[float, tuple]:
    """(least distance - d_ss(t) km, (a, b, t since t0 s, distance km, d_ss km) where it is) of
    ``tracks`` {id: (n, 4) t_s, x, y, z km} (one clock) between ``t0_s`` (the start) and ``t1_s``,
    each track interpolated linearly every ``step_s`` where both have samples."""
    worst = (math.inf, ())
    ids = sorted(tracks)
    t = np.arange(t0_s, t1_s, step_s)
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            ta, tb = tracks[a], tracks[b]
            lo, hi = max(ta[0, 0], tb[0, 0], t0_s), min(ta[-1, 0], tb[-1, 0], t1_s)
            tt = t[(t >= lo) & (t <= hi)]
            if len(tt) == 0:
                continue
            pa = np.stack([np.interp(tt, ta[:, 0], ta[:, k]) for k in (1, 2, 3)], axis=1)
            pb = np.stack([np.interp(tt, tb[:, 0], tb[:, k]) for k in (1, 2, 3)], axis=1)
            dist = np.sqrt(((pa - pb) ** 2).sum(axis=1))
            need = np.where(tt - t0_s <= t_lm_s, D_km, d_km)
            j = int(np.argmin(dist - need))
            if dist[j] - need[j] < worst[0]:
                worst = (float(dist[j] - need[j]), (a, b, float(tt[j] - t0_s), float(dist[j]), float(need[j])))
    return worst
