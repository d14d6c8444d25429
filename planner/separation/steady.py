"""One vehicle's steady timetable (``[mission] speeds = "one"``): a whole-second hold at its hold
vertex and one commanded speed for the rest of its flight (a plane's airspeed, a copter's ground
speed, each leg clipped into the range its limits allow there: planner.separation.legs), arriving
at the common arrival T and keeping d_ss(t) to the vehicles already placed while either one is up
to the schedule tolerance off its schedule (planner.separation.forbidden).  Times s, lengths m.

[choice] The smallest hold that works (the common arrival T is the earliest the schedule finds:
what time the vehicle has to spare it flies rather than waits): every hold h = 0, 1, 2... s up to
the longest its fastest flight leaves, each with the command that then arrives at T (by
bisection), judged at sample points of its path every ``SAMPLE_M`` (planner.separation.timetable's
widening) and at its hold vertex for the whole of its hold.
"""
from __future__ import annotations

import numpy as np

from ..wind import ground_speed_m_s
from .timetable import BISECT, GRID_S, SAMPLE_M, Placement, exact_ends, pads
from .forbidden import forbidden

CHUNK = 128  # holds judged at once


def steady_ground(legs, c):
    """Per-leg ground speeds (holds, legs) at commands ``c`` (holds,), each leg's command clipped."""
    lo, hi = legs.command(legs.lo), legs.command(legs.hi)
    cmd = np.clip(np.asarray(c, float)[:, None], lo[None], hi[None])
    return ground_speed_m_s(cmd, legs.direction, legs.wind) if legs.plane else cmd


def steady_commands(legs, flight_s):
    """The command (per flight time) that flies the whole path in ``flight_s`` (array), by bisection."""
    lo = np.full(len(flight_s), float(np.nanmin(legs.command(legs.lo))))
    hi = np.full(len(flight_s), float(np.nanmax(legs.command(legs.hi))))
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        slow = (legs.length_m[None] / steady_ground(legs, mid)).sum(axis=1) > flight_s
        lo, hi = np.where(slow, mid, lo), np.where(slow, hi, mid)
    return 0.5 * (lo + hi)


def place_steady(legs, path, hold_vertex: int, T: float, others, cons, tau_s: float):
    """The steady timetable with the smallest hold that arrives at T and keeps d_ss(t) to the
    motions ``others`` under slips of up to ``tau_s`` (see the module); None when none does."""
    L = legs.length_m
    s_v = np.concatenate([[0.0], np.cumsum(L)])
    n = max(1, int(np.ceil(s_v[-1] / SAMPLE_M)))
    s = np.unique(np.concatenate([np.linspace(0.0, s_v[-1], n + 1), [s_v[hold_vertex]]]))
    path = np.asarray(path, float)
    pts = np.stack([np.interp(s, s_v, path[:, d]) for d in range(3)], axis=-1)
    pad = pads(s / 1000.0, cons.final_safe_distance_km)
    slow = float(np.nanmin(legs.lo))
    m, a, b = forbidden(pts, others, cons.final_phase_fraction * T, cons.safe_distance_km + pad,
                        cons.final_safe_distance_km + pad, tau_s + 1000.0 * np.maximum(pad, 0.0) / slow)
    if not exact_ends(m, a, b, len(s) - 1, T):
        return None
    fastest, slowest = float((L / legs.hi).sum()), float((L / legs.lo).sum())
    h_max = int(np.floor((T - fastest) / GRID_S + 1e-9))
    h_min = max(0, int(np.ceil((T - slowest) / GRID_S - 1e-9)))
    leg_of = np.clip(np.searchsorted(s_v, s, side="right") - 1, 0, len(L) - 1)
    at_hold = np.isclose(s, s_v[hold_vertex])
    after = s > s_v[hold_vertex] + 1e-9
    for h0 in range(h_min, h_max + 1, CHUNK):
        h = GRID_S * np.arange(h0, min(h_max, h0 + CHUNK - 1) + 1, dtype=float)
        c = steady_commands(legs, T - h)
        g = steady_ground(legs, c)
        tv = np.concatenate([np.zeros((len(h), 1)), np.cumsum(L[None] / g, axis=1)], axis=1)
        t = tv[:, leg_of] + (s - s_v[leg_of])[None] / g[:, leg_of] + np.where(after, h[:, None], 0.0)
        # a sample in a forbidden interval (open); the hold vertex is occupied for the whole hold
        lo_t, hi_t = t[:, m], t[:, m] + np.where(at_hold[m], h[:, None], 0.0)
        bad = np.zeros(len(h), bool)
        if len(m):
            bad = ((hi_t > a[None]) & (lo_t < b[None])).any(axis=1)
        ok = np.nonzero(~bad)[0]
        if len(ok):
            i = int(ok[0])
            return Placement(g[i], float(h[i]), float(h[i]))
    return None
