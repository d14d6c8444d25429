"""Other corridors for a vehicle's own path: ant routes ranked by a cheap smoothed length.

[choice] Beside the paper: ants' routes are compared by lattice length (the route cost J_l), but
the 26-neighbour lattice's length is up to 8 % over the straight line off its axes and diagonals,
so the route of least lattice length may lie in a corridor whose smoothed (flown) length is percent
longer than another's (issue 9: dense_cross_30x20, paper2_10uav).  When the string-pulled length of
a vehicle's best routes is more than ``GATE`` over its straight-line lower bound (else no corridor
can be much shorter), ``WALKS`` more walks of its colonies on their final pheromone give a pool of
routes; each is string-pulled with coarse sight checks (:func:`sight_length_km`, 100 m samples) and
the shortest joins the colonies' best routes; :func:`planner.paths.own.own_path` smooths the
first two by that length and keeps the shortest flown path.  Lengths km.
"""
from __future__ import annotations

import numpy as np

from .taut import legs_free

GATE = 0.01  # a path within 1 % of its straight-line lower bound leaves no corridor worth looking for
COARSE_KM = 0.1  # sight checks of the ranking sample every 100 m (the full smoothing checks every 10 m)
WALKS = 4  # walks of the vehicle's colonies that fill the pool
STRIDE = 2  # the ranking string-pulls every 2nd lattice node (the ends always): half the sight checks
KEEP = 1  # pool routes that go on to the full smoothing (each costs one smoothing, ~0.25 s)


def lower_bound_km(e) -> float:
    """Straight legs start -> top of climb -> approach point -> goal (km): no path is shorter."""
    return float(np.linalg.norm(e.top - e.start) + np.linalg.norm(e.approach - e.top)
                 + np.linalg.norm(e.goal - e.approach))


def worth_looking(e, length_km: float) -> bool:
    """True when ``length_km`` is more than ``GATE`` over the ends' lower bound."""
    return length_km > (1.0 + GATE) * lower_bound_km(e)


def _sight(space, a, b) -> np.ndarray:
    """Legs a[i] -> b[i] free at 100 m samples and within the vehicle's climb / descent slopes."""
    return legs_free(space, a, b, COARSE_KM, 0.0)


def sight_length_km(space, pts: np.ndarray, stride: int = STRIDE) -> float:
    """Length (km) of the greedy string pulling of polyline ``pts``: from each kept point to the
    farthest later point in (coarse, 100 m samples) free sight; the next point always counts as seen.  Every
    ``stride``-th point only (and the last): a lattice route's neighbours 2 nodes apart see each other
    but where it hugs a flank, which the length then rounds up a little."""
    n, i, L = len(pts), 0, 0.0
    if stride > 1 and n > 2:
        pts = pts[np.unique(np.r_[np.arange(0, n, stride), n - 1])]
        n = len(pts)
    while i < n - 1:
        js = np.arange(i + 1, n)
        ok = _sight(space, np.repeat(pts[i][None], len(js), 0), pts[js])
        ok[0] = True
        j = int(js[np.nonzero(ok)[0][-1]])
        L += float(np.linalg.norm(pts[j] - pts[i]))
        i = j
    return L


def pool_routes(colonies, k: int, space, e, rng, exclude=()) -> list:
    """Up to ``KEEP`` (sight length km, lattice route) pairs of vehicle k from ``WALKS`` more walks of its
    colonies (planner.search.colonies.Colonies) on their pheromone (``rng`` drives it), shortest by
    :func:`sight_length_km` first; routes equal to one in ``exclude`` are left out."""
    ids = colonies.ids_of(k)
    seen = [np.asarray(r) for r in exclude]
    scored = []
    for _ in range(WALKS):
        w, _ = colonies.walk(ids, rng)
        for i in np.nonzero(w.ok)[0]:
            r = w.route(i)
            if any(len(r) == len(s) and np.array_equal(r, s) for s in seen):
                continue
            seen.append(r)
            mid = np.concatenate([[e.top], colonies.lat.pos[r], [e.approach]])
            scored.append((sight_length_km(space, mid), len(scored), r))
    scored.sort(key=lambda t: (t[0], t[1]))
    return [(L, r) for L, _, r in scored[:KEEP]]
