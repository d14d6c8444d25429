"""Pheromone on the lattice's directed edges, ``tau[c, a, k]`` for colony c from node a along
lattice offset k: its initial value, deposits, the classical update (9)-(11), the max-min update
(12)-(13), and the entries where the colonies can differ, so DE (eqs. 14-15) works on those only.

[choice] With ``tau_init = "max"`` every colony starts with the same matrix; evaporation and the
clamp of eq. (13) treat every entry of every colony alike while all colonies iterate together, and
only deposits (eq. 12, on a best ant's route) and accepted DE trials make entries differ.  So
outside the entries some best ant has deposited on, all colonies hold the same value and a trial
matrix equals its target there (:func:`planner.search.de.de_trial_values`).  The trial is walked by
writing its values into the colony's matrix and restoring them afterwards: no copy of a (N, K)
matrix per colony and iteration.  When that equality cannot be assumed (random initial
pheromone, or a re-plan iterating only some colonies, which evaporate alone), every entry is active.
"""
from __future__ import annotations

from contextlib import contextmanager

import numpy as np

from .ants import Walks


def initial_pheromone(shape, algo, rng) -> np.ndarray:
    """Every entry at tau_max, or **[choice]** (``tau_init = "random"``) uniform in [tau_min,
    tau_max] drawn from ``rng``: colonies that differ from the start, so DE has something to combine."""
    if algo.tau_init == "random":
        return rng.uniform(algo.tau_min, algo.tau_max, size=shape)
    return np.full(shape, algo.tau_max, dtype=float)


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


class ActiveEntries:
    """Flat indices (node * K + direction) into one colony's (N, K) pheromone matrix that some
    best ant has deposited on, or None (every entry) once colonies may differ anywhere."""

    def __init__(self, shape, uniform: bool, nbr=None):
        self.K = int(shape[2])
        self.mask = np.zeros(int(shape[1]) * self.K, dtype=bool)
        self.dense = not uniform
        self._idx = None
        # an entry of no lattice edge: never deposited on, so it holds every colony's common value
        ghost = np.flatnonzero(np.asarray(nbr).ravel() < 0)[:1] if nbr is not None else []
        self.ghost = int(ghost[0]) if len(ghost) else None

    def index(self, all_colonies: bool):
        """The active entries for an iteration (``all_colonies``: every colony iterates)."""
        if not all_colonies:
            self.dense = True  # only some colonies evaporate from here on
        if self.dense:
            return None
        if self._idx is None:
            self._idx = np.flatnonzero(self.mask)
        return self._idx

    def deposited(self, nodes: np.ndarray, dirs: np.ndarray) -> None:
        """Record the edges (nodes[i] along direction dirs[i]) a deposit touched."""
        self.mask[np.asarray(nodes) * self.K + np.asarray(dirs)] = True
        self._idx = None


def put(tau: np.ndarray, i: int, active, values: np.ndarray) -> None:
    """Write ``values`` at the entries ``active`` (None: all) of colony i's matrix, in place."""
    flat = tau.reshape(len(tau), -1)
    flat[i, slice(None) if active is None else active] = values


def changed_fraction(tau: np.ndarray, i: int, active, values: np.ndarray) -> float:
    """Share of colony i's entries that ``values`` (at ``active``) would change (the DE figure)."""
    flat = tau.reshape(len(tau), -1)
    old = flat[i, slice(None) if active is None else active]
    return float(np.count_nonzero(np.abs(values - old) > 1e-12)) / flat.shape[1]


@contextmanager
def trial_matrices(tau: np.ndarray, ids, active, values):
    """Colonies ``ids`` hold their trial values (``values[j]`` at ``active``) inside the block,
    their own pheromone again after it."""
    flat = tau.reshape(len(tau), -1)
    sel = slice(None) if active is None else active
    saved = [flat[i, sel].copy() for i in ids]
    try:
        for i, v in zip(ids, values):
            flat[i, sel] = v
        yield tau
    finally:
        for i, v in zip(ids, saved):
            flat[i, sel] = v


def maxmin_update_tracked(tau, i, entries: ActiveEntries, walks, best, best_cost, rho, q, tau_min, tau_max, sparse=True):
    """Eqs. (12)-(13) for colony i (:func:`maxmin_update`), recording the edges the
    best ant deposits on.  Once the common value outside the active entries has evaporated down to
    tau_min it stays there (tau_min (1 - rho) is clamped back up), so with ``sparse`` only the
    active entries are updated then: the same arithmetic on the entries that can change."""
    if np.isfinite(best_cost):
        s = walks.steps[best]
        entries.deposited(walks.nodes[best, :s], walks.dirs[best, :s])
    row = tau[i]
    if not sparse or entries.dense or entries.ghost is None or row.flat[entries.ghost] != tau_min:
        maxmin_update(row, walks, best, best_cost, rho, q, tau_min, tau_max)
        return
    idx = entries.index(True)
    flat = row.reshape(-1)
    v = flat[idx] * (1.0 - rho)
    if np.isfinite(best_cost):
        s = walks.steps[best]
        if s > 0:
            at = np.searchsorted(idx, walks.nodes[best, :s] * entries.K + walks.dirs[best, :s])
            np.add.at(v, at, q / best_cost)
    flat[idx] = np.clip(v, tau_min, tau_max, out=v)
