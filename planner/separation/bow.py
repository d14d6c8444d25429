"""Separation by the smallest offset where two UAVs meet (distances km, times s, speeds m/s).

[choice] Beside the paper: when no start delay or common arrival keeps two UAVs d_ss(t) apart
(eqs. 1-2; head-on with swapped goals: on one line they meet at any timing), the cheapest repair
is not a detour but a shallow *bow*: on the schedule that leaves the conflict, the point of each
path where they meet is displaced by h_k u_k, and the displacement falls linearly to zero over a
base of B km along the path on each side (a tent: vertices inside it move by w(s) h_k u_k, w = 1
at the meeting point).  A tent of height h over a base of half-width B adds about h^2 / B km,
so the search wants the smallest h, the longest B, and the offset shared between the two UAVs
(each takes h / 2: half the cost of one taking h).  u is any direction across the track (eq. 1 is
a 3-D distance: lateral, vertical, or between), so a vertical layer is one of the candidates;
the terrain clearance, the ceiling, the climb / descent slopes and the turn limit (18) are kept
by :func:`planner.problem.path_check.check_path` on every candidate.  Candidates are ranked by added
length; the first that keeps every flight limit and leaves this pair clear on a new schedule
(:func:`planner.separation.schedule.schedule`) is taken.
"""
from __future__ import annotations

import math

import numpy as np

from ..problem.geometry import arc_lengths_km, path_length_km, split_long
from ..problem.path_check import check_path
from ..problem.vehicle import slope_limits, slopes
from .pairs import flown_km, pair_separation, positions_at
from .legs import leg_speeds

SNAP_KM = 0.35  # a break point this close to a vertex moves onto it (no leg shorter than a turn needs)
BASES_KM = (np.inf, 6.0, 3.0, 1.5)  # half-widths of the tent tried (inf: as far as the path allows)
SHARES = (0.5, 1.0, 0.0)  # part of the offset UAV a takes (b takes the rest)
N_DIRS = 12  # directions across the track, 30 deg apart
N_HEIGHTS = 48  # heights tried at once per candidate (up to 1.5 D)
MAX_TRIES = 40  # candidates checked exactly: separation and flight limits
MAX_SCHEDULES = 3  # of those, re-scheduled (a schedule of many UAVs that finds no timing costs seconds)
MANY_UAVS = 4  # above this, a bow is designed on the conflict's timing only (the others hold theirs)
N_SAMPLES = 600  # times per timing at which the approximate margin is judged


def _movable(path, e):
    """Arc-length range (km) of ``path`` a bow may move: after the take-off leg and a plane's
    climb-out, before the landing leg (the fixed ends of :class:`planner.problem.vehicle.Ends`)."""
    s = arc_lengths_km(path)
    first = 1 if e.takeoff else 0
    last = len(path) - 2 if e.landing else len(path) - 1
    lo = s[first] + (max(e.climb_out_km, s[first + 1] - s[first]) if e.climb_out_km > 0 else 0.0)
    return s, min(lo, s[last]), s[last]


def _break(s, x, lo, hi):
    """x snapped onto a vertex arc length in [lo, hi] within SNAP_KM, else x."""
    j = int(np.argmin(np.abs(s - x)))
    return float(s[j]) if abs(s[j] - x) <= SNAP_KM and lo <= s[j] <= hi else float(x)


def tent_breaks(s, lo, hi, s_star, half_km):
    """(start, apex, end) arc lengths (km) of a tent at ``s_star`` of half-width ``half_km``."""
    a = _break(s, max(lo, s_star - half_km), lo, hi)
    c = _break(s, min(hi, s_star + half_km), lo, hi)
    m = _break(s, min(max(s_star, lo), hi), lo, hi)
    return a, m, c


