"""Kinematic flight of one mock vehicle through its stored mission, in simulated time.

:class:`Flight` is the mission's progress (current item, DO items, jumps, loiters, landing) over
an :class:`~sitl_mock.airframe.Airframe` (position and the physics of a step).  One
:meth:`Flight.step` advances ``dt`` simulated seconds; on a waypoint leg the altitude target
slides linearly from the leg's start altitude to the waypoint's with the horizontal progress
along the leg (as ArduPlane's altitude slope and a multirotor's straight 3D leg do); a waypoint
is reached within its acceptance radius (param2, or the default) or once past the line through it
perpendicular to the leg (as ArduPlane does, so a waypoint inside the turning circle is not
orbited forever).

Mission items: NAV_TAKEOFF climbs vertically at the climb-rate limit to its altitude (VTOL-like),
then legs fly at the last DO_CHANGE_SPEED (param2 m/s) or the cruise speed; NAV_WAYPOINT (param1 hold s, param2 acceptance m), NAV_LOITER_UNLIM /
LOITER_TIME (param1 s) / LOITER_TURNS (param1 turns) orbit at param3 metres (sign: + clockwise;
0 -> default radius, never tighter than the turning radius v^2 / (g tan phi_max)), NAV_LAND flies
to the point and descends at the sink-rate limit, then disarms; NAV_RETURN_TO_LAUNCH flies home
at its altitude and loiters (a "copter" lands there and disarms, as ArduCopter's RTL); DO_JUMP
(param1 seq, param2 repeats) and DO_SET_HOME act at once.  After the last item the vehicle
loiters where it is.  Terrain frames are flown as relative to home (the mock has
no terrain model).

That is the "generic" model (``FlightParams.kind``); :func:`sitl_mock.limits.ardupilot_flight`
gives an ArduPilot vehicle's limits from its parameters, with two kinds measured on SITL: "copter"
(top speed from ANGLE_MAX, straight 3-D legs slowed to the climb / descent limits, hover at the
end and at loiters) and "plane" (ArduPlane's airspeed and DO_CHANGE_SPEED rules, an L1-like
turn-rate cap, take-off along the heading, no MISSION_ITEM_REACHED for LOITER_UNLIM).  In wind
(:attr:`Flight.air`, :mod:`sitl_mock.wind`) a plane or generic vehicle flies its airspeed and
crabs so that its track follows the leg; a copter leans into it (:mod:`sitl_mock.speeds`).
Faults (:mod:`sitl_mock.flight_faults`): a hold loiters where it is, ``speeds.slow`` caps speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import ap_mission
from ._mav import mavlink2 as m
from .airframe import Airframe
from .navigation import copter_speed_m_s, course_on_leg, l1_steer, turn_distance_m
from .flight_params import G_M_S2, FlightParams  # noqa: F401  (G_M_S2: the g of the docstrings)
from .speeds import SpeedRules
from .wind import CALM, WindField, tas_per_eas

LOITERS = {m.MAV_CMD_NAV_LOITER_UNLIM, m.MAV_CMD_NAV_LOITER_TIME, m.MAV_CMD_NAV_LOITER_TURNS}
#: A copter's landing slows to LAND_SPEED this many metres above the ground.
LAND_SPEED_BELOW_M = 10.0


@dataclass
class Event:
    """Something telemetry must report: kind ``reached`` (seq), ``current`` (seq), ``do``
    (a DO item executed), ``landed``."""

    kind: str
    seq: int = -1


class Flight:
    """Mission progress of one vehicle over its :attr:`body` (an Airframe built from ``params``,
    ``home`` and any of its state fields: ``Flight(p, home, u=30.0, airborne=True)``)."""

    def __init__(self, params: FlightParams, home: tuple[float, float, float], **state):
        self.body = Airframe(params, home, **state)
        self.active = False  # flying the mission (armed, AUTO)
        self.complete = False
        self.landed = False  # touched down at the end of a NAV_LAND
        self.items: list = []
        self.seq = 0
        self.speeds = SpeedRules()
        self.air = WindField(CALM, "calm")  # the vehicle's air (the vehicle gives its own)
        self.hold: tuple | None = None  # a stall fault's orbit (here_orbit, for so many seconds)
        self._orbit: tuple | None = None  # (ce, cn, radius, clockwise, u_target, seconds_left or None)
        self._leg_from: tuple[float, float, float] | None = None  # (e, n, u) where the leg began
        self._line_from: tuple | None = None  # the waypoint the leg's line starts at, if any
        self._jumps: dict = {}
        self._landing = False
        self._targets: dict = {}

    @property
    def params(self) -> FlightParams:
        """The performance limits (changed at once by a PARAM_SET on an ArduPilot vehicle)."""
        return self.body.params

    @params.setter
    def params(self, value: FlightParams) -> None:
        self.body.params = value

    def item_target(self, it) -> tuple[float, float, float]:
        """Local (e, n, u) of a mission item; lat = lon = 0 means "here" (where the vehicle
        was when the item became current).  Cached per item while it is being flown."""
        key = id(it)
        hit = self._targets.get(key)
        if hit is not None:
            return hit
        if len(self._targets) > 64:
            self._targets.clear()
        self._targets[key] = self.body.target_of(it)
        return self._targets[key]

    def _new_leg(self) -> None:
        self._orbit = None
        self._landing = False
        self._leg_from = (self.body.e, self.body.n, self.body.u)
        self._line_from = None

    # --- control -------------------------------------------------------------------------
    def start(self, items, first_seq: int) -> list[Event]:
        """Begin flying ``items`` (stored Item objects) at ``first_seq``."""
        self.items = list(items)
        self._targets = {}
        self.landed = False
        self.active = True
        self.complete = False
        self._jumps = {}
        self._new_leg()
        return self._enter(first_seq)

    def stop(self) -> None:
        """Stop following the mission (disarm or mode change); on the ground speed drops to 0."""
        self.active = False
        if not self.body.airborne:
            self.body.speed_m_s = 0.0
            self.body.vz_m_s = 0.0

    def set_seq(self, seq: int) -> list[Event]:
        """Jump to item ``seq`` (MISSION_SET_CURRENT while flying)."""
        self._new_leg()
        self.complete = False
        return self._enter(seq)

    def swap_items(self, items, restart: bool) -> tuple[bool, list[Event]]:
        """The stored mission changed under a flying vehicle (ArduPilot writes items as they
        arrive).  ``restart`` (ArduCopter's mission change detector on a waypoint): fly the new
        item at the current seq from here, if the new mission still has it.  Otherwise (ArduPlane,
        or the seq is gone) the current nav item stays as it was loaded, and only the items after
        it come from the new mission (AP_Mission caches the running command).  Returns
        (restarted, events)."""
        items = list(items)
        cur = self.items[self.seq] if 0 <= self.seq < len(self.items) else None
        if restart and self.seq < len(items) and not self.complete:
            self.items = items
            self._targets = {}
            self._new_leg()
            return True, self._enter(self.seq)
        if cur is not None and not self.complete:
            if self.seq < len(items):
                items[self.seq] = cur
            else:  # the running item is past the new end: finish it, then the mission ends
                items += [cur] * (self.seq + 1 - len(items))
        self.items = items
        return False, []

    def cruise_m_s(self) -> float:
        """The speed legs are flown at in calm air (a plane's indicated airspeed): the last
        DO_CHANGE_SPEED or the cruise speed, within the limits (:mod:`sitl_mock.speeds`)."""
        return self.speeds.nominal_m_s(self.params)

    def _enter(self, seq: int) -> list[Event]:
        """Make ``seq`` current, executing DO items on the way; returns events."""
        events = []
        guard = 0
        while True:
            guard += 1
            if seq >= len(self.items) or guard > 10 * max(1, len(self.items)) + 10:
                self.seq = min(seq, max(len(self.items) - 1, 0))
                self._finish_mission()
                events.append(Event("current", self.seq))
                return events
            it = self.items[seq]
            cmd = it.command
            if cmd == m.MAV_CMD_DO_CHANGE_SPEED:
                self.change_speed(int(it.param1), float(it.param2))
                events.append(Event("do", seq))
                seq += 1
            elif cmd == m.MAV_CMD_DO_SET_HOME:
                seq += 1
            elif cmd == m.MAV_CMD_DO_JUMP:
                seq = self._jump(seq, it)
            elif not ap_mission.has_location(cmd) and cmd != m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                seq += 1  # a DO / CONDITION command the mock does not act on: passed at once
            else:
                self.seq = seq
                self._targets = {}
                events.append(Event("current", seq))
                return events

    def _jump(self, seq: int, it) -> int:
        """DO_JUMP at ``seq``: to param1 while repeats (param2, -1 for ever) are left."""
        left = self._jumps.setdefault(seq, int(it.param2))
        if left == 0:
            return seq + 1
        if left > 0:
            self._jumps[seq] = left - 1
        return int(it.param1)

    def change_speed(self, speed_type: int, v: float) -> bool:
        """DO_CHANGE_SPEED (mission item or COMMAND_LONG; v m/s), by ArduPilot's rules
        (:meth:`sitl_mock.speeds.SpeedRules.change`); False when the speed was not taken."""
        return self.speeds.change(self.params, speed_type, v)

    def here_orbit(self, left_s: float | None = None) -> tuple:
        """An orbit where the vehicle is: a copter hovers, others circle (clockwise, starting
        on the circle along their heading)."""
        b = self.body
        if self.params.kind == "copter":
            return (b.e, b.n, 0.0, True, b.u, left_s)
        r = max(self.params.loiter_radius_m, 1.05 * self.params.turn_radius_m(self.cruise_m_s()))
        return (b.e - r * math.cos(b.heading_rad), b.n + r * math.sin(b.heading_rad), r, True,
                b.u, left_s)

    def _finish_mission(self) -> None:
        self.complete = True
        if self.body.airborne:
            self._orbit = self.here_orbit()

    def _advance(self, events: list[Event], line_from: tuple | None = None) -> None:
        events.append(Event("reached", self.seq))
        self._leg_from = (self.body.e, self.body.n, self.body.u)
        self._line_from = line_from
        self._orbit = None
        events.extend(self._enter(self.seq + 1))

    def _fly_orbit(self, dt: float, orbit: tuple | None = None) -> None:
        ce, cn, r, cw, ut, _ = orbit or self._orbit
        b = self.body
        v = self.cruise_m_s()
        if self.params.kind == "plane":
            v *= tas_per_eas(b.home[2] + b.height_m)
        b.orbit(ce, cn, r, cw, ut, v, dt)

    def _feel_air(self, dt: float) -> None:
        """Step the vehicle's air; the body drifts with it (a copter with what is beyond its
        top speed only)."""
        b = self.body
        self.air.step(dt, b.height_m, b.airborne)
        top = self.speeds.top_m_s(self.params) if self.params.kind == "copter" else None
        b.feel(self.air.drift, top)

    # --- a step ------------------------------------------------------------------------------
    def step(self, dt: float) -> list[Event]:
        """Advance ``dt`` simulated seconds; returns the events (reached, current, landed)."""
        events: list[Event] = []
        self._feel_air(dt)
        if self.hold is not None and self.body.airborne:  # a stall fault (flight_faults)
            self._fly_orbit(dt, self.hold)
            left = self.hold[5] - dt
            self.hold = self.hold[:5] + (left,) if left > 1e-9 else None
            return events
        if not self.active:
            if self.body.airborne:  # not following the mission but still in the air: keep orbiting
                if self._orbit is None or (self.params.kind == "copter" and self._orbit[2] > 0):
                    self._finish_mission()
                    self.complete = False
                self._fly_orbit(dt)
            return events
        if self.complete:
            if self._orbit is not None:
                self._fly_orbit(dt)
            return events
        it = self.items[self.seq]
        if it.command == m.MAV_CMD_NAV_TAKEOFF:
            self._take_off(it, dt, events)
        elif self._orbit is not None:
            self._loiter(dt, events)
        elif self._landing:
            self._descend(self._target(it)[2], dt, events)
        else:
            self._fly_leg(it, self._target(it), dt, events)
        return events

    def _target(self, it) -> tuple[float, float, float]:
        if it.command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:  # at its altitude; a copter then lands at home
            return 0.0, 0.0, 0.0 if self._landing else self.body.u
        return self.item_target(it)

    def _take_off(self, it, dt: float, events: list[Event]) -> None:
        b = self.body
        _, _, ut = self.item_target(it)
        b.speed_m_s = 0.0 if not b.airborne else b.speed_m_s
        b.airborne = True
        if self.params.kind == "plane":  # climb-out along the heading at cruise speed
            b.speed_m_s = self.speeds.flown_m_s(self.params, b.heading_rad, self.air.drift,
                                                b.home[2] + b.height_m)[0]
            rate = self.params.takeoff_climb_m_s or self.params.climb_rate_m_s
            du = max(0.0, min(rate * dt, ut - b.u))
            b.u += du
            b.vz_m_s = du / dt
        else:
            b.climb(ut, dt)
        if b.speed_m_s:
            b.move(dt)
        if b.u >= ut - 0.5:
            self._advance(events)

    def _loiter(self, dt: float, events: list[Event]) -> None:
        self._fly_orbit(dt)
        ce, cn, r, cw, ut, left = self._orbit
        if left is not None:
            left -= dt
            self._orbit = (ce, cn, r, cw, ut, left)
            if left <= 0:
                self._advance(events)

    def _descend(self, tu: float, dt: float, events: list[Event]) -> None:
        """NAV_LAND (or a copter's RTL) over its point: down to ``tu``, then landed."""
        b, p = self.body, self.params
        b.speed_m_s = 0.0
        b.drift_e_m_s = b.drift_n_m_s = 0.0  # over its point, as a VTOL / copter lands
        if p.kind == "copter" and p.land_speed_m_s > 0 and b.u - tu < LAND_SPEED_BELOW_M:
            du = max(-p.land_speed_m_s * dt, tu - b.u)
            b.u += du
            b.vz_m_s = du / dt
        else:
            b.climb(tu, dt)
        if b.u <= tu + 0.1:
            b.u = tu
            b.vz_m_s = 0.0
            b.airborne = False
            self.active = False
            self.complete = True
            self.landed = True
            self._landing = False
            events.append(Event("reached", self.seq))
            events.append(Event("landed", self.seq))

    def _fly_leg(self, it, target, dt: float, events: list[Event]) -> None:
        """Toward the item's point; on arrival advance, or land, or begin a loiter / hold."""
        b, cmd = self.body, it.command
        te, tn, tu = target
        b.airborne = True
        de, dn = te - b.e, tn - b.n
        was = b.speed_m_s
        if self.params.kind == "copter":
            course = math.atan2(de, dn) if (de or dn) else b.heading_rad
        else:
            course = course_on_leg(b, self._line_from or self._leg_from, te, tn,
                                   self.params.l1_distance_m(b.ground_speed_m_s))
        b.speed_m_s, off = self.speeds.flown_m_s(self.params, course, self.air.drift,
                                                 b.home[2] + b.height_m)
        if self.params.kind == "copter":
            b.drift_e_m_s, b.drift_n_m_s = off * math.cos(course), -off * math.sin(course)
            b.point_along_leg(self._leg_from, de, dn, tu, self.params)
            fe, fn = self._leg_from[:2] if self._leg_from else (b.e, b.n)
            b.speed_m_s = copter_speed_m_s(self, it, b.speed_m_s, was, math.hypot(de, dn),
                                           te - fe, tn - fn, dt)
        elif self.params.l1_damping > 0:
            l1_steer(b, self._line_from or self._leg_from, te, tn, dt)
        else:
            b.steer_track(course, dt)
        b.climb(b.slope_target(self._leg_from, te, tn, tu), dt)
        b.move(dt)
        dist = math.hypot(te - b.e, tn - b.n)
        radius = it.param2 if (cmd == m.MAV_CMD_NAV_WAYPOINT and it.param2 > 0) \
            else self.params.acceptance_radius_m
        line = self._line_from or self._leg_from
        fe, fn = line[:2] if line else (b.e, b.n)
        le, ln = te - fe, tn - fn
        passed = (le * (b.e - te) + ln * (b.n - tn)) > 0 and math.hypot(le, ln) > radius
        if not passed and (dist > radius or dist > turn_distance_m(self, it, radius, le, ln)):
            return
        if cmd == m.MAV_CMD_NAV_LAND or (cmd == m.MAV_CMD_NAV_RETURN_TO_LAUNCH and self.params.kind == "copter"):
            self._landing = True  # ArduCopter's RTL lands and disarms (measured on SITL 4.7)
        elif cmd in LOITERS or (cmd == m.MAV_CMD_NAV_WAYPOINT and it.param1 > 0) \
                or cmd == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._begin_loiter(it, te, tn, tu, events)
        else:
            self._advance(events, line_from=(te, tn))

    def _begin_loiter(self, it, te: float, tn: float, tu: float, events: list[Event]) -> None:
        """A loiter, a waypoint's hold or an RTL reached its point: orbit there (a copter holds
        it), for its time / turns or for ever."""
        cmd = it.command
        v = self.cruise_m_s()
        rmin = 1.05 * self.params.turn_radius_m(v)
        p3 = it.param3 if cmd in LOITERS else 0.0
        r = max(abs(p3) or self.params.loiter_radius_m, rmin)
        cw = p3 >= 0
        if cmd == m.MAV_CMD_NAV_LOITER_TIME:
            left = float(it.param1)
        elif cmd == m.MAV_CMD_NAV_LOITER_TURNS:
            left = float(it.param1) * 2 * math.pi * r / v
        elif cmd == m.MAV_CMD_NAV_WAYPOINT:
            left = float(it.param1)
        else:
            left = None  # LOITER_UNLIM and RTL: for ever
        if self.params.kind == "copter" and cmd != m.MAV_CMD_NAV_LOITER_TURNS:
            r = 0.0  # a copter holds the point
        if left is None and self.params.kind == "generic":
            events.append(Event("reached", self.seq))
            self.complete = True
        self._orbit = (te, tn, r, cw, tu, left)
