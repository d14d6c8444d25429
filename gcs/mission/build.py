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

from planner.result import PlanResult, VehiclePlan
from planner.scenario import Scenario, Vehicle

from ..dialect import MAV
from .encoding import FRAMES, command_name, f32, turn_radius_m
from .geodesy import alt_in_frame, ground_km, home_z_km, local_to_latlon_e7, mission_home, starts_with_takeoff
from .items import Mission, MissionItem
from .limits import check_mission
from .waypoints import write_plan, write_waypoints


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
    problems = [MissionError(p.message, sysid=vp.sysid, seq=p.seq, limit=p.limit)
                for p in check_mission(steps, items, vp, vehicle, scenario, sample_m, tolerance_m)]
    if problems:
        first = problems[0]
        more = f" (and {len(problems) - 1} more violations)" if len(problems) > 1 else ""
        raise MissionError(str(first) + more, sysid=first.sysid, seq=first.seq, limit=first.limit,
                           violations=tuple(problems))
    return Mission(vp.sysid, tuple(items))


@dataclass(frozen=True)
class _Shape:
    """Where the path's flight begins and ends: ``first``/``last`` index the cruise points of
    ``p`` (km); ``takeoff``/``landing`` say whether it starts/ends on the ground."""

    p: np.ndarray
    finite: bool
    takeoff: bool
    landing: bool
    first: int
    last: int
    home_z: float


def _same_xy(a, b) -> bool:
    return math.hypot(a[0] - b[0], a[1] - b[1]) <= 1e-6


