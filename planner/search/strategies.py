"""The search strategies behind one interface: ACO, MMACO and MMACO-DE differ only in how an
iteration picks each colony's ant and updates its pheromone (steps 6-10 of the paper).

A :class:`Strategy` sees the running colonies (:class:`planner.search.colonies.Colonies`) after
their ants walked (a :class:`~planner.search.ants.Batch`) and, per colony:

- ``trial``: anything more to walk before the choice (MMACO-DE: DE's trial matrices, eqs. 14-15,
  and a walk on them), once per iteration; None for the others;
- ``select``: the ant whose route this iteration keeps (the iteration-best ant; MMACO-DE: the
  better of the best ants on the pheromone and on the trial, eq. 16, keeping the trial's matrix
  when it wins);
- ``update``: the pheromone rule (ACO: eqs. 9-11, every ant deposits; MMACO and MMACO-DE: eqs.
  12-13, the selected ant deposits, tau clamped).

``STRATEGIES`` maps the scenario's ``[algorithm] name`` to its class; :func:`make_strategy` makes
one for a search.  ``min_colonies``: how many pheromone matrices the strategy needs (DE draws three
distinct colonies).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ants import Batch, Pick
from .de import de_select, de_trial_values
from .pheromone import changed_fraction, classical_update, maxmin_update_tracked, put, trial_matrices


class Strategy:
    """The search strategy interface (see the module); ``algo`` the scenario's [algorithm]."""

    name = ""
    min_colonies = 1

    def __init__(self, algo):
        self.algo = algo

    def trial(self, colonies, ids, first: Batch, obstacles, weight):
        """What more this iteration walks before the choice (None: nothing)."""
        return None

    def select(self, colonies, i: int, j: int, first: Batch, trial) -> Pick:
        """The ant colony i (the j-th of those that walked) keeps: its iteration-best."""
        return first.best(j)

    def update(self, colonies, i: int, j: int, first: Batch, pick: Pick) -> None:
        """Colony i's pheromone update after this iteration."""
        raise NotImplementedError

    def figures(self) -> dict:
        """What the strategy measured (DE's share of changed entries and of kept trials)."""
        return dict(de_changed_fraction=math.nan, de_acceptance=math.nan)


class ACO(Strategy):
    """Classical ACO: evaporation and every ant's Q / J deposit (eqs. 9-11)."""

    name = "aco"

    def update(self, colonies, i, j, first, pick):
        classical_update(colonies.tau[i], first.walks, first.ants_of(j), first.cost, self.algo.rho, self.algo.q)


class MMACO(Strategy):
    """Max-min ACO: only the selected (iteration-best) ant deposits, tau clamped to
    [tau_min, tau_max] (eqs. 12-13)."""

    name = "mmaco"
    sparse = False  # the update on every entry (planner.search.pheromone.maxmin_update_tracked)

    def update(self, colonies, i, j, first, pick):
        a = self.algo
        maxmin_update_tracked(colonies.tau, i, colonies.active, pick.walks, pick.index, pick.cost, a.rho, a.q,
                              a.tau_min, a.tau_max, sparse=self.sparse)


@dataclass(frozen=True, eq=False)
class _Trials:
    """DE's trial of one iteration: the active entries, each colony's trial values there, the walk on them."""

    active: np.ndarray | None
    values: list
    batch: Batch


class MMACODE(MMACO):
    """MMACO plus DE on the colonies' pheromone matrices: mutation (14) and crossover (15) give each
    colony a trial matrix, its ants walk it, and greedy selection (16) keeps the matrix whose best
    route is shorter; its best ant then updates it (eqs. 12-13), on the active entries only."""

    name = "mmaco-de"
    min_colonies = 3
    sparse = True

    def __init__(self, algo):
        super().__init__(algo)
        self.changed = []  # per trial: fraction of pheromone entries the trial changes
        self.trials = 0
        self.accepted = 0

    def trial(self, colonies, ids, first, obstacles, weight):
        a = self.algo
        # eqs. (14)-(15) on the entries where colonies can differ (planner.search.pheromone)
        act = colonies.active.index(ids == list(range(len(colonies.colonies))))
        values = [de_trial_values(colonies.tau, i, act, a.de_f, a.de_cr, a.tau_min, a.tau_max, colonies.de_rng,
                                  mutate=len(colonies.colonies) >= 3) for i in ids]
        self.changed += [changed_fraction(colonies.tau, i, act, v) for i, v in zip(ids, values)]
        with trial_matrices(colonies.tau, ids, act, values):
            w, ac = colonies.walk(ids)
        J, L = colonies.costs(w, ac, ids, obstacles, weight)
        return _Trials(act, values, Batch(w, ac, J, L))

    def select(self, colonies, i, j, first, trial):
        pick, other = first.best(j), trial.batch.best(j)
        self.trials += 1
        if de_select(pick.cost, other.cost):  # eq. (16)
            self.accepted += 1
            put(colonies.tau, i, trial.active, trial.values[j])
            return other
        return pick

    def figures(self):
        return dict(de_changed_fraction=float(np.mean(self.changed)) if self.changed else math.nan,
                    de_acceptance=self.accepted / self.trials if self.trials else math.nan)


STRATEGIES: dict[str, type[Strategy]] = {s.name: s for s in (ACO, MMACO, MMACODE)}


def make_strategy(algo) -> Strategy:
    """The strategy of ``algo.name`` (one of planner.scenario.ALGORITHMS: a test keeps the two equal)."""
    return STRATEGIES[algo.name](algo)
