"""One vehicle's timetable for a common arrival T, against the vehicles already placed: a hold (whole
seconds, at its hold vertex) and a commanded speed per group of legs, such that it keeps d_ss(t)
(eqs. 1-2) to each of them while either one is up to the schedule tolerance off its schedule
(planner.separation.forbidden).  Times s, lengths m, speeds m/s.

[choice] (``[mission] speeds = "per-leg"``; "one": planner.separation.steady.)  Its legs are
grouped into runs of about ``GROUP_M`` over which it commands one speed (a plane's airspeed, a
copter's ground speed: planner.separation.legs), cut at its hold vertex, at its vertical legs and
where the legs' ranges leave no common command (a climb its rate limits).  Group ends fall on a
grid of ``GRID_S`` seconds; a dynamic programme over the groups finds, for every grid time at
every group end, the cheapest way there: the cost of a group is its share of the path times the
squared relative deviation of its speed from the one steady speed that would arrive at T without a
hold, a hold costs ``HOLD_COST`` per second (a speed change is preferred to a hold), and a group
flown at a time some point of it is forbidden is not taken.  The timetable arriving exactly at T
of least cost wins; runs of groups no other vehicle comes near are then flown at one steady speed
(no speed change where none is needed).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..wind import ground_speed_m_s
from .forbidden import forbidden
from .pairs import SEPARATION_TOL_KM

GROUP_M = 1000.0
GRID_S = 1.0
SAMPLE_M = 40.0  # points of the path checked against the others' tubes
HOLD_COST = 1.0 / 1200.0  # per second of hold (a 10 % speed change over a whole path costs 0.01, 12 s of hold)
BISECT = 40


@dataclass(frozen=True, eq=False)
class Groups:
    """The legs of one vehicle's path in groups of one commanded speed: ``bounds[g]`` = (first
    leg, last leg + 1), its command range [``c_lo``, ``c_hi``] (m/s)."""

    bounds: tuple[tuple[int, int], ...]
    c_lo: np.ndarray
    c_hi: np.ndarray


def make_groups(legs, hold_vertex: int, group_m: float = GROUP_M) -> Groups:
    """Runs of legs of about ``group_m``, cut at the hold vertex, around vertical legs and where one
    command could no longer fly every leg of the run."""
    clo, chi = legs.command(legs.lo), legs.command(legs.hi)
    vert = legs.vertical
    bounds, lo, hi = [], [], []
    start, acc, glo, ghi = 0, 0.0, -np.inf, np.inf
    for i in range(len(legs.length_m)):
        cut = i > start and (i == hold_vertex or vert[i] or vert[i - 1] or acc >= group_m
                             or max(glo, clo[i]) > min(ghi, chi[i]))
        if cut:
            bounds.append((start, i)), lo.append(glo), hi.append(ghi)
            start, acc, glo, ghi = i, 0.0, -np.inf, np.inf
        acc += legs.length_m[i]
        glo, ghi = max(glo, clo[i]), min(ghi, chi[i])
    bounds.append((start, len(legs.length_m))), lo.append(glo), hi.append(ghi)
    return Groups(tuple(bounds), np.array(lo), np.array(hi))


def group_ground(legs, g0, g1, command):
    """Ground speeds (n, legs) of legs g0..g1 at each of the commands ``command`` (n,)."""
    c = np.asarray(command, float)[:, None] * np.ones(g1 - g0)[None]
    if not legs.plane:
        return c
    return ground_speed_m_s(c, legs.direction[g0:g1], legs.wind)


def command_for(legs, g0, g1, c_lo, c_hi, duration_s):
    """The command (per duration) that flies legs g0..g1 in ``duration_s`` (array), by bisection."""
    d = np.atleast_1d(np.asarray(duration_s, float))
    lo, hi = np.full(d.shape, c_lo), np.full(d.shape, c_hi)
    L = legs.length_m[g0:g1]
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        slow = (L[None] / group_ground(legs, g0, g1, mid)).sum(axis=1) > d
        lo, hi = np.where(slow, mid, lo), np.where(slow, hi, mid)
    return 0.5 * (lo + hi)


@dataclass(frozen=True, eq=False)
class Placement:
    """A vehicle's timetable: per-leg ground speeds (m/s), its hold (whole seconds at its hold
    vertex) and its cost (see the module)."""

    ground: np.ndarray
    delay_s: float
    cost: float


class _Group:
    """One group's grid durations (k steps of GRID_S), the command and the leg ground speeds of
    each, the arc offsets (m) of its sample points and their times from the group's start."""

    def __init__(self, legs, g0, g1, c_lo, c_hi):
        self.g0, self.g1 = g0, g1
        L = legs.length_m[g0:g1]
        self.length_m = float(L.sum())
        d_min = float((L / group_ground(legs, g0, g1, [c_hi])[0]).sum())
        d_max = float((L / group_ground(legs, g0, g1, [c_lo])[0]).sum())
        k0, k1 = int(np.ceil(d_min / GRID_S - 1e-9)), int(np.floor(d_max / GRID_S + 1e-9))
        self.k = np.arange(k0, max(k0, k1) + 1)
        self.command = command_for(legs, g0, g1, c_lo, c_hi, self.k * GRID_S)
        self.ground = group_ground(legs, g0, g1, self.command)  # (durations, legs)
        edges = np.concatenate([[0.0], np.cumsum(L)])
        n = max(1, int(np.ceil(self.length_m / SAMPLE_M)))
        self.s = np.linspace(0.0, self.length_m, n + 1)  # sample arc offsets in the group
        leg = np.clip(np.searchsorted(edges, self.s, side="right") - 1, 0, len(L) - 1)
        t_edges = np.concatenate([np.zeros((len(self.k), 1)), np.cumsum(L[None] / self.ground, axis=1)], axis=1)
        self.off = t_edges[:, leg] + (self.s - edges[leg])[None] / self.ground[:, leg]  # (durations, samples)

    def points(self, path, s_km):
        base = s_km[self.g0]
        return np.stack([np.interp(base + self.s / 1000.0, s_km, path[:, d]) for d in range(3)], axis=-1)


