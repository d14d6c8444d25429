"""The ants' walk on the lattice (eq. 6 with the progress rule), all ants of all colonies in
lock-step with numpy, and what one walk gives: routes, their costs, each colony's best ant."""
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


@dataclass(frozen=True, eq=False)
class Pick:
    """One ant of a batch: its ``walks``, its ``index`` there, its route cost J and length L (km)."""

    walks: Walks
    index: int
    cost: float
    length: float


@dataclass(frozen=True, eq=False)
class Batch:
    """One walk of some colonies' ants: ``walks``, ``ant_colony[a]`` (the position of ant a's colony
    in the ids that walked), route costs J (``cost``, km) and lengths L (``length``, km)."""

    walks: Walks
    ant_colony: np.ndarray
    cost: np.ndarray
    length: np.ndarray

    def ants_of(self, j: int) -> np.ndarray:
        """The ants of the j-th colony that walked."""
        return np.nonzero(self.ant_colony == j)[0]

    def best(self, j: int) -> Pick:
        """The iteration-best ant of the j-th colony (least J)."""
        mine = self.ants_of(j)
        b = mine[np.argmin(self.cost[mine])]
        return Pick(self.walks, b, self.cost[b], self.length[b])


def walk(nbr, tau, eta, dgoal, colony_of_ant, start, goal, alpha, beta, rng, max_steps=None) -> Walks:
    """Every ant walks from its colony's start node to its goal node, all ants in lock-step.

    Moves follow eq. (6), p_ab = tau_ab^alpha eta_ab^beta / sum over the allowed e of
    tau_ae^alpha eta_ae^beta, over the unvisited free neighbours (drawn unnormalised: the draw is
    scaled by the row total); among them only those that bring the ant closer to its goal (smaller
    ``dgoal``: the straight distance, or the cost-to-go) are allowed when there is one
    (**[choice]** a progress rule, so the weak 1/d heuristic of eq. (8) still gives directed walks;
    with the cost-to-go there is always one, so no ant meets a dead end).  Nodes are never
    revisited; an ant in a dead end steps back along its own route (the dead end stays visited)
    and fails only when it backs out of its start.  ``tau`` (C, N, K); ``eta`` per node (C, N)
    (eq. 8) or per edge (C, N, K); ``dgoal`` (C, N).
    """
    N, K = nbr.shape
    col = np.asarray(colony_of_ant)
    if max_steps is None:
        max_steps = 2 * N + 2
    per_edge = eta.ndim == 3
    if not per_edge:  # no edge is -1: the last column of the padded arrays, a sentinel always "visited"
        eta = np.concatenate([eta, np.zeros((eta.shape[0], 1))], axis=1)
    dg = np.concatenate([dgoal, np.full((dgoal.shape[0], 1), np.inf)], axis=1)
    ants = _Ants(N, np.asarray(start)[col].copy(), np.asarray(goal)[col], min(max_steps, N, 256) + 1)
    for _ in range(max_steps):
        act = np.flatnonzero(ants.live)
        if len(act) == 0:
            break
        c = ants.cur[act]
        ca = col[act]
        cand = nbr[c]  # (a, K)
        allowed = ~ants.visited[act[:, None], cand]
        prog = allowed & (dg[ca[:, None], cand] < dg[ca, c][:, None])
        use = np.where(prog.any(axis=1)[:, None], prog, allowed)
        # eq. (6) unnormalised: the draw below scales by the row total instead
        w = _pow(tau[ca, c], alpha) * _pow(eta[ca, c] if per_edge else eta[ca[:, None], cand], beta)
        w[~use] = 0.0
        cs = np.cumsum(w, axis=1)
        tot = cs[:, -1]
        u = (1.0 - rng.random(len(act))) * tot  # in (0, tot]
        ants.move(act, cand, np.argmax(cs >= u[:, None], axis=1), tot <= 0)
    return ants.walks()


class _Ants:
    """The walking ants' state: visited nodes (a sentinel column N always visited), current node,
    target, routes so far (``nodes``, ``dirs``, grown on demand: routes are far shorter than N
    steps), depth, and done / failed / live flags."""

    def __init__(self, N: int, cur, tgt, cap: int):
        A = len(cur)
        self.visited = np.zeros((A, N + 1), dtype=bool)
        self.visited[:, N] = True
        self.cur, self.tgt = cur, tgt
        self.visited[np.arange(A), cur] = True
        self.nodes = np.full((A, cap), -1, dtype=int)
        self.dirs = np.full((A, cap), -1, dtype=int)
        self.nodes[:, 0] = cur
        self.depth = np.zeros(A, dtype=int)
        self.done = cur == tgt
        self.failed = np.zeros(A, dtype=bool)
        self.live = ~(self.done | self.failed)

    def move(self, act, cand, k, dead) -> None:
        """Ants ``act`` take move ``k`` (their candidates ``cand``); those in a dead end step back."""
        if dead.any():
            mv, km, nxt = act[~dead], k[~dead], cand[~dead, k[~dead]]
        else:
            mv, km, nxt = act, k, cand[np.arange(len(act)), k]
        if len(mv):
            if self.depth[mv].max() + 2 >= self.nodes.shape[1]:
                self.nodes = np.concatenate([self.nodes, np.full_like(self.nodes, -1)], axis=1)
                self.dirs = np.concatenate([self.dirs, np.full_like(self.dirs, -1)], axis=1)
            d = self.depth[mv] + 1
            self.depth[mv] = d
            self.nodes[mv, d] = nxt
            self.dirs[mv, d - 1] = km
            self.visited[mv, nxt] = True
            self.cur[mv] = nxt
            arrived = mv[nxt == self.tgt[mv]]
            self.done[arrived] = True
            self.live[arrived] = False
        if dead.any():
            self._step_back(act[dead])

    def _step_back(self, bk) -> None:
        """Ants ``bk`` in a dead end step back along their own route; one that backs out of its
        start has failed."""
        self.depth[bk] -= 1
        gone = self.depth[bk] < 0
        self.failed[bk[gone]] = True
        self.live[bk[gone]] = False
        back = bk[~gone]
        self.cur[back] = self.nodes[back, self.depth[back]]

    def walks(self) -> Walks:
        used = int(np.nonzero((self.nodes >= 0).any(axis=0))[0][-1]) + 1  # columns ever written
        return Walks(self.nodes[:, :used].copy(), self.dirs[:, :used].copy(), self.depth.copy(),
                     self.done & ~self.failed)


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
