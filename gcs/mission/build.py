"""Plans to missions: each vehicle's path (local km) becomes the MAVLink mission it flies.

``build_missions(plan, scenario) -> {sysid: Mission}`` turns every :class:`VehiclePlan` into
``MissionItem``s (exactly the fields of MISSION_ITEM_INT) and checks the flight limits on what
the vehicle will actually fly *before* anything is written or sent; a violation raises
:class:`MissionError` with one line naming the vehicle, the item and the limit.

Geodesy (pymap3d, WGS84): local x east / y north (km) -> latitude/longitude with
``enu2geodetic(1000 x, 1000 y, 0, origin)``; altitudes are not ENU "up" but height above the
datum, as in the planner and the terrain model: ``AMSL_m = origin.alt_m + 1000 z_km``.  This is
the same convention ``planner.terrain.hgt_to_local_grid`` uses to put SRTM heights on the grid.

The item sequence of one vehicle (``[mission]`` table of the scenario, ``[[vehicle]] type``):

====  ==========================  =============================================================
seq   command                     contents
====  ==========================  =============================================================
0     NAV_WAYPOINT (home)         ArduPilot only; frame GLOBAL_INT, altitude AMSL of the home
..    NAV_TAKEOFF                 only when the path starts with a take-off.  Copter: vertical
                                  climb (param1 0).  Plane: param1 = ``takeoff_pitch_deg``; it
                                  climbs out along its heading (the first leg's), so the climb
                                  at ``max_climb_m_s`` must end on the first leg
..    DO_CHANGE_SPEED             param2 = the plan's speed (m/s); param1 = SPEED_TYPE_AIRSPEED
                                  for a plane (ArduPlane takes a ground speed only as a minimum),
                                  SPEED_TYPE_GROUNDSPEED for a copter
..    NAV_LOITER_TIME             only with a start delay (``VehiclePlan.start_delay_s`` > 0): the
                                  hold at the top of the take-off (or at the airborne start),
                                  param1 = the delay in whole seconds; param3 = 1 (ArduPilot keeps
                                  only the direction, the radius is WP_LOITER_RAD) or, on PX4,
                                  a plane's loiter radius; then the path at the plan's speed
..    NAV_WAYPOINT x N            the path's points, param2 = acceptance radius = turn radius
..    (the last NAV_WAYPOINT)     the goal
..    NAV_LOITER_UNLIM / NAV_LAND ``end = "loiter"``: plane circles at radius param3 =
                                  max(``loiter_radius_m``, its turn radius), copter hovers (0);
                                  ``"land"``: NAV_LAND; ``"none"``: nothing (a copter hovers at
                                  the goal, ArduPlane flies home: RTL at the end of a mission)
====  ==========================  =============================================================

Home and the relative frame: a vehicle's *home* is its start point when the path starts with a
take-off (the start sits on the ground), else the terrain under the start.  ``home_z_km`` is that
point's local z; ``frame = "relative"`` items carry ``z = 1000 (z_km - home_z_km)`` metres,
``"amsl"`` items ``origin.alt_m + 1000 z_km``, and ``"terrain"`` items ``1000 (z_km -
terrain(x, y))`` at the item's position.  The ArduPilot home item carries ``origin.alt_m + 1000
home_z_km`` (AMSL) in MAV_FRAME_GLOBAL_INT whatever the mission's frame.

All params and ``z`` are rounded to float32, as MISSION_ITEM_INT carries them, so a mission
survives a MAVLink pack/unpack unchanged.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
import pymap3d
# the v20 dialect module directly, not mavutil: importing mavutil first would fix its wire
# protocol before gcs.link.connection selects MAVLink 2 (the enums are the same in every dialect)
from pymavlink.dialects.v20 import common as mavlink2

from planner.result import PlanResult, VehiclePlan
from planner.scenario import Scenario, Vehicle

from .items import Mission, MissionItem

MAV = mavlink2
G_M_S2 = 9.80665  # standard gravity, m/s^2

#: ``[mission] frame`` -> the MAV_FRAME of the positional items
FRAMES = {
    "relative": MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    "amsl": MAV.MAV_FRAME_GLOBAL_INT,
    "terrain": MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
}

_SEGMENT_SLACK_KM = 5e-5  # 5 cm: the degE7 rounding (about 1 cm) of the items' positions
_LAT_E7_MAX = 900_000_000
_LON_E7_MAX = 1_800_000_000


class MissionError(ValueError):
    """A plan that cannot become a safe mission.  ``str(e)`` is one line naming vehicle, item, limit.

    ``sysid``, ``seq`` (None when no item is concerned) and ``limit`` (a short key: ``z_max``,
    ``clearance``, ``turn``, ``turn_radius``, ``segment``, ``speed``, ``latlon``, ``max_items``,
    ``takeoff``, ``plan``) say what failed; ``violations`` lists every violation found for that
    vehicle, the first of which is the message.
    """

    def __init__(self, message: str, *, sysid: int | None = None, seq: int | None = None,
                 limit: str = "", violations: tuple["MissionError", ...] = ()):
        super().__init__(message)
        self.sysid = sysid
        self.seq = seq
        self.limit = limit
        self.violations = violations or (self,)


def f32(v: float) -> float:
    """``v`` rounded to the nearest float32 (what MAVLink carries), back as a Python float."""
    return float(np.float32(v))


def command_name(command: int) -> str:
    """``16 -> "NAV_WAYPOINT"`` (the MAV_CMD name without its prefix)."""
    e = MAV.enums["MAV_CMD"].get(command)
    return e.name.removeprefix("MAV_CMD_") if e is not None else f"MAV_CMD {command}"


def turn_radius_m(speed_m_s: float, bank_deg: float) -> float:
    """Radius (m) of a level coordinated turn at ``speed_m_s`` and bank ``bank_deg``: v^2 / (g tan(bank))."""
    return speed_m_s**2 / (G_M_S2 * math.tan(math.radians(bank_deg)))


def local_to_latlon_e7(x_km, y_km, origin) -> tuple[np.ndarray, np.ndarray]:
    """Local (x east, y north) km -> (lat, lon) in degE7 integers (int64 arrays), WGS84 by pymap3d.

    Longitude is wrapped into [-180, 180).  Non-finite input stays out: the caller checks first.
    """
    x = np.asarray(x_km, float) * 1000.0
    y = np.asarray(y_km, float) * 1000.0
    lat, lon, _ = pymap3d.enu2geodetic(x, y, np.zeros_like(x), origin.lat_deg, origin.lon_deg, origin.alt_m)
    lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0
    return np.rint(np.asarray(lat) * 1e7).astype(np.int64), np.rint(lon * 1e7).astype(np.int64)


def latlon_e7_to_local(lat_e7, lon_e7, origin) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`local_to_latlon_e7`: degE7 -> local (x, y) km (exact to the degE7 step, ~1 cm).

    The forward map puts points on the ENU plane (up = 0), whose geodetic height grows with the
    distance from the origin; two fixed-point steps find that height so the inverse lands on it.
    """
    lat = np.asarray(lat_e7, float) / 1e7
    lon = np.asarray(lon_e7, float) / 1e7
    h = np.full_like(lat, origin.alt_m)
    for _ in range(3):
        e, n, u = pymap3d.geodetic2enu(lat, lon, h, origin.lat_deg, origin.lon_deg, origin.alt_m)
        h = h - np.asarray(u)
    return np.asarray(e) / 1000.0, np.asarray(n) / 1000.0


