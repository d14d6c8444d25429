"""Stage 2, search: steps 1-12 of the paper for every vehicle at once.

The scenario's algorithm names the strategy (:mod:`planner.search.strategies`); each vehicle gets
``colonies_per_vehicle`` colonies (at least the strategy's ``min_colonies`` in all: **[choice]** with
fewer than three UAVs DE's three matrices come from sub-colonies, the paper's "divide the colony
into three sub-colonies"), its ants shared among them, pheromone at tau_max (or random) and the
heuristic to its goal; then ``iterations`` iterations of all colonies together.
"""
from __future__ import annotations

import math

import numpy as np

from ..problem.setup import PlanFailed, SetUp
from .colonies import Colonies, Colony
from .strategies import make_strategy


def search(setup: SetUp, callback=None) -> Colonies:
    """The colonies after Nc_max iterations; fails when a vehicle's goal cannot be reached on the
    lattice, or no ant of any of its colonies reached it.  [choice] Each vehicle's own shortest
    route: separation is resolved afterwards (stage 4), the cooperation penalty only steers its re-plans."""
    col = colonies_for(setup)
    col.iterate(list(range(len(col.colonies))), col.algo.iterations, obstacles={}, weight=0.0, callback=callback)
    k = unrouted_vehicle(col)
    if k is not None:
        raise PlanFailed(f"UAV {col.sc.vehicles[k].sysid}: no ant reached the goal: no free route between start and "
                         "goal (terrain, ceiling or no-fly zones block it)", partial=col)
    return col


def colonies_for(setup: SetUp) -> Colonies:
    """The colonies of the scenario's strategy before their first iteration; fails when a
    vehicle's goal cannot be reached from its start on the lattice."""
    problem, st = setup.problem, setup.streams
    sc = problem.scenario
    algo = sc.algorithm
    strategy = make_strategy(algo)
    V = len(sc.vehicles)
    cpv = algo.colonies_per_vehicle or math.ceil(strategy.min_colonies / V)
    if V * cpv < strategy.min_colonies:
        cpv = math.ceil(strategy.min_colonies / V)
    ants_per = max(1, math.ceil(algo.ants / cpv))
    colonies = [Colony(k, *problem.attach[k], ants_per) for k in range(V) for _ in range(cpv)]
    const_km = np.array([problem.fixed_km(c.vehicle) for c in colonies])
    col = Colonies(sc, problem.lattice, colonies, const_km, st.walk, st.de, strategy)
    for i, c in enumerate(colonies):
        if not np.isfinite(col.dgoal[i, c.start]):
            raise PlanFailed(f"UAV {sc.vehicles[c.vehicle].sysid}: no free route between start and goal on the "
                             f"lattice (terrain, ceiling or no-fly zones block it at grid_km {algo.grid_km})")
    return col


def unrouted_vehicle(colonies) -> int | None:
    """The first vehicle none of whose colonies found a route (a vehicle with at least one routed
    colony has a route), or None."""
    for k in range(len(colonies.sc.vehicles)):
        if colonies.vehicle_best(k) is None:
            return k
    return None
