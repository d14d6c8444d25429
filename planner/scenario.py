"""Scenario: the planning problem, loaded from TOML (``tomllib``) and validated on load.

Every length is in km in the local frame (x east, y north, z up above the origin's altitude);
speeds in m/s; angles in degrees.  A bad file raises :class:`ScenarioError` with one line that
names the file, the key and the valid range.
"""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field

import numpy as np

from .replan_threat import Threat
from .terrain import GridTerrain, Peak, PeaksTerrain, hgt_to_local_grid

ALGORITHMS = ("mmaco-de", "mmaco", "aco")
HEURISTICS = ("cost-to-go", "distance")  # eta: backward lattice distance [choice], or eq. (8)
FIRMWARES = ("ardupilot", "px4")
FRAMES = ("relative", "amsl", "terrain")
ENDS = ("loiter", "land", "none")
VEHICLE_TYPES = ("plane", "copter")


class ScenarioError(ValueError):
    """A scenario file that cannot be planned; the message is one line naming file and key."""


@dataclass(frozen=True)
class Origin:
    """Geodetic position of local (0, 0, 0): latitude/longitude in degrees, altitude AMSL in m."""

    lat_deg: float
    lon_deg: float
    alt_m: float


@dataclass(frozen=True)
class Airspace:
    x_km: tuple[float, float]
    y_km: tuple[float, float]
    z_max_km: float


@dataclass(frozen=True)
class Vehicle:
    """One UAV: MAVLink system id, start and goal (km), speed limits (m/s), bank limit (deg),
    climb and descent limits (m/s), and its ``type``: "plane" (fixed wing: take-off climb-out,
    loiter at the end) or "copter" (multirotor: vertical take-off, hover or land at the end)."""

    sysid: int
    start_km: tuple[float, float, float]
    goal_km: tuple[float, float, float]
    cruise_speed_m_s: float
    min_speed_m_s: float
    max_speed_m_s: float
    max_bank_deg: float = 30.0
    max_climb_m_s: float = 5.0
    max_descent_m_s: float = 5.0
    type: str = "plane"


@dataclass(frozen=True)
class Constraints:
    """Flight and cooperation limits: clearance, turn (eq. 18), segment (eq. 17), D and d (eq. 2)."""

    clearance_km: float = 0.1
    max_turn_deg: float = 60.0
    max_segment_km: float = 2.0
    safe_distance_km: float = 1.0
    final_safe_distance_km: float = 0.2
    final_phase_fraction: float = 0.85


@dataclass(frozen=True)
class NoFly:
    """Vertical cylinder from the ground up to ``top_km`` (km above datum)."""

    x_km: float
    y_km: float
    radius_km: float
    top_km: float


@dataclass(frozen=True)
class Algorithm:
    """Planner settings; the paper's values are the defaults (alpha..tau_max, m = 10, Nc_max = 25).

    ``de_f``/``de_cr`` are our choice (the paper does not give them).  ``grid_km`` is the lattice
    spacing in x and y, ``grid_z_km`` in z.  ``colonies_per_vehicle = 0`` means "enough that there
    are at least three colonies" (DE mutation, eq. 14, needs three distinct matrices).
    """

    name: str = "mmaco-de"
    ants: int = 10
    iterations: int = 25
    alpha: float = 2.0
    beta: float = 3.0
    rho: float = 0.75
    q: float = 10.0
    tau_min: float = 0.1
    tau_max: float = 1.0
    de_f: float = 0.5
    de_cr: float = 0.9
    grid_km: float = 1.0
    grid_z_km: float = 0.25
    seed: int = 0
    colonies_per_vehicle: int = 0
    separation_weight: float = 10.0
    max_repairs: int = 10
    heuristic: str = "cost-to-go"  # [choice] beside eq. (8); "distance" is eq. (8) itself
    tau_init: str = "max"  # every colony starts at tau_max; "random": uniform in [tau_min, tau_max] per entry [choice]