# --------------------------------------------------------------------------------------------
# the vehicle's home


def _ground_km(scenario: Scenario, x: float, y: float) -> float:
    return float(scenario.terrain.height_km(x, y))


def _starts_with_takeoff(path: np.ndarray, scenario: Scenario, tol_km: float) -> bool:
    x, y, z = path[0]
    return z <= _ground_km(scenario, x, y) + scenario.constraints.clearance_km + tol_km


def home_z_km(vp: VehiclePlan, scenario: Scenario, tolerance_m: float = 0.5) -> float:
    """Local z (km) of the vehicle's home: its start if the path takes off there, else the ground under it."""
    p = np.asarray(vp.path_km, float)
    if _starts_with_takeoff(p, scenario, tolerance_m / 1000.0):
        return float(p[0, 2])
    return _ground_km(scenario, p[0, 0], p[0, 1])


def mission_home(vp: VehiclePlan, scenario: Scenario, tolerance_m: float = 0.5) -> tuple[int, int, float]:
    """The vehicle's home as (lat degE7, lon degE7, altitude m AMSL): ArduPilot's item 0, a .plan's
    ``plannedHomePosition``, the reference of the relative frame."""
    p = np.asarray(vp.path_km, float)
    lat, lon = local_to_latlon_e7(p[0, 0], p[0, 1], scenario.origin)
    return int(lat), int(lon), f32(scenario.origin.alt_m + 1000.0 * home_z_km(vp, scenario, tolerance_m))


