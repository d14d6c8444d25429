"""Planning a scenario: the algorithm and seed overridden from the command line, the plan itself
(``planner.plan``), and ``plan.json`` written with the scenario's path in it, with the plan's
pictures beside it."""
from __future__ import annotations

import json
import os

import planner
from planner import PlanResult, Scenario
from planner.scenario import ALGORITHMS

from .errors import InputError
from .missions import PLAN_FILE


def with_overrides(scenario: Scenario, algorithm: str | None = None, seed: int | None = None) -> Scenario:
    """The scenario with ``[algorithm] name`` and/or ``seed`` replaced (validated)."""
    changes = {}
    if algorithm is not None:
        if algorithm not in ALGORITHMS:
            raise InputError(f"--algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
        changes["name"] = algorithm
    if seed is not None:
        if seed < 0:
            raise InputError(f"--seed must be >= 0, got {seed}")
        changes["seed"] = int(seed)
    return scenario.replace(algorithm=changes) if changes else scenario


def run_plan(scenario: Scenario, *, callback=None) -> PlanResult:
    """``planner.plan(scenario, callback=callback)`` (the seed is the scenario's)."""
    return planner.plan(scenario, callback=callback)


def save_plan(plan: PlanResult, path, scenario: Scenario) -> str:
    """Write ``plan.json`` (atomically) with ``scenario_path`` = the scenario's absolute path
    beside the plan's own keys, so ``gcs export plan.json`` and ``gcs replay DIR`` find it
    (``planner.plan_schema`` knows the key; any other unknown key is refused)."""
    d = plan.to_dict()
    if scenario.source:
        d["scenario_path"] = os.path.abspath(scenario.source)
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(d, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)
    return path


def save_plan_and_pictures(plan: PlanResult, scenario: Scenario, out_dir, *, pictures: bool = True) -> list[str]:
    """Write ``out_dir/plan.json`` and, with ``pictures`` and a plan that has vehicles, the plan's
    pictures (:func:`gcs.plots.plot_plan`) and its page ``plan.html`` (:mod:`gcs.app.view`);
    returns the files written."""
    files = [save_plan(plan, os.path.join(out_dir, PLAN_FILE), scenario)]
    if pictures and plan.vehicles:
        from ..plots import plot_plan  # matplotlib (about 0.5 s to load) only when pictures are drawn
        from .view import write_plan_page  # and Bokeh (about 1 s) only when the page is written

        files += plot_plan(scenario, plan, out_dir)
        files.append(write_plan_page(scenario, plan, out_dir))
    return files
