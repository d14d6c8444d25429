"""How a mock vehicle navigates a leg (the guidance; :mod:`sitl_mock.airframe` is the motion).

* a plane: ArduPlane's L1 navigation (:func:`l1_steer`; Park, Deyst and How's nonlinear path
  following law as ArduPilot's AP_L1_Control uses it): the lateral acceleration
  4 zeta^2 V^2 / L1 sin(nu) toward the point where a circle of radius L1 = zeta P V / pi around
  the vehicle meets the leg's line, V the ground speed; in wind it crabs by itself, the track
  follows the line.  A waypoint counts as reached within ArduPlane's turn distance
  (:func:`turn_distance_m`), shorter where the next leg turns less, or once passed;
* a generic vehicle: toward a point L1 ahead on the leg's line (:func:`course_on_leg`), its
  heading crabbing into the wind (:meth:`sitl_mock.airframe.Airframe.steer_track`);
* a copter points straight at the waypoint (:meth:`sitl_mock.airframe.Airframe.point_along_leg`),
  speeding up at its ``accel_m_s2`` and slowing down at ``brake_m_s2``: before a waypoint to the
  speed it can turn the corner at (``corner_speed_m_s`` for 90 deg or more, v cos(turn) up to
  the leg's speed for less; :func:`copter_corner_m_s`), and to a stop where it stops (a hold,
  the last waypoint, a loiter, landing or RTL next), :func:`copter_speed_m_s`.
"""
from __future__ import annotations

import math

from ._mav import mavlink2 as m
from .airframe import wrap_rad
from .flight_params import G_M_S2
from .wind import tas_per_eas

#: A copter coming to a stop at a waypoint covers its last centimetres at this speed (m/s).
STOP_CREEP_M_S = 0.3


def course_on_leg(b, leg_from, te: float, tn: float, l1_m: float) -> float:
    """Body ``b``'s course (rad) toward a point ``l1_m`` ahead on the leg line from ``leg_from``
    (e, n, u or None) to (te, tn), as ArduPlane's L1 navigation holds the line after a
    turn or in a crosswind; straight at (te, tn) without a leg or near its end."""
    de, dn = te - b.e, tn - b.n
    if leg_from is None:
        return math.atan2(de, dn) if (de or dn) else b.heading_rad
    fe, fn = leg_from[0], leg_from[1]
    length = math.hypot(te - fe, tn - fn)
    if length < 1e-6:
        return math.atan2(de, dn) if (de or dn) else b.heading_rad
    ue, un = (te - fe) / length, (tn - fn) / length
    ahead = max((b.e - fe) * ue + (b.n - fn) * un, 0.0) + l1_m
    if ahead >= length:
        return math.atan2(de, dn) if (de or dn) else b.heading_rad
    return math.atan2(fe + ue * ahead - b.e, fn + un * ahead - b.n)


def l1_steer(b, line_from, te: float, tn: float, dt: float) -> None:
    """Turn body ``b`` as ArduPlane's L1 navigation does on the leg from ``line_from`` (e, n, ... or
    None: from here) to (te, tn): lateral acceleration 4 zeta^2 V^2 / L1 sin(nu), V the
    ground speed, L1 = zeta P V / pi, nu the angle to the point where a circle of radius L1
    meets the leg (the track error's angle, at most 45 deg, plus the ground velocity's angle
    to the leg; straight at the leg's start when far behind it, at its end when 3 s past
    it); the heading turns at that acceleration over the airspeed, at most the bank
    limit's."""
    p = b.params
    ve, vn = b.ground_velocity()
    v = math.hypot(ve, vn)
    fe, fn = (line_from[0], line_from[1]) if line_from else (b.e, b.n)
    ue, un = te - fe, tn - fn
    length = math.hypot(ue, un)
    if length < 1e-6:
        ue, un, length = te - b.e, tn - b.n, 0.0
    norm = math.hypot(ue, un) or 1.0
    ue, un = ue / norm, un / norm
    l1 = max(p.l1_damping * p.l1_period_s * v / math.pi, 1.0)
    re, rn = b.e - fe, b.n - fn
    along = re * ue + rn * un
    if math.hypot(re, rn) > l1 and along < -0.7071 * math.hypot(re, rn):
        ue, un = -re / math.hypot(re, rn), -rn / math.hypot(re, rn)  # to the leg's start
        nu = math.atan2(ve * un - vn * ue, ve * ue + vn * un)
    elif along > length + 3.0 * v:
        de, dn = te - b.e, tn - b.n
        d = math.hypot(de, dn) or 1.0
        nu = math.atan2(ve * dn / d - vn * de / d, ve * de / d + vn * dn / d)  # to its end
    else:
        cross = re * un - rn * ue  # right of the leg positive
        nu = math.asin(max(-0.7071, min(0.7071, cross / l1))) \
            + math.atan2(ve * un - vn * ue, ve * ue + vn * un)
    nu = max(-math.pi / 2, min(math.pi / 2, nu))
    acc = 4.0 * p.l1_damping ** 2 * v * v / l1 * math.sin(nu)
    air = max(b.speed_m_s, 1.0)
    w = min(abs(acc) / air, G_M_S2 * math.tan(math.radians(p.max_bank_deg)) / air)
    b.heading_rad = wrap_rad(b.heading_rad - math.copysign(w, acc) * dt)