# --------------------------------------------------------------------------------------------
# building


@dataclass(frozen=True)
class _Step:
    kind: str  # home, takeoff, speed, waypoint, loiter, land
    command: int
    frame: int
    params: tuple[float, float, float, float]
    pos_km: tuple[float, float, float] | None  # local x, y, z (km) of a positional item


def build_missions(plan: PlanResult, scenario: Scenario, *, sample_m: float = 10.0,
                   tolerance_m: float = 0.5, allow_failed: bool = False) -> dict[int, Mission]:
    """One checked :class:`Mission` per vehicle of ``plan``, keyed by sysid (the plan's order).

    ``sample_m`` is the spacing (m) at which every leg and the loiter circle are checked against
    terrain + clearance and z_max; ``tolerance_m`` the slack of the altitude checks (m).  A failed
    plan (``success = False``) is refused unless ``allow_failed``.  Raises :class:`MissionError`.
    """
    if not plan.success and not allow_failed:
        raise MissionError(
            f"plan of {plan.scenario!r} failed ({plan.message}); refusing to build missions from it",
            limit="plan")
    planned = {vp.sysid for vp in plan.vehicles}
    for v in scenario.vehicles:
        if v.sysid not in planned:
            raise MissionError(f"vehicle {v.sysid}: the plan has no path for it", sysid=v.sysid, limit="plan")
    out: dict[int, Mission] = {}
    for vp in plan.vehicles:
        try:
            vehicle = scenario.vehicle(vp.sysid)
        except KeyError:
            raise MissionError(f"vehicle {vp.sysid}: in the plan but not in scenario {scenario.name!r}",
                               sysid=vp.sysid, limit="plan") from None
        out[vp.sysid] = build_mission(vp, vehicle, scenario, sample_m=sample_m, tolerance_m=tolerance_m)
    return out


def build_mission(vp: VehiclePlan, vehicle: Vehicle, scenario: Scenario, *, sample_m: float = 10.0,
                  tolerance_m: float = 0.5) -> Mission:
    """The checked mission of one vehicle (see :func:`build_missions` and the module docstring)."""
    steps = _steps(vp, vehicle, scenario, tolerance_m)
    items = _encode(steps, vp, vehicle, scenario, tolerance_m)
    problems = _check(steps, items, vp, vehicle, scenario, sample_m, tolerance_m)
    if problems:
        first = problems[0]
        more = f" (and {len(problems) - 1} more violations)" if len(problems) > 1 else ""
        raise MissionError(str(first) + more, sysid=first.sysid, seq=first.seq, limit=first.limit,
                           violations=tuple(problems))
    return Mission(vp.sysid, tuple(items))