def _bad(grp, n, m, a, b):
    """(durations, n + 1) True where leaving the group's start at that grid step puts one of its
    samples in a forbidden interval (m: the group's sample index; (a, b) the interval, s)."""
    nd = len(grp.k)
    diff = np.zeros((nd, n + 2), int)
    if len(m):
        off = grp.off[:, m]  # (durations, intervals)
        lo = np.clip(np.ceil((a[None] - off) / GRID_S - 1e-9), 0, n + 1).astype(int)
        hi = np.clip(np.floor((b[None] - off) / GRID_S + 1e-9) + 1, 0, n + 1).astype(int)
        rows = np.broadcast_to(np.arange(nd)[:, None], lo.shape)
        keep = hi > lo
        np.add.at(diff, (rows[keep], lo[keep]), 1)
        np.add.at(diff, (rows[keep], hi[keep]), -1)
    return np.cumsum(diff, axis=1)[:, :n + 1] > 0


def _hold(cost, blocked):
    """Waiting at the hold vertex: the cheapest arrival at each grid step from any earlier one,
    HOLD_COST per second, never through a blocked step.  (new cost, the step it left from)."""
    n = len(cost)
    steps = np.arange(n)
    val = np.where(blocked, np.inf, cost) - HOLD_COST * GRID_S * steps
    out, came = np.full(n, np.inf), np.arange(n)
    cuts = np.concatenate([[-1], np.nonzero(blocked)[0], [n]])
    for a, b in zip(cuts[:-1] + 1, cuts[1:]):
        if b <= a:
            continue
        seg = val[a:b]
        run = np.minimum.accumulate(seg)
        new_min = np.concatenate([[True], seg[1:] < run[:-1]])
        came[a:b] = a + np.maximum.accumulate(np.where(new_min, np.arange(b - a), 0))
        out[a:b] = run + HOLD_COST * GRID_S * steps[a:b]
    return out, came


def steady_command(legs, groups: Groups, flight_s: float) -> float:
    """The one command (clipped into each group's range) that flies the whole path in ``flight_s``,
    or the slowest when even that arrives early."""
    lo, hi = float(np.min(groups.c_lo)), float(np.max(groups.c_hi))

    def flight(c):
        return sum(float((legs.length_m[a:b] / group_ground(legs, a, b, [np.clip(c, clo, chi)])[0]).sum())
                   for (a, b), clo, chi in zip(groups.bounds, groups.c_lo, groups.c_hi))

    if flight(lo) <= flight_s:
        return lo
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if flight(mid) > flight_s else (lo, mid)
    return 0.5 * (lo + hi)


