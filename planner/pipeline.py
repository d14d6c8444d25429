"""The facade: ``plan(scenario)`` runs the planner's stages in order and returns a checked PlanResult.

The planner is a problem (planner.problem: the scenario, its free space and what makes a path
valid) plus a search strategy (planner.search: ACO, MMACO or MMACO-DE behind one interface) plus
the ordered stages of :data:`STAGES`, each a function of the outputs of the stages before it:

======  ==============  =========================================  ==================================
stage   name            takes                                      gives
======  ==============  =========================================  ==================================
1       set-up          scenario, rng                              setup: Problem + random Streams
2       search          setup, callback                            search: the Colonies after Nc_max
3       flyable paths   setup, search                              flyable: FlyablePaths
4       separation      setup, search, flyable                     separated: Separated
5       terrain frame   setup, separated                           final_paths: paths (N, 3) km
6       schedule        setup, final_paths                         timing: Timing
7       final checks    setup, separated, final_paths, timing      verdict: Verdict
======  ==============  =========================================  ==================================

A stage that finds no plan can be made raises :class:`~planner.problem.setup.PlanFailed`; the plan
is then a result with ``success = False`` and the reason.  Re-planning in flight
(:mod:`planner.replan`) is built from the same stages' parts.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from .final import Verdict, failed_result, final_checks, final_schedule, frame_paths, plan_result
from .paths.stage import FlyablePaths, flyable_paths
from .problem.setup import PlanFailed, SetUp, set_up
from .result import PlanResult
from .scenario import Scenario
from .search.colonies import Colonies
from .search.stage import search
from .separation.schedule import Timing
from .separation.stage import Separated, separate


@dataclass
class PlanRun:
    """What the stages hand each other: the inputs, then one field per stage's output (None until
    that stage has run)."""

    scenario: Scenario
    rng: object = None  # None (the scenario's seed), an int seed or a numpy Generator
    callback: Callable | None = None  # callback(iteration, {sysid: best cost km}) -> True to stop
    setup: SetUp | None = None
    search: Colonies | None = None
    flyable: FlyablePaths | None = None
    separated: Separated | None = None
    final_paths: tuple | None = None
    timing: Timing | None = None
    verdict: Verdict | None = None


@dataclass(frozen=True)
class Stage:
    """A named step: ``run(*takes) -> gives``, the names fields of :class:`PlanRun`."""

    name: str
    run: Callable
    takes: tuple[str, ...]
    gives: str


STAGES = (
    Stage("set-up", set_up, ("scenario", "rng"), "setup"),
    Stage("search", search, ("setup", "callback"), "search"),
    Stage("flyable paths", flyable_paths, ("setup", "search"), "flyable"),
    Stage("separation", separate, ("setup", "search", "flyable"), "separated"),
    Stage("terrain frame", frame_paths, ("setup", "separated"), "final_paths"),
    Stage("schedule", final_schedule, ("setup", "final_paths"), "timing"),
    Stage("final checks", final_checks, ("setup", "separated", "final_paths", "timing"), "verdict"),
)


def run_stage(run: PlanRun, stage: Stage) -> None:
    """Run one stage on ``run``'s fields; a failure keeps what the stage had made (PlanFailed.partial)."""
    try:
        setattr(run, stage.gives, stage.run(*(getattr(run, n) for n in stage.takes)))
    except PlanFailed as e:
        if e.partial is not None:
            setattr(run, stage.gives, e.partial)
        raise


def plan(scenario: Scenario, *, rng=None, callback=None) -> PlanResult:
    """Plan cooperative paths for every vehicle of ``scenario``.

    ``rng``: None (use ``scenario.algorithm.seed``), an int seed, or a ``numpy.random.Generator``;
    the same seed gives the same plan.  ``callback(iteration, best_costs_km)`` is called after every
    iteration (``best_costs_km`` {sysid: best route cost so far}); return True to stop early.
    A plan that cannot meet the constraints is returned with ``success = False`` and a reason.
    """
    t0 = time.perf_counter()
    run = PlanRun(scenario, rng, callback)
    try:
        for stage in STAGES:
            run_stage(run, stage)
    except PlanFailed as e:
        return failed_result(run, str(e), t0)
    return plan_result(run, t0)
