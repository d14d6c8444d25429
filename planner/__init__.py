"""MMACO-DE cooperative path planning for several UAVs over terrain (pure numpy/scipy).

``load_scenario(path) -> Scenario`` and ``plan(scenario, *, rng=None, callback=None) -> PlanResult``.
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

__all__.append("plan")