def tent(path, s, breaks, offset):
    """``path`` with the tent of :mod:`planner.separation.bow` applied: the vertices between the breaks
    (start, apex, end) moved by w(s) ``offset`` (3-vector km), w = 1 at the apex; None when the
    breaks leave no tent."""
    a, m, c = breaks
    if not a < m < c:
        return None
    sn = np.union1d(s, [a, m, c])
    p = np.stack([np.interp(sn, s, path[:, d]) for d in range(3)], axis=-1)
    w = np.interp(sn, [a, m, c], [0.0, 1.0, 0.0], left=0.0, right=0.0)
    q = p + w[:, None] * np.asarray(offset)[None, :]
    keep = np.concatenate([[True], np.linalg.norm(np.diff(q, axis=0), axis=1) > 1e-9])
    return q[keep]


def _tangent(path, s, x):
    j = int(np.clip(np.searchsorted(s, x, side="right") - 1, 0, len(path) - 2))
    d = path[j + 1] - path[j]
    return d / max(np.linalg.norm(d), 1e-12)


def _across(t, other_rel):
    """Unit vectors across the unit tangent ``t``: N_DIRS of them from the horizontal normal
    (level, climbing, sinking and between), and the pair's relative position made perpendicular
    when it is not along the track (the way they already lean apart)."""
    e1 = np.cross(t, [0.0, 0.0, 1.0])
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([1.0, 0.0, 0.0]) - t[0] * t
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.cross(t, e1)
    ang = np.arange(N_DIRS) * (2.0 * np.pi / N_DIRS)
    out = [np.cos(x) * e1 + np.sin(x) * e2 for x in ang]
    r = other_rel - np.dot(other_rel, t) * t
    if np.linalg.norm(r) > 0.05:
        out.append(r / np.linalg.norm(r))
    return out


class _Pair:
    """Two UAVs a, b on one timing: their paths and ends, start delays (s), hold vertices, flight
    times (s, kept when a path changes length) and the horizon (s) of d_ss(t)."""

    def __init__(self, scenario, paths, ends, delays, holds, flights, horizon):
        self.c = scenario.constraints
        self.pa, self.pb = paths
        self.ea, self.eb = ends
        self.da, self.db = delays
        self.ha, self.hb = holds
        self.Ta, self.Tb = flights
        self.horizon = horizon

    def separation(self, qa, qb):
        """pair_separation of paths qa, qb flown on this timing (eqs. 1-2, exact)."""
        c = self.c
        wa, wb = 1000.0 * path_length_km(qa) / self.Ta, 1000.0 * path_length_km(qb) / self.Tb
        return pair_separation(qa, wa, qb, wb, self.horizon, c.safe_distance_km, c.final_safe_distance_km,
                               c.final_phase_fraction, (self.da, self.ha), (self.db, self.hb))

    def samples(self):
        """(times s, arc lengths on a and b km, a's position minus b's km, d_ss km) at the
        N_SAMPLES times and the worst one, where the two are within reach of a bow."""
        c = self.c
        va = 1000.0 * path_length_km(self.pa) / self.Ta
        vb = 1000.0 * path_length_km(self.pb) / self.Tb
        t_w = self.separation(self.pa, self.pb)[2]
        t = np.union1d(np.linspace(0.0, self.horizon, N_SAMPLES), [t_w])
        sa = flown_km(arc_lengths_km(self.pa), va, t, self.da, self.ha)
        sb = flown_km(arc_lengths_km(self.pb), vb, t, self.db, self.hb)
        rel = positions_at(self.pa, va, t, self.da, self.ha) - positions_at(self.pb, vb, t, self.db, self.hb)
        need = np.where(t <= c.final_phase_fraction * self.horizon, c.safe_distance_km, c.final_safe_distance_km)
        near = np.linalg.norm(rel, axis=1) < need + 1.5 * c.safe_distance_km
        w = int(np.searchsorted(t, t_w))
        return t[near], sa[near], sb[near], rel[near], need[near], (float(sa[w]), float(sb[w]), rel[w])


def _height(rel, need, da, db, heights):
    """The smallest of ``heights`` at which the sampled relative positions ``rel + h (da - db)``
    keep ``need`` with 10 m to spare (the samples are 1-3 s apart), or None."""
    r = rel[None] + heights[:, None, None] * (da - db)[None]
    ok = (np.linalg.norm(r, axis=2) - need[None] >= 0.01).all(axis=1)
    i = np.nonzero(ok)[0]
    return float(heights[i[0]]) if len(i) else None


