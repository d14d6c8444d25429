"""Separation in space, where timing alone cannot keep two vehicles apart: a bow of both paths
(planner.separation.bow), else one path climbed, sunk or pushed clear of everyone, and a path
smoothed against the others' fixed paths (a re-planned vehicle's).  Distances km."""
from __future__ import annotations

from ..paths.edits import altitude_offset, push_apart
from ..paths.flyable import smooth_route
from ..paths.smoothing import limit_turns, relax
from ..problem.geometry import path_length_km, split_long
from ..problem.path_check import check_path
from ..problem.vehicle import assemble, vehicle_space
from ..scenario import Scenario
from .bow import bow_repair
from .pairs import separation_conflict
from .schedule import equal_arrival_speeds, schedule
from .shortfall import shortfall_fn


def cooperative_path(space, scenario: Scenario, e, route, others):
    """A flyable path from lattice ``route`` (km) between ends ``e`` that keeps clear of the fixed
    ``others`` paths: smoothing that never worsens the separation, and free smoothing whose
    conflicts are then resolved locally (altitude offset, vertex pushes); the one that keeps every
    flight limit, then the one without conflict, then the shorter, wins.  (path, reason or "")."""
    coop = shortfall_fn(scenario, others)
    cands = [smooth_route(space, scenario, e, route, coop=coop)]
    free, why = smooth_route(space, scenario, e, route)
    if not why:
        if coop(free) > 0:
            free = resolve_locally(space, scenario, e, free, coop)
        if free is not None:
            cands.append((free, ""))

    def rank(c):
        p, w = c
        return (bool(w) or bool(check_path(space, scenario, e, p)), coop(p) > 0, path_length_km(p))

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


def try_resolve(space, scenario, ends, paths, conflict, tm=None) -> bool:
    """Resolve a conflict without a new search: climb/descend or push one of the two UAVs (the
    later first) until it is clear of everyone (eq. 1 is a 3D distance), judged on the schedule
    ``tm`` (a :class:`Timing`; None: equal-arrival speeds from t = 0).  First the cheapest bow
    of both (:func:`planner.separation.bow.bow_repair`).  True if a path changed."""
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