def _shape(vp: VehiclePlan, scenario: Scenario, tolerance_m: float) -> _Shape:
    """The path's take-off, landing and cruise span, with one-line errors for paths no mission fits."""
    sysid = vp.sysid
    p = np.asarray(vp.path_km, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise MissionError(f"vehicle {sysid}: path_km must be an (N >= 2, 3) array of km, got shape {p.shape}",
                           sysid=sysid, limit="plan")
    tol_km = tolerance_m / 1000.0
    clr = scenario.constraints.clearance_km
    finite = bool(np.all(np.isfinite(p)))
    takeoff = finite and starts_with_takeoff(p, scenario, tol_km)
    first = 0
    if takeoff:
        if not _same_xy(p[0], p[1]):
            g = ground_km(scenario, p[0, 0], p[0, 1])
            raise MissionError(
                f"vehicle {sysid}: path starts on the ground (z {p[0, 2]:.4f} km <= terrain {g:.4f} + clearance "
                f"{clr} km) but path_km[1] is not directly above it: no vertical take-off leg",
                sysid=sysid, limit="takeoff")
        first = 2
    last = len(p) - 1
    landing = (finite and last - 1 >= first and _same_xy(p[-1], p[-2])
               and p[-1, 2] <= ground_km(scenario, p[-1, 0], p[-1, 1]) + clr + tol_km)
    if landing:
        last -= 1
    if last < first:
        raise MissionError(f"vehicle {sysid}: the path has no waypoint between its take-off and its landing",
                           sysid=sysid, limit="plan")
    home_z = home_z_km(vp, scenario, tolerance_m) if finite else 0.0
    return _Shape(p, finite, takeoff, landing, first, last, home_z)


def _command_speed(vp: VehiclePlan, vehicle: Vehicle, s: _Shape) -> float:
    """The one speed the mission commands (DO_CHANGE_SPEED): the plan's command on its legs between
    take-off and landing (a plane's airspeed, a copter's ground speed); a plan that changes speed
    between those legs ([mission] speeds = "per-leg") is refused: one speed per mission is written."""
    cmd = np.asarray(vp.command_speeds_m_s(vehicle.type), float)[s.first:max(s.first + 1, s.last)]
    if not len(cmd) or not np.all(np.isfinite(cmd)):
        return float(vp.speed_m_s)
    if float(cmd.max() - cmd.min()) > 0.05:
        raise MissionError(f"vehicle {vp.sysid}: the plan changes its speed between legs ({cmd.min():.1f}-"
                           f"{cmd.max():.1f} m/s); the mission writes one speed: plan with [mission] speeds = \"one\"",
                           sysid=vp.sysid, limit="speed")
    return float(np.median(cmd))


def _steps(vp: VehiclePlan, vehicle: Vehicle, scenario: Scenario, tolerance_m: float) -> list[_Step]:
    """The mission's items as :class:`_Step` (module docstring's table), positions in local km."""
    ms = scenario.mission
    if ms.firmware == "px4" and ms.frame == "terrain":
        raise MissionError(f"vehicle {vp.sysid}: [mission] frame 'terrain' (MAV_FRAME_GLOBAL_TERRAIN_ALT_INT) is "
                           "refused by PX4 (UNSUPPORTED_FRAME); use 'relative' or 'amsl'", sysid=vp.sysid,
                           limit="frame")
    s = _shape(vp, scenario, tolerance_m)
    p, frame, plane = s.p, FRAMES[ms.frame], vehicle.type == "plane"
    steps: list[_Step] = []
    if ms.firmware == "ardupilot":
        steps.append(_Step("home", MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_FRAME_GLOBAL_INT, (0.0, 0.0, 0.0, 0.0),
                           (p[0, 0], p[0, 1], s.home_z)))
    if s.takeoff:
        top = max(float(p[1, 2]), s.home_z + ms.takeoff_alt_m / 1000.0)
        # param1: minimum pitch (deg) of a plane's climb-out; a copter climbs vertically
        pitch = ms.takeoff_pitch_deg if plane else 0.0
        steps.append(_Step("takeoff", MAV.MAV_CMD_NAV_TAKEOFF, frame, (pitch, 0.0, 0.0, 0.0), (p[0, 0], p[0, 1], top)))
    # param1 speed type, param2 m/s, param3 throttle -1 = no change, param4 0 = absolute speed.
    # ArduPlane flies an airspeed (a ground speed only sets its minimum): the plan's airspeed, its
    # ground speed in still air.  ArduCopter takes the ground speed.
    kind = MAV.SPEED_TYPE_AIRSPEED if plane else MAV.SPEED_TYPE_GROUNDSPEED
    speed = _command_speed(vp, vehicle, s)
    steps.append(_Step("speed", MAV.MAV_CMD_DO_CHANGE_SPEED, MAV.MAV_FRAME_MISSION,
                       (float(kind), speed, -1.0, 0.0), None))
    accept = turn_radius_m(speed, vehicle.max_bank_deg) if math.isfinite(speed) and speed > 0 else 0.0
    wps = [_Step("waypoint", MAV.MAV_CMD_NAV_WAYPOINT, frame, (0.0, accept, 0.0, 0.0), tuple(q))
           for q in p[s.first:s.last + 1]]  # param1 hold s, param2 acceptance m, param3 pass radius m, param4 yaw
    hold = _hold_step(vp, steps[-2] if s.takeoff else wps[0], plane, accept, ms)
    steps.extend(([hold] if hold and s.takeoff else []) + wps[:1] + ([hold] if hold and not s.takeoff else [])
                 + wps[1:])
    end = _end_step(s, scenario, frame, plane, accept)
    return steps + ([end] if end else [])


def _end_step(s: _Shape, scenario: Scenario, frame: int, plane: bool, accept_m: float) -> _Step | None:
    """The item after the goal: ``[mission] end`` = loiter, land or none (module docstring)."""
    ms, p = scenario.mission, s.p
    goal = p[s.last]
    if ms.end == "loiter":
        # param3: radius m (positive: clockwise); a plane cannot circle tighter than its turn
        # radius, a copter hovers on the spot
        radius = float(math.ceil(max(ms.loiter_radius_m, accept_m))) if plane else 0.0
        return _Step("loiter", MAV.MAV_CMD_NAV_LOITER_UNLIM, frame, (0.0, 0.0, radius, 0.0), tuple(goal))
    if ms.end == "land":
        if s.landing:
            where = tuple(p[-1])
        else:
            where = (goal[0], goal[1], ground_km(scenario, goal[0], goal[1]) if s.finite else 0.0)
        # param1 abort altitude (0 = default), param2 precision-land mode (0 = off), param4 yaw
        return _Step("land", MAV.MAV_CMD_NAV_LAND, frame, (0.0, 0.0, 0.0, 0.0), where)
    return None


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
            z = f32(alt_in_frame(s.frame, px, py, pz, home_z, scenario))
        items.append(MissionItem(
            seq=seq, frame=s.frame, command=s.command, current=1 if seq == 0 else 0, autocontinue=1,
            param1=f32(s.params[0]), param2=f32(s.params[1]), param3=f32(s.params[2]), param4=f32(s.params[3]),
            x=x, y=y, z=z))
    return items


# --------------------------------------------------------------------------------------------
# export


def export_missions(plan: PlanResult, scenario: Scenario, out_dir, **build_kw) -> list[str]:
    """Build the missions and write ``uav<sysid>.waypoints`` and ``uav<sysid>.plan`` into ``out_dir``.

    Nothing is written unless every vehicle's mission passes its checks.  Returns the paths written.
    """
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
    import planner  # (deferred: the planner's search imports scipy; building missions needs none of it)

    scenario = planner.load_scenario(scenario_path)
    if plan is None:
        plan = planner.plan(scenario)
    written = export_missions(plan, scenario, out_dir, **build_kw)
    if save_plan:
        path = os.path.join(out_dir, "plan.json")
        plan.save(path)
        written.append(path)
    return written
