"""Resume missions: a re-planned path (planner.replan) as the mission a FLYING vehicle switches to.

:func:`resume_mission` encodes a new path the way :mod:`gcs.mission.build` encodes a plan, with
the differences a vehicle in the air needs:

====  ==========================  =============================================================
seq   command                     contents
====  ==========================  =============================================================
0     NAV_WAYPOINT (home)         ArduPilot only: the old mission's item 0, unchanged (the home
                                  does not move in flight; the relative frame refers to it)
..    DO_CHANGE_SPEED             the new path's speed (m/s), the old mission's speed type
..    NAV_WAYPOINT x N            the new path's points after its first (the first is where the
                                  vehicle was when it was re-planned: it flies on from there),
                                  param2 = the turn radius at the new speed; the first of them
                                  is the **resume item** (MISSION_SET_CURRENT)
..    NAV_LOITER_UNLIM / LAND     the old mission's end item at the new goal; for a vehicle that
                                  must hold (:class:`planner.replan.Hold`) NAV_LOITER_UNLIM at the
                                  hold centre, radius the hold's (a plane; a copter hovers)
====  ==========================  =============================================================

No take-off: the vehicle is flying.  The new path's first leg keeps the vehicle's heading
(``lead_s`` of planner.replan), so the resume item lies ahead of it whatever the few seconds the
swap takes.  The terrain clearance and z_max are checked on the legs actually flown (every
``sample_m``) before anything is sent; a violation raises :class:`gcs.mission.build.MissionError`.
"""
from __future__ import annotations

import math

import numpy as np

from ..dialect import MAV
from .build import MissionError
from .encoding import f32, turn_radius_m
from .geodesy import home_z_km, latlon_e7_to_local, local_to_latlon_e7
from .items import Mission, MissionItem

_END_COMMANDS = (MAV.MAV_CMD_NAV_LOITER_UNLIM, MAV.MAV_CMD_NAV_LAND)
_NAV_POS = (MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_LOITER_UNLIM,
            MAV.MAV_CMD_NAV_LAND)


def _nav_frame(old: Mission) -> int:
    """The frame of the old mission's positional items after its home (they share one frame)."""
    return next((it.frame for it in old.items if it.seq > 0 and it.command in _NAV_POS and (it.x or it.y)),
                MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)


def _alt_m(frame: int, x: float, y: float, z_km: float, home_z: float, scenario) -> float:
    """Item altitude (m) in ``frame`` of local point (x, y, z) km (build.py's convention)."""
    if frame == MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
        return 1000.0 * (z_km - home_z)
    if frame == MAV.MAV_FRAME_GLOBAL_INT:
        return scenario.origin.alt_m + 1000.0 * z_km
    if frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT:
        return 1000.0 * (z_km - float(scenario.terrain.height_km(x, y)))
    raise MissionError(f"resume mission: frame {frame} is not one the ground station writes", limit="frame")


def _item(seq, frame, command, params, pos=None, home_z=0.0, scenario=None) -> MissionItem:
    x = y = 0
    z = 0.0
    if pos is not None:
        lat, lon = local_to_latlon_e7(pos[0], pos[1], scenario.origin)
        x, y = int(lat), int(lon)
        z = f32(_alt_m(frame, pos[0], pos[1], pos[2], home_z, scenario))
    return MissionItem(seq=seq, frame=frame, command=command, current=1 if seq == 0 else 0, autocontinue=1,
                       param1=f32(params[0]), param2=f32(params[1]), param3=f32(params[2]),
                       param4=f32(params[3]), x=x, y=y, z=z)


