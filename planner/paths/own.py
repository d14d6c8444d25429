"""Each vehicle's own flyable path: the shortest that keeps every flight limit among its colonies'
best routes and, where they fly well over the straight line, the corridor pool's (planner.paths.corridors)."""
from __future__ import annotations

import numpy as np

from ..problem.geometry import path_length_km
from ..problem.vehicle import vehicle_space
from .corridors import pool_routes, sight_length_km, worth_looking
from .flyable import smooth_route


def own_path(problem, colonies, k: int, rng, within: float = 0.05, smooth: int = 2):
    """[choice] Vehicle k's shortest flyable path alone: (path, reason or "", reserve), ``reserve``
    the path (and reason) from the colonies' own routes when the pool's corridor won, else None.
    Candidates: every colony's best route of k within ``within`` of the best cost (the colonies of
    one vehicle may end on routes of equal cost, or nearly, whose smoothed lengths differ by
    percent: another corridor, another side of a peak) and, when their string-pulled length is over
    the straight-line bound by more than :data:`planner.paths.corridors.GATE`, the pool's best other
    corridor (:func:`planner.paths.corridors.pool_routes`, walked with ``rng``).  They are ranked by
    string-pulled length (:func:`planner.paths.corridors.sight_length_km`); the first ``smooth`` are
    smoothed (more while none keeps every flight limit) and the shortest path that keeps every
    flight limit wins (ties: the better rank)."""
    space, e, sc, pos = problem.space, problem.ends[k], problem.scenario, colonies.lat.pos
    cs = sorted((c for c in colonies.colonies if c.vehicle == k and c.best_route is not None),
                key=lambda c: c.best_cost)
    vs = vehicle_space(space, e)
    cands = []  # (sight length km, rank, lattice route)
    for c in cs:
        if c.best_cost > (1.0 + within) * cs[0].best_cost or any(np.array_equal(c.best_route, r) for _, _, r in cands):
            continue
        cands.append((sight_length_km(vs, np.concatenate([[e.top], pos[c.best_route], [e.approach]])), len(cands),
                      c.best_route))
    if worth_looking(e, min(L for L, _, _ in cands)):  # another corridor may be shorter once smoothed
        cands += [(L, len(cands) + n, r) for n, (L, r) in
                  enumerate(pool_routes(colonies, k, vs, e, rng, exclude=[r for _, _, r in cands]))]
    best, own, n_own = None, None, sum(1 for c in cs if any(r is c.best_route for _, _, r in cands))
    for n, (_, rank, r) in enumerate(sorted(cands, key=lambda t: t[:2])):
        if n >= smooth and best is not None and not best[0][0]:
            break
        p, why = smooth_route(space, sc, e, pos[r])
        key = (bool(why), path_length_km(p), rank >= n_own)
        if best is None or key < best[0]:
            best = (key, p, why)
        if rank < n_own and (own is None or key < own[0]):
            own = (key, p, why)
    reserve = (own[1], own[2]) if best[0][2] and own is not None else None  # the pool's corridor won
    return best[1], best[2], reserve
