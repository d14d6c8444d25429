"""MMACO-DE cooperative path planning for several UAVs over terrain (pure numpy/scipy).

``load_scenario(path) -> Scenario`` and ``plan(scenario, *, rng=None, callback=None) -> PlanResult``;
``replan(scenario, plan, t_s, states, threats)`` re-plans in flight around threats (planner.replan).
The stages of ``plan`` are listed in planner.pipeline; the functions below the data types answer
questions about a plan's paths and timing without the planner's internals (``path_violations``,
``separation_summary``, ``positions_at``, ``arc_lengths_km``, ``required_separation_km``).
"""
from .result import PlanResult, VehiclePlan
from .scenario import (
    Airspace,
    Algorithm,
    Constraints,
    MissionSettings,
    NoFly,
    Origin,
    Scenario,
    ScenarioError,
    Vehicle,
    load_scenario,
    scenario_from_dict,
)
from .terrain import GridTerrain, Peak, PeaksTerrain

__all__ = [
    "Airspace", "Algorithm", "Constraints", "GridTerrain", "MissionSettings", "NoFly", "Origin",
    "Peak", "PeaksTerrain", "PlanResult", "Scenario", "ScenarioError", "Vehicle", "VehiclePlan",
    "load_scenario", "scenario_from_dict",
]

from .pipeline import plan  # noqa: E402
from .problem.geometry import arc_lengths_km  # noqa: E402
from .problem.path_check import path_violations  # noqa: E402
from .replan import (Hold, ReplanResult, Threat, VehicleState, heading_from_compass_deg,  # noqa: E402
                     replan, state_on_plan)
from .separation.pairs import positions_at, required_separation_km, separation_summary  # noqa: E402

__all__ += ["plan", "Hold", "ReplanResult", "Threat", "VehicleState", "heading_from_compass_deg", "replan",
            "state_on_plan", "arc_lengths_km", "path_violations", "positions_at", "required_separation_km",
            "separation_summary"]
