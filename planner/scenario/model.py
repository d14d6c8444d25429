"""The scenario's data and the declaration of its tables: one frozen dataclass per table, whose
fields are the table's keys, with their types, ranges, defaults, meanings and cross-key rules.

The same classes are the data the planner and the ground station read (``scenario.vehicles[i]
.cruise_speed_m_s``) and the schema pydantic validates a file's tables against
(``planner.scenario.load``): each default is written once, here. Plain dataclasses, not pydantic
ones, so building or ``dataclasses.replace``-ing one in the planner costs and checks nothing.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

from ..keys import Bound, DefaultFrom, Integer, Number, Rule, Table, Vec, key
from ..replan_threat import Threat
from ..terrain import GridTerrain, PeaksTerrain

ALGORITHMS = ("mmaco-de", "mmaco", "aco")
HEURISTICS = ("cost-to-go", "distance")  # eta: backward lattice distance [choice], or eq. (8)
TAU_INITS = ("max", "random")
FIRMWARES = ("ardupilot", "px4")
FRAMES = ("relative", "amsl", "terrain")
ENDS = ("loiter", "land", "none")
SPEEDS = ("one", "per-leg")
VEHICLE_TYPES = ("plane", "copter")
MAX_LATTICE_NODES = 400_000
MAX_SPAN_KM = 500

_CHECKED = {"validate_default": True}  # a rule joining keys holds for the default too (tau_max = 1 > tau_min)


@dataclass(frozen=True)
class Origin(Table):
    """Geodetic position of local (0, 0, 0): latitude/longitude in degrees, altitude AMSL in m."""

    lat_deg: Annotated[Number, key("latitude (WGS84) of local (0, 0, 0)", ge=-90, le=90)]
    lon_deg: Annotated[Number, key("longitude of local (0, 0, 0)", ge=-180, le=180)]
    alt_m: Annotated[Number, key("altitude AMSL of local (0, 0, 0); z is km above `alt_m`", ge=-500, le=9000)]


def _extent(r, known):
    if not r[1] > r[0]:
        return f"must be [min, max] with max > min, got {list(r)}"
    if r[1] - r[0] > MAX_SPAN_KM:
        return f"spans {r[1] - r[0]} km; at most {MAX_SPAN_KM} km is supported"
    return None


_EXTENT = Rule(f"max > min, max - min <= {MAX_SPAN_KM}", _extent)
_RANGE_KM = Vec("min", "max")
_POINT_KM = Vec("x", "y", "z")


@dataclass(frozen=True)
class Airspace(Table):
    x_km: Annotated[_RANGE_KM, key("east bounds"), _EXTENT]
    y_km: Annotated[_RANGE_KM, key("north bounds"), _EXTENT]
    z_max_km: Annotated[Number, key("ceiling", gt=0, le=20)]


def _sysid_unique(sysid, known):
    if sysid in known["sysids"]:
        return f"= {sysid} is used by another vehicle; system ids must be unique"
    return None


def _reachable(p, known):
    """A start or goal inside the airspace, under its ceiling, at most 1 m under the terrain
    (rounding), where terrain + clearance is below the ceiling."""
    a, terrain, clearance = known["airspace"], known["terrain"], known["clearance_km"]
    x, y, z = p
    if not (a.x_km[0] <= x <= a.x_km[1] and a.y_km[0] <= y <= a.y_km[1]):
        return f"= {list(p)} is outside the airspace x {list(a.x_km)}, y {list(a.y_km)} km"
    if z > a.z_max_km:
        return f"altitude {z} km is above z_max_km = {a.z_max_km}"
    ground = float(terrain.height_km(x, y))
    if z < ground - 0.001:
        return f"altitude {z} km is {1000 * (ground - z):.0f} m under the terrain ({ground:.3f} km)"
    if ground + clearance > a.z_max_km:
        return f"terrain {ground:.3f} km + clearance {clearance} km is above z_max_km"
    return None


def _cruise_within(vmax, known):
    vmin, cruise = known["min_speed_m_s"], known["cruise_speed_m_s"]
    if not vmin <= cruise <= vmax:
        return f"= {cruise} must lie in [min_speed_m_s, max_speed_m_s] = [{vmin}, {vmax}]"
    return None


def _goal_not_start(_, known):
    return "is the same point as start_km" if math.dist(known["start_km"], known["goal_km"]) < 1e-6 else None


_REACHABLE = Rule("see below", _reachable)
_SPEED = Annotated[Number, key("", gt=0, le=200)]


@dataclass(frozen=True)
class Vehicle(Table):
    """One UAV: MAVLink system id, start and goal (km), speed limits (m/s), bank limit (deg),
    climb and descent limits (m/s), and its ``type``: "plane" (fixed wing: take-off climb-out,
    loiter at the end) or "copter" (multirotor: vertical take-off, hover or land at the end)."""

    sysid: Annotated[Integer, key("MAVLink system id", ge=1, le=254), Rule("unique", _sysid_unique)]
    start_km: Annotated[_POINT_KM, key("the start"), _REACHABLE]
    goal_km: Annotated[_POINT_KM, key("the goal"), _REACHABLE]
    cruise_speed_m_s: Annotated[_SPEED, key("preferred speed: the common flight time T minimises the deviation "
                                            "from it")]
    min_speed_m_s: Annotated[_SPEED, key("lowest commanded speed")]
    max_speed_m_s: Annotated[_SPEED, key("highest commanded speed"),
                             Rule("in [`min_speed_m_s`, `max_speed_m_s`]", _cruise_within, key="cruise_speed_m_s")]
    # floors, not just > 0: a bank of 1e-300 deg gives a turn radius of 1e300 m, a climb rate of
    # 1e-300 m/s overflowed the planner (OverflowError, found by probing the ranges)
    max_bank_deg: Annotated[Number, key("bank limit: turn radius v^2 / (g tan bank) for acceptance radii and the "
                                        "mock's flight", ge=1, le=80)] = 30.0
    max_climb_m_s: Annotated[Number, key("climb-rate limit: the planner keeps every leg within it at the top speed; "
                                         "the mission check at the commanded speed", ge=0.1, le=50)] = 5.0
    max_descent_m_s: Annotated[Number, key("descent-rate limit, kept like the climb limit (a copter descends slower "
                                           "than it climbs: ArduCopter's WPNAV_SPEED_DN 1.5 m/s against "
                                           "WPNAV_SPEED_UP 2.5 m/s)", ge=0.1, le=50),
                               DefaultFrom("max_climb_m_s")] = 5.0
    type: Annotated[Literal[VEHICLE_TYPES], key(
        '`"plane"`: fixed wing (take-off with a climb-out, airspeed, loiter at the goal); `"copter"`: multirotor '
        "(vertical take-off, ground speed, hover or land at the goal). See [Vehicle types and their limits]"
        "(missions.md#vehicle-types-and-their-limits)", **_CHECKED),
        Rule("not the start", _goal_not_start, key="goal_km")] = "plane"
    endurance_s: Annotated[Number, key("how long it can fly (s): a plan whose flight, holds included, is longer is "
                                       "refused, naming the closest plan that fits (no limit when left out)",
                                       gt=0)] = math.inf


def _final_within_safe(d, known):
    if d > known["safe_distance_km"]:
        return f"= {d} must not exceed safe_distance_km = {known['safe_distance_km']}"
    return None


@dataclass(frozen=True)
class Constraints(Table):
    """Flight and cooperation limits: clearance, turn (eq. 18), segment (eq. 17), D and d (eq. 2)."""

    clearance_km: Annotated[Number, key("minimum height above terrain"), Bound(0, "z_max_km", hi_open=True)] = 0.1
    max_turn_deg: Annotated[Number, key("eq. (18): maximum angle between consecutive legs", gt=0, le=180)] = 60.0
    # at least the finest lattice spacing: paths are split into legs this long (1e-300 never ended)
    max_segment_km: Annotated[Number, key("eq. (17): L_max (paths are split into legs at most this long; 0.05 km "
                                          "is the finest lattice spacing)", ge=0.05)] = 2.0
    safe_distance_km: Annotated[Number, key("eq. (2): D", ge=0)] = 1.0
    final_safe_distance_km: Annotated[Number, key("eq. (2): d", ge=0, **_CHECKED),
                                      Rule("at most `safe_distance_km`", _final_within_safe)] = 0.2
    final_phase_fraction: Annotated[Number, key("T_lm / T: d_ss switches from D to d", ge=0, le=1)] = 0.85
    schedule_tolerance_s: Annotated[Number, key(
        "the schedule margin: every pair keeps d_ss(t) while any one vehicle is up to this many seconds ahead of "
        "or behind its whole schedule (T_lm stays the planned one)", ge=0, le=600)] = 30.0


@dataclass(frozen=True)
class Environment(Table):
    """The air the vehicles fly in: a steady wind (m/s, the compass direction it blows from, deg)
    and gusts up to ``gust_m_s`` above it (planner.wind)."""

    wind_speed_m_s: Annotated[Number, key("steady wind speed", ge=0, le=60)] = 0.0
    wind_from_deg: Annotated[Number, key("the compass direction the wind blows from (0 north, 90 east)", ge=0,
                                         le=360)] = 0.0
    gust_m_s: Annotated[Number, key("gusts reach this much above `wind_speed_m_s`: every leg must be flyable in "
                                    "them and a plane's turns are judged at them", ge=0, le=40)] = 0.0


@dataclass(frozen=True)
class NoFly(Table):
    """Vertical cylinder from the ground up to ``top_km`` (km above datum)."""

    x_km: Annotated[Number, key("centre, east")]
    y_km: Annotated[Number, key("centre, north")]
    radius_km: Annotated[Number, key("radius", gt=0)]
    top_km: Annotated[Number, key("the cylinder reaches from the ground up to this altitude", gt=0)]


@dataclass(frozen=True)
class Rally(Table):
    """A rally point: where a vehicle in RTL goes instead of home when it is the nearer (ArduPilot's
    MAV_MISSION_TYPE_RALLY), at ``alt_m`` above home."""

    x_km: Annotated[Number, key("east"), Bound(within="x_km")]
    y_km: Annotated[Number, key("north"), Bound(within="y_km")]
    alt_m: Annotated[Number, key("the altitude above home a vehicle returns to it at (ArduPilot keeps whole metres)",
                                 ge=0, le=32767)] = 50.0


def _tau_order(tau_max, known):
    if tau_max <= known["tau_min"]:
        return f"= {tau_max} must be greater than tau_min = {known['tau_min']}"
    return None


def _lattice_size(grid_z, known):
    a, grid = known["airspace"], known["grid_km"]
    n_xy = ((a.x_km[1] - a.x_km[0]) / grid + 1) * ((a.y_km[1] - a.y_km[0]) / grid + 1)
    n = n_xy * (a.z_max_km / grid_z + 1)
    if n > MAX_LATTICE_NODES:
        return f"= {grid} with grid_z_km = {grid_z} gives {int(n)} lattice nodes; at most {MAX_LATTICE_NODES}"
    return None


_PAPER = " (paper default)"


@dataclass(frozen=True)
class Algorithm(Table):
    """Planner settings; the paper's values are the defaults (alpha..tau_max, m = 10, Nc_max = 25).

    ``de_f``/``de_cr`` are our choice (the paper does not give them).  ``grid_km`` is the lattice
    spacing in x and y, ``grid_z_km`` in z.  ``colonies_per_vehicle = 0`` means "enough that there
    are at least three colonies" (DE mutation, eq. 14, needs three distinct matrices).
    """

    name: Annotated[Literal[ALGORITHMS], key("the algorithm (see [the planner](planner.md))")] = "mmaco-de"
    ants: Annotated[Integer, key("m, ants per colony", ge=1, le=1000)] = 10
    iterations: Annotated[Integer, key("Nc_max", ge=1, le=10000)] = 25
    alpha: Annotated[Number, key("eq. (6): weight of the pheromone" + _PAPER, ge=0, le=10)] = 2.0
    beta: Annotated[Number, key("eq. (6): weight of the heuristic" + _PAPER, ge=0, le=10)] = 3.0
    rho: Annotated[Number, key("eqs. (9), (12): evaporation" + _PAPER, gt=0, le=1)] = 0.75
    q: Annotated[Number, key("eqs. (10)-(11): deposit Q" + _PAPER, gt=0)] = 10.0
    tau_min: Annotated[Number, key("eq. (13): lower pheromone bound" + _PAPER, gt=0)] = 0.1
    tau_max: Annotated[Number, key("eq. (13): upper pheromone bound" + _PAPER, gt=0, **_CHECKED),
                       Rule("greater than `tau_min`", _tau_order)] = 1.0
    de_f: Annotated[Number, key("DE F, eq. (14) (the paper gives none)", ge=0, le=2)] = 0.5
    de_cr: Annotated[Number, key("DE CR, eq. (15) (the paper gives none)", ge=0, le=1)] = 0.9
    grid_km: Annotated[Number, key("lattice spacing in x/y", ge=0.05, le=10)] = 1.0
    grid_z_km: Annotated[Number, key("lattice spacing in z", ge=0.01, le=10, **_CHECKED),
                         DefaultFrom("grid_km", smaller=True),
                         Rule(f"at most {MAX_LATTICE_NODES} lattice nodes", _lattice_size,
                              key="grid_km")] = 0.25
    seed: Annotated[Integer, key("the one seed every random draw flows from", ge=0, le=2**63 - 1)] = 0
    colonies_per_vehicle: Annotated[Integer, key("0 = enough for three colonies in all", ge=0, le=16)] = 0
    separation_weight: Annotated[Number, key("weight of the separation shortfall in the route cost J", ge=0)] = 10.0
    max_repairs: Annotated[Integer, key("conflict re-plans", ge=0, le=20)] = 10
    heuristic: Annotated[Literal[HEURISTICS], key(
        '`"cost-to-go"`: backward shortest lattice distance to the goal (**[choice]**); `"distance"`: eq. (8), '
        "1/d(b, goal)")] = "cost-to-go"
    tau_init: Annotated[Literal[TAU_INITS], key(
        '`"max"`: every colony\'s pheromone starts at tau_max (the paper); `"random"` (**[choice]**): uniform in '
        "[tau_min, tau_max] per entry, so the colonies differ from the first iteration and DE has something to "
        "combine")] = "max"


def _frame_for_firmware(frame, known):
    if known["firmware"] == "px4" and frame == "terrain":
        return "'terrain' (MAV_FRAME_GLOBAL_TERRAIN_ALT_INT) is not supported by PX4; use 'relative' or 'amsl'"
    return None


@dataclass(frozen=True)
class MissionSettings(Table):
    """How paths become MAVLink missions (see gcs.mission.build): firmware, altitude frame, end item,
    take-off altitude (m) and, for planes, the take-off pitch (deg, NAV_TAKEOFF param1)."""

    firmware: Annotated[Literal[FIRMWARES], key("ArduPilot: seq 0 is the home item; PX4: no home item")] = "ardupilot"
    frame: Annotated[Literal[FRAMES], key("altitude frame of the positional items"),
                     Rule('not `"terrain"` with `"px4"`', _frame_for_firmware)] = "relative"
    end: Annotated[Literal[ENDS], key("the item after the goal")] = "loiter"
    takeoff_alt_m: Annotated[Number, key("the take-off climbs at least this high above home", ge=1, le=1000)] = 30.0
    max_items: Annotated[Integer, key("most items one vehicle's mission may hold", ge=3, le=65535)] = 700
    loiter_radius_m: Annotated[Number, key("radius of a plane's final loiter; never below its turn radius",
                                           ge=0, le=10_000)] = 80.0
    takeoff_pitch_deg: Annotated[Number, key("a plane's NAV_TAKEOFF param1: the minimum pitch of its climb-out",
                                             ge=0, le=45)] = 15.0
    speeds: Annotated[Literal[SPEEDS], key(
        '"one": each vehicle commands one speed after its hold (a plane its airspeed, a copter its ground '
        'speed); "per-leg": a speed per run of about 1 km where one speed would force a hold or a later '
        'arrival (a DO_CHANGE_SPEED between legs)')] = "one"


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
    environment: Environment = field(default_factory=Environment)
    rally: tuple[Rally, ...] = ()  # [[rally]]: the vehicles' rally points (gcs upload)

    def vehicle(self, sysid: int) -> Vehicle:
        for v in self.vehicles:
            if v.sysid == sysid:
                return v
        raise KeyError(sysid)

    def replace(self, **changes) -> "Scenario":
        """A copy with some fields changed; ``algorithm=dict(...)`` updates single settings."""
        if isinstance(changes.get("algorithm"), dict):
            changes["algorithm"] = dataclasses.replace(self.algorithm, **changes["algorithm"])
        for name in ("constraints", "environment", "mission"):
            if isinstance(changes.get(name), dict):
                changes[name] = dataclasses.replace(getattr(self, name), **changes[name])
        return dataclasses.replace(self, **changes)
