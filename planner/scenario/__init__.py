"""Scenario: the planning problem, loaded from TOML (``tomllib``) and validated on load.

Every length is in km in the local frame (x east, y north, z up above the origin's altitude);
speeds in m/s; angles in degrees.  A bad file raises :class:`ScenarioError` with one line that
names the file, the key and the valid range.  Each table is a frozen dataclass declaring its keys
(``model``: the data the planner reads; ``file``: the tables only a file has), validated by pydantic
(``load``) with one-line messages (``messages``); docs/scenario.md's key tables are generated from
the same declarations (:data:`TABLES`).

A new key is a field of its table's class (type, range, rules and default in its annotation,
``key("...")`` its meaning); ``.venv/bin/python docs/gen_cli.py`` puts it on docs/scenario.md.
"""
from ..keys import specs
from ..terrain import Peak
from .file import TERRAIN_KEYS, HgtTable, NpyTable, PeaksTable, ScenarioFile, TerrainKind, ThreatTable
from .load import load_scenario, scenario_from_dict
from .messages import ScenarioError
from .model import (ALGORITHMS, ENDS, FIRMWARES, FRAMES, HEURISTICS, TAU_INITS, VEHICLE_TYPES, Airspace, Algorithm,
                    Constraints, Environment, MissionSettings, NoFly, Origin, Rally, Scenario, Vehicle)

# every table of a scenario file, by the name docs/scenario.md and the tests use, with its class
TABLES = {
    "top": ScenarioFile, "origin": Origin, "airspace": Airspace, "terrain": TerrainKind,
    "terrain.peaks": PeaksTable, "terrain.npy": NpyTable, "terrain.hgt": HgtTable, "peaks": Peak,
    "constraints": Constraints, "algorithm": Algorithm, "mission": MissionSettings, "environment": Environment,
    "vehicle": Vehicle, "no_fly": NoFly, "threat": ThreatTable, "rally": Rally,
}


def table_keys() -> dict[str, tuple[str, ...]]:
    """Every key a scenario file may hold, per table (``[terrain]``: those of all its kinds)."""
    out = {name: tuple(specs(cls)) for name, cls in TABLES.items() if not name.startswith("terrain.")}
    out["terrain"] = TERRAIN_KEYS
    return out


__all__ = [
    "ALGORITHMS", "ENDS", "FIRMWARES", "FRAMES", "HEURISTICS", "TABLES", "TAU_INITS", "VEHICLE_TYPES", "Airspace",
    "Algorithm", "Constraints", "Environment", "MissionSettings", "NoFly", "Origin", "Rally", "Scenario", "ScenarioError",
    "Vehicle", "load_scenario", "scenario_from_dict", "table_keys",
]
