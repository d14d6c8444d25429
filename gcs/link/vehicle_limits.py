"""Does the vehicle fit the mission?  Its type (HEARTBEAT) and limits (parameters) against what
the mission asks, before anything is uploaded.

* :func:`mission_needs`: what a mission asks of its vehicle: the commanded speed (DO_CHANGE_SPEED
  m/s), the steepest climb and descent rates (m/s: a leg's rise over its run times the speed it
  is flown at), the bank (deg) of its turns (acceptance radius = turn radius, a plane's loiter
  radius: ``atan(v^2 / (g r))``) and the vehicle type it was built for.
* :func:`gcs.link.params.read_vehicles`: every vehicle's HEARTBEAT type and its limit parameters over
  the MAVLink parameter protocol (PARAM_REQUEST_READ by name, re-asked every 0.5 s until
  PARAM_VALUE with that name arrives; all vehicles in parallel; one bounded wait).
* :func:`check_fit`: one :class:`Problem` per limit the mission exceeds, naming vehicle,
  parameter, its value and the need, e.g. ``UAV 2: WPNAV_SPEED_UP = 250 cm/s (2.5 m/s) but the
  plan climbs at 4.1 m/s``.
* :func:`param_changes` / :func:`gcs.link.params.write_params`: the parameter values that make it fit
  (PARAM_SET, confirmed by the PARAM_VALUE echo); refused where a parameter's valid range
  cannot hold it.
* :func:`gcs.link.limit_check.check_vehicles`: all of it for a fleet, the entry point of
  ``gcs upload / fly / replay``.

Limits (ArduPilot parameter names and units, read off ArduCopter / ArduPlane 4.7 SITL):

* Copter: ``WPNAV_SPEED_UP`` / ``WPNAV_SPEED_DN`` (cm/s) bound the climb and descent on a leg
  (the copter slows down along it); the horizontal speed is bounded by the lean angle
  (``ANGLE_MAX`` cdeg, or ``PSC_ANGLE_MAX`` deg when > 0): :func:`copter_speed_at_angle`, measured
  on ArduCopter SITL's default quad (10.3 m/s at 30 deg, 15.2 at 45, 18.6 at 60).  A DO_CHANGE_SPEED
  overrides ``WPNAV_SPEED`` (cm/s), which is read and raised by ``set_params`` but not a limit.
* Plane: ``AIRSPEED_MIN`` .. ``AIRSPEED_MAX`` (m/s; ArduPlane ignores a DO_CHANGE_SPEED airspeed
  outside it), ``ROLL_LIMIT_DEG`` (bank), ``TECS_CLMB_MAX`` / ``TECS_SINK_MAX`` (m/s);
  ``AIRSPEED_CRUISE`` is read (what it flies before the mission's speed item).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..mission.items import Mission
from ..dialect import MAV

G_M_S2 = 9.80665
RESEND_S = 0.5  # wall seconds between re-asks of an unanswered parameter

COPTER_TYPES = {MAV.MAV_TYPE_QUADROTOR, MAV.MAV_TYPE_HEXAROTOR, MAV.MAV_TYPE_OCTOROTOR, MAV.MAV_TYPE_TRICOPTER,
                MAV.MAV_TYPE_COAXIAL, MAV.MAV_TYPE_HELICOPTER, MAV.MAV_TYPE_DODECAROTOR, MAV.MAV_TYPE_DECAROTOR}
PLANE_TYPES = {MAV.MAV_TYPE_FIXED_WING}

#: logical limit -> (parameter name, scale to the unit of the limit) candidates, newest first;
#: (required, kind).  Older ArduPlane names are asked too; the first that answers is used.
PARAMS = {
    "copter": {"WPNAV_SPEED": [("WPNAV_SPEED", 1.0)], "WPNAV_SPEED_UP": [("WPNAV_SPEED_UP", 1.0)],
               "WPNAV_SPEED_DN": [("WPNAV_SPEED_DN", 1.0)], "ANGLE_MAX": [("ANGLE_MAX", 1.0)],
               "PSC_ANGLE_MAX": [("PSC_ANGLE_MAX", 1.0)]},
    "plane": {"AIRSPEED_MIN": [("AIRSPEED_MIN", 1.0), ("ARSPD_FBW_MIN", 1.0)],
              "AIRSPEED_MAX": [("AIRSPEED_MAX", 1.0), ("ARSPD_FBW_MAX", 1.0)],
              "AIRSPEED_CRUISE": [("AIRSPEED_CRUISE", 1.0), ("TRIM_ARSPD_CM", 0.01)],
              "ROLL_LIMIT_DEG": [("ROLL_LIMIT_DEG", 1.0), ("LIM_ROLL_CD", 0.01)],
              "TECS_CLMB_MAX": [("TECS_CLMB_MAX", 1.0)], "TECS_SINK_MAX": [("TECS_SINK_MAX", 1.0)]},
}
OPTIONAL = {"PSC_ANGLE_MAX", "AIRSPEED_CRUISE"}
OPTIONAL_GRACE_S = 0.5  # how long an optional parameter may lag the required ones (one re-ask)
#: the valid range of the parameters ``set_params`` writes (ArduPilot's @Range, in their units)
RANGES = {"WPNAV_SPEED": (10, 2000), "WPNAV_SPEED_UP": (10, 1000), "WPNAV_SPEED_DN": (10, 500),
          "ANGLE_MAX": (1000, 8000), "PSC_ANGLE_MAX": (0, 45), "AIRSPEED_MAX": (5, 100),
          "ROLL_LIMIT_DEG": (0, 90), "TECS_CLMB_MAX": (0.1, 20), "TECS_SINK_MAX": (0, 20)}
MARGIN = 1.1  # set_params leaves 10 % above the need

# ArduCopter SITL's default quad (4.7.0-dev, ../shared/ardupilot): top ground speed (m/s) at an
# ANGLE_MAX (deg), measured in AUTO on a 6 km level leg with DO_CHANGE_SPEED 25 m/s
_ANGLE_SPEED = ((30.0, 10.3), (45.0, 15.2), (60.0, 18.6))


def copter_speed_at_angle(angle_deg: float) -> float:
    """Horizontal speed (m/s) a copter reaches at lean limit ``angle_deg``: interpolated between
    the measured points in tan(angle); below 30 deg as sqrt(tan) (drag ~ v^2); no more than the
    60 deg figure above it (the thrust to hold altitude runs out)."""
    a = max(0.0, min(float(angle_deg), 89.0))
    (a0, v0) = _ANGLE_SPEED[0]
    if a <= a0:
        return v0 * math.sqrt(math.tan(math.radians(a)) / math.tan(math.radians(a0)))
    for (a1, v1), (a2, v2) in zip(_ANGLE_SPEED, _ANGLE_SPEED[1:]):
        if a <= a2:
            t1, t2, t = (math.tan(math.radians(x)) for x in (a1, a2, a))
            return v1 + (v2 - v1) * (t - t1) / (t2 - t1)
    return _ANGLE_SPEED[-1][1]


def copter_angle_for_speed(speed_m_s: float) -> float | None:
    """The smallest lean limit (deg) at which :func:`copter_speed_at_angle` reaches the speed, or
    None beyond the last measured point."""
    if speed_m_s > _ANGLE_SPEED[-1][1]:
        return None
    lo, hi = 0.0, _ANGLE_SPEED[-1][0]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if copter_speed_at_angle(mid) < speed_m_s else (lo, mid)
    return hi


@dataclass(frozen=True)
class Problem:
    """One limit the vehicle cannot meet (or a vehicle that could not be checked); ``str`` is the
    line to print."""

    sysid: int
    parameter: str
    message: str
    value: float | None = None
    need: float | None = None

    def __str__(self) -> str:
        return f"UAV {self.sysid}: {self.message}"


@dataclass(frozen=True)
class Needs:
    """What one mission asks of its vehicle (speeds and rates m/s, bank deg; 0 = nothing asked).
    ``kind``: "plane", "copter" or None (unknown); ``where``: the item behind each figure."""

    sysid: int
    kind: str | None
    speed_m_s: float = 0.0
    climb_m_s: float = 0.0
    descent_m_s: float = 0.0
    bank_deg: float = 0.0
    where: dict = field(default_factory=dict)


@dataclass
class VehicleInfo:
    """What a vehicle said: HEARTBEAT type and autopilot, parameter values (logical name -> value
    in the unit of the first candidate name) and their MAVLink names and types as the vehicle
    reported them."""

    sysid: int
    mav_type: int | None = None
    autopilot: int | None = None
    params: dict = field(default_factory=dict)
    names: dict = field(default_factory=dict)  # logical -> (param_id, param_type, scale)

    @property
    def kind(self) -> str | None:
        if self.mav_type in COPTER_TYPES:
            return "copter"
        if self.mav_type in PLANE_TYPES:
            return "plane"
        return None


def _distance_m(a, b) -> float:
    """Horizontal distance (m) between two items' degE7 positions (WGS84, east/north of ``a``)."""
    import pymap3d  # (deferred: 0.1-1 s of start-up, needed only by a mission with legs)

    e, n, _ = pymap3d.geodetic2enu(b.x / 1e7, b.y / 1e7, 0.0, a.x / 1e7, a.y / 1e7, 0.0)
    return math.hypot(float(e), float(n))


