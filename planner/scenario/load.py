"""Reading a scenario: the TOML file (``tomllib``), then each table validated by pydantic against
its declaration, in the order the tables depend on each other; the first problem is a
:class:`ScenarioError` of one line naming the file and the key.

The order: a misspelled key anywhere first, then the top level, ``[origin]``, ``[airspace]``,
``[constraints]`` (its clearance below the airspace's ceiling), ``[terrain]`` (its file read),
``[[no_fly]]``, ``[algorithm]`` (its lattice within the airspace), ``[mission]``, ``[environment]``, ``[[vehicle]]``
(starts and goals in the airspace, above the terrain, outside the no-fly zones), ``[[threat]]``, ``[[rally]]``.
"""
from __future__ import annotations

import functools
import math
import os
import tomllib

import numpy as np
from pydantic import TypeAdapter, ValidationError

from ..keys import specs
from ..terrain import GridTerrain, PeaksTerrain, hgt_to_local_grid
from .file import TERRAIN_KEYS, HgtTable, NpyTable, PeaksTable, ScenarioFile, TerrainKind, ThreatTable
from .messages import Label, ScenarioError, error_line, join, unknown_key
from .model import (Airspace, Algorithm, Constraints, Environment, MissionSettings, NoFly, Origin, Rally, Scenario,
                    Vehicle)


@functools.cache
def _adapter(cls) -> TypeAdapter:
    return TypeAdapter(cls)


class _Reader:
    """Validates the tables of one file, turning the first problem into a :class:`ScenarioError`."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, where: str, message: str):
        raise ScenarioError(f"{self.source}: {join(where, message)}")

    def __call__(self, cls, data, label: Label, taken_elsewhere=(), **context):
        """``data`` validated as table ``cls``; ``context``: what its rules may look at."""
        if not isinstance(data, dict):  # an item of an array of tables
            self.fail(label(None) if callable(label) else label, "must be a table")
        try:
            return _adapter(cls).validate_python(data, context=context)
        except ValidationError as e:
            line = error_line(cls, e.errors(include_url=False), label, data, context, taken_elsewhere=taken_elsewhere)
            raise ScenarioError(f"{self.source}: {line}") from None


class _Top:
    """The top level of a file, read as :class:`ScenarioFile`: an unknown key or a bad name is
    reported at once, a table that is missing or not a table when the loader comes to it, so the
    first problem in the tables' order is the one reported."""

    def __init__(self, read: _Reader, doc):
        if not isinstance(doc, dict):
            read.fail("the top level", "must be a table")
        _unknown_keys(read, doc)
        self.source, self.doc, self.errors = read.source, doc, {}
        try:
            top = _adapter(ScenarioFile).validate_python(doc)
            self.values = {k: getattr(top, k) for k in specs(ScenarioFile)}
            return
        except ValidationError as e:
            for x in e.errors(include_url=False):
                self.errors.setdefault(x["loc"][0], x)
        self.values = {k: doc.get(k, s.default) for k, s in specs(ScenarioFile).items()}
        self["name"]  # a bad name now: it comes before every table

    def __getitem__(self, k):
        if k in self.errors:
            line = error_line(ScenarioFile, [self.errors[k]], "", self.doc)
            raise ScenarioError(f"{self.source}: {line}")
        return self.values[k]


def _unknown_keys(read: _Reader, doc: dict) -> None:
    """A misspelled key anywhere is reported before any other problem (it may be why a key is
    missing, or a kind wrong): each table's keys against its class(es), down into its tables."""
    def check(t: dict, classes, where: str):
        valid = tuple(dict.fromkeys(k for c in classes for k in specs(c)))
        for k in t:
            if k not in valid:
                raise ScenarioError(f"{read.source}: {unknown_key(k, valid, where)}")
        for c in classes:
            for k, spec in specs(c).items():
                inner, name = t.get(k), f"{where} {k}" if where else f"[{k}]" if spec.kind == "table" else f"[[{k}]]"
                if spec.of and spec.kind == "table" and isinstance(inner, dict):
                    check(inner, spec.of, name)
                elif spec.of and spec.kind == "tables" and isinstance(inner, list):
                    for i, item in enumerate(inner):
                        if isinstance(item, dict):
                            check(item, spec.of, f"{name} #{i + 1}")

    check(doc, (ScenarioFile,), "")


def load_scenario(path) -> Scenario:
    """Read and validate a scenario TOML file. Raises :class:`ScenarioError` (one line)."""
    path = str(path)
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a directory, not a scenario file") from None
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {e.start}): not a scenario .toml") from None
    except RecursionError:
        raise ScenarioError(f"{path}: not valid TOML: nested too deeply") from None
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read: {e.strerror}") from None
    return scenario_from_dict(doc, source=path)