def _candidates(space, scenario, pair: _Pair):
    """(added length km, new path a, new path b) of every bow that clears the pair on its timing
    (approximately: the arc positions of the old paths) and keeps the moved vertices free."""
    c = scenario.constraints
    pa, pb = pair.pa, pair.pb
    _, s_a, s_b, rel, need, (sa_star, sb_star, rel_star) = pair.samples()
    sa, lo_a, hi_a = _movable(pa, pair.ea)
    sb, lo_b, hi_b = _movable(pb, pair.eb)
    ta, tb = _tangent(pa, sa, sa_star), _tangent(pb, sb, sb_star)
    Pa = np.array([np.interp(sa_star, sa, pa[:, d]) for d in range(3)])
    Pb = np.array([np.interp(sb_star, sb, pb[:, d]) for d in range(3)])
    L0 = path_length_km(pa) + path_length_km(pb)
    heights = np.linspace(1.5 * c.safe_distance_km / N_HEIGHTS, 1.5 * c.safe_distance_km, N_HEIGHTS)
    brk_a = {half: tent_breaks(sa, lo_a, hi_a, sa_star, half) for half in BASES_KM}
    brk_b = {half: tent_breaks(sb, lo_b, hi_b, sb_star, half) for half in BASES_KM}
    out = []
    for u in _across(ta, rel_star):
        ub = -(u - np.dot(u, tb) * tb)
        ub = ub / np.linalg.norm(ub) if np.linalg.norm(ub) > 1e-6 else -u
        for share in SHARES:
            # cheap screen: the two displaced meeting points must be free at a separation's height
            apex = np.array([Pa + share * c.safe_distance_km * u, Pb + (1 - share) * c.safe_distance_km * ub])
            if (space.margin_km(apex) < 0).any():
                continue
            for half in BASES_KM:
                ba, bb = brk_a[half], brk_b[half]
                wa = np.interp(s_a, ba, [0.0, 1.0, 0.0], left=0.0, right=0.0)
                wb = np.interp(s_b, bb, [0.0, 1.0, 0.0], left=0.0, right=0.0)
                h = _height(rel, need, share * wa[:, None] * u, (1 - share) * wb[:, None] * ub, heights)
                if h is None:
                    continue
                qa = tent(pa, sa, ba, share * h * u) if share > 0 else pa
                qb = tent(pb, sb, bb, (1.0 - share) * h * ub) if share < 1 else pb
                if qa is None or qb is None or _moved_bad(space, pa, qa, pb, qb) or _too_steep(qa, pair.ea) \
                        or _too_steep(qb, pair.eb):
                    continue
                out.append((path_length_km(qa) + path_length_km(qb) - L0, h, qa, qb, (u, ub, share, ba, bb)))
    return out


def _too_steep(q, e):
    """True if a leg of ``q`` (take-off and landing legs aside) climbs or sinks beyond the
    vehicle's limits (a vertical bow next to a climb-out or a descent can)."""
    first = 1 if e.takeoff else 0
    last = len(q) - 2 if e.landing else len(q) - 1
    a, b = q[first:last], q[first + 1:last + 1]
    return bool(len(a)) and bool((slopes(a, b) > slope_limits(a, b, e.max_slope, e.max_descent_slope) + 1e-6).any())


def _moved_bad(space, pa, qa, pb, qb):
    """True if a vertex the bow moved left the free space."""
    for p, q in ((pa, qa), (pb, qb)):
        if q is p:
            continue
        d = np.min(np.linalg.norm(q[:, None, :] - p[None, :, :], axis=2), axis=1)
        m = q[d > 1e-9]
        if len(m) and (space.margin_km(m) < 0).any():
            return True
    return False