_NAV = {MAV.MAV_CMD_NAV_WAYPOINT, MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_CMD_NAV_LOITER_UNLIM,
        MAV.MAV_CMD_NAV_LOITER_TIME, MAV.MAV_CMD_NAV_LOITER_TURNS, MAV.MAV_CMD_NAV_SPLINE_WAYPOINT}


def mission_needs(mission: Mission, kind: str | None = None) -> Needs:
    """What ``mission`` asks (see :class:`Needs`).  ``kind`` (the scenario's vehicle type) wins over
    the mission's own hint: a DO_CHANGE_SPEED airspeed is a plane's, a ground speed a copter's.
    Item 0 of an ArduPilot mission (home, frame GLOBAL_INT) is no leg."""
    items = list(mission.items)
    speed = 0.0
    top = climb = descent = bank = 0.0
    where: dict = {}
    hint = None
    prev = None
    for it in items:
        if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED and it.param2 > 0 and \
                int(it.param1) in (MAV.SPEED_TYPE_AIRSPEED, MAV.SPEED_TYPE_GROUNDSPEED):
            speed = float(it.param2)
            hint = "plane" if int(it.param1) == MAV.SPEED_TYPE_AIRSPEED else "copter"
            if speed > top:
                top, where["speed"] = speed, f"item {it.seq} (DO_CHANGE_SPEED)"
            continue
        if it.command not in _NAV or (it.seq == 0 and it.frame == MAV.MAV_FRAME_GLOBAL_INT):
            continue
        if prev is not None and prev.frame == it.frame and speed > 0:
            run = _distance_m(prev, it)
            if run > 1.0:
                rate = (it.z - prev.z) / run * speed
                leg = f"leg item {prev.seq} -> {it.seq}"
                if rate > climb:
                    climb, where["climb"] = rate, leg
                if -rate > descent:
                    descent, where["descent"] = -rate, leg
        radius = it.param2 if it.command == MAV.MAV_CMD_NAV_WAYPOINT else (
            abs(it.param3) if it.command == MAV.MAV_CMD_NAV_LOITER_UNLIM else 0.0)
        if radius > 0 and speed > 0:
            b = math.degrees(math.atan(speed ** 2 / (G_M_S2 * radius)))
            if b > bank + 1e-9:
                bank, where["bank"] = b, f"item {it.seq} (turn radius {radius:.0f} m at {speed:.1f} m/s)"
        prev = it
    return Needs(mission.sysid, kind or hint, top, climb, descent, bank, where)


