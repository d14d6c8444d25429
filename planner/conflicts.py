"""Flyable paths and conflict resolution: a space-time schedule (start delays held at the top of
the take-off, speeds for a common arrival, vehicles placed in order against the ones already
placed), cooperation-aware smoothing, local separation repairs (altitude offsets, vertex pushes),
equal-arrival speeds (eqs. 3-5) and the exact separation check in continuous time (eqs. 1-2).
Distances km, times s, speeds m/s."""
from __future__ import annotations

import numpy as np

from dataclasses import dataclass

from .bow import bow_repair
from .cooperation import arc_lengths_km, pair_separation, positions_at
from .corridors import pool_routes, sight_length_km, worth_looking
from .postprocess import (altitude_offset, assemble, check_path, limit_turns, path_length_km, push_apart, relax,
                          smooth_route, split_long, vehicle_space)
from .scenario import Scenario
from .validity import Space

SEPARATION_TOL_KM = 1e-6  # 1 mm of floating-point slack (goals may sit exactly d apart)


def path_for(ctx, space: Space, ends, k: int, others=()):
    """Vehicle k's flyable path from its best route.  With fixed paths of other UAVs, two candidates:
    smoothing that never worsens the separation, and free smoothing whose conflicts are then
    resolved locally (altitude offset, vertex pushes); the one without conflict, then the shorter, wins."""
    b = ctx.vehicle_best(k)
    route = ctx.lat.pos[b.best_route]
    if not len(others):
        return _shortest_own(ctx, space, ends[k], k)
    coop = shortfall_fn(ctx.sc, others)
    cands = [smooth_route(space, ctx.sc, ends[k], route, coop=coop)]
    free, why = smooth_route(space, ctx.sc, ends[k], route)
    if not why:
        if coop(free) > 0:
            free = resolve_locally(space, ctx.sc, ends[k], free, coop)
        if free is not None:
            cands.append((free, ""))

    def rank(c):
        p, w = c
        return (bool(w) or bool(check_path(space, ctx.sc, ends[k], p)), coop(p) > 0, path_length_km(p))

    return min(cands, key=rank)


def _shortest_own(ctx, space, e, k, within: float = 0.05, smooth: int = 2):
    """[choice] Vehicle k's shortest flyable path alone.  Candidates: every colony's best route of
    k within ``within`` of the best cost (the colonies of one vehicle may end on routes of equal
    cost, or nearly, whose smoothed lengths differ by percent: another corridor, another side of a
    peak) and, when their string-pulled length is over the straight-line bound by more than
    :data:`planner.corridors.GATE`, the pool's best other corridor (:func:`planner.corridors.pool_routes`).
    They are ranked by string-pulled length (:func:`planner.corridors.sight_length_km`); the first
    ``smooth`` are smoothed (more while none keeps every flight limit) and the shortest path that
    keeps every flight limit wins (ties: the better rank)."""
    cs = sorted((c for c in ctx.colonies if c.vehicle == k and c.best_route is not None), key=lambda c: c.best_cost)
    vs = vehicle_space(space, e)
    cands = []  # (sight length km, rank, lattice route)
    for c in cs:
        if c.best_cost > (1.0 + within) * cs[0].best_cost or any(np.array_equal(c.best_route, r) for _, _, r in cands):
            continue
        cands.append((sight_length_km(vs, _mid(ctx, e, c.best_route)), len(cands), c.best_route))
    if worth_looking(e, min(L for L, _, _ in cands)):  # another corridor may be shorter once smoothed
        cands += [(L, len(cands) + n, r) for n, (L, r) in
                  enumerate(pool_routes(ctx, k, vs, e, ctx.pool_rng, exclude=[r for _, _, r in cands]))]
    best, own, n_own = None, None, sum(1 for c in cs if any(r is c.best_route for _, _, r in cands))
    for n, (_, rank, r) in enumerate(sorted(cands, key=lambda t: t[:2])):
        if n >= smooth and best is not None and not best[0][0]:
            break
        p, why = smooth_route(space, ctx.sc, e, ctx.lat.pos[r])
        key = (bool(why), path_length_km(p), rank >= n_own)
        if best is None or key < best[0]:
            best = (key, p, why)
        if rank < n_own and (own is None or key < own[0]):
            own = (key, p, why)
    if best[0][2] and own is not None:  # the pool's corridor won: keep the colonies' own in reserve
        ctx.plain_paths[k] = (own[1], own[2])
    return best[1], best[2]


