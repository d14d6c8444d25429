"""Stage 4, separation in space and time: every pair keeps d_ss(t) (eqs. 1-2) on a schedule.

Until no conflict and no broken path is left (at most ``max_repairs`` rounds): every final approach
clear of the other goals (planner.paths.approach), then schedule in time
(:func:`planner.separation.schedule.schedule`: a common arrival and start delays, vehicles placed
in order against space-time reservations); a conflict timing cannot clear is resolved in space
(:func:`planner.separation.repair.try_resolve`: a bow, an altitude offset, vertex pushes), else the
vehicle concerned walks again against the others' paths (its colonies, the cooperation penalty
weighted 4 times more each round) and is smoothed against them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..paths.approach import clear_approaches
from ..paths.own import own_path
from ..problem.path_check import check_path
from .repair import cooperative_path, try_resolve
from .schedule import schedule

POOL_REPAIRS = 2  # re-plans spent on the pool's corridors' conflicts before their reserve paths take over


@dataclass(frozen=True, eq=False)
class Separated:
    """Stage 4's output: per vehicle its ``paths`` and ``reasons`` (as stage 3's), and the number of
    repair rounds used (``repairs``)."""

    paths: tuple[np.ndarray, ...]
    reasons: tuple[str, ...]
    repairs: int


def separate(setup, colonies, flyable) -> Separated:
    """Stage 3's paths repaired until every pair is separated on a schedule and every path keeps its
    flight limits, or ``max_repairs`` rounds are spent (the final checks then say what is left)."""
    problem = setup.problem
    sc, V = problem.scenario, len(problem.scenario.vehicles)
    paths, reasons = list(flyable.paths), list(flyable.reasons)
    weight = sc.algorithm.separation_weight
    repairs = 0
    reserve = dict(flyable.reserve)
    while repairs < sc.algorithm.max_repairs:
        if V > 1:  # final approaches clear of the goals where neighbours may already sit
            paths[:] = clear_approaches(problem.space, sc, problem.ends, paths)
        tm = schedule(sc, paths, problem.holds)
        conflict = tm.conflict
        broken = [k for k in range(V) if reasons[k] or check_path(problem.space, sc, problem.ends[k], paths[k])]
        if conflict is None and not broken:
            break
        if reserve and repairs >= POOL_REPAIRS:
            # [choice] a shorter corridor from the pool (planner.paths.corridors) that meets the others where
            # re-plans cannot part them costs more than it saves: back to the colonies' own paths
            paths[:], reasons[:] = list(flyable.paths), list(flyable.reasons)  # the re-plans' detours go too
            for k, (p, why) in reserve.items():
                paths[k], reasons[k] = p, why
            reserve = {}
            continue
        repairs += 1
        if not broken and try_resolve(problem.space, sc, problem.ends, paths, conflict, tm):
            continue
        if broken:
            k = broken[-1]  # a path that breaks a flight limit: walk again for that vehicle
        else:
            weight *= 4.0
            # the later vehicle gives way first; if that was not enough, the earlier one tries
            k = max(conflict[0], conflict[1]) if repairs % 2 == 1 else min(conflict[0], conflict[1])
        walk_again(setup, colonies, k, paths, reasons, weight)
    return Separated(tuple(paths), tuple(reasons), repairs)


def walk_again(setup, colonies, k: int, paths, reasons, weight: float) -> None:
    """Vehicle k's colonies walk again against the others' final paths (their best routes
    forgotten: the re-plan judges routes against those paths), then its path is smoothed against
    them; its old route and path stay if no ant finds a route.  ``paths`` / ``reasons`` change in place."""
    problem = setup.problem
    V = len(problem.scenario.vehicles)
    others = {j: (paths[j], None) for j in range(V) if j != k}
    ids = colonies.ids_of(k)
    kept = colonies.forget(ids)
    colonies.iterate(ids, problem.scenario.algorithm.iterations, obstacles=others if V > 1 else {}, weight=weight)
    if colonies.vehicle_best(k) is None:
        colonies.restore(ids, kept)
        return
    if V == 1:  # no one to keep clear of: its own shortest path again
        paths[k], reasons[k], _ = own_path(problem, colonies, k, setup.streams.pool)
        return
    route = colonies.lat.pos[colonies.vehicle_best(k).best_route]
    paths[k], reasons[k] = cooperative_path(problem.space, problem.scenario, problem.ends[k], route,
                                            [paths[j] for j in range(V) if j != k])