def place(legs, path, hold_vertex: int, T: float, others, cons, tau_s: float, group_m: float = GROUP_M):
    """The cheapest timetable arriving at T (module docstring) that keeps d_ss(t) to the motions
    ``others`` (each (times, positions)) under slips of up to ``tau_s``; None when none does.
    ``cons``: the scenario's constraints (D, d, T_lm / T); ``group_m``: the legs' runs of one speed."""
    groups = make_groups(legs, hold_vertex, group_m)
    s_km = np.concatenate([[0.0], np.cumsum(legs.length_m / 1000.0)])
    grps = [_Group(legs, a, b, lo, hi) for (a, b), lo, hi in zip(groups.bounds, groups.c_lo, groups.c_hi)]
    n = int(round(T / GRID_S))
    pts = [g.points(np.asarray(path, float), s_km) for g in grps]
    first = np.cumsum([0] + [len(p) for p in pts])
    slow = float(np.nanmin(legs.lo))
    last = first[-1] - 1
    pad = pads(np.concatenate([s_km[g.g0] + g.s / 1000.0 for g in grps]), cons.final_safe_distance_km)
    m, a, b = forbidden(np.concatenate(pts), others, cons.final_phase_fraction * T, cons.safe_distance_km + pad,
                        cons.final_safe_distance_km + pad, tau_s + 1000.0 * np.maximum(pad, 0.0) / slow)
    if not exact_ends(m, a, b, last, T):
        return None
    c_ref = steady_command(legs, groups, T)
    cost = np.full(n + 1, np.inf)
    cost[0] = 0.0
    trail = []
    for gi, g in enumerate(grps):
        came = None
        if g.g0 == hold_vertex:
            at = (m == first[gi])
            blocked = _bad_steps(n, a[at] - GRID_S, b[at] + GRID_S)
            cost, came = _hold(cost, blocked)
        sel = (m >= first[gi]) & (m < first[gi + 1])
        bad = _bad(g, n, m[sel] - first[gi], a[sel], b[sel])
        price = g.length_m / legs.length_m.sum() * ((g.command - c_ref) / c_ref) ** 2
        new, arg = np.full(n + 1, np.inf), np.full(n + 1, -1)
        for j, k in enumerate(g.k):
            if k > n:
                continue
            cand = np.where(bad[j, :n + 1 - k], np.inf, cost[:n + 1 - k] + price[j])
            better = cand < new[k:]
            new[k:] = np.where(better, cand, new[k:])
            arg[k:] = np.where(better, j, arg[k:])
        trail.append((came, arg, bool(sel.any())))
        cost = new
    if not np.isfinite(cost[n]):
        return None
    return _timetable(legs, grps, trail, n, float(cost[n]))


def pads(s_km, d_km):
    """The widening (km) of each sample's radius, at arc lengths ``s_km``: points between samples
    are covered by half the spacing; near the ends, where the vehicle sits before and after its
    flight and a final leg may pass a neighbour's goal tangentially (goals may sit exactly d
    apart), no more than (distance to the end)^2 / 4d, exact at the ends (the exact check of the
    whole schedule judges what falls between)."""
    r = np.minimum(s_km - s_km[0], s_km[-1] - s_km)
    return np.minimum(SAMPLE_M / 2000.0, r * r / (4.0 * d_km) if d_km > 0 else 0.0) - SEPARATION_TOL_KM


def exact_ends(m, a, b, last: int, T: float) -> bool:
    """False when the start (sample 0) is forbidden before take-off or the goal (sample ``last``)
    after the arrival T: the vehicle sits there, no timetable helps."""
    return not (np.any((m == 0) & (a < 0.0)) or np.any((m == last) & (b > T)))


def _bad_steps(n, a, b):
    """Grid steps 0..n inside any of the intervals (a, b) (s)."""
    diff = np.zeros(n + 2, int)
    lo = np.clip(np.ceil(a / GRID_S - 1e-9), 0, n + 1).astype(int)
    hi = np.clip(np.floor(b / GRID_S + 1e-9) + 1, 0, n + 1).astype(int)
    keep = hi > lo
    np.add.at(diff, lo[keep], 1)
    np.add.at(diff, hi[keep], -1)
    return np.cumsum(diff)[:n + 1] > 0


def _timetable(legs, grps, trail, n, cost) -> Placement:
    """Back from the arrival at step n: each group's duration and the hold; then every run of
    groups that no one comes near flown at one steady command."""
    t, durations, delay = n, [0] * len(grps), 0.0
    for gi in range(len(grps) - 1, -1, -1):
        came, arg, _ = trail[gi]
        j = int(arg[t])
        durations[gi] = j
        t -= int(grps[gi].k[j])
        if came is not None:
            delay = float((t - came[t]) * GRID_S)
            t = int(came[t])
    ground = np.zeros(len(legs.length_m))
    run = []
    for gi, g in enumerate(grps):
        contested = trail[gi][2]
        if not contested and trail[gi][0] is None:
            run.append(gi)
            continue
        _steady(legs, grps, run, durations, ground)
        run = [] if contested else [gi]
        if contested:
            ground[g.g0:g.g1] = g.ground[durations[gi]]
    _steady(legs, grps, run, durations, ground)
    return Placement(ground, delay, cost)


def _steady(legs, grps, run, durations, ground) -> None:
    """The groups ``run`` (consecutive, none contested) flown in their total time at one command."""
    if not run:
        return
    a, b = grps[run[0]].g0, grps[run[-1]].g1
    total = sum(float(grps[gi].k[durations[gi]]) * GRID_S for gi in run)
    lo = max(float(np.min(grps[gi].command)) for gi in run)
    hi = min(float(np.max(grps[gi].command)) for gi in run)
    if lo > hi:  # the groups' command ranges do not meet: each keeps its own
        for gi in run:
            ground[grps[gi].g0:grps[gi].g1] = grps[gi].ground[durations[gi]]
        return
    c = command_for(legs, a, b, lo, hi, total)
    g = group_ground(legs, a, b, c)[0]
    if abs(float((legs.length_m[a:b] / g).sum()) - total) > 1e-6:  # one command cannot take that long: as planned
        for gi in run:
            ground[grps[gi].g0:grps[gi].g1] = grps[gi].ground[durations[gi]]
        return
    ground[a:b] = g
