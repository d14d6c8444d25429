"""Kinematic flight of one mock vehicle through its stored mission, in simulated time.

State is kept in local east/north/up metres around the vehicle's home (pymap3d's WGS84
tangent plane, so converting a waypoint to local metres and the flown position back gives the
same latitude, longitude and altitude).  One :meth:`Flight.step` advances ``dt`` simulated
seconds:

* heading psi (rad, clockwise from north) turns toward the desired course at most at the
  coordinated-turn rate  omega = g tan(phi_max) / v  (g = 9.80665 m/s^2, phi_max the bank limit,
  v the horizontal speed in m/s);
* position  e += v sin(psi) dt,  n += v cos(psi) dt;
* altitude  u += clip(u_target - u, -sink_rate dt, +climb_rate dt), where on a waypoint leg
  u_target slides linearly from the leg's start altitude to the waypoint's with the horizontal
  progress along the leg (as ArduPlane's altitude slope and a multirotor's straight 3D leg do);
* a waypoint is reached within its acceptance radius (param2, or the default) or once past the
  line through it perpendicular to the leg (as ArduPlane does, so a waypoint inside the turning
  circle is not orbited forever).

Mission items: NAV_TAKEOFF climbs vertically at the climb-rate limit to its altitude (a VTOL /
multirotor-like take-off), then legs fly at the speed of the last DO_CHANGE_SPEED (param2 m/s)
or the cruise speed; NAV_WAYPOINT (param1 hold s, param2 acceptance m), NAV_LOITER_UNLIM /
LOITER_TIME (param1 s) / LOITER_TURNS (param1 turns) orbit at param3 metres (sign: + clockwise;
0 -> default radius, never tighter than the turning radius v^2 / (g tan phi_max)), NAV_LAND flies
to the point and descends at the sink-rate limit, then disarms; NAV_RETURN_TO_LAUNCH flies home
at its altitude and loiters (a "copter" lands there and disarms, as ArduCopter's RTL); DO_JUMP
(param1 seq, param2 repeats) and DO_SET_HOME act at once.  After the last item the vehicle
loiters where it is.  Terrain frames are flown as relative to home (the mock has
no terrain model).

That is the "generic" model (``FlightParams.kind``).  :func:`sitl_mock.limits.ardupilot_flight` gives the limits of
an ArduPilot vehicle from its parameters, with two more kinds measured on real SITL: "copter"
(top speed from ANGLE_MAX whatever DO_CHANGE_SPEED asks, straight 3-D legs slowed to the climb /
descent limits, hover at the end and at loiters) and "plane" (airspeed within its limits,
DO_CHANGE_SPEED rules of ArduPlane, an L1-like turn-rate cap, take-off along the heading, no
MISSION_ITEM_REACHED / completion for LOITER_UNLIM).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymap3d

from ._mav import mavlink2 as m

G_MPS2 = 9.80665

ABSOLUTE_FRAMES = {m.MAV_FRAME_GLOBAL, m.MAV_FRAME_GLOBAL_INT}
RELATIVE_FRAMES = {m.MAV_FRAME_GLOBAL_RELATIVE_ALT, m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                   m.MAV_FRAME_GLOBAL_TERRAIN_ALT, m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
LOITERS = {m.MAV_CMD_NAV_LOITER_UNLIM, m.MAV_CMD_NAV_LOITER_TIME, m.MAV_CMD_NAV_LOITER_TURNS}


@dataclass(frozen=True)
class FlightParams:
    """Performance limits of a mock vehicle (SI units).

    cruise_speed_mps: horizontal speed until a DO_CHANGE_SPEED; max_bank_deg: bank limit phi_max;
    climb_rate_mps / sink_rate_mps: vertical speed limits; acceptance_radius_m: used when an
    item's param2 is 0; loiter_radius_m: used when a loiter's param3 is 0; step_s: simulated
    integration step.
    """

    cruise_speed_mps: float = 15.0
    max_bank_deg: float = 30.0
    climb_rate_mps: float = 5.0
    sink_rate_mps: float = 3.0
    acceptance_radius_m: float = 10.0
    loiter_radius_m: float = 60.0
    step_s: float = 0.1
    #: "generic" (the kinematics above, any speed asked), "plane" (ArduPlane-like) or "copter"
    #: (ArduCopter-like); see :func:`ardupilot_flight`.
    kind: str = "generic"
    min_speed_mps: float = 0.0
    max_speed_mps: float = math.inf
    #: plane: L1 navigation's turn-rate cap pi / (NAVL1_PERIOD * NAVL1_DAMPING), rad/s
    turn_rate_cap_rad_s: float = math.inf
    #: plane: climb-out rate of a take-off (m/s); 0 = climb_rate_mps
    takeoff_climb_mps: float = 0.0
    #: copter: final descent rate of a landing below 10 m (m/s); 0 = sink_rate_mps
    land_speed_mps: float = 0.0

    def turn_rate_rad_s(self, speed_mps: float) -> float:
        """omega = min(g tan(phi_max) / v, the L1 cap) in rad/s (v floored at 1 m/s)."""
        w = G_MPS2 * math.tan(math.radians(self.max_bank_deg)) / max(speed_mps, 1.0)
        return min(w, self.turn_rate_cap_rad_s)

    def turn_radius_m(self, speed_mps: float) -> float:
        """R = max(v^2 / (g tan(phi_max)), v / L1 cap) in metres."""
        r = speed_mps ** 2 / (G_MPS2 * math.tan(math.radians(self.max_bank_deg)))
        if math.isfinite(self.turn_rate_cap_rad_s):
            r = max(r, speed_mps / self.turn_rate_cap_rad_s)
        return r


@dataclass
class Event:
    """Something telemetry must report: kind ``reached`` (seq), ``current`` (seq), ``landed``."""

    kind: str
    seq: int = -1


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Flight:
    """Position, attitude and mission progress of one vehicle.

    home: (lat_deg, lon_deg, alt_amsl_m).  e, n, u: metres east, north, up of home.
    heading_rad: clockwise from north.  speed_mps: horizontal.  vz_mps: up positive.
    """

    params: FlightParams
    home: tuple[float, float, float]
    e: float = 0.0
    n: float = 0.0
    u: float = 0.0
    heading_rad: float = 0.0
    speed_mps: float = 0.0
    vz_mps: float = 0.0
    airborne: bool = False
    active: bool = False  # flying the mission (armed, AUTO)
    complete: bool = False
    landed: bool = False  # touched down at the end of a NAV_LAND
    items: list = field(default_factory=list)
    seq: int = 0
    commanded_speed_mps: float | None = None
    _orbit: tuple | None = None  # (ce, cn, radius, clockwise, u_target, seconds_left or None)
    _leg_from: tuple[float, float] | None = None
    _jumps: dict = field(default_factory=dict)
    _landing: bool = False
    _targets: dict = field(default_factory=dict)

    # --- geodesy -------------------------------------------------------------------------
    def to_local(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple[float, float, float]:
        """Geodetic (deg, deg, m AMSL) -> local (e, n, u) metres around home."""
        e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, alt_amsl_m, *self.home)
        return float(e), float(n), float(u)

    def geodetic(self) -> tuple[float, float, float]:
        """The current position as (lat_deg, lon_deg, alt_amsl_m)."""
        lat, lon, h = pymap3d.enu2geodetic(self.e, self.n, self.u, *self.home)
        return float(lat), float(lon), float(h)

    def item_target(self, it) -> tuple[float, float, float]:
        """Local (e, n, u) of a mission item; lat = lon = 0 means "here" (where the vehicle
        was when the item became current).  Cached per item while it is being flown."""
        key = id(it)
        hit = self._targets.get(key)
        if hit is not None:
            return hit
        if len(self._targets) > 64:
            self._targets.clear()
        self._targets[key] = self._item_target(it)
        return self._targets[key]

    def _item_target(self, it) -> tuple[float, float, float]:
        if it.frame in ABSOLUTE_FRAMES:
            alt = it.z
        else:
            alt = self.home[2] + it.z
        if it.x == 0 and it.y == 0:
            lat, lon, _ = self.geodetic()
        else:
            lat, lon = it.x * 1e-7, it.y * 1e-7
        return self.to_local(lat, lon, alt)

    # --- control -------------------------------------------------------------------------
    def start(self, items, first_seq: int) -> list[Event]:
        """Begin flying ``items`` (stored Item objects) at ``first_seq``."""
        self.items = list(items)
        self._targets = {}
        self.landed = False
        self.active = True
        self.complete = False
        self._jumps = {}
        self._orbit = None
        self._landing = False
        self._leg_from = (self.e, self.n)
        self._leg_from_u = self.u
        return self._enter(first_seq)

    def stop(self) -> None:
        """Stop following the mission (disarm or mode change); on the ground speed drops to 0."""
        self.active = False
        if not self.airborne:
            self.speed_mps = 0.0
            self.vz_mps = 0.0

    def set_seq(self, seq: int) -> list[Event]:
        """Jump to item ``seq`` (MISSION_SET_CURRENT while flying)."""
        self._orbit = None
        self._landing = False
        self._leg_from = (self.e, self.n)
        self._leg_from_u = self.u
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
            self._orbit = None
            self._landing = False
            self._leg_from = (self.e, self.n)
            self._leg_from_u = self.u
            return True, self._enter(self.seq)
        if cur is not None and not self.complete:
            if self.seq < len(items):
                items[self.seq] = cur
            else:  # the running item is past the new end: finish it, then the mission ends
                items += [cur] * (self.seq + 1 - len(items))
        self.items = items
        return False, []

    def _cruise(self) -> float:
        v = self.commanded_speed_mps or self.params.cruise_speed_mps
        return min(max(v, self.params.min_speed_mps), self.params.max_speed_mps)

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
                self._change_speed(it)
                events.append(Event("do", seq))
                seq += 1
                continue
            if cmd == m.MAV_CMD_DO_SET_HOME:
                seq += 1
                continue
            if cmd == m.MAV_CMD_DO_JUMP:
                left = self._jumps.setdefault(seq, int(it.param2))
                if left != 0:  # -1 repeats forever
                    if left > 0:
                        self._jumps[seq] = left - 1
                    seq = int(it.param1)
                else:
                    seq += 1
                continue
            self.seq = seq
            self._targets = {}
            events.append(Event("current", seq))
            return events

    def _change_speed(self, it) -> None:
        self.change_speed(int(it.param1), float(it.param2))

    def change_speed(self, speed_type: int, v: float) -> bool:
        """DO_CHANGE_SPEED (mission item or COMMAND_LONG; v m/s): generic takes it as is; a
        copter up to its top speed; a plane an airspeed (type 0) only within [min, max] (else
        ignored, as ArduPlane does), a ground speed (type 1) as a minimum, clamped to the
        airspeed limits.  False when the speed was not taken."""
        if v <= 0:
            return False
        p = self.params
        if p.kind == "copter":
            self.commanded_speed_mps = min(v, p.max_speed_mps)
        elif p.kind == "plane":
            if speed_type == m.SPEED_TYPE_GROUNDSPEED:
                self.commanded_speed_mps = min(max(v, p.cruise_speed_mps), p.max_speed_mps)
            elif p.min_speed_mps <= v <= p.max_speed_mps:
                self.commanded_speed_mps = v
            else:
                return False
        else:
            self.commanded_speed_mps = v
        return True

    def _finish_mission(self) -> None:
        self.complete = True
        if self.airborne and self.params.kind == "copter":
            self._orbit = (self.e, self.n, 0.0, True, self.u, None)  # hover where it is
        elif self.airborne:
            r = max(self.params.loiter_radius_m, 1.05 * self.params.turn_radius_m(self._cruise()))
            ce = self.e - r * math.cos(self.heading_rad)
            cn = self.n + r * math.sin(self.heading_rad)
            self._orbit = (ce, cn, r, True, self.u, None)

    def _advance(self, events: list[Event]) -> None:
        events.append(Event("reached", self.seq))
        self._leg_from = (self.e, self.n)
        self._leg_from_u = self.u
        self._orbit = None
        events.extend(self._enter(self.seq + 1))

    def _slope_target(self, te: float, tn: float, tu: float) -> float:
        """Altitude target (m) on the leg toward (te, tn, tu): linear in horizontal progress."""
        if not self._leg_from or getattr(self, "_leg_from_u", None) is None:
            return tu
        fe, fn = self._leg_from
        total = math.hypot(te - fe, tn - fn)
        if total < 1e-6:
            return tu
        left = math.hypot(te - self.e, tn - self.n)
        frac = min(1.0, max(0.0, 1.0 - left / total))
        return self._leg_from_u + frac * (tu - self._leg_from_u)

    # --- physics -------------------------------------------------------------------------
    def _steer(self, course_rad: float, dt: float) -> None:
        w = self.params.turn_rate_rad_s(self.speed_mps)
        err = _wrap(course_rad - self.heading_rad)
        self.heading_rad = _wrap(self.heading_rad + max(-w * dt, min(w * dt, err)))

    def _climb(self, u_target: float, dt: float) -> None:
        du = max(-self.params.sink_rate_mps * dt, min(self.params.climb_rate_mps * dt,
                                                      u_target - self.u))
        self.u += du
        self.vz_mps = du / dt

    def _move(self, dt: float) -> None:
        self.e += self.speed_mps * math.sin(self.heading_rad) * dt
        self.n += self.speed_mps * math.cos(self.heading_rad) * dt

    def _fly_orbit(self, dt: float) -> None:
        ce, cn, r, cw, ut, _ = self._orbit
        if r <= 0:  # copter hover: hold the point
            self.speed_mps = 0.0
            self.e, self.n = ce, cn
            self._climb(ut, dt)
            return
        pe, pn = self.e - ce, self.n - cn
        d = math.hypot(pe, pn) or 1e-6
        te, tn = (pn / d, -pe / d) if cw else (-pn / d, pe / d)
        k = 2.0 * (d - r) / r
        de, dn = te - k * pe / d, tn - k * pn / d
        self.speed_mps = self._cruise()
        self._steer(math.atan2(de, dn), dt)
        self._climb(ut, dt)
        self._move(dt)

    def _copter_leg(self, de: float, dn: float, tu: float) -> None:
        """A copter points straight at the waypoint and slows down so that its climb or descent
        limit keeps it on the straight 3-D leg."""
        self.heading_rad = math.atan2(de, dn) if (de or dn) else self.heading_rad
        fe, fn = self._leg_from if self._leg_from else (self.e, self.n)
        fu = getattr(self, "_leg_from_u", None)
        if fu is None:
            return
        h = math.hypot(de + self.e - fe, dn + self.n - fn)
        dz = tu - fu
        if h < 1e-6 or abs(dz) < 1e-6:
            return
        rate = self.params.climb_rate_mps if dz > 0 else self.params.sink_rate_mps
        self.speed_mps = min(self.speed_mps, rate * h / abs(dz))

    def step(self, dt: float) -> list[Event]:
        """Advance ``dt`` simulated seconds; returns the events (reached, current, landed)."""
        events: list[Event] = []
        if not self.active:
            if self.airborne:  # not following the mission but still in the air: keep orbiting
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
        cmd = it.command
        if cmd == m.MAV_CMD_NAV_TAKEOFF:
            _, _, ut = self.item_target(it)
            self.speed_mps = 0.0 if not self.airborne else self.speed_mps
            self.airborne = True
            if self.params.kind == "plane":  # climb-out along the heading at cruise speed
                self.speed_mps = self._cruise()
                rate = self.params.takeoff_climb_mps or self.params.climb_rate_mps
                du = max(0.0, min(rate * dt, ut - self.u))
                self.u += du
                self.vz_mps = du / dt
            else:
                self._climb(ut, dt)
            if self.speed_mps:
                self._move(dt)
            if self.u >= ut - 0.5:
                self._advance(events)
            return events
        if cmd == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:  # at its altitude; a copter then lands at home
            te, tn, tu = 0.0, 0.0, 0.0 if self._landing else self.u
        else:
            te, tn, tu = self.item_target(it)
        if self._orbit is not None:
            self._fly_orbit(dt)
            ce, cn, r, cw, ut, left = self._orbit
            if left is not None:
                left -= dt
                self._orbit = (ce, cn, r, cw, ut, left)
                if left <= 0:
                    self._advance(events)
            return events
        if self._landing:
            self.speed_mps = 0.0
            if self.params.kind == "copter" and self.params.land_speed_mps > 0 \
                    and self.u - tu < 10.0:
                du = max(-self.params.land_speed_mps * dt, tu - self.u)
                self.u += du
                self.vz_mps = du / dt
            else:
                self._climb(tu, dt)
            if self.u <= tu + 0.1:
                self.u = tu
                self.vz_mps = 0.0
                self.airborne = False
                self.active = False
                self.complete = True
                self.landed = True
                self._landing = False
                events.append(Event("reached", self.seq))
                events.append(Event("landed", self.seq))
            return events
        # fly toward (te, tn)
        self.airborne = True
        self.speed_mps = self._cruise()
        de, dn = te - self.e, tn - self.n
        if self.params.kind == "copter":
            self._copter_leg(de, dn, tu)
        else:
            self._steer(math.atan2(de, dn), dt)
        self._climb(self._slope_target(te, tn, tu), dt)
        self._move(dt)
        dist = math.hypot(te - self.e, tn - self.n)
        radius = it.param2 if (cmd == m.MAV_CMD_NAV_WAYPOINT and it.param2 > 0) \
            else self.params.acceptance_radius_m
        fe, fn = self._leg_from if self._leg_from else (self.e, self.n)
        le, ln = te - fe, tn - fn
        passed = (le * (self.e - te) + ln * (self.n - tn)) > 0 and math.hypot(le, ln) > radius
        if dist > radius and not passed:
            return events
        if cmd == m.MAV_CMD_NAV_LAND or (cmd == m.MAV_CMD_NAV_RETURN_TO_LAUNCH and self.params.kind == "copter"):
            self._landing = True  # ArduCopter's RTL lands and disarms (measured on SITL 4.7)
            return events
        if cmd in LOITERS or (cmd == m.MAV_CMD_NAV_WAYPOINT and it.param1 > 0) \
                or cmd == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            v = self._cruise()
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
            return events
        self._advance(events)
        return events