# --------------------------------------------------------------------------------------------
# the check


def unchecked(info: VehicleInfo) -> str:
    """Why the vehicle's limits are not checked ("" when they are): not heard (the upload then
    reports it, with its own diagnosis: no vehicle, signing), or not ArduPilot (no PX4 limit
    table here)."""
    if info.mav_type is None:
        return "no HEARTBEAT: not checked (the upload reports the vehicle)"
    if info.autopilot != MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
        name = MAV.enums["MAV_AUTOPILOT"][info.autopilot].name if info.autopilot in MAV.enums["MAV_AUTOPILOT"] \
            else str(info.autopilot)
        return f"autopilot {name}: its limits are not checked (ArduPilot parameters only)"
    return ""


def _copter_angle(info: VehicleInfo) -> tuple[str, float, str]:
    """(parameter, lean limit deg, value as the vehicle holds it) that bounds a copter's speed."""
    psc = info.params.get("PSC_ANGLE_MAX", 0.0)
    if psc > 0:
        return "PSC_ANGLE_MAX", psc, f"{psc:g} deg"
    a = info.params["ANGLE_MAX"]
    return "ANGLE_MAX", a / 100.0, f"{a:g} cdeg ({a / 100:g} deg)"


def check_fit(info: VehicleInfo, needs: Needs) -> list[Problem]:
    """Every limit of ``info`` that ``needs`` exceeds (empty: the vehicle can fly it as planned)."""
    s, out = info.sysid, []
    if unchecked(info):
        return []
    kind = info.kind
    tname = MAV.enums["MAV_TYPE"][info.mav_type].name if info.mav_type in MAV.enums["MAV_TYPE"] else str(info.mav_type)
    if kind is None:
        return [Problem(s, "HEARTBEAT", f"HEARTBEAT type {tname} ({info.mav_type}): no limit check for this vehicle "
                        "type (give --no-limit-check to upload anyway)")]
    if needs.kind is not None and needs.kind != kind:
        # said first; the limits are still judged by what the vehicle is
        out.append(Problem(s, "HEARTBEAT", f"HEARTBEAT type {tname} ({info.mav_type}) is a {kind} but the mission is "
                           f"built for a {needs.kind} ([[vehicle]] type = \"{needs.kind}\")"))
    missing = [k for k in PARAMS[kind] if k not in info.params and k not in OPTIONAL]
    if missing:
        return out + [Problem(s, m, f"no answer to PARAM_REQUEST_READ {m}: limits unknown (give --no-limit-check for a "
                        "vehicle that does not answer parameters)") for m in missing]
    p, w = info.params, needs.where
    at = lambda key: f" ({w[key]})" if key in w else ""  # noqa: E731
    if kind == "copter":
        for name, need, what in (("WPNAV_SPEED_UP", needs.climb_m_s, "climbs"),
                                 ("WPNAV_SPEED_DN", needs.descent_m_s, "descends")):
            key = "climb" if what == "climbs" else "descent"
            if need > p[name] / 100.0 + 1e-3:
                out.append(Problem(s, name, f"{name} = {p[name]:g} cm/s ({p[name] / 100:g} m/s) but the plan {what} at "
                                   f"{need:.1f} m/s{at(key)}", p[name], need))
        name, angle, shown = _copter_angle(info)
        top = copter_speed_at_angle(angle)
        if needs.speed_m_s > top + 1e-3:
            out.append(Problem(s, name, f"{name} = {shown} allows about {top:.1f} m/s but the plan flies "
                               f"{needs.speed_m_s:.1f} m/s{at('speed')}", p.get(name), needs.speed_m_s))
        return out
    lo, hi = p["AIRSPEED_MIN"], p["AIRSPEED_MAX"]
    v = needs.speed_m_s
    if v > 0 and v < lo - 1e-3:
        out.append(Problem(s, "AIRSPEED_MIN", f"AIRSPEED_MIN = {lo:g} m/s but the plan flies {v:.1f} m/s{at('speed')} "
                           "(ArduPlane ignores a speed outside [AIRSPEED_MIN, AIRSPEED_MAX])", lo, v))
    if v > hi + 1e-3:
        out.append(Problem(s, "AIRSPEED_MAX", f"AIRSPEED_MAX = {hi:g} m/s but the plan flies {v:.1f} m/s{at('speed')} "
                           "(ArduPlane ignores a speed outside [AIRSPEED_MIN, AIRSPEED_MAX])", hi, v))
    if needs.bank_deg > p["ROLL_LIMIT_DEG"] + 0.01:  # float32 radii: 0.01 deg of noise
        out.append(Problem(s, "ROLL_LIMIT_DEG", f"ROLL_LIMIT_DEG = {p['ROLL_LIMIT_DEG']:g} deg but the plan's turns "
                           f"need {needs.bank_deg:.1f} deg{at('bank')}", p["ROLL_LIMIT_DEG"], needs.bank_deg))
    for name, need, what, key in (("TECS_CLMB_MAX", needs.climb_m_s, "climbs", "climb"),
                                  ("TECS_SINK_MAX", needs.descent_m_s, "descends", "descent")):
        if need > p[name] + 1e-3:
            out.append(Problem(s, name, f"{name} = {p[name]:g} m/s but the plan {what} at {need:.1f} m/s{at(key)}",
                               p[name], need))
    return out


