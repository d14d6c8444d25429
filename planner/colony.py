"""Ant colonies on the lattice: the walk (6), (8); pheromone updates (9)-(13); DE (14)-(16).

Pheromone lives on directed lattice edges: ``tau[c, a, k]`` for colony c, from node a along
lattice offset k.  Every operator takes the random generator explicitly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Walks:
    """Routes of a batch of ants.  ``nodes[i, :steps[i]+1]`` and ``dirs[i, :steps[i]]``; ``ok``."""

    nodes: np.ndarray
    dirs: np.ndarray
    steps: np.ndarray
    ok: np.ndarray

    def route(self, i: int) -> np.ndarray:
        return self.nodes[i, : self.steps[i] + 1]


def heuristic(pos: np.ndarray, goal: np.ndarray, floor_km: float = 1e-3) -> np.ndarray:
    """Eq. (8): eta_b = 1 / d(b, goal) (km^-1), floored so the goal node itself is finite."""
    d = np.linalg.norm(pos - goal, axis=1)
    return 1.0 / np.maximum(d, floor_km)


def cost_to_go(nbr: np.ndarray, edge_km: np.ndarray, goal) -> np.ndarray:
    """Shortest lattice distance (km) from every node to ``goal`` (inf where none), by Dijkstra
    (scipy.sparse.csgraph) on the reversed edges: the **[choice]** cost-to-go heuristic.  ``goal``
    an int: (N,); a sequence of goals: (G, N), one graph built for all."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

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


def walk(nbr, tau, eta, dgoal, colony_of_ant, start, goal, alpha, beta, rng, max_steps=None) -> Walks:
    """Every ant walks from its colony's start node to its goal node, all ants in lock-step.

    Moves follow eq. (6), p_ab = tau_ab^alpha eta_ab^beta / sum over the allowed e of
    tau_ae^alpha eta_ae^beta, over the unvisited free neighbours (drawn unnormalised: the draw is
    scaled by the row total); among
    them only those that bring the ant closer to its goal (smaller ``dgoal``: the straight
    distance, or the cost-to-go) are allowed when there is one (**[choice]** a progress rule, so
    the weak 1/d heuristic of eq. (8) still gives directed walks; with the cost-to-go there is
    always one, so no ant meets a dead end).  Nodes are never revisited; an ant in a dead end steps
    back along its own route (the dead end stays visited) and fails only when it backs out of its
    start.  ``tau`` (C, N, K); ``eta`` per node (C, N) (eq. 8) or per edge (C, N, K); ``dgoal`` (C, N).
    """
    N, K = nbr.shape
    A = len(colony_of_ant)
    col = np.asarray(colony_of_ant)
    if max_steps is None:
        max_steps = 2 * N + 2
    nb = nbr  # no edge is -1: the last column of the padded arrays below, a sentinel always "visited"
    per_edge = eta.ndim == 3
    if not per_edge:
        eta = np.concatenate([eta, np.zeros((eta.shape[0], 1))], axis=1)
    dg = np.concatenate([dgoal, np.full((dgoal.shape[0], 1), np.inf)], axis=1)
    visited = np.zeros((A, N + 1), dtype=bool)
    visited[:, N] = True
    cur = np.asarray(start)[col].copy()
    tgt = np.asarray(goal)[col]
    ar = np.arange(A)
    visited[ar, cur] = True
    cap = min(max_steps, N, 256) + 1  # grown on demand: routes are far shorter than N steps
    nodes = np.full((A, cap), -1, dtype=int)
    dirs = np.full((A, cap), -1, dtype=int)
    nodes[:, 0] = cur
    depth = np.zeros(A, dtype=int)
    done = cur == tgt
    failed = np.zeros(A, dtype=bool)
    live = ~(done | failed)
    for _ in range(max_steps):
        act = np.flatnonzero(live)
        if len(act) == 0:
            break
        c = cur[act]
        ca = col[act]
        cand = nb[c]  # (a, K)
        allowed = ~visited[act[:, None], cand]
        prog = allowed & (dg[ca[:, None], cand] < dg[ca, c][:, None])
        use = np.where(prog.any(axis=1)[:, None], prog, allowed)
        # eq. (6) unnormalised: the draw below scales by the row total instead
        w = _pow(tau[ca, c], alpha) * _pow(eta[ca, c] if per_edge else eta[ca[:, None], cand], beta)
        w[~use] = 0.0
        cs = np.cumsum(w, axis=1)
        tot = cs[:, -1]
        u = (1.0 - rng.random(len(act))) * tot  # in (0, tot]
        k = np.argmax(cs >= u[:, None], axis=1)
        dead = tot <= 0
        if dead.any():
            mv, km, nxt = act[~dead], k[~dead], cand[~dead, k[~dead]]
        else:
            mv, km, nxt = act, k, cand[np.arange(len(act)), k]
        if len(mv):
            if depth[mv].max() + 2 >= nodes.shape[1]:
                nodes = np.concatenate([nodes, np.full_like(nodes, -1)], axis=1)
                dirs = np.concatenate([dirs, np.full_like(dirs, -1)], axis=1)
            d = depth[mv] + 1
            depth[mv] = d
            nodes[mv, d] = nxt
            dirs[mv, d - 1] = km
            visited[mv, nxt] = True
            cur[mv] = nxt
            arrived = mv[nxt == tgt[mv]]
            done[arrived] = True
            live[arrived] = False
        if dead.any():
            _step_back(act[dead], depth, failed, live, cur, nodes)
    used = int(np.nonzero((nodes >= 0).any(axis=0))[0][-1]) + 1  # columns ever written
    return Walks(nodes[:, :used].copy(), dirs[:, :used].copy(), depth.copy(), done & ~failed)