def timings(scenario, paths, tm, a, b, n_grid: int = 16, every: int = 5):
    """The timings ((delay a, delay b) s, (flight a, flight b) s, horizon s) a bow is designed on:
    that of ``tm``, and at its common arrival and the slowest the two can make, one of the two
    waiting (every ``every``-th of ``n_grid`` whole-second delays) while the other leaves at once:
    where they meet moves along the paths, so a bow can be placed where the terrain and the ceiling
    leave room.  Flights from the vehicles' speed ranges in the wind (planner.separation.legs)."""
    out = [((tm.delays[a], tm.delays[b]), (tm.arrivals[a] - tm.delays[a], tm.arrivals[b] - tm.delays[b]),
            float(tm.arrivals.max()))]
    legs = {k: leg_speeds(scenario, scenario.vehicles[k], paths[k]) for k in (a, b)}
    fast = {k: legs[k].min_flight_s() for k in (a, b)}
    slow = {k: legs[k].max_flight_s() for k in (a, b)}
    T0 = float(tm.T)
    T_hi = max(T0, max(slow.values()))
    for T in ((T0, T_hi) if T_hi > T0 + 1.0 else (T0,)):
        if not all(math.isfinite(x) for x in (fast[a], fast[b], slow[a], slow[b])):
            break
        lo = {k: float(np.ceil(max(0.0, T - slow[k]) - 1e-9)) for k in (a, b)}
        hi = {k: max(lo[k], float(np.floor(T - fast[k] + 1e-9))) for k in (a, b)}
        for k in (a, b):
            for d in np.unique(np.round(np.linspace(lo[k], hi[k], n_grid)))[::every]:
                da = d if k == a else lo[a]
                db = d if k == b else lo[b]
                out.append(((da, db), (T - da, T - db), T))
    return out


def _exact(pair: _Pair, cand):
    """The candidate's paths raised until the exact separation on the pair's timing clears (the
    heights were judged on samples of the old paths), or None."""
    _, h, qa, qb, (u, ub, share, ba, bb) = cand
    for grow in (1.0, 1.05, 1.15, 1.3):
        if grow > 1.0:
            qa = tent(pair.pa, arc_lengths_km(pair.pa), ba, share * grow * h * u) if share > 0 else pair.pa
            qb = tent(pair.pb, arc_lengths_km(pair.pb), bb, (1 - share) * grow * h * ub) if share < 1 else pair.pb
        if pair.separation(qa, qb)[1] >= 1e-6:
            return qa, qb
    return None


def bow_repair(space, scenario, ends, paths, tm, conflict, schedule_fn):
    """New paths (a list) that clear the conflict ``conflict`` (a, b, ...) of schedule ``tm`` by
    the cheapest bow (see the module), or None.  ``schedule_fn(paths, holds)`` re-schedules."""
    a, b = int(conflict[0]), int(conflict[1])
    c = scenario.constraints
    ps = (np.asarray(paths[a], float), np.asarray(paths[b], float))
    cands = []
    tms = timings(scenario, paths, tm, a, b)
    for delays, flights, horizon in (tms if len(paths) <= MANY_UAVS else tms[:1]):
        pair = _Pair(scenario, ps, (ends[a], ends[b]), delays, (tm.holds[a], tm.holds[b]), flights, horizon)
        if pair.separation(*ps)[1] >= 1e-6:
            continue  # this timing already keeps them apart; the schedule is to find it
        cands += [(x, pair) for x in _candidates(space, scenario, pair)]
    cands.sort(key=lambda x: x[0][0])
    scheduled = 0
    for cand, pair in cands[:MAX_TRIES]:
        if scheduled >= MAX_SCHEDULES:
            break
        q = _exact(pair, cand)
        if q is None:
            continue
        qa, qb = split_long(q[0], c.max_segment_km), split_long(q[1], c.max_segment_km)
        if check_path(space, scenario, ends[a], qa) or check_path(space, scenario, ends[b], qb):
            continue
        trial = list(paths)
        trial[a], trial[b] = qa, qb
        new = schedule_fn(trial, tm.holds)
        scheduled += 1
        if new.conflict is None:
            return trial
        m = pair_separation(qa, new.speeds[a], qb, new.speeds[b], float(new.arrivals.max()), c.safe_distance_km,
                            c.final_safe_distance_km, c.final_phase_fraction, (new.delays[a], new.holds[a]),
                            (new.delays[b], new.holds[b]))[1]
        if m >= -1e-6:  # this pair is clear; another pair is the next repair
            return trial
    return None
