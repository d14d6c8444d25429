"""Flyable paths and conflict resolution: cooperation-aware smoothing, local separation repairs
(altitude offsets, vertex pushes), equal-arrival speeds (eqs. 3-5) and the exact separation check
in continuous time (eqs. 1-2).  Distances km, times s, speeds m/s."""
from __future__ import annotations

import numpy as np

from .cooperation import arc_lengths_km, pair_separation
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
        return smooth_route(space, ctx.sc, ends[k], route)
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


def shortfall_fn(scenario: Scenario, others, n: int = 800):
    """``f(path) -> km^2``: integral over the path of max(0, d_ss - distance) to each fixed path.

    Positions are compared at equal fractions of flight time; with equal arrival times and
    constant speeds that is equal fractions of path length, so no speeds are needed."""
    c = scenario.constraints
    # include both sides of T_lm so the step of d_ss(t) is sampled exactly where it bites
    # denser near the end too: the UAVs converge on their goals there
    f = np.unique(np.concatenate([np.linspace(0.0, 1.0, n), np.linspace(0.97, 1.0, n // 8),
                                  np.linspace(0.995, 1.0, 50), [c.final_phase_fraction]]))
    need = np.where(f <= c.final_phase_fraction + 1e-9, c.safe_distance_km, c.final_safe_distance_km)
    wgt = np.gradient(f)  # quadrature weights for the uneven samples
    fixed = [_at_fractions(np.asarray(p, float), f) for p in others]

    def per_sample(path):
        q = _at_fractions(path, f)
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


def try_resolve(space, scenario, ends, paths, conflict) -> bool:
    """Resolve a conflict without a new search: climb/descend or push one of the two UAVs (the
    later first) until it is clear of everyone (eq. 1 is a 3D distance).  True if a path changed."""
    a, b = conflict[0], conflict[1]
    for k in (max(a, b), min(a, b)):
        sf = shortfall_fn(scenario, [paths[j] for j in range(len(paths)) if j != k])
        path = paths[k]
        if sf.region(path)[0] > sf.region(path)[1]:
            # the breach falls between samples: widen the samples' view with the check's time
            continue
        q = resolve_locally(space, scenario, ends[k], path, sf)
        if q is None:
            continue
        trial = list(paths)
        trial[k] = q
        speeds, _, _ = equal_arrival_speeds(scenario, trial)
        c = separation_conflict(scenario, trial, speeds)
        if c is None or k not in c[:2]:  # k now clear of everyone; other pairs are next
            paths[k] = q
            return True
    return False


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


def _pairs(scenario: Scenario, paths, speeds):
    """(a, b, min distance, worst margin, t, dist, need) per pair, exact in continuous time."""
    horizon = max(path_length_km(p) * 1000.0 / v for p, v in zip(paths, speeds))
    c = scenario.constraints
    return [(a, b) + pair_separation(paths[a], speeds[a], paths[b], speeds[b], horizon, c.safe_distance_km,
                                     c.final_safe_distance_km, c.final_phase_fraction)
            for a in range(len(paths)) for b in range(a + 1, len(paths))]


def separation_conflict(scenario: Scenario, paths, speeds):
    """The worst breach of d_ss(t) (eqs. 1-2) as (a, b, t_s, dist_km, need_km), or None."""
    if len(paths) < 2:
        return None
    a, b, _, m, t, d, need = min(_pairs(scenario, paths, speeds), key=lambda r: r[3])
    return (a, b, t, d, need) if m < -SEPARATION_TOL_KM else None


def separation_summary(scenario: Scenario, paths, speeds):
    """(min distance km over all pairs and times, min of distance - d_ss(t) km, worst conflict)."""
    if len(paths) < 2:
        return np.inf, np.inf, None
    rows = _pairs(scenario, paths, speeds)
    a, b, _, m, t, d, need = min(rows, key=lambda r: r[3])
    return min(r[2] for r in rows), m, ((a, b, t, d, need) if m < -SEPARATION_TOL_KM else None)
