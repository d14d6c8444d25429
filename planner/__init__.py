"""MMACO-DE cooperative path planning for several UAVs over terrain (pure numpy/scipy).

``load_scenario(path) -> Scenario`` and ``plan(scenario, *, rng=None, callback=None) -> PlanResult``;
``replan(scenario, plan, t_s, states, threats)`` re-plans in flight around threats (planner.replan).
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

from .core import plan  # noqa: E402
from .replan import (Hold, ReplanResult, Threat, VehicleState, heading_from_compass_deg,  # noqa: E402
                     replan, state_on_plan)

__all__ += ["plan", "Hold", "ReplanResult", "Threat", "VehicleState", "heading_from_compass_deg", "replan",
            "state_on_plan"]