def _mid(ctx, e, route):
    """Lattice ``route`` of vehicle ends ``e`` between its top of climb and approach point (km)."""
    return np.concatenate([[e.top], ctx.lat.pos[route], [e.approach]])


def resolve_locally(space, scenario, e, path, sf):
    """Clear ``path`` of the separation shortfall ``sf`` by an altitude offset over the conflict
    window, else by vertex pushes; None if neither keeps every flight limit."""

    space = vehicle_space(space, e)
    lo, hi = sf.region(path)
    if lo <= hi:
        for dz in (0.15, -0.15, 0.3, -0.3, 0.5, -0.5, 0.7, 0.9):
            q = altitude_offset(space, scenario, e, path, lo, hi, dz)
            if q is not None and sf(q) <= 0:
                return q
    mid = path[(1 if e.takeoff else 0): len(path) - (1 if e.landing else 0)]

    def f(m):
        return sf(assemble(e, m))

    f.region = lambda m: sf.region(assemble(e, m))
    mid = relax(space, push_apart(space, mid, f, rounds=16), coop=f)
    mid, why = limit_turns(space, mid, scenario.constraints.max_turn_deg, coop=f, radius_km=e.turn_radius_km)
    q = split_long(assemble(e, mid), scenario.constraints.max_segment_km)
    if why or sf(q) > 0 or check_path(space, scenario, e, q):
        return None
    return q