def check_resume_path(path_km: np.ndarray, scenario, sysid: int, *, sample_m: float = 10.0,
                      tolerance_m: float = 0.5) -> None:
    """Terrain clearance and z_max on every leg of ``path_km`` (km, sampled every ``sample_m``)."""
    p = np.asarray(path_km, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.all(np.isfinite(p)):
        raise MissionError(f"vehicle {sysid}: resume path must be a finite (N >= 2, 3) array of km, "
                           f"got shape {p.shape}", sysid=sysid, limit="plan")
    tol = tolerance_m / 1000.0
    for i in range(len(p) - 1):
        n = max(2, int(math.ceil(np.linalg.norm(p[i + 1, :2] - p[i, :2]) * 1000.0 / sample_m)) + 1)
        u = np.linspace(0.0, 1.0, n)[:, None]
        q = p[i] + u * (p[i + 1] - p[i])
        above = q[:, 2] - np.asarray(scenario.terrain.height_km(q[:, 0], q[:, 1]), float)
        k = int(np.argmin(above))
        if above[k] < scenario.constraints.clearance_km - tol:
            raise MissionError(f"vehicle {sysid}: resume leg {i}-{i + 1} passes {1000 * above[k]:.0f} m above the "
                               f"terrain at ({q[k, 0]:.3f}, {q[k, 1]:.3f}) km; required >= "
                               f"{1000 * scenario.constraints.clearance_km:.0f} m", sysid=sysid, limit="clearance")
        if q[:, 2].max() > scenario.airspace.z_max_km + tol:
            raise MissionError(f"vehicle {sysid}: resume leg {i}-{i + 1} reaches {q[:, 2].max():.3f} km, above "
                               f"z_max {scenario.airspace.z_max_km:g} km", sysid=sysid, limit="z_max")


def resume_mission(old: Mission, new_vp, first_vp, vehicle, scenario, *, hold=None,
                   sample_m: float = 10.0, tolerance_m: float = 0.5) -> tuple[Mission, int]:
    """(the mission to swap in, the seq of its resume item) for a vehicle flying ``old``.

    ``new_vp``: its re-planned :class:`planner.result.VehiclePlan` (path_km from where it was to
    the goal, or to the hold centre; speed_m_s); ``first_vp``: its VehiclePlan in the plan it took
    off with (its home: the relative frame's reference); ``vehicle``: its scenario entry (bank
    limit); ``hold``: a :class:`planner.replan.Hold` when it must hold instead.  See the module
    docstring for the items.  Raises :class:`MissionError`.
    """
    sysid = old.sysid
    p = np.asarray(new_vp.path_km, float)
    check_resume_path(p, scenario, sysid, sample_m=sample_m, tolerance_m=tolerance_m)
    frame = _nav_frame(old)
    home_z = home_z_km(first_vp, scenario, tolerance_m)
    items: list[MissionItem] = []
    if old.items and old.items[0].seq == 0 and old.items[0].command == MAV.MAV_CMD_NAV_WAYPOINT \
            and scenario.mission.firmware == "ardupilot":
        items.append(old.items[0])
    speed_type = next((it.param1 for it in old.items if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED),
                      float(MAV.SPEED_TYPE_AIRSPEED if vehicle.type == "plane" else MAV.SPEED_TYPE_GROUNDSPEED))
    speed = float(new_vp.speed_m_s)
    items.append(_item(len(items), MAV.MAV_FRAME_MISSION, MAV.MAV_CMD_DO_CHANGE_SPEED, (speed_type, speed, -1.0, 0.0)))
    accept = turn_radius_m(speed, vehicle.max_bank_deg) if math.isfinite(speed) and speed > 0 else 0.0
    resume_seq = len(items)
    for q in p[1:]:
        items.append(_item(len(items), frame, MAV.MAV_CMD_NAV_WAYPOINT, (0.0, accept, 0.0, 0.0), q, home_z, scenario))
    end = next((it for it in reversed(old.items) if it.command in _END_COMMANDS), None)
    goal = p[-1]
    if hold is not None:
        radius = float(math.ceil(1000.0 * hold.radius_km)) if vehicle.type == "plane" else 0.0
        items.append(_item(len(items), frame, MAV.MAV_CMD_NAV_LOITER_UNLIM, (0.0, 0.0, radius, 0.0),
                           (hold.x_km, hold.y_km, hold.z_km), home_z, scenario))
    elif end is not None and end.command == MAV.MAV_CMD_NAV_LAND:
        ground = float(scenario.terrain.height_km(goal[0], goal[1]))
        items.append(_item(len(items), frame, end.command, (end.param1, end.param2, end.param3, end.param4),
                           (goal[0], goal[1], ground), home_z, scenario))
    elif end is not None:
        items.append(_item(len(items), frame, end.command, (end.param1, end.param2, end.param3, end.param4),
                           tuple(goal), home_z, scenario))
    return Mission(sysid, tuple(items)), resume_seq


def nav_vertex_index(mission: Mission, path_km, scenario) -> dict[int, int]:
    """{seq: index of the path_km vertex it flies to} for the mission's positional items (matched
    horizontally in order, within 20 m), so MISSION_CURRENT gives planner.replan's next_index."""
    p = np.asarray(path_km, float)
    out: dict[int, int] = {}
    j = 0
    for it in mission.items:
        if it.seq == 0 or it.command not in _NAV_POS or not (it.x or it.y):
            continue
        x, y = latlon_e7_to_local(it.x, it.y, scenario.origin)
        d = np.hypot(p[j:, 0] - float(x), p[j:, 1] - float(y))
        if it.command == MAV.MAV_CMD_NAV_TAKEOFF:
            out[it.seq] = min(1, len(p) - 1)
            j = out[it.seq]
            continue
        near = np.nonzero(d < 0.02)[0]
        if len(near):
            j = j + int(near[0])
            if j == 0 and len(p) > 1:
                j = 1  # the start vertex itself (a path starting in the air): the leg to vertex 1
            out[it.seq] = j
    return out
