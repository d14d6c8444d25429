"""The running colonies of one search: pheromone, heuristics, best routes, and the iteration
(steps 4-11 of the paper) that a :class:`~planner.search.strategies.Strategy` specialises.

Colony c belongs to vehicle ``colonies[c].vehicle``; all colonies' ants walk in one batch.  The
route cost J_l (km) is the route's length, plus, in a re-plan against other vehicles' paths,
``weight`` times the separation shortfall integrated along it (eqs. 1-2 as a penalty).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..problem.geometry import arc_lengths_km
from ..problem.lattice import Lattice
from .ants import Batch, Pick, Walks, route_lengths, walk
from .heuristic import colony_heuristics
from .pheromone import ActiveEntries, initial_pheromone

N_FRACTIONS = 48  # samples along a route for the cooperation penalty


@dataclass
class Colony:
    """One colony: its vehicle (index into the scenario's vehicles), start and goal nodes, number of
    ants, and the best route found so far (lattice nodes), its length and cost (km)."""

    vehicle: int
    start: int
    goal: int
    ants: int
    best_route: np.ndarray | None = None
    best_len: float = math.inf
    best_cost: float = math.inf


class Colonies:
    """The colonies of one search and their state.

    ``sc`` the scenario, ``algo`` its [algorithm], ``lat`` the lattice, ``colonies`` the
    :class:`Colony` list, ``strategy`` the search strategy; ``tau`` (C, N, K) pheromone,
    ``active`` the entries where colonies can differ (planner.search.pheromone); ``eta`` / ``dgoal``
    each colony's heuristic and distance to its goal; ``const_km[c]`` the part of colony c's route
    length outside the lattice; ``walk_rng`` / ``de_rng`` the generators; ``history[sysid]`` the best
    cost after each iteration that vehicle took part in; ``nit`` iterations run; ``evaluations``
    ant routes built and costed (trial walks and extra walks included).
    """

    def __init__(self, scenario, lat: Lattice, colonies, const_km, walk_rng, de_rng, strategy):
        self.sc = scenario
        self.algo = scenario.algorithm
        self.lat = lat
        self.colonies = colonies
        self.strategy = strategy
        self.tau = initial_pheromone((len(colonies), lat.n, lat.nbr.shape[1]), self.algo, de_rng)
        self.eta, self.dgoal = colony_heuristics(lat, [c.goal for c in colonies], self.algo)
        self.const_km = const_km
        self.walk_rng = walk_rng
        self.de_rng = de_rng
        self.history = {v.sysid: [] for v in scenario.vehicles}
        self.nit = 0
        self.evaluations = 0
        self.starts = np.array([c.start for c in colonies])
        self.goal_nodes = np.array([c.goal for c in colonies])
        self.active = ActiveEntries(self.tau.shape, uniform=self.algo.tau_init != "random", nbr=lat.nbr)

    # ------------------------------------------------------------ the iteration
    def iterate(self, ids, iterations, obstacles, weight, callback=None) -> int:
        """Steps 4-11 for colonies ``ids``, ``iterations`` times: their ants walk, the strategy
        picks each colony's ant and updates its pheromone, the best routes are kept.
        ``obstacles`` {key: (path km, None)}: other vehicles' paths for the cooperation penalty
        (with ``weight``).  ``callback(iteration, {sysid: best cost})`` returning True stops early.
        Returns the iterations run."""
        ids = list(ids)
        for it in range(iterations):
            w, ac = self.walk(ids)
            J, L = self.costs(w, ac, ids, obstacles, weight)
            first = Batch(w, ac, J, L)
            trial = self.strategy.trial(self, ids, first, obstacles, weight)
            for j, i in enumerate(ids):
                pick = self.strategy.select(self, i, j, first, trial)
                self.strategy.update(self, i, j, first, pick)
                self._keep(self.colonies[i], pick)
            best = self._record(ids)
            self.nit += 1
            if callback is not None and callback(it, best):
                return it + 1
        return iterations

    def walk(self, ids, rng=None) -> tuple[Walks, np.ndarray]:
        """One walk of the ants of colonies ``ids`` on their pheromone (``rng``: the walk's
        generator by default); (walks, the position in ``ids`` of each ant's colony)."""
        ant_col = np.concatenate([np.full(self.colonies[i].ants, j) for j, i in enumerate(ids)])
        every = ids == list(range(len(self.colonies)))  # no copy of the arrays when all walk
        sel = (lambda x: x) if every else (lambda x: x[ids])
        w = walk(self.lat.nbr, sel(self.tau), sel(self.eta), sel(self.dgoal), ant_col, self.starts[ids],
                 self.goal_nodes[ids], self.algo.alpha, self.algo.beta, self.walk_rng if rng is None else rng)
        self.evaluations += len(ant_col)
        return w, ant_col

    def costs(self, w, ant_col, ids, obstacles, weight):
        """Route cost J_l (km): length start to goal, plus ``weight`` times the integral over the
        route of the separation shortfall to the other vehicles (km x km), sampled in fraction of
        flight time (arrivals are equalised, so the fraction of length is the fraction of time)."""
        L = route_lengths(w, self.lat.edge_km) + self.const_km[ids][ant_col]
        veh = np.array([self.colonies[ids[j]].vehicle for j in ant_col])
        if not obstacles or weight <= 0:
            return L, L
        f = (np.arange(N_FRACTIONS) + 0.5) / N_FRACTIONS
        P = sample_routes(self.lat.pos, w, f)  # (A, F, 3)
        c = self.sc.constraints
        need = np.where(f <= c.final_phase_fraction, c.safe_distance_km, c.final_safe_distance_km)
        pen = np.zeros(len(L))
        for k, (path, _speed) in obstacles.items():
            s = arc_lengths_km(path)
            q = np.stack([np.interp(f * s[-1], s, path[:, d]) for d in range(3)], axis=-1)  # (F, 3)
            dist = np.linalg.norm(P - q[None], axis=2)
            short = np.maximum(0.0, need[None] - dist)
            mask = veh != k
            pen += np.where(mask, (short * (np.where(np.isfinite(L), L, 0.0)[:, None] / N_FRACTIONS)).sum(axis=1), 0.0)
        return L + weight * pen, L

    def _keep(self, c: Colony, pick: Pick) -> None:
        if np.isfinite(pick.cost) and pick.cost < c.best_cost:
            c.best_cost, c.best_len = float(pick.cost), float(pick.length)
            c.best_route = pick.walks.route(pick.index).copy()

    def _record(self, ids) -> dict:
        """Append each vehicle of ``ids``' best cost to its history; {sysid: best cost}."""
        best = {}
        for k, v in enumerate(self.sc.vehicles):
            if any(self.colonies[i].vehicle == k for i in ids):
                best[v.sysid] = self.vehicle_cost(k)
                self.history[v.sysid].append(best[v.sysid])
        return best

    # ------------------------------------------------------------ the best routes
    def ids_of(self, k: int) -> list[int]:
        """The colonies of vehicle k."""
        return [i for i, c in enumerate(self.colonies) if c.vehicle == k]

    def vehicle_best(self, k):
        """Vehicle k's colony with the least best cost, or None when none has a route."""
        cs = [c for c in self.colonies if c.vehicle == k and c.best_route is not None]
        return min(cs, key=lambda c: c.best_cost) if cs else None

    def vehicle_cost(self, k) -> float:
        b = self.vehicle_best(k)
        return b.best_cost if b else math.inf

    def forget(self, ids) -> list:
        """Colonies ``ids`` forget their best routes (a re-plan judges routes anew); returns what
        they had, for :meth:`restore`."""
        kept = [(c.best_cost, c.best_route, c.best_len) for c in (self.colonies[i] for i in ids)]
        for i in ids:
            self.colonies[i].best_cost, self.colonies[i].best_route, self.colonies[i].best_len = math.inf, None, math.inf
        return kept

    def restore(self, ids, kept) -> None:
        for i, kp in zip(ids, kept):
            self.colonies[i].best_cost, self.colonies[i].best_route, self.colonies[i].best_len = kp

    def figures(self) -> dict:
        """The search's figures for the PlanResult: the strategy's (DE) and the ant evaluations."""
        return dict(self.strategy.figures(), ant_evaluations=self.evaluations)


def sample_routes(pos, w: Walks, f: np.ndarray) -> np.ndarray:
    """Positions (A, F, 3) at fractions ``f`` of each ant's lattice route length."""
    nodes = np.where(w.nodes >= 0, w.nodes, 0)
    P = pos[nodes]  # (A, S, 3)
    idx = np.arange(nodes.shape[1])[None, :]
    valid = idx <= w.steps[:, None]
    P = np.where(valid[..., None], P, P[np.arange(len(P)), w.steps][:, None, :])
    seg = np.linalg.norm(np.diff(P, axis=1), axis=2)
    cum = np.concatenate([np.zeros((len(P), 1)), np.cumsum(seg, axis=1)], axis=1)
    total = cum[:, -1:]
    s = f[None, :] * total  # (A, F)
    # one searchsorted over all rows: offset each row so the rows stay sorted end to end
    off = (np.arange(len(P)) * (float(total.max()) + 1.0))[:, None]
    flat = (cum + off).ravel()
    pos_idx = np.searchsorted(flat, (s + off).ravel(), side="right").reshape(s.shape)
    j = np.clip(pos_idx - np.arange(len(P))[:, None] * cum.shape[1] - 1, 0, cum.shape[1] - 2)
    r = np.arange(len(P))[:, None]
    c0 = cum[r, j]
    c1 = cum[r, j + 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(c1 > c0, (s - c0) / (c1 - c0), 0.0)
    return P[r, j] + (P[r, j + 1] - P[r, j]) * t[..., None]