def shortfall_fn(scenario: Scenario, others, n: int = 800, timing=None):
    """``f(path) -> km^2``: integral over the path of max(0, d_ss - distance) to each fixed path.

    Without ``timing``, positions are compared at equal fractions of flight time; with equal
    arrival times and constant speeds from t = 0 that is equal fractions of path length.  With
    ``timing = (T, others' (speed, delay, hold) list, own (delay, hold))`` positions are compared
    at equal times t = f T, the path under test flown at the speed that arrives at T after its delay."""
    c = scenario.constraints
    # include both sides of T_lm so the step of d_ss(t) is sampled exactly where it bites
    # denser near the end too: the UAVs converge on their goals there
    f = np.unique(np.concatenate([np.linspace(0.0, 1.0, n), np.linspace(0.97, 1.0, n // 8),
                                  np.linspace(0.995, 1.0, 50), [c.final_phase_fraction]]))
    need = np.where(f <= c.final_phase_fraction + 1e-9, c.safe_distance_km, c.final_safe_distance_km)
    wgt = np.gradient(f)  # quadrature weights for the uneven samples
    if timing is None:
        fixed = [_at_fractions(np.asarray(p, float), f) for p in others]

        def at(path):
            return _at_fractions(path, f)
    else:
        T, tms, (dk, hk) = timing
        fixed = [positions_at(np.asarray(p, float), v, f * T, d, h) for p, (v, d, h) in zip(others, tms)]

        def at(path):
            return positions_at(path, 1000.0 * path_length_km(path) / max(T - dk, 1e-9), f * T, dk, hk)

    def per_sample(path):
        q = at(path)
        return sum(np.maximum(0.0, need - np.linalg.norm(q - o, axis=1)) for o in fixed)

    def shortfall(path):
        ps = per_sample(path)
        return float((np.where(ps > SEPARATION_TOL_KM, ps, 0.0) * wgt).sum() * path_length_km(path))

    def region(path):
        """(first, last) fraction of flight where the separation falls short."""
        bad = np.nonzero(per_sample(path) > SEPARATION_TOL_KM)[0]
        return (float(f[bad[0]]), float(f[bad[-1]])) if len(bad) else (1.0, 0.0)

    shortfall.region = region
    return shortfall


def _at_fractions(path, f):
    s = arc_lengths_km(path)
    return np.stack([np.interp(f * s[-1], s, path[:, d]) for d in range(3)], axis=-1)


def try_resolve(space, scenario, ends, paths, conflict, tm=None) -> bool:
    """Resolve a conflict without a new search: climb/descend or push one of the two UAVs (the
    later first) until it is clear of everyone (eq. 1 is a 3D distance), judged on the schedule
    ``tm`` (a :class:`Timing`; None: equal-arrival speeds from t = 0).  First the cheapest bow
    of both (:func:`planner.bow.bow_repair`).  True if a path changed."""
    a, b = conflict[0], conflict[1]
    if tm is not None:
        new = bow_repair(space, scenario, ends, paths, tm, conflict, lambda ps, holds: schedule(scenario, ps, holds))
        if new is not None:
            paths[:] = new
            return True
    for k in (max(a, b), min(a, b)):
        idx = [j for j in range(len(paths)) if j != k]
        timing = None if tm is None else (tm.T, [(tm.speeds[j], tm.delays[j], tm.holds[j]) for j in idx],
                                          (tm.delays[k], tm.holds[k]))
        sf = shortfall_fn(scenario, [paths[j] for j in idx], timing=timing)
        path = paths[k]
        if sf.region(path)[0] > sf.region(path)[1]:
            # the breach falls between samples: widen the samples' view with the check's time
            continue
        q = resolve_locally(space, scenario, ends[k], path, sf)
        if q is None:
            continue
        trial = list(paths)
        trial[k] = q
        if tm is None:
            speeds, _, _ = equal_arrival_speeds(scenario, trial)
            c = separation_conflict(scenario, trial, speeds)
        else:
            c = schedule(scenario, trial, tm.holds).conflict
        if c is None or k not in c[:2]:  # k now clear of everyone; other pairs are next
            paths[k] = q
            return True
    return False


@dataclass(frozen=True)
class Timing:
    """A space-time schedule: common arrival ``T`` (s), per vehicle its ``speeds`` (m/s), start
    ``delays`` (s, held at vertex ``holds``: the top of the take-off leg, or the start when
    airborne), ``arrivals`` (s), the arrival ``spread`` (s), the worst separation ``conflict`` left
    (a, b, t_s, dist_km, need_km) or None, and its ``margin`` (km, distance - d_ss)."""

    T: float
    speeds: np.ndarray
    delays: np.ndarray
    holds: tuple
    arrivals: np.ndarray
    spread: float
    conflict: tuple | None
    margin: float


def schedule(scenario: Scenario, paths, holds, n_delays: int = 16, max_delay_s: float = np.inf) -> Timing:
    """[choice] Separation resolved in time before space: a common arrival T and start delays.

    The equal-arrival T of eqs. (3)-(5) first (:func:`equal_arrival_speeds`), then later ones up to
    the slowest vehicle's time at its minimum speed.  Vehicles are placed one at a time, the least
    slack (room to wait, T - L / v_max) first, each at the smallest start delay d in [0, T - L/v_max]
    whose flight (speed L / (T - d)) keeps d_ss(t) (eqs. 1-2, exact in continuous time) to every
    vehicle already placed: space-time reservations.  A delay also absorbs the arrival spread the
    speed limits leave (a short path waits instead of arriving early).  The first T that leaves no
    conflict wins; else the schedule with the largest worst margin.  Delays are at most
    ``max_delay_s``; they are whole seconds (what a mission's LOITER_TIME holds)."""
    L = np.array([path_length_km(p) * 1000.0 for p in paths])  # m
    vs = scenario.vehicles[:len(paths)] if len(scenario.vehicles) >= len(paths) else scenario.vehicles
    vmin = np.array([v.min_speed_m_s for v in vs])
    vmax = np.array([v.max_speed_m_s for v in vs])
    _, arr0, _ = equal_arrival_speeds(scenario, paths)
    T0 = float(arr0.max())
    lo = float(np.max(L / vmax))
    T_hi = max(T0, float(np.max(L / vmin)))
    Ts = [T0] + [float(x) for x in np.linspace(T0, T_hi, 6)[1:]] if T_hi > T0 + 1.0 else [T0]
    best = None
    for T in Ts:
        tm = _place(scenario, paths, holds, L, vmin, vmax, max(T, lo), n_delays, max_delay_s)
        if tm.conflict is None:
            return tm
        if best is None or tm.margin > best.margin:
            best = tm
    return best


def _place(scenario, paths, holds, L, vmin, vmax, T, n_delays, max_delay_s) -> Timing:
    """Place every vehicle at its smallest conflict-free delay for arrival at T (see :func:`schedule`)."""
    V = len(paths)
    # whole seconds: ArduPilot stores a LOITER_TIME as whole seconds, so the mission holds exactly this
    d_lo = np.ceil(np.maximum(0.0, T - L / vmin) - 1e-9)  # a short path at its minimum speed must wait this long
    d_hi = np.maximum(d_lo, np.floor(T - L / vmax + 1e-9))
    d_hi = np.minimum(d_hi, np.maximum(d_lo, np.floor(max_delay_s)))
    delays = d_lo.copy()
    placed = []
    c = scenario.constraints
    for k in np.argsort(d_hi - d_lo, kind="stable"):
        cands = np.unique(np.round(np.linspace(d_lo[k], d_hi[k], n_delays)))

        def margin(d):
            v = L[k] / max(T - d, 1e-9)
            return min((pair_separation(paths[k], v, paths[j], L[j] / (T - delays[j]), T, c.safe_distance_km,
                                        c.final_safe_distance_km, c.final_phase_fraction, (d, holds[k]),
                                        (delays[j], holds[j]))[1] for j in placed), default=np.inf)

        best_d, best_m, prev = cands[0], -np.inf, None
        for d in cands:
            m = margin(d)
            if m >= SEPARATION_TOL_KM:
                best_d, best_m = d, m
                if prev is not None:  # the smallest clear delay: bisect back toward the last blocked one
                    a, b = prev, d
                    while b - a > 1.0:
                        mid = float(np.floor(0.5 * (a + b)))
                        a, b = (a, mid) if margin(mid) >= SEPARATION_TOL_KM else (mid, b)
                    best_d = b
                break
            if m > best_m:
                best_d, best_m = d, m
            prev = d
        delays[k] = best_d
        placed.append(int(k))
    speeds = np.clip(L / np.maximum(T - delays, 1e-9), vmin, vmax)
    arrivals = delays + L / speeds
    conflict, margin = _worst(scenario, paths, speeds, delays, holds)
    return Timing(float(arrivals.max()), speeds, delays, tuple(holds), arrivals, float(arrivals.max() - arrivals.min()),
                  conflict, margin)


def closest_spread(scenario: Scenario, paths, tm: Timing, n_delays: int = 48) -> Timing | None:
    """The closest feasible alternative when no equal-arrival schedule keeps d_ss(t): each vehicle
    keeps its speed of ``tm`` and waits at its hold for the smallest whole-second delay (up to the
    common arrival T) that keeps every vehicle placed before it clear, least slack first; the
    arrivals then spread.  None when even that leaves a conflict (the paths must change)."""
    L = np.array([path_length_km(p) * 1000.0 for p in paths])
    c = scenario.constraints
    delays = tm.delays.copy()
    order = np.argsort(tm.delays - tm.delays.max() + L / tm.speeds, kind="stable")[::-1]  # longest flight first
    placed = []
    for k in order:
        def margin(d):
            T = max(max((delays[j] + L[j] / tm.speeds[j] for j in placed), default=0.0), d + L[k] / tm.speeds[k])
            return min((pair_separation(paths[k], tm.speeds[k], paths[j], tm.speeds[j], T, c.safe_distance_km,
                                        c.final_safe_distance_km, c.final_phase_fraction, (d, tm.holds[k]),
                                        (delays[j], tm.holds[j]))[1] for j in placed), default=np.inf)

        d0 = delays[k]
        cands = np.unique(np.round(np.linspace(d0, d0 + tm.T, n_delays)))
        ok = [d for d in cands if margin(d) >= SEPARATION_TOL_KM]
        if not ok:
            return None
        delays[k] = ok[0]
        placed.append(int(k))
    arrivals = delays + L / tm.speeds
    conflict, margin_km = _worst(scenario, paths, tm.speeds, delays, tm.holds)
    if conflict is not None:
        return None
    return Timing(float(arrivals.max()), tm.speeds, delays, tm.holds, arrivals, float(arrivals.max() - arrivals.min()),
                  None, margin_km)


def _worst(scenario, paths, speeds, delays, holds):
    """(worst breach (a, b, t, dist, need) or None, worst margin km) over all pairs."""
    if len(paths) < 2:
        return None, np.inf
    rows = _pairs(scenario, paths, speeds, delays, holds)
    a, b, _, m, t, d, need = min(rows, key=lambda r: r[3])
    return ((a, b, t, d, need) if m < -SEPARATION_TOL_KM else None), m


def equal_arrival_speeds(scenario: Scenario, paths) -> tuple[np.ndarray, np.ndarray, float]:
    """Speeds (m/s) within each vehicle's limits that make the arrival times equal (eqs. 3-5).

    The common flight time T minimises sum_k (v_k / cruise_k - 1)^2 over the times every vehicle
    can meet, i.e. T = sum a_k^2 / sum a_k with a_k = L_k / cruise_k, clipped into
    [max_k L_k / vmax_k, min_k L_k / vmin_k].  When that interval is empty the arrival spread is
    minimised instead (T in the gap, speeds clipped) and returned.  Returns (speeds, arrivals, spread).
    """
    L = np.array([path_length_km(p) * 1000.0 for p in paths])  # m
    vs = scenario.vehicles
    cruise = np.array([v.cruise_speed_m_s for v in vs])
    vmin = np.array([v.min_speed_m_s for v in vs])
    vmax = np.array([v.max_speed_m_s for v in vs])
    lo, hi = float(np.max(L / vmax)), float(np.min(L / vmin))
    a = L / cruise
    T = float((a**2).sum() / a.sum())
    T = min(max(T, lo), hi) if lo <= hi else 0.5 * (lo + hi)
    v = np.clip(L / T, vmin, vmax)
    arr = L / v
    return v, arr, float(arr.max() - arr.min())


def _pairs(scenario: Scenario, paths, speeds, delays=None, holds=None):
    """(a, b, min distance, worst margin, t, dist, need) per pair, exact in continuous time."""
    n = len(paths)
    delays = np.zeros(n) if delays is None else delays
    holds = (0,) * n if holds is None else holds
    horizon = max(d + path_length_km(p) * 1000.0 / v for p, v, d in zip(paths, speeds, delays))
    c = scenario.constraints
    return [(a, b) + pair_separation(paths[a], speeds[a], paths[b], speeds[b], horizon, c.safe_distance_km,
                                     c.final_safe_distance_km, c.final_phase_fraction, (delays[a], holds[a]),
                                     (delays[b], holds[b]))
            for a in range(n) for b in range(a + 1, n)]


def separation_conflict(scenario: Scenario, paths, speeds, delays=None, holds=None):
    """The worst breach of d_ss(t) (eqs. 1-2) as (a, b, t_s, dist_km, need_km), or None."""
    if len(paths) < 2:
        return None
    a, b, _, m, t, d, need = min(_pairs(scenario, paths, speeds, delays, holds), key=lambda r: r[3])
    return (a, b, t, d, need) if m < -SEPARATION_TOL_KM else None


def separation_summary(scenario: Scenario, paths, speeds, delays=None, holds=None):
    """(min distance km over all pairs and times, min of distance - d_ss(t) km, worst conflict)."""
    if len(paths) < 2:
        return np.inf, np.inf, None
    rows = _pairs(scenario, paths, speeds, delays, holds)
    a, b, _, m, t, d, need = min(rows, key=lambda r: r[3])
    return min(r[2] for r in rows), m, ((a, b, t, d, need) if m < -SEPARATION_TOL_KM else None)