def copter_corner_m_s(flight, it, le: float, ln: float, v: float) -> float:
    """The speed (m/s) ``flight``'s copter may pass waypoint ``it`` at, flying the leg (``le``,
    ``ln``) at ``v``: 0 where it stops there, ``v`` straight on, else the corner's speed."""
    p = flight.params
    if it.command != m.MAV_CMD_NAV_WAYPOINT or it.param1 > 0:
        return 0.0
    nxt = next((x for x in flight.items[flight.seq + 1:] if x.command < m.MAV_CMD_NAV_LAST), None)
    if nxt is None or nxt.command != m.MAV_CMD_NAV_WAYPOINT:
        return 0.0
    te, tn, _ = flight.item_target(it)
    ne, nn, _ = flight.item_target(nxt)
    if math.hypot(ne - te, nn - tn) < 1.0 or not (le or ln):
        return 0.0
    turn = abs(wrap_rad(math.atan2(ne - te, nn - tn) - math.atan2(le, ln)))
    if turn >= math.pi / 2:
        return min(p.corner_speed_m_s, v)
    return min(max(p.corner_speed_m_s, v * math.cos(turn)), v)


def copter_speed_m_s(flight, it, v: float, was_m_s: float, dist_m: float, le: float, ln: float,
                     dt: float) -> float:
    """A copter's speed (m/s) this step toward waypoint ``it`` ``dist_m`` away: ``v`` at most,
    at most ``accel_m_s2 dt`` more than ``was_m_s``, and slow enough to be at the corner's
    speed (:func:`copter_corner_m_s`) when it reaches it (its acceptance radius; where it stops,
    creeping the last of the way at ``STOP_CREEP_M_S``)."""
    p = flight.params
    if p.accel_m_s2 <= 0:
        return v
    corner = copter_corner_m_s(flight, it, le, ln, v)
    if corner >= v - 1e-6:  # straight on
        return min(v, was_m_s + p.accel_m_s2 * dt)
    left = max(dist_m - p.acceptance_radius_m, 0.0)
    b = p.brake_m_s2 or p.accel_m_s2
    bdt = b * dt  # v^2 = corner^2 + 2 b (left - v dt): at most b of braking per step
    slow = max(math.sqrt(bdt * bdt + corner * corner + 2.0 * b * left) - bdt, STOP_CREEP_M_S)
    return min(v, was_m_s + p.accel_m_s2 * dt, slow)


def turn_distance_m(flight, it, radius: float, le: float, ln: float) -> float:
    """How close ``flight``'s plane must come to waypoint ``it`` (leg direction ``le``, ``ln``):
    ArduPlane's min(WP_RADIUS * EAS2TAS^2, L1 distance) times the turn onto the next leg /
    90 deg (straight on: only passing it counts); param2 as given; others ``radius``."""
    if flight.params.kind != "plane" or it.command != m.MAV_CMD_NAV_WAYPOINT or it.param2 > 0:
        return radius
    b = flight.body
    radius = min(radius * tas_per_eas(b.home[2] + b.height_m) ** 2,
                 flight.params.l1_distance_m(b.ground_speed_m_s))
    nxt = next((x for x in flight.items[flight.seq + 1:] if x.command < m.MAV_CMD_NAV_LAST), None)
    if nxt is None or (nxt.x == 0 and nxt.y == 0) or nxt.command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return radius
    te, tn, _ = flight.item_target(flight.items[flight.seq])
    ne, nn, _ = flight.item_target(nxt)
    turn = abs(math.degrees(wrap_rad(math.atan2(ne - te, nn - tn) - math.atan2(le, ln))))
    return radius * min(turn, 90.0) / 90.0
