"""Independent space-time check of flights against threats (written apart from ``planner/``).

A threat is read only through its data attributes (``x_km``, ``y_km``, ``radius_km``, ``top_km``,
``known_s``, ``velocity_km_s``, ``until_s``): a vertical cylinder from the ground to ``top_km``,
existing for ``known_s <= t <= until_s``, its centre at ``(x, y) + velocity * (t - known_s)``.
A flight is a path (km) flown at a constant speed (m/s) from a start time (s), optionally holding
``delay_s`` at vertex ``hold_vertex``.  Everything here is dense sampling in time (default every
0.05 s, plus every vertex time and the threat's first and last instants), so it shares no code
and no method with the planner's closed-form test.  Units: km, s, m/s, radians.
"""
from __future__ import annotations

import math

import numpy as np


def centre(threat, t):
    """Centre (x, y) km of ``threat`` at times ``t`` (s): fixed before known_s, moving after."""
    dt = np.maximum(np.asarray(t, float) - float(threat.known_s), 0.0)
    vx, vy = (float(c) for c in threat.velocity_km_s)
    return float(threat.x_km) + vx * dt, float(threat.y_km) + vy * dt


def sample_flight(path_km, t0_s, speed_m_s, step_s=0.05, delay_s=0.0, hold_vertex=0, extra_t=()):
    """(times s, positions km (n, 3)) of the flight, sampled every ``step_s`` from its start to
    its arrival, plus each vertex time and ``extra_t`` inside that span."""
    p = np.asarray(path_km, float)
    dist = np.concatenate([[0.0], np.cumsum(np.sqrt(((p[1:] - p[:-1]) ** 2).sum(axis=1)))])
    tv = t0_s + dist * 1000.0 / speed_m_s
    if delay_s > 0:
        tv[hold_vertex + 1:] += delay_s
    t_end = tv[-1]
    t = np.concatenate([np.arange(t0_s, t_end, step_s), tv, [t_end],
                        [x for x in extra_t if t0_s <= x <= t_end]])
    t = np.unique(t)
    # flown distance at time t, holding at the hold vertex for delay_s
    flown = (t - t0_s) * speed_m_s / 1000.0
    if delay_s > 0:
        t_h = t0_s + dist[hold_vertex] * 1000.0 / speed_m_s
        flown = np.where(t <= t_h, flown, np.maximum(dist[hold_vertex], flown - delay_s * speed_m_s / 1000.0))
    flown = np.clip(flown, 0.0, dist[-1])
    pos = np.stack([np.interp(flown, dist, p[:, k]) for k in range(3)], axis=1)
    return t, pos


def intrusions(path_km, t0_s, speed_m_s, threats, margin_km=0.0, step_s=0.05, **timing):
    """[(threat index, first time s inside, deepest horizontal intrusion km)] for every threat the
    flight enters (grown by ``margin_km``) while it exists; [] when it stays out of all."""
    out = []
    for i, th in enumerate(threats):
        t, q = sample_flight(path_km, t0_s, speed_m_s, step_s,
                             extra_t=(float(th.known_s), float(th.until_s)), **timing)
        live = (t >= th.known_s) & (t <= th.until_s)
        cx, cy = centre(th, t)
        depth = float(th.radius_km) + margin_km - np.hypot(q[:, 0] - cx, q[:, 1] - cy)
        inside = live & (depth > 0) & (q[:, 2] < float(th.top_km) + margin_km)
        if inside.any():
            out.append((i, float(t[np.argmax(inside)]), float(depth[inside].max())))
    return out


def min_distance_km(path_km, t0_s, speed_m_s, threats, step_s=0.05, **timing):
    """Least horizontal distance (km) from the flight to any threat's wall while the threat
    exists and the vehicle is below its top (negative: inside; inf: never near)."""
    best = math.inf
    for th in threats:
        t, q = sample_flight(path_km, t0_s, speed_m_s, step_s,
                             extra_t=(float(th.known_s), float(th.until_s)), **timing)
        cx, cy = centre(th, t)
        d = np.hypot(q[:, 0] - cx, q[:, 1] - cy) - float(th.radius_km)
        ok = (t >= th.known_s) & (t <= th.until_s) & (q[:, 2] < float(th.top_km))
        if ok.any():
            best = min(best, float(d[ok].min()))
    return best


def first_turn_deg(path_km, heading_rad):
    """Angle (deg) between the current course (radians from +x east, counter-clockwise) and the
    horizontal direction of the path's first leg with a horizontal component."""
    p = np.asarray(path_km, float)
    for a, b in zip(p[:-1], p[1:]):
        dx, dy = b[0] - a[0], b[1] - a[1]
        if math.hypot(dx, dy) > 1e-9:
            ang = math.atan2(dy, dx) - heading_rad
            return abs(math.degrees(math.atan2(math.sin(ang), math.cos(ang))))
    return 0.0


def loiter_clear_km(x_km, y_km, z_km, radius_km, threats, t_from_s, horizon_s=3600.0, step_s=0.5):
    """Least margin (km) between a loiter circle and every threat from ``t_from_s`` for as long
    as the threat exists (at most ``horizon_s`` after ``t_from_s``): the horizontal gap between
    the circle and the wall, or, when the circle is above the top, the height above it."""
    best = math.inf
    ring = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    px, py = x_km + radius_km * np.cos(ring), y_km + radius_km * np.sin(ring)
    for th in threats:
        lo, hi = max(t_from_s, float(th.known_s)), min(float(th.until_s), t_from_s + horizon_s)
        if lo > hi:
            continue
        t = np.append(np.arange(lo, hi, step_s), hi)
        cx, cy = centre(th, t)
        gap = (np.hypot(px[None, :] - cx[:, None], py[None, :] - cy[:, None]) - float(th.radius_km)).min()
        above = z_km - float(th.top_km)
        best = min(best, max(float(gap), above))
    return best


def separation_breaches(flights, t_from_s, fraction, D_km, d_km, step_s=0.05):
    """Sampled separation of timed flights from ``t_from_s``: ``flights`` {id: (path km, start s,
    speed m/s, delay s, hold vertex)}; each holds at its end after arriving.  d_ss = D until
    ``fraction`` of the last arrival (s after take-off), d after (eqs. 1-2).  Returns (least
    distance km, [(a, b, t s, distance km, d_ss km)] for each pair's worst breach)."""
    ends = {}
    for k, (p, t0, v, delay, hv) in flights.items():
        L = float(np.sqrt(((np.diff(np.asarray(p, float), axis=0)) ** 2).sum(axis=1)).sum())
        ends[k] = t0 + delay + 1000.0 * L / v
    T = max(ends.values())
    t = np.append(np.arange(t_from_s, T, step_s), T)
    pos = {}
    for k, (p, t0, v, delay, hv) in flights.items():
        ts, q = sample_flight(p, t0, v, step_s, delay, hv, extra_t=tuple(t))
        pos[k] = np.stack([np.interp(t, ts, q[:, d]) for d in range(3)], axis=1)
    need = np.where(t <= fraction * T, D_km, d_km)
    ids, worst, out = sorted(flights), math.inf, []
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            dist = np.sqrt(((pos[a] - pos[b]) ** 2).sum(axis=1))
            worst = min(worst, float(dist.min()))
            bad = np.nonzero(dist < need - 1e-5)[0]
            if len(bad):
                j = bad[np.argmin(dist[bad] - need[bad])]
                out.append((a, b, float(t[j]), float(dist[j]), float(need[j])))
    return worst, out