@dataclass(frozen=True)
class MissionSettings:
    """How paths become MAVLink missions (see gcs.mission.build): firmware, altitude frame, end item,
    take-off altitude (m) and, for planes, the take-off pitch (deg, NAV_TAKEOFF param1)."""

    firmware: str = "ardupilot"
    frame: str = "relative"
    end: str = "loiter"
    takeoff_alt_m: float = 30.0
    max_items: int = 700
    loiter_radius_m: float = 80.0
    takeoff_pitch_deg: float = 15.0


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    origin: Origin
    airspace: Airspace
    terrain: PeaksTerrain | GridTerrain
    vehicles: tuple[Vehicle, ...]
    constraints: Constraints
    no_fly: tuple[NoFly, ...]
    algorithm: Algorithm
    mission: MissionSettings = field(default_factory=MissionSettings)
    source: str = ""
    threats: tuple[Threat, ...] = ()  # [[threat]]: known in flight only; planner.plan ignores them

    def vehicle(self, sysid: int) -> Vehicle:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(sysid)

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed; ``algorithm=dict(...)`` updates single settings."""
        import dataclasses

        if isinstance(changes.get("algorithm"), dict):
            changes["algorithm"] = dataclasses.replace(self.algorithm, **changes["algorithm"])
        if isinstance(changes.get("constraints"), dict):
            changes["constraints"] = dataclasses.replace(self.constraints, **changes["constraints"])
        return dataclasses.replace(self, **changes)


# --------------------------------------------------------------------------------------------
# validation helpers


class _Reader:
    def __init__(self, path: str):
        self.path = path

    def fail(self, where: str, msg: str):
        sep = " " if msg.startswith("= ") else ": "  # "key = value is ..." reads as one phrase
        raise ScenarioError(f"{self.path}: {where}{sep}{msg}")

    def table(self, doc, key, where="", required=True):
        name = f"[{key}]" if not where else f"{where}.{key}"
        if key not in doc:
            if required:
                self.fail(name, "missing table")
            return {}
        if not isinstance(doc[key], dict):
            self.fail(name, "must be a table")
        return doc[key]

    def get(self, t, key, where, kind, *, default=..., lo=None, hi=None, lo_open=False, hi_open=False, choices=None):
        name = f"{where} {key}" if where else key
        if key not in t:
            if default is ...:
                self.fail(name, f"missing key{self._range(kind, lo, hi, lo_open, hi_open, choices)}")
            return default
        v = t[key]
        if kind is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                self.fail(name, f"must be a number, got {v!r}")
            v = float(v)
            if not math.isfinite(v):
                self.fail(name, f"must be finite, got {v!r}")
        elif kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(name, f"must be an integer, got {v!r}")
        elif kind is str:
            if not isinstance(v, str):
                self.fail(name, f"must be a string, got {v!r}")
            if choices is not None and v not in choices:
                self.fail(name, f"must be one of {', '.join(repr(c) for c in choices)}, got {v!r}")
            return v
        bad = (lo is not None and (v < lo or (lo_open and v == lo))) or (
            hi is not None and (v > hi or (hi_open and v == hi))
        )
        if bad:
            self.fail(name, f"= {v!r} is out of range{self._range(kind, lo, hi, lo_open, hi_open, None)}")
        return v

    @staticmethod
    def _range(kind, lo, hi, lo_open, hi_open, choices):
        if choices:
            return f" (one of {', '.join(repr(c) for c in choices)})"
        if lo is None and hi is None:
            return ""
        a = "(" if lo_open else "["
        b = ")" if hi_open else "]"
        return f" (valid: {a}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{b})"

    def vec(self, t, key, where, n, *, default=...):
        name = f"{where} {key}" if where else key
        if key not in t:
            if default is ...:
                self.fail(name, f"missing key (a list of {n} numbers)")
            return default
        v = t[key]
        if (
            not isinstance(v, list)
            or len(v) != n
            or any(isinstance(e, bool) or not isinstance(e, (int, float)) or not math.isfinite(e) for e in v)
        ):
            self.fail(name, f"must be a list of {n} finite numbers, got {v!r}")
        return tuple(float(e) for e in v)


def load_scenario(path) -> Scenario:
    """Read and validate a scenario TOML file. Raises :class:`ScenarioError` (one line)."""
    path = str(path)
    r = _Reader(path)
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


def _fields(cls) -> tuple[str, ...]:
    import dataclasses

    return tuple(f.name for f in dataclasses.fields(cls))


# every key a scenario may hold, per table (a misspelled key is an error, never silently ignored)
_TERRAIN_KEYS = ("kind", "peaks", "file", "cell_km", "units", "reference", "origin_km")
_PEAK_KEYS = ("x_km", "y_km", "height_km", "sx_km", "sy_km")
_TOP_KEYS = ("name", "origin", "airspace", "terrain", "constraints", "no_fly", "algorithm", "mission", "vehicle",
             "threat")
_THREAT_KEYS = ("name", "x_km", "y_km", "radius_km", "top_km", "known_s", "velocity_km_s", "until_s")


def _check_keys(r: "_Reader", doc: dict) -> None:
    """Fail on the first unknown key, naming its table and the nearest valid key (difflib)."""
    import difflib

    def check(t, valid, where):
        if not isinstance(t, dict):
            return
        for key in t:
            if key not in valid:
                near = difflib.get_close_matches(str(key), valid, n=1, cutoff=0.6)
                hint = f" (did you mean {near[0]!r}?)" if near else f" (valid: {', '.join(valid)})"
                raise ScenarioError(f"{r.path}: unknown key {key!r} in {where}{hint}")

    check(doc, _TOP_KEYS, "the top level")
    for name, valid in (("origin", _fields(Origin)), ("airspace", _fields(Airspace)), ("terrain", _TERRAIN_KEYS),
                        ("constraints", _fields(Constraints)), ("algorithm", _fields(Algorithm)),
                        ("mission", _fields(MissionSettings))):
        check(doc.get(name), valid, f"[{name}]")
    peaks = doc.get("terrain", {}).get("peaks") if isinstance(doc.get("terrain"), dict) else None
    for i, p in enumerate(peaks if isinstance(peaks, list) else []):
        check(p, _PEAK_KEYS, f"[terrain] peaks #{i + 1}")
    for arr, valid in (("no_fly", _fields(NoFly)), ("vehicle", _fields(Vehicle)), ("threat", _THREAT_KEYS)):
        items = doc.get(arr)
        for i, t in enumerate(items if isinstance(items, list) else []):
            check(t, valid, f"[[{arr}]] #{i + 1}")


def scenario_from_dict(doc: dict, source: str = "<scenario>") -> Scenario:
    """Validate a parsed TOML document (every key: docs/scenario.md)."""
    r = _Reader(source)
    _check_keys(r, doc)
    name = r.get(doc, "name", "", str)

    o = r.table(doc, "origin")
    origin = Origin(
        r.get(o, "lat_deg", "[origin]", float, lo=-90, hi=90),
        r.get(o, "lon_deg", "[origin]", float, lo=-180, hi=180),
        r.get(o, "alt_m", "[origin]", float, lo=-500, hi=9000),
    )

    a = r.table(doc, "airspace")
    xr = r.vec(a, "x_km", "[airspace]", 2)
    yr = r.vec(a, "y_km", "[airspace]", 2)
    for k, rng in (("x_km", xr), ("y_km", yr)):
        if not rng[1] > rng[0]:
            r.fail(f"[airspace] {k}", f"must be [min, max] with max > min, got {list(rng)}")
        if rng[1] - rng[0] > 500:
            r.fail(f"[airspace] {k}", f"spans {rng[1] - rng[0]} km; at most 500 km is supported")
    zmax = r.get(a, "z_max_km", "[airspace]", float, lo=0, hi=20, lo_open=True)
    airspace = Airspace(xr, yr, zmax)

    c = r.table(doc, "constraints", required=False)
    cons = Constraints(
        clearance_km=r.get(c, "clearance_km", "[constraints]", float, default=0.1, lo=0, hi=zmax, hi_open=True),
        max_turn_deg=r.get(c, "max_turn_deg", "[constraints]", float, default=60.0, lo=0, hi=180, lo_open=True),
        # at least the finest lattice spacing: paths are split into legs this long (1e-300 never ended)
        max_segment_km=r.get(c, "max_segment_km", "[constraints]", float, default=2.0, lo=0.05),
        safe_distance_km=r.get(c, "safe_distance_km", "[constraints]", float, default=1.0, lo=0),
        final_safe_distance_km=r.get(c, "final_safe_distance_km", "[constraints]", float, default=0.2, lo=0),
        final_phase_fraction=r.get(c, "final_phase_fraction", "[constraints]", float, default=0.85, lo=0, hi=1),
    )
    if cons.final_safe_distance_km > cons.safe_distance_km:
        r.fail(
            "[constraints] final_safe_distance_km",
            f"= {cons.final_safe_distance_km} must not exceed safe_distance_km = {cons.safe_distance_km}",
        )

    terrain = _terrain(r, doc, origin, airspace)

    nofly = []
    nf = doc.get("no_fly", [])
    if not isinstance(nf, list):
        r.fail("[[no_fly]]", "must be an array of tables")
    for i, z in enumerate(nf):
        w = f"[[no_fly]] #{i + 1}"
        if not isinstance(z, dict):
            r.fail(w, "must be a table")
        nofly.append(
            NoFly(
                r.get(z, "x_km", w, float),
                r.get(z, "y_km", w, float),
                r.get(z, "radius_km", w, float, lo=0, lo_open=True),
                r.get(z, "top_km", w, float, lo=0, lo_open=True),
            )
        )

    al = r.table(doc, "algorithm", required=False)
    w = "[algorithm]"
    tau_min = r.get(al, "tau_min", w, float, default=0.1, lo=0, lo_open=True)
    tau_max = r.get(al, "tau_max", w, float, default=1.0, lo=0, lo_open=True)
    if tau_max <= tau_min:
        r.fail(f"{w} tau_max", f"= {tau_max} must be greater than tau_min = {tau_min}")
    grid = r.get(al, "grid_km", w, float, default=1.0, lo=0.05, hi=10)
    n_xy = ((xr[1] - xr[0]) / grid + 1) * ((yr[1] - yr[0]) / grid + 1)
    grid_z = r.get(al, "grid_z_km", w, float, default=min(grid, 0.25), lo=0.01, hi=10)
    n_nodes = n_xy * (zmax / grid_z + 1)
    if n_nodes > 400_000:
        r.fail(f"{w} grid_km", f"= {grid} with grid_z_km = {grid_z} gives {int(n_nodes)} lattice nodes; at most 400000")
    algo = Algorithm(
        name=r.get(al, "name", w, str, default="mmaco-de", choices=ALGORITHMS),
        ants=r.get(al, "ants", w, int, default=10, lo=1, hi=1000),
        iterations=r.get(al, "iterations", w, int, default=25, lo=1, hi=10000),
        alpha=r.get(al, "alpha", w, float, default=2.0, lo=0, hi=10),
        beta=r.get(al, "beta", w, float, default=3.0, lo=0, hi=10),
        rho=r.get(al, "rho", w, float, default=0.75, lo=0, hi=1, lo_open=True),
        q=r.get(al, "q", w, float, default=10.0, lo=0, lo_open=True),
        tau_min=tau_min,
        tau_max=tau_max,
        de_f=r.get(al, "de_f", w, float, default=0.5, lo=0, hi=2),
        de_cr=r.get(al, "de_cr", w, float, default=0.9, lo=0, hi=1),
        grid_km=grid,
        grid_z_km=grid_z,
        seed=r.get(al, "seed", w, int, default=0, lo=0, hi=2**63 - 1),
        colonies_per_vehicle=r.get(al, "colonies_per_vehicle", w, int, default=0, lo=0, hi=16),
        separation_weight=r.get(al, "separation_weight", w, float, default=10.0, lo=0),
        max_repairs=r.get(al, "max_repairs", w, int, default=10, lo=0, hi=20),
        heuristic=r.get(al, "heuristic", w, str, default="cost-to-go", choices=HEURISTICS),
        tau_init=r.get(al, "tau_init", w, str, default="max", choices=("max", "random")),
    )

    m = r.table(doc, "mission", required=False)
    w = "[mission]"
    ms = MissionSettings(
        firmware=r.get(m, "firmware", w, str, default="ardupilot", choices=FIRMWARES),
        frame=r.get(m, "frame", w, str, default="relative", choices=FRAMES),
        end=r.get(m, "end", w, str, default="loiter", choices=ENDS),
        takeoff_alt_m=r.get(m, "takeoff_alt_m", w, float, default=30.0, lo=1, hi=1000),
        max_items=r.get(m, "max_items", w, int, default=700, lo=3, hi=65535),
        loiter_radius_m=r.get(m, "loiter_radius_m", w, float, default=80.0, lo=0, hi=10_000),
        takeoff_pitch_deg=r.get(m, "takeoff_pitch_deg", w, float, default=15.0, lo=0, hi=45),
    )
    if ms.firmware == "px4" and ms.frame == "terrain":
        r.fail(f"{w} frame", "'terrain' (MAV_FRAME_GLOBAL_TERRAIN_ALT_INT) is not supported by PX4; use 'relative' or 'amsl'")

    vehicles = _vehicles(r, doc, airspace, terrain, cons)
    for i, v in enumerate(vehicles):
        for key in ("start_km", "goal_km"):
            x, y, z = getattr(v, key)
            for k, zone in enumerate(nofly):
                if math.hypot(x - zone.x_km, y - zone.y_km) < zone.radius_km and z < zone.top_km:
                    r.fail(f"[[vehicle]] #{i + 1} (sysid {v.sysid}) {key}",
                           f"= [{x:g}, {y:g}, {z:g}] is inside [[no_fly]] #{k + 1} (centre {zone.x_km:g}, "
                           f"{zone.y_km:g} km, radius {zone.radius_km:g} km, top {zone.top_km:g} km)")
    threats = _threats(r, doc, airspace)
    return Scenario(name, origin, airspace, terrain, tuple(vehicles), cons, tuple(nofly), algo, ms, source,
                    threats)


def _threats(r: _Reader, doc, airspace: Airspace) -> tuple[Threat, ...]:
    """[[threat]] tables: vertical cylinders known from known_s (s after take-off), moving at
    velocity_km_s (km/s) from then on, gone after until_s (see planner.replan)."""
    ts = doc.get("threat", [])
    if not isinstance(ts, list):
        r.fail("[[threat]]", "must be an array of tables")
    out = []
    for i, z in enumerate(ts):
        w = f"[[threat]] #{i + 1}"
        if not isinstance(z, dict):
            r.fail(w, "must be a table")
        ident = r.get(z, "name", w, str, default=f"threat {i + 1}")
        if not ident.strip() or len(ident) > 40:
            r.fail(f"{w} name", f"must be 1 to 40 characters, got {ident!r}")
        x = r.get(z, "x_km", w, float, lo=airspace.x_km[0], hi=airspace.x_km[1])
        y = r.get(z, "y_km", w, float, lo=airspace.y_km[0], hi=airspace.y_km[1])
        radius = r.get(z, "radius_km", w, float, lo=0, hi=100, lo_open=True)
        top = r.get(z, "top_km", w, float, lo=0, hi=20, lo_open=True)
        known = r.get(z, "known_s", w, float, lo=0, hi=86400)
        vel = r.vec(z, "velocity_km_s", w, 2, default=(0.0, 0.0))
        if math.hypot(*vel) > 0.5:
            r.fail(f"{w} velocity_km_s", f"= {list(vel)} is {math.hypot(*vel):g} km/s; at most 0.5 km/s is supported")
        until = r.get(z, "until_s", w, float, default=math.inf, lo=known, lo_open=True)
        out.append(Threat(ident, x, y, radius, top, known, vel, until))
    return tuple(out)


def _terrain(r: _Reader, doc, origin: Origin, airspace: Airspace):
    t = r.table(doc, "terrain")
    kind = r.get(t, "kind", "[terrain]", str, choices=("peaks", "grid"))
    hgt = kind == "grid" and str(t.get("file", "")).lower().endswith(".hgt")
    takes = ("kind", "peaks") if kind == "peaks" else ("kind", "file", "cell_km") if hgt else \
        ("kind", "file", "cell_km", "units", "reference", "origin_km")
    for key in t:  # a key of another kind of terrain would be silently ignored
        if key not in takes:
            what = "an SRTM .hgt grid" if hgt else f"kind = {kind!r}"
            r.fail(f"[terrain] {key}", f"is not used with {what} (it takes {', '.join(takes)})")
    if kind == "peaks":
        peaks = t.get("peaks")
        if not isinstance(peaks, list):
            r.fail("[terrain] peaks", "missing: a list of {x_km, y_km, height_km, sx_km, sy_km} tables")
        out = []
        for i, p in enumerate(peaks):
            w = f"[terrain] peaks #{i + 1}"
            if not isinstance(p, dict):
                r.fail(w, "must be a table {x_km, y_km, height_km, sx_km, sy_km}")
            out.append(
                Peak(
                    r.get(p, "x_km", w, float),
                    r.get(p, "y_km", w, float),
                    r.get(p, "height_km", w, float, lo=0, hi=20),
                    r.get(p, "sx_km", w, float, lo=0, lo_open=True),
                    r.get(p, "sy_km", w, float, lo=0, lo_open=True),
                )
            )
        return PeaksTerrain(tuple(out))
    # grid
    fname = r.get(t, "file", "[terrain]", str)
    base = os.path.dirname(os.path.abspath(r.path)) if os.path.exists(r.path) else os.getcwd()
    fpath = fname if os.path.isabs(fname) else os.path.join(base, fname)
    if not os.path.exists(fpath):
        r.fail("[terrain] file", f"{fname!r}: no such file")
    if fpath.lower().endswith(".hgt"):
        cell = r.get(t, "cell_km", "[terrain]", float, default=0.03, lo=0.005, hi=10)
        try:
            return hgt_to_local_grid(
                fpath, origin.lat_deg, origin.lon_deg, origin.alt_m, airspace.x_km, airspace.y_km, cell
            )
        except (ValueError, OSError) as e:
            r.fail("[terrain] file", str(e))
    if not fpath.lower().endswith(".npy"):
        r.fail("[terrain] file", f"{fname!r}: a height grid is a .npy array or an SRTM .hgt tile")
    cell = r.get(t, "cell_km", "[terrain]", float, lo=0.001, hi=100)
    units = r.get(t, "units", "[terrain]", str, default="m", choices=("m", "km"))
    ref = r.get(t, "reference", "[terrain]", str, default="datum", choices=("datum", "amsl"))
    org = r.vec(t, "origin_km", "[terrain]", 2, default=(airspace.x_km[0], airspace.y_km[0]))
    try:
        h = np.load(fpath, allow_pickle=False)
    except Exception as e:  # numpy raises several types for a bad file
        r.fail("[terrain] file", f"{fname!r}: cannot read as .npy: {e}")
    if h.ndim != 2 or min(h.shape) < 2 or not np.issubdtype(h.dtype, np.number):
        r.fail("[terrain] file", f"{fname!r}: must be a 2-D numeric array [row = y, column = x], got shape {h.shape}")
    h = h.astype(float)
    if not np.all(np.isfinite(h)):
        r.fail("[terrain] file", f"{fname!r}: holds NaN or infinite heights")
    if units == "m":
        h = h / 1000.0
    if ref == "amsl":
        h = h - origin.alt_m / 1000.0
    return GridTerrain(h, org[0], org[1], cell, source=fpath)


def _vehicles(r: _Reader, doc, airspace: Airspace, terrain, cons: Constraints):
    vs = doc.get("vehicle")
    if not isinstance(vs, list) or not vs:
        r.fail("[[vehicle]]", "missing: at least one [[vehicle]] table")
    out = []
    seen = set()
    tol = 0.001  # 1 m: a start or goal may sit this far under the terrain model (rounding)
    for i, v in enumerate(vs):
        w = f"[[vehicle]] #{i + 1}"
        if not isinstance(v, dict):
            r.fail(w, "must be a table")
        sysid = r.get(v, "sysid", w, int, lo=1, hi=254)
        if sysid in seen:
            r.fail(f"{w} sysid", f"= {sysid} is used by another vehicle; system ids must be unique")
        seen.add(sysid)
        w = f"[[vehicle]] sysid {sysid}"
        pts = {}
        for key in ("start_km", "goal_km"):
            p = r.vec(v, key, w, 3)
            x, y, z = p
            if not (airspace.x_km[0] <= x <= airspace.x_km[1] and airspace.y_km[0] <= y <= airspace.y_km[1]):
                r.fail(
                    f"{w} {key}",
                    f"= {list(p)} is outside the airspace x {list(airspace.x_km)}, y {list(airspace.y_km)} km",
                )
            if z > airspace.z_max_km:
                r.fail(f"{w} {key}", f"altitude {z} km is above z_max_km = {airspace.z_max_km}")
            ground = float(terrain.height_km(x, y))
            if z < ground - tol:
                r.fail(f"{w} {key}", f"altitude {z} km is {1000 * (ground - z):.0f} m under the terrain ({ground:.3f} km)")
            if ground + cons.clearance_km > airspace.z_max_km:
                r.fail(f"{w} {key}", f"terrain {ground:.3f} km + clearance {cons.clearance_km} km is above z_max_km")
            pts[key] = p
        vmin = r.get(v, "min_speed_m_s", w, float, lo=0, hi=200, lo_open=True)
        vmax = r.get(v, "max_speed_m_s", w, float, lo=0, hi=200, lo_open=True)
        cruise = r.get(v, "cruise_speed_m_s", w, float, lo=0, hi=200, lo_open=True)
        if not vmin <= cruise <= vmax:
            r.fail(f"{w} cruise_speed_m_s", f"= {cruise} must lie in [min_speed_m_s, max_speed_m_s] = [{vmin}, {vmax}]")
        # floors, not just > 0: a bank of 1e-300 deg gives a turn radius of 1e300 m, a climb rate of
        # 1e-300 m/s overflowed the planner (OverflowError, found by probing the ranges)
        bank = r.get(v, "max_bank_deg", w, float, default=30.0, lo=1, hi=80)
        climb = r.get(v, "max_climb_m_s", w, float, default=5.0, lo=0.1, hi=50)
        descent = r.get(v, "max_descent_m_s", w, float, default=climb, lo=0.1, hi=50)
        kind = r.get(v, "type", w, str, default="plane", choices=VEHICLE_TYPES)
        if math.dist(pts["start_km"], pts["goal_km"]) < 1e-6:
            r.fail(f"{w} goal_km", "is the same point as start_km")
        out.append(Vehicle(sysid, pts["start_km"], pts["goal_km"], cruise, vmin, vmax, bank, climb, descent, kind))
    return out
