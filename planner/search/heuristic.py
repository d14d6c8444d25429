"""The ants' heuristic: eq. (8), eta_b = 1 / d(b, goal), or **[choice]** the cost-to-go on the
lattice (``[algorithm] heuristic``), and the distance to the goal that drives the walk's progress rule."""
from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ..problem.lattice import Lattice


def heuristic(pos: np.ndarray, goal: np.ndarray, floor_km: float = 1e-3) -> np.ndarray:
    """Eq. (8): eta_b = 1 / d(b, goal) (km^-1), floored so the goal node itself is finite."""
    d = np.linalg.norm(pos - goal, axis=1)
    return 1.0 / np.maximum(d, floor_km)


def cost_to_go(nbr: np.ndarray, edge_km: np.ndarray, goal) -> np.ndarray:
    """Shortest lattice distance (km) from every node to ``goal`` (inf where none), by Dijkstra
    (scipy.sparse.csgraph) on the reversed edges: the **[choice]** cost-to-go heuristic.  ``goal``
    an int: (N,); a sequence of goals: (G, N), one graph built for all."""
    N, K = nbr.shape
    a, k = np.nonzero(nbr >= 0)
    g = csr_matrix((edge_km[k], (nbr[a, k], a)), shape=(N, N))  # reversed: b -> a for edge a -> b
    many = np.ndim(goal) > 0
    return dijkstra(g, directed=True, indices=np.asarray(goal, int) if many else int(goal))


def edge_heuristic(nbr: np.ndarray, edge_km: np.ndarray, h: np.ndarray, grid_km: float) -> np.ndarray:
    """**[choice]** beside eq. (8): eta_ab = g / (g + e_ab), where e_ab = |ab| + h(b) - h(a) >= 0 is
    the detour (km) that edge a -> b adds to the shortest route, h the cost-to-go and g the grid
    spacing.  Edges on a shortest route get 1; an edge into a dead end (h = inf) gets 0.  (N, K)."""
    hb = np.where(nbr >= 0, h[np.maximum(nbr, 0)], np.inf)
    with np.errstate(invalid="ignore"):
        excess = np.maximum(edge_km[None, :] + hb - h[:, None], 0.0)
    out = grid_km / (grid_km + excess)
    return np.where(np.isfinite(out), out, 0.0)


def colony_heuristics(lat: Lattice, goals, algo):
    """(eta, dgoal) per colony, ``goals[c]`` its goal node: eq. (8) 1/d(b, goal) and the straight distance (``heuristic =
    "distance"``), or the **[choice]** cost-to-go: eta per edge from the backward shortest lattice
    distance to the goal, which also drives the progress rule (``heuristic = "cost-to-go"``)."""
    if algo.heuristic == "distance":
        eta = np.stack([heuristic(lat.pos, lat.pos[g]) for g in goals])
        dgoal = np.stack([np.linalg.norm(lat.pos - lat.pos[g], axis=1) for g in goals])
        return eta, dgoal
    distinct = sorted(set(goals))
    cache = {}
    for g, h in zip(distinct, cost_to_go(lat.nbr, lat.edge_km, distinct)):  # one graph for every goal
        cache[g] = (edge_heuristic(lat.nbr, lat.edge_km, h, algo.grid_km), h)
    return np.stack([cache[g][0] for g in goals]), np.stack([cache[g][1] for g in goals])