def _raised(name: str, need: float, sysid: int, unit: str, step: float) -> tuple[float | None, Problem | None]:
    """The value to write for ``need`` (plus the margin, rounded up to ``step``, capped at the top
    of the parameter's valid range when the need itself fits), or the problem when it cannot."""
    lo, hi = RANGES[name]
    if need > hi:
        return None, Problem(sysid, name, f"{name} cannot hold {need:g} {unit}: its valid range is {lo:g} .. {hi:g} "
                             f"{unit}", hi, need)
    want = max(lo, math.ceil(need * MARGIN / step - 0.01) * step)  # 1 % of a step: noise of the need
    return round(min(want, hi), 3), None


def param_changes(info: VehicleInfo, needs: Needs) -> tuple[dict[str, float], list[Problem]]:
    """({logical name: new value}, problems no parameter can fix) that make ``info`` fit ``needs``.

    Raised with a 10 % margin: WPNAV_SPEED_UP / _DN, the lean angle, AIRSPEED_MAX,
    ROLL_LIMIT_DEG, TECS_CLMB_MAX / TECS_SINK_MAX; and a copter's WPNAV_SPEED to the plan's
    speed.  AIRSPEED_MIN is never lowered (the plane's stall margin)."""
    changes: dict[str, float] = {}
    left: list[Problem] = []
    s = info.sysid
    for prob in check_fit(info, needs):
        name = prob.parameter
        if name == "HEARTBEAT" or prob.need is None:
            left.append(prob)
            continue
        if name in ("WPNAV_SPEED_UP", "WPNAV_SPEED_DN"):
            val, bad = _raised(name, prob.need * 100.0, s, "cm/s", 10.0)
        elif name in ("ANGLE_MAX", "PSC_ANGLE_MAX"):
            deg = copter_angle_for_speed(min(prob.need * MARGIN, _ANGLE_SPEED[-1][1]))
            if deg is None or prob.need > _ANGLE_SPEED[-1][1]:
                top = _ANGLE_SPEED[-1]
                left.append(Problem(s, name, f"no {name} gives {prob.need:.1f} m/s: about {top[1]:g} m/s at "
                                    f"{top[0]:g} deg is the most a copter's lean angle is known to give", None,
                                    prob.need))
                continue
            scale = 100.0 if name == "ANGLE_MAX" else 1.0
            val, bad = _raised(name, deg * scale / MARGIN, s, "cdeg" if scale > 1 else "deg", 100.0 if scale > 1 else 1.0)
        elif name == "AIRSPEED_MIN":
            left.append(Problem(s, name, prob.message.split(" (")[0] + "; AIRSPEED_MIN keeps the plane above its stall "
                                "speed and is not lowered: plan with min_speed_m_s >= AIRSPEED_MIN", prob.value,
                                prob.need))
            continue
        else:
            val, bad = _raised(name, prob.need, s, "deg" if name == "ROLL_LIMIT_DEG" else "m/s",
                               1.0 if name == "ROLL_LIMIT_DEG" else 0.1)
        if bad is not None:
            left.append(bad)
        else:
            changes[name] = val
    if not left and info.kind == "copter" and needs.speed_m_s * 100.0 > info.params.get("WPNAV_SPEED", math.inf):
        val, _ = _raised("WPNAV_SPEED", needs.speed_m_s * 100.0 / MARGIN, s, "cm/s", 10.0)
        if val is not None:
            changes["WPNAV_SPEED"] = val  # what it flies before the mission's DO_CHANGE_SPEED
    return changes, left


__all__ = ["Needs", "Problem", "VehicleInfo", "check_fit", "unchecked", "copter_angle_for_speed",
           "copter_speed_at_angle", "mission_needs", "param_changes"]