def _step_back(bk, depth, failed, live, cur, nodes):
    """Ants ``bk`` in a dead end step back along their own route (in place); one that backs out of
    its start has failed."""
    depth[bk] -= 1
    gone = depth[bk] < 0
    failed[bk[gone]] = True
    live[bk[gone]] = False
    back = bk[~gone]
    cur[back] = nodes[back, depth[back]]


def _pow(x, e):
    """x ** e, by products for the small integer exponents of the paper's alpha, beta."""
    if e == 1:
        return x
    if e == 2:
        return x * x
    if e == 3:
        return x * x * x
    return np.power(x, e)


def route_lengths(walks: Walks, edge_km: np.ndarray) -> np.ndarray:
    """Lattice length (km) of each ant's route; inf for an ant that did not arrive."""
    d = np.where(walks.dirs >= 0, edge_km[np.maximum(walks.dirs, 0)], 0.0)
    L = d.sum(axis=1)
    return np.where(walks.ok, L, np.inf)


def deposit(tau_c: np.ndarray, walks: Walks, which: np.ndarray, amount: np.ndarray) -> None:
    """Add ``amount[j]`` on every edge of route ``which[j]`` (in place, eq. 10-11's sum)."""
    for j, i in enumerate(which):
        s = walks.steps[i]
        if s <= 0 or not np.isfinite(amount[j]):
            continue
        np.add.at(tau_c, (walks.nodes[i, :s], walks.dirs[i, :s]), amount[j])


def classical_update(tau_c, walks, ants, costs, rho, q):
    """Eqs. (9)-(11): tau <- (1 - rho) tau + sum_l Q / J_l over the edges ant l used."""
    tau_c *= 1.0 - rho
    good = [i for i in ants if np.isfinite(costs[i])]
    deposit(tau_c, walks, np.array(good, int), q / np.asarray(costs)[good])


def maxmin_update(tau_c, walks, best, best_cost, rho, q, tau_min, tau_max):
    """Eqs. (12)-(13): evaporate, let only the best ant deposit Q / J_best, clamp to [tau_min, tau_max]."""
    tau_c *= 1.0 - rho
    if best is not None and np.isfinite(best_cost):
        deposit(tau_c, walks, np.array([best]), np.array([q / best_cost]))
    np.clip(tau_c, tau_min, tau_max, out=tau_c)


def de_trial_values(taus: np.ndarray, i: int, active, F: float, CR: float, tau_min: float, tau_max: float, rng,
                    mutate: bool = True) -> np.ndarray:
    """Eqs. (14)-(15) for colony ``i``'s trial matrix, on the entries ``active`` (flat indices into
    one colony's matrix; None: all) only.  [choice] Where every colony's pheromone is equal (edges
    no best ant of any colony has used), the mutant equals the target, t + F (t - t) = t, so the
    trial does too whatever the crossover draws: only the other entries are drawn and computed.
    Returns the trial's values at ``active`` (clamped to [tau_min, tau_max]); ``mutate`` False
    (fewer than three colonies) takes the target as the mutant.  The draws, in this order: r1, r2,
    r3 (``rng.choice``, distinct; none without ``mutate``), one uniform per active entry (crossed
    where <= CR), the forced entry (``rng.integers`` over the whole matrix)."""
    flat = taus.reshape(len(taus), -1)
    sel = slice(None) if active is None else active
    tgt = flat[i, sel]
    if mutate:
        r1, r2, r3 = (int(v) for v in rng.choice(len(taus), size=3, replace=False))
        mut = flat[r2, sel] - flat[r3, sel]
        mut *= F
        mut += flat[r1, sel]
    else:
        mut = tgt
    mask = rng.random(len(tgt)) <= CR
    forced = int(rng.integers(flat.shape[1]))  # the one entry always from the mutant (eq. 15)
    if active is None:
        mask[forced] = True
    else:
        mask |= active == forced
    out = np.where(mask, mut, tgt)
    return np.clip(out, tau_min, tau_max, out=out)


def de_select(L_best1: float, L_best2: float) -> bool:
    """Eq. (16): greedy selection; True means keep the trial matrix (its best route is shorter)."""
    return bool(L_best2 < L_best1)