def scenario_from_dict(doc: dict, source: str = "<scenario>") -> Scenario:
    """Validate a parsed TOML document (every key: docs/scenario.md)."""
    read = _Reader(source)
    top = _Top(read, doc)
    origin = read(Origin, top["origin"], "[origin]")
    airspace = read(Airspace, top["airspace"], "[airspace]")
    cons = read(Constraints, top["constraints"], "[constraints]", z_max_km=airspace.z_max_km)
    terrain = _terrain(read, top["terrain"], origin, airspace)
    no_fly = tuple(read(NoFly, z, f"[[no_fly]] #{i + 1}") for i, z in enumerate(top["no_fly"]))
    algo = read(Algorithm, top["algorithm"], "[algorithm]", airspace=airspace)
    mission = read(MissionSettings, top["mission"], "[mission]")
    environment = read(Environment, top["environment"], "[environment]")
    vehicles = _vehicles(read, top["vehicle"], airspace=airspace, terrain=terrain, clearance_km=cons.clearance_km)
    _outside_no_fly(read, vehicles, no_fly)
    threats = tuple(read(ThreatTable, t, f"[[threat]] #{i + 1}", default_name=f"threat {i + 1}",
                         x_km=airspace.x_km, y_km=airspace.y_km).threat() for i, t in enumerate(top["threat"]))
    rally = tuple(read(Rally, r, f"[[rally]] #{i + 1}", x_km=airspace.x_km, y_km=airspace.y_km)
                  for i, r in enumerate(top["rally"]))
    return Scenario(top["name"], origin, airspace, terrain, vehicles, cons, no_fly, algo, mission, source, threats,
                    environment, rally)


def _vehicles(read: _Reader, tables: list[dict], **context) -> tuple[Vehicle, ...]:
    """Each ``[[vehicle]]``, named ``#i`` until its sysid is known and by its sysid after."""
    out, seen = [], set()
    for i, t in enumerate(tables):
        def label(key, i=i, t=t):
            return f"[[vehicle]] #{i + 1}" if key in (None, "sysid") else f"[[vehicle]] sysid {t['sysid']}"

        v = read(Vehicle, t, label, sysids=seen, **context)
        seen.add(v.sysid)
        out.append(v)
    return tuple(out)


def _outside_no_fly(read: _Reader, vehicles, no_fly) -> None:
    for i, v in enumerate(vehicles):
        for key in ("start_km", "goal_km"):
            x, y, z = getattr(v, key)
            for k, zone in enumerate(no_fly):
                if math.hypot(x - zone.x_km, y - zone.y_km) < zone.radius_km and z < zone.top_km:
                    read.fail(f"[[vehicle]] #{i + 1} (sysid {v.sysid}) {key}",
                              f"= [{x:g}, {y:g}, {z:g}] is inside [[no_fly]] #{k + 1} (centre {zone.x_km:g}, "
                              f"{zone.y_km:g} km, radius {zone.radius_km:g} km, top {zone.top_km:g} km)")


def _terrain(read: _Reader, t: dict, origin: Origin, airspace: Airspace):
    """``[terrain]``: its kind (and for a grid, its file's type) says which table the rest is."""
    kind = read(TerrainKind, t, "[terrain]").kind
    hgt = kind == "grid" and str(t.get("file", "")).lower().endswith(".hgt")
    cls = PeaksTable if kind == "peaks" else HgtTable if hgt else NpyTable
    base = os.path.dirname(os.path.abspath(read.source)) if os.path.exists(read.source) else os.getcwd()
    table = read(cls, t, "[terrain]", taken_elsewhere=TERRAIN_KEYS, base_dir=base,
                 corner_km=[airspace.x_km[0], airspace.y_km[0]])
    if cls is PeaksTable:
        return PeaksTerrain(tuple(table.peaks))
    fpath = table.file if os.path.isabs(table.file) else os.path.join(base, table.file)
    if cls is HgtTable:
        try:
            return hgt_to_local_grid(fpath, origin.lat_deg, origin.lon_deg, origin.alt_m, airspace.x_km,
                                     airspace.y_km, table.cell_km)
        except (ValueError, OSError) as e:
            read.fail("[terrain] file", str(e))
    return _npy_terrain(read, table, fpath, origin)


def _npy_terrain(read: _Reader, table: NpyTable, fpath: str, origin: Origin) -> GridTerrain:
    fname = table.file
    try:
        h = np.load(fpath, allow_pickle=False)
    except Exception as e:  # numpy raises several types for a bad file
        read.fail("[terrain] file", f"{fname!r}: cannot read as .npy: {e}")
    if h.ndim != 2 or min(h.shape) < 2 or not np.issubdtype(h.dtype, np.number):
        read.fail("[terrain] file", f"{fname!r}: must be a 2-D numeric array [row = y, column = x], got shape {h.shape}")
    h = h.astype(float)
    if not np.all(np.isfinite(h)):
        read.fail("[terrain] file", f"{fname!r}: holds NaN or infinite heights")
    if table.units == "m":
        h = h / 1000.0
    if table.reference == "amsl":
        h = h - origin.alt_m / 1000.0
    try:
        return GridTerrain(h, table.origin_km[0], table.origin_km[1], table.cell_km, source=fpath)
    except ValueError:  # scipy: the cells' coordinates do not ascend, they coincide in floating point
        read.fail("[terrain] origin_km", f"= {list(table.origin_km)} is too large for cell_km = {table.cell_km}: "
                  "the grid's cells would have the same coordinates")
