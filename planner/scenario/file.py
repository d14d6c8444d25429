"""The tables that exist only in a scenario file: its top level, the three kinds of ``[terrain]``
and ``[[threat]]``; each builds the data the planner reads (a terrain model, a
:class:`planner.replan_threat.Threat`), declared as ``planner.scenario.model``'s tables are.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import ConfigDict

from ..keys import Bound, DefaultFrom, Number, Of, Rule, Table, Text, Vec, default_of, key
from ..replan_threat import Threat
from ..terrain import Peak
from .model import Airspace, Algorithm, Constraints, Environment, MissionSettings, NoFly, Origin, Rally, Vehicle


@dataclass(frozen=True)
class TerrainKind(Table):
    """``[terrain] kind``, which says which of the tables below the rest of ``[terrain]`` is."""

    __pydantic_config__ = ConfigDict(extra="ignore")
    kind: Annotated[Literal["peaks", "grid"], key("the paper's peaks, or a height grid from a file")]


@dataclass(frozen=True)
class PeaksTable(Table):
    """``[terrain]`` with ``kind = "peaks"``: the paper's model."""

    used_with = "kind = 'peaks'"
    kind: Literal["peaks"]
    peaks: Annotated[list[Peak], key("the paper's model: `sum Z exp(-((x-x0)/sx)^2 - ((y-y0)/sy)^2)`, one table "
                                     "per peak (below)")]


def _existing(fname, known):
    base = known["base_dir"]
    if not os.path.exists(fname if os.path.isabs(fname) else os.path.join(base, fname)):
        return f"{fname!r}: no such file"
    return None


def _npy(fname, known):
    if not fname.lower().endswith(".npy"):
        return f"{fname!r}: a height grid is a .npy array or an SRTM .hgt tile"
    return None


_XY_KM = Vec("x", "y")
_EXISTING = Rule("an existing file (a path relative to the scenario file)", _existing)


@dataclass(frozen=True, kw_only=True)
class NpyTable(Table):
    """``[terrain]`` with ``kind = "grid"`` and a ``.npy`` file: a height array."""

    used_with = "kind = 'grid'"
    kind: Literal["grid"]
    file: Annotated[Text, key("a `.npy` height array `[row = y, column = x]` (2-D, numeric, at least 2 x 2, every "
                              "height finite)"), _EXISTING, Rule("named `*.npy`", _npy)]
    cell_km: Annotated[Number, key("grid spacing", ge=0.001, le=100)]
    units: Annotated[Literal["m", "km"], key("units of the heights")] = "m"
    reference: Annotated[Literal["datum", "amsl"], key("heights above the datum (the origin's altitude) or above "
                                                       "sea level")] = "datum"
    origin_km: Annotated[_XY_KM, key("local position of element [0, 0]"),
                         DefaultFrom("corner_km", doc="the airspace's corner (`x_km[0]`, `y_km[0]`)")]


@dataclass(frozen=True, kw_only=True)
class HgtTable(Table):
    """``[terrain]`` with ``kind = "grid"`` and an SRTM ``.hgt`` tile, resampled onto the local frame."""

    used_with = "an SRTM .hgt grid"
    kind: Literal["grid"]
    file: Annotated[Text, key("an SRTM `.hgt` tile, named like `S36E149.hgt` after its south-west corner "
                              "(resampled onto the local frame with pymap3d)"), _EXISTING]
    cell_km: Annotated[Number, key("resampling step", ge=0.005, le=10)] = 0.03


TERRAIN_TABLES = (PeaksTable, NpyTable, HgtTable)
TERRAIN_KEYS = tuple(dict.fromkeys(k for t in TERRAIN_TABLES for k in t.__dataclass_fields__))


_VELOCITY_KM_S = Vec("vx", "vy")


def _name_length(name, known):
    return None if name.strip() and len(name) <= 40 else f"must be 1 to 40 characters, got {name!r}"


def _speed_limit(vel, known):
    speed = math.hypot(*vel)
    return f"= {list(vel)} is {speed:g} km/s; at most 0.5 km/s is supported" if speed > 0.5 else None


@dataclass(frozen=True, kw_only=True)
class ThreatTable(Table):
    """``[[threat]]``: a vertical cylinder known from ``known_s`` (s after take-off), moving at
    ``velocity_km_s`` (km/s) from then on, gone after ``until_s`` (see planner.replan)."""

    name: Annotated[Text, key("shown in reports"), DefaultFrom("default_name", doc='`"threat N"` (N its position)'),
                    Rule("1 to 40 characters, not blank", _name_length)]
    x_km: Annotated[Number, key("centre, east, when it becomes known"), Bound(within="x_km")]
    y_km: Annotated[Number, key("centre, north, when it becomes known"), Bound(within="y_km")]
    radius_km: Annotated[Number, key("radius of its vertical cylinder", gt=0, le=100)]
    top_km: Annotated[Number, key("the cylinder reaches from the ground up to this altitude", gt=0, le=20)]
    known_s: Annotated[Number, key("seconds after take-off when it becomes known", ge=0, le=86400)]
    velocity_km_s: Annotated[_VELOCITY_KM_S, key("it moves at this velocity from `known_s` on"),
                             Rule("speed at most 0.5 km/s", _speed_limit)] = default_of(Threat, "velocity_km_s")
    until_s: Annotated[Number, key("seconds after take-off when it is gone (inf: it stays)"),
                       Bound("known_s", lo_open=True)] = default_of(Threat, "until_s")

    def threat(self) -> Threat:
        return Threat(self.name, self.x_km, self.y_km, self.radius_km, self.top_km, self.known_s,
                      self.velocity_km_s, self.until_s)


_SEE = "see below"
_TABLES = list[Any]  # each item is checked as a table of its class when the loader comes to it


@dataclass(frozen=True, kw_only=True)
class ScenarioFile(Table):
    """The top level of a scenario file: its name and its tables (each checked by its own class)."""

    name: Annotated[Text, key("the scenario's name (shown in pictures and tables)")]
    origin: Annotated[dict, key(_SEE), Of(Origin)]
    airspace: Annotated[dict, key(_SEE), Of(Airspace)]
    terrain: Annotated[dict, key(_SEE), Of(*TERRAIN_TABLES)]
    constraints: Annotated[dict, key(_SEE), Of(Constraints)] = field(default_factory=dict)
    no_fly: Annotated[_TABLES, key("no-fly cylinders, " + _SEE), Of(NoFly)] = field(default_factory=list)
    algorithm: Annotated[dict, key(_SEE), Of(Algorithm)] = field(default_factory=dict)
    mission: Annotated[dict, key(_SEE), Of(MissionSettings)] = field(default_factory=dict)
    environment: Annotated[dict, key("the wind, " + _SEE), Of(Environment)] = field(default_factory=dict)
    vehicle: Annotated[_TABLES, key("one per UAV, " + _SEE, min_length=1), Of(Vehicle)]
    threat: Annotated[_TABLES, key("threats known only in flight, " + _SEE), Of(ThreatTable)] = field(
        default_factory=list)
    rally: Annotated[_TABLES, key("rally points, " + _SEE), Of(Rally)] = field(default_factory=list)