def _steps(vp: VehiclePlan, vehicle: Vehicle, scenario: Scenario, tolerance_m: float) -> list[_Step]:
    sysid = vp.sysid
    ms = scenario.mission
    if ms.firmware == "px4" and ms.frame == "terrain":
        raise MissionError(f"vehicle {sysid}: [mission] frame 'terrain' (MAV_FRAME_GLOBAL_TERRAIN_ALT_INT) is "
                           "refused by PX4 (UNSUPPORTED_FRAME); use 'relative' or 'amsl'", sysid=sysid, limit="frame")
    p = np.asarray(vp.path_km, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise MissionError(f"vehicle {sysid}: path_km must be an (N >= 2, 3) array of km, got shape {p.shape}",
                           sysid=sysid, limit="plan")
    tol_km = tolerance_m / 1000.0
    clr = scenario.constraints.clearance_km
    frame = FRAMES[ms.frame]
    finite = bool(np.all(np.isfinite(p)))

    def same_xy(a, b):
        return math.hypot(a[0] - b[0], a[1] - b[1]) <= 1e-6

    takeoff = finite and _starts_with_takeoff(p, scenario, tol_km)
    first = 0
    if takeoff:
        if not same_xy(p[0], p[1]):
            g = _ground_km(scenario, p[0, 0], p[0, 1])
            raise MissionError(
                f"vehicle {sysid}: path starts on the ground (z {p[0, 2]:.4f} km <= terrain {g:.4f} + clearance "
                f"{clr} km) but path_km[1] is not directly above it: no vertical take-off leg",
                sysid=sysid, limit="takeoff")
        first = 2
    home_z = home_z_km(vp, scenario, tolerance_m) if finite else 0.0
    last = len(p) - 1
    landing = (finite and last - 1 >= first and same_xy(p[-1], p[-2])
               and p[-1, 2] <= _ground_km(scenario, p[-1, 0], p[-1, 1]) + clr + tol_km)
    if landing:
        last -= 1
    if last < first:
        raise MissionError(f"vehicle {sysid}: the path has no waypoint between its take-off and its landing",
                           sysid=sysid, limit="plan")

    steps: list[_Step] = []
    if ms.firmware == "ardupilot":
        steps.append(_Step("home", MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_GLOBAL_INT, (0.0, 0.0, 0.0, 0.0),
                           (p[0, 0], p[0, 1], home_z)))
    plane = vehicle.type == "plane"
    if takeoff:
        top = max(float(p[1, 2]), home_z + ms.takeoff_alt_m / 1000.0)
        # param1: minimum pitch (deg) of a plane's climb-out; a copter climbs vertically
        pitch = ms.takeoff_pitch_deg if plane else 0.0
        steps.append(_Step("takeoff", MAV.MAV_CMD_NAV_TAKEOFF, frame, (pitch, 0.0, 0.0, 0.0), (p[0, 0], p[0, 1], top)))
    # param1 speed type, param2 m/s, param3 throttle -1 = no change, param4 0 = absolute speed.
    # ArduPlane flies an airspeed (a ground speed only sets its minimum); in still air the plan's
    # ground speed is that airspeed.  ArduCopter takes the ground speed.
    kind = MAV.SPEED_TYPE_AIRSPEED if plane else MAV.SPEED_TYPE_GROUNDSPEED
    steps.append(_Step("speed", MAV.MAV_CMD_DO_CHANGE_SPEED, MAV.MAV_FRAME_MISSION,
                       (float(kind), float(vp.speed_m_s), -1.0, 0.0), None))
    speed = float(vp.speed_m_s)
    accept = turn_radius_m(speed, vehicle.max_bank_deg) if math.isfinite(speed) and speed > 0 else 0.0
    wps = [_Step("waypoint", MAV.MAV_CMD_NAV_WAYPOINT, frame, (0.0, accept, 0.0, 0.0), tuple(q))
           for q in p[first:last + 1]]  # param1 hold s, param2 acceptance m, param3 pass radius m, param4 yaw
    hold = _hold_step(vp, steps[-2] if takeoff else wps[0], plane, accept, ms)
    steps.extend(([hold] if hold and takeoff else []) + wps[:1] + ([hold] if hold and not takeoff else []) + wps[1:])
    goal = p[last]
    if ms.end == "loiter":
        # param3: radius m (positive: clockwise); a plane cannot circle tighter than its turn
        # radius, a copter hovers on the spot
        radius = float(math.ceil(max(ms.loiter_radius_m, accept))) if plane else 0.0
        steps.append(_Step("loiter", MAV.MAV_CMD_NAV_LOITER_UNLIM, frame, (0.0, 0.0, radius, 0.0),
                           tuple(goal)))
    elif ms.end == "land":
        if landing:
            where = tuple(p[-1])
        else:
            where = (goal[0], goal[1], _ground_km(scenario, goal[0], goal[1]) if finite else 0.0)
        # param1 abort altitude (0 = default), param2 precision-land mode (0 = off), param4 yaw
        steps.append(_Step("land", MAV.MAV_CMD_NAV_LAND, frame, (0.0, 0.0, 0.0, 0.0), where))
    return steps


def _hold_step(vp: VehiclePlan, at: _Step, plane: bool, accept_m: float, ms) -> _Step | None:
    """The plan's start delay (s) as a NAV_LOITER_TIME at ``at`` (the take-off top or the first
    waypoint, the plan's hold vertex), or None without a delay.  param1 whole seconds (what
    ArduPilot stores); param3 the direction +1 on ArduPilot (radius WP_LOITER_RAD), on PX4 the
    radius in m (a plane's loiter radius, 0 for a copter)."""
    delay = float(getattr(vp, "start_delay_s", 0.0))
    if not (math.isfinite(delay) and delay >= 0.5):
        return None
    radius = 1.0 if ms.firmware == "ardupilot" else (float(math.ceil(max(ms.loiter_radius_m, accept_m))) if plane else 0.0)
    return _Step("hold", MAV.MAV_CMD_NAV_LOITER_TIME, at.frame, (float(round(delay)), 0.0, radius, 0.0), at.pos_km)


def _alt_in_frame(frame: int, x: float, y: float, z_km: float, home_z: float, scenario: Scenario) -> float:
    """Item altitude (m) in ``frame`` of local point (x, y, z) km."""
    if frame == MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
        return 1000.0 * (z_km - home_z)
    if frame == MAV.MAV_FRAME_GLOBAL_INT:
        return scenario.origin.alt_m + 1000.0 * z_km
    if frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT:
        return 1000.0 * (z_km - _ground_km(scenario, x, y))
    raise ValueError(f"no altitude in frame {frame}")


def item_local_km(item: MissionItem, scenario: Scenario, home_z: float) -> tuple[float, float, float]:
    """Local (x, y, z) km of a positional item (degE7 + altitude in its frame); ``home_z`` in km.

    The inverse of the encoding, used by the limit checks so they judge what the vehicle flies.
    """
    x, y = latlon_e7_to_local(item.x, item.y, scenario.origin)
    x, y = float(x), float(y)
    if item.frame in (MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT):
        z = home_z + item.z / 1000.0
    elif item.frame in (MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_FRAME_GLOBAL):
        z = (item.z - scenario.origin.alt_m) / 1000.0
    elif item.frame in (MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT):
        z = _ground_km(scenario, x, y) + item.z / 1000.0
    else:
        raise ValueError(f"item {item.seq}: frame {item.frame} has no global position")
    return x, y, z


def _encode(steps, vp, vehicle, scenario, tolerance_m) -> list[MissionItem]:
    sysid = vp.sysid
    finite = bool(np.all(np.isfinite(np.asarray(vp.path_km, float))))
    home_z = home_z_km(vp, scenario, tolerance_m) if finite else 0.0
    items = []
    for seq, s in enumerate(steps):
        x = y = 0
        z = 0.0
        if s.pos_km is not None:
            px, py, pz = (float(c) for c in s.pos_km)
            name = command_name(s.command)
            if not all(math.isfinite(c) for c in (px, py, pz)):
                raise MissionError(
                    f"vehicle {sysid}: item {seq} ({name}): position ({px}, {py}, {pz}) km is not finite, so "
                    "no valid latitude/longitude (limit: lat in [-90, 90], lon in [-180, 180] deg)",
                    sysid=sysid, seq=seq, limit="latlon")
            lat, lon = local_to_latlon_e7(px, py, scenario.origin)
            x, y = int(lat), int(lon)
            if not (-_LAT_E7_MAX <= x <= _LAT_E7_MAX and -_LON_E7_MAX <= y <= _LON_E7_MAX):
                raise MissionError(
                    f"vehicle {sysid}: item {seq} ({name}): lat/lon {x / 1e7}, {y / 1e7} deg is invalid "
                    "(limit: lat in [-90, 90], lon in [-180, 180] deg)", sysid=sysid, seq=seq, limit="latlon")
            z = f32(_alt_in_frame(s.frame, px, py, pz, home_z, scenario))
        items.append(MissionItem(
            seq=seq, frame=s.frame, command=s.command, current=1 if seq == 0 else 0, autocontinue=1,
            param1=f32(s.params[0]), param2=f32(s.params[1]), param3=f32(s.params[2]), param4=f32(s.params[3]),
            x=x, y=y, z=z))
    return items


# --------------------------------------------------------------------------------------------
# limit checks


def _check(steps, items, vp, vehicle, scenario, sample_m, tolerance_m) -> list[MissionError]:
    sysid = vp.sysid
    ms = scenario.mission
    cons = scenario.constraints
    zmax = scenario.airspace.z_max_km
    alt0 = scenario.origin.alt_m
    tol_km = tolerance_m / 1000.0
    home_z = home_z_km(vp, scenario, tolerance_m)
    probs: list[MissionError] = []

    def fail(seq, limit, text):
        where = f"item {seq} ({command_name(items[seq].command)})" if seq is not None else "mission"
        probs.append(MissionError(f"vehicle {sysid}: {where}: {text}", sysid=sysid, seq=seq, limit=limit))

    # item count
    if len(items) > ms.max_items:
        fail(ms.max_items, "max_items",
             f"the mission has {len(items)} items, more than [mission] max_items = {ms.max_items}")

    # speed
    for it in items:
        if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED:
            v = it.param2
            if not (math.isfinite(v) and vehicle.min_speed_m_s - 1e-4 <= v <= vehicle.max_speed_m_s + 1e-4):
                fail(it.seq, "speed", f"speed {v:.2f} m/s is outside the vehicle's limits [min_speed_m_s, "
                     f"max_speed_m_s] = [{vehicle.min_speed_m_s}, {vehicle.max_speed_m_s}] m/s")
    speed = float(vp.speed_m_s)
    radius = turn_radius_m(speed, vehicle.max_bank_deg) if math.isfinite(speed) and speed > 0 else 0.0

    # positions as the vehicle will read them back from the items
    pos = {}
    for s, it in zip(steps, items):
        if s.pos_km is not None:
            pos[it.seq] = np.array(item_local_km(it, scenario, home_z))
    airborne = [it.seq for s, it in zip(steps, items) if s.kind in ("takeoff", "waypoint", "loiter", "hold")]

    def amsl(z_km):
        return alt0 + 1000.0 * z_km

    # altitude at every airborne item
    for seq in airborne:
        x, y, z = pos[seq]
        g = _ground_km(scenario, x, y)
        at = f"at ({x:.3f}, {y:.3f}) km"
        if z > zmax + tol_km:
            fail(seq, "z_max", f"altitude {amsl(z):.1f} m AMSL {at} is above z_max {amsl(zmax):.1f} m AMSL "
                 f"(limit: [airspace] z_max_km = {zmax})")
        if z < g + cons.clearance_km - tol_km:
            fail(seq, "clearance", f"altitude {amsl(z):.1f} m AMSL {at} is {1000 * (g + cons.clearance_km - z):.1f} m "
                 f"below terrain {amsl(g):.1f} m + clearance {1000 * cons.clearance_km:.0f} m "
                 f"(limit: [constraints] clearance_km = {cons.clearance_km})")

    # the cruise legs: take-off top and waypoints in flight order (climb and descent legs are vertical)
    chain = [it.seq for s, it in zip(steps, items) if s.kind in ("takeoff", "waypoint")]
    terrain_frame = items[chain[0]].frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT if chain else False
    for a, b in zip(chain, chain[1:]):
        pa, pb = pos[a], pos[b]
        leg = f"leg item {a} -> {b}"
        length = float(np.linalg.norm(pb - pa))
        if length <= 1e-9:
            fail(b, "segment", f"{leg} has zero length (the items coincide)")
            continue
        if length > cons.max_segment_km + _SEGMENT_SLACK_KM:
            fail(b, "segment", f"{leg} is {length:.3f} km long, more than max_segment_km = {cons.max_segment_km} "
                 "(eq. 17)")
        horiz_m = 1000.0 * math.hypot(*(pb[:2] - pa[:2]))
        climb_m = 1000.0 * abs(float(pb[2] - pa[2]))
        if horiz_m > 1e-6 and math.isfinite(speed) and speed > 0:
            # at the commanded ground speed the vehicle must climb or sink this leg within its limit
            rate = climb_m / horiz_m * speed
            up = pb[2] >= pa[2]
            lim, key = (vehicle.max_climb_m_s, "max_climb_m_s") if up else (vehicle.max_descent_m_s, "max_descent_m_s")
            if rate > lim + 1e-6:
                fail(b, "climb", f"{leg} {'climbs' if up else 'sinks'} {climb_m:.0f} m over {horiz_m:.0f} m: "
                     f"{rate:.1f} m/s at {speed:.1f} m/s, more than {key} = {lim}")
        n = max(2, int(math.ceil(horiz_m / sample_m)) + 1)
        t = np.linspace(0.0, 1.0, n)
        xs = pa[0] + t * (pb[0] - pa[0])
        ys = pa[1] + t * (pb[1] - pa[1])
        g = np.asarray(scenario.terrain.height_km(xs, ys), float)
        if terrain_frame:  # the firmware holds a linearly varying height above the terrain
            ha = items[a].z / 1000.0
            hb = items[b].z / 1000.0
            zs = g + ha + t * (hb - ha)
        else:
            zs = pa[2] + t * (pb[2] - pa[2])
        _profile(fail, b, leg, xs, ys, zs, g, zmax, cons.clearance_km, tol_km, amsl, t * length)

    to = next((it.seq for s, it in zip(steps, items) if s.kind == "takeoff"), None)
    if vehicle.type == "plane" and to is not None:
        _check_climb_out(fail, to, pos, chain, home_z, vehicle, scenario, speed, radius, tol_km, amsl)

    # the loiter circle
    lo = next((it.seq for s, it in zip(steps, items) if s.kind == "loiter"), None)
    loiter_m = items[lo].param3 if lo is not None else 0.0
    if lo is not None and loiter_m > 0:
        cx, cy, cz = pos[lo]
        r_km = loiter_m / 1000.0
        n = max(36, int(math.ceil(2 * math.pi * loiter_m / sample_m)))
        ang = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        xs = cx + r_km * np.sin(ang)
        ys = cy + r_km * np.cos(ang)
        g = np.asarray(scenario.terrain.height_km(xs, ys), float)
        zs = g + items[lo].z / 1000.0 if items[lo].frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT else np.full(n, cz)
        _profile(fail, lo, f"loiter circle of radius {loiter_m:.0f} m", xs, ys, zs, g, zmax,
                 cons.clearance_km, tol_km, amsl, None)

    # turns (eq. 18) and whether the turn radius fits the legs; the take-off top is exempt (its
    # incoming leg is the vertical climb)
    kinds = {it.seq: s.kind for s, it in zip(steps, items)}
    theta = {seq: 0.0 for seq in chain}
    for i in range(1, len(chain) - 1):
        prev, here, nxt = chain[i - 1], chain[i], chain[i + 1]
        u = pos[here] - pos[prev]
        w = pos[nxt] - pos[here]
        nu, nw = np.linalg.norm(u), np.linalg.norm(w)
        if nu <= 1e-9 or nw <= 1e-9 or kinds[here] == "takeoff":
            continue
        ang = math.degrees(math.acos(float(np.clip(np.dot(u, w) / (nu * nw), -1.0, 1.0))))
        theta[here] = ang
        if ang > cons.max_turn_deg + 1e-6:
            fail(here, "turn", f"turn of {ang:.1f} deg between legs item {prev} -> {here} -> {nxt} is more than "
                 f"max_turn_deg = {cons.max_turn_deg} (eq. 18)")
    for a, b in zip(chain, chain[1:]):
        length_m = 1000.0 * float(np.linalg.norm(pos[b] - pos[a]))
        if length_m <= 1e-6:
            continue
        need = radius * (math.tan(math.radians(min(theta[a], 179.0)) / 2) + math.tan(math.radians(min(theta[b], 179.0)) / 2))
        if need > length_m + 1e-6:
            fail(b, "turn_radius", f"leg item {a} -> {b} is {length_m:.1f} m long but the turns at its ends "
                 f"({theta[a]:.1f} and {theta[b]:.1f} deg) need {need:.1f} m at turn radius {radius:.1f} m "
                 f"(speed {speed:.1f} m/s, max_bank_deg = {vehicle.max_bank_deg})")
        elif length_m <= radius:
            fail(b, "turn_radius", f"leg item {a} -> {b} is {length_m:.1f} m long, not longer than the acceptance "
                 f"radius = turn radius {radius:.1f} m (speed {speed:.1f} m/s, max_bank_deg = {vehicle.max_bank_deg})")
    return probs


def _check_climb_out(fail, to, pos, chain, home_z, vehicle, scenario, speed, radius, tol_km, amsl):
    """A plane's take-off (item ``to``): it climbs along its heading (the first leg's) at
    ``max_climb_m_s`` and the plan's speed (m/s), so the climb must end, with room for a turn of
    ``radius`` m, within the first leg, and stay above the terrain on the way up."""
    nxt = next((c for c in chain if c != to), None)
    if nxt is None or not (math.isfinite(speed) and speed > 0):
        return
    home = np.array([pos[to][0], pos[to][1], home_z])
    climb_m = 1000.0 * float(pos[to][2] - home[2])
    need_m = max(climb_m, 0.0) / vehicle.max_climb_m_s * speed
    d = pos[nxt][:2] - pos[to][:2]
    leg_m = 1000.0 * float(np.hypot(*d))
    if need_m + radius > leg_m + 1e-6:
        fail(to, "takeoff", f"a plane climbs out along its first leg: {climb_m:.0f} m at max_climb_m_s = "
             f"{vehicle.max_climb_m_s} and {speed:.1f} m/s takes {need_m:.0f} m + turn radius {radius:.0f} m, "
             f"but the first leg (to item {nxt}) is {leg_m:.0f} m long")
        return
    n = max(2, int(math.ceil(need_m / 10.0)) + 1)
    t = np.linspace(0.0, 1.0, n)
    u = d / max(np.hypot(*d), 1e-12)
    xs = pos[to][0] + u[0] * t * need_m / 1000.0
    ys = pos[to][1] + u[1] * t * need_m / 1000.0
    zs = home[2] + t * climb_m / 1000.0
    g = np.asarray(scenario.terrain.height_km(xs, ys), float)
    j = int(np.argmax(g - zs))
    if g[j] - zs[j] > tol_km:
        fail(to, "takeoff", f"the climb-out along the first leg meets the terrain {1000 * t[j] * need_m / 1000:.0f} m "
             f"from the start: altitude {amsl(zs[j]):.1f} m AMSL under terrain {amsl(g[j]):.1f} m")


def _profile(fail, seq, what, xs, ys, zs, g, zmax, clr, tol_km, amsl, along_km):
    """Report the worst sample of a sampled leg/circle that breaks z_max or terrain + clearance."""
    over = zs - zmax
    i = int(np.argmax(over))
    where = lambda i: (f"{along_km[i]:.3f} km along it, " if along_km is not None else "") + \
        f"at ({xs[i]:.3f}, {ys[i]:.3f}) km"
    if over[i] > tol_km:
        fail(seq, "z_max", f"{what}: {where(i)} the altitude {amsl(zs[i]):.1f} m AMSL is above z_max "
             f"{amsl(zmax):.1f} m AMSL (limit: [airspace] z_max_km = {zmax})")
    under = g + clr - zs
    j = int(np.argmax(under))
    if under[j] > tol_km:
        fail(seq, "clearance", f"{what}: {where(j)} the altitude {amsl(zs[j]):.1f} m AMSL is {1000 * under[j]:.1f} m "
             f"below terrain {amsl(g[j]):.1f} m + clearance {1000 * clr:.0f} m "
             f"(limit: [constraints] clearance_km = {clr})")


# --------------------------------------------------------------------------------------------
# export


def export_missions(plan: PlanResult, scenario: Scenario, out_dir, **build_kw) -> list[str]:
    """Build the missions and write ``uav<sysid>.waypoints`` and ``uav<sysid>.plan`` into ``out_dir``.

    Nothing is written unless every vehicle's mission passes its checks.  Returns the paths written.
    """
    from .waypoints import write_plan, write_waypoints

    missions = build_missions(plan, scenario, **build_kw)
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for sysid, m in missions.items():
        vp = plan.vehicle(sysid)
        wp = os.path.join(out_dir, f"uav{sysid}.waypoints")
        pl = os.path.join(out_dir, f"uav{sysid}.plan")
        write_waypoints(m, wp)
        write_plan(m, pl, firmware=scenario.mission.firmware, home=mission_home(vp, scenario),
                   cruise_speed_m_s=vp.speed_m_s)
        written += [wp, pl]
    return written


def export_scenario(scenario_path, out_dir, *, plan: PlanResult | None = None, save_plan: bool = True,
                    **build_kw) -> list[str]:
    """Load a scenario TOML, plan it with ``planner.plan`` (unless ``plan`` is given), export its files.

    Writes ``uav<sysid>.waypoints``, ``uav<sysid>.plan`` and (``save_plan``) the ``plan.json`` they
    came from.  This regenerates the golden files of paper scenario 2:
    ``export_scenario("missions/paper_scenario2.toml", "missions/paper_scenario2")``.
    """
    import planner

    scenario = planner.load_scenario(scenario_path)
    if plan is None:
        plan = planner.plan(scenario)
    written = export_missions(plan, scenario, out_dir, **build_kw)
    if save_plan:
        path = os.path.join(out_dir, "plan.json")
        plan.save(path)
        written.append(path)
    return written
