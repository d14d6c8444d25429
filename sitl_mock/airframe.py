"""Where one mock vehicle is and how it moves: its kinematic state and the physics of a step.

State in local east/north/up metres around the vehicle's home (the WGS84 tangent plane: pymap3d
to local metres, :mod:`sitl_mock.geodesy` back, agreeing to under a micrometre, so converting a
waypoint to local metres and the flown position back gives the same latitude, longitude and
altitude).  Per step of ``dt`` simulated seconds:

* heading psi (rad, clockwise from north) turns toward a course at most at the coordinated-turn
  rate  omega = g tan(phi_max) / v  (g = 9.80665 m/s^2, phi_max the bank limit, v the horizontal
  speed in m/s), :meth:`Airframe.steer`;
* position  e += (v sin(psi) + w_e) dt,  n += (v cos(psi) + w_n) dt, :meth:`Airframe.move`, with
  (w_e, w_n) the wind the body drifts with (``drift_e_m_s``, ``drift_n_m_s``: a plane's or a
  generic vehicle's wind, zero for a copter, which leans into it);
* in wind a course over the ground is flown by crabbing: the heading psi = chi - asin(w_r / v)
  for a course chi and a wind w_r across it (to its right), as ArduPlane's L1 navigation holds
  the track of a leg, :meth:`Airframe.steer_track`;
* altitude  u += clip(u_target - u, -sink_rate dt, +climb_rate dt), :meth:`Airframe.climb`;
* an orbit of radius r around (ce, cn) is followed by steering the track along the tangent with
  a radial correction k = 2 (d - r) / r; radius 0 holds the point (a copter's hover; in a wind
  beyond its top speed it is blown downwind at the difference), :meth:`Airframe.orbit`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymap3d

from ._mav import mavlink2 as m
from .flight_params import FlightParams
from .geodesy import LocalFrame


#: Frames whose altitude is above mean sea level (the others: above home).
ABSOLUTE_FRAMES = {m.MAV_FRAME_GLOBAL, m.MAV_FRAME_GLOBAL_INT}
#: A hovering copter this close to its point (m) stands on it.
HOVER_HOLD_M = 0.5


def wrap_rad(a: float) -> float:
    """``a`` wrapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Airframe:
    """Position and motion of one vehicle.

    home: (lat_deg, lon_deg, alt_amsl_m).  e, n, u: metres east, north, up of home.
    heading_rad: clockwise from north (where the nose points).  speed_m_s: horizontal speed
    along the heading (a plane's or generic vehicle's true airspeed, a copter's ground speed).
    vz_m_s: up positive.  drift_e_m_s / drift_n_m_s: the wind the body drifts with (m/s).
    """

    params: FlightParams
    home: tuple[float, float, float]
    e: float = 0.0
    n: float = 0.0
    u: float = 0.0
    heading_rad: float = 0.0
    speed_m_s: float = 0.0
    vz_m_s: float = 0.0
    airborne: bool = False
    drift_e_m_s: float = 0.0
    drift_n_m_s: float = 0.0
    _frame: LocalFrame | None = field(default=None, repr=False, compare=False)
    _geo: tuple | None = field(default=None, repr=False, compare=False)  # ((e, n, u, home), geodetic)

    # --- geodesy -------------------------------------------------------------------------
    def to_local(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple[float, float, float]:
        """Geodetic (deg, deg, m AMSL) -> local (e, n, u) metres around home."""
        e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, alt_amsl_m, *self.home)
        return float(e), float(n), float(u)

    def target_of(self, it) -> tuple[float, float, float]:
        """Local (e, n, u) of mission item ``it``; lat = lon = 0 means "here"."""
        alt = it.z if it.frame in ABSOLUTE_FRAMES else self.home[2] + it.z
        if it.x == 0 and it.y == 0:
            lat, lon, _ = self.geodetic()
        else:
            lat, lon = it.x * 1e-7, it.y * 1e-7
        return self.to_local(lat, lon, alt)

    def geodetic(self) -> tuple[float, float, float]:
        """The current position as (lat_deg, lon_deg, alt_amsl_m) (:mod:`sitl_mock.geodesy`:
        plain floats, it runs for every position message)."""
        key = (self.e, self.n, self.u, self.home)
        if self._geo is not None and self._geo[0] == key:
            return self._geo[1]  # the same state: several messages of one step
        if self._frame is None or self._frame.home != self.home:
            self._frame = LocalFrame(self.home)
        geo = self._frame.to_geodetic(self.e, self.n, self.u)
        self._geo = (key, geo)
        return geo

    # --- physics -------------------------------------------------------------------------
    def steer(self, course_rad: float, dt: float) -> None:
        """Turn toward ``course_rad`` at most at the turn rate of the current speed."""
        w = self.params.turn_rate_rad_s(self.speed_m_s)
        err = wrap_rad(course_rad - self.heading_rad)
        self.heading_rad = wrap_rad(self.heading_rad + max(-w * dt, min(w * dt, err)))

    def steer_track(self, course_rad: float, dt: float) -> None:
        """Turn toward the heading that makes the track over the ground ``course_rad`` in the
        drift wind (crabbing; pointing straight across when the wind is stronger than the
        speed)."""
        we, wn = self.drift_e_m_s, self.drift_n_m_s
        if we or wn:
            across = we * math.cos(course_rad) - wn * math.sin(course_rad)
            course_rad -= math.asin(max(-1.0, min(1.0, across / max(self.speed_m_s, 1e-6))))
        self.steer(course_rad, dt)

    def ground_velocity(self) -> tuple[float, float]:
        """(east, north) m/s over the ground: the speed along the heading plus the drift."""
        return (self.speed_m_s * math.sin(self.heading_rad) + self.drift_e_m_s,
                self.speed_m_s * math.cos(self.heading_rad) + self.drift_n_m_s)

    @property
    def height_m(self) -> float:
        """Height above home (m), never below it: what the wind profile and the air's density
        are reckoned at."""
        return max(self.u, 0.0)

    @property
    def ground_speed_m_s(self) -> float:
        """Horizontal speed over the ground (m/s)."""
        if not (self.drift_e_m_s or self.drift_n_m_s):
            return abs(self.speed_m_s)
        return math.hypot(*self.ground_velocity())

    def feel(self, wind: tuple[float, float], top_m_s: float | None) -> None:
        """Drift with ``wind`` (east, north m/s) in the air; ``top_m_s`` (a copter, which leans
        into the wind): drift only with what is beyond that speed."""
        we, wn = wind if self.airborne else (0.0, 0.0)
        if top_m_s is not None and (we or wn):
            k = max(0.0, 1.0 - top_m_s / math.hypot(we, wn))
            we, wn = we * k, wn * k
        self.drift_e_m_s, self.drift_n_m_s = we, wn

    def slope_target(self, leg_from, te: float, tn: float, tu: float) -> float:
        """Altitude target (m) on the leg from ``leg_from`` (e, n, u or None) toward (te, tn,
        tu): linear in horizontal progress."""
        if leg_from is None:
            return tu
        fe, fn, fu = leg_from
        total = math.hypot(te - fe, tn - fn)
        if total < 1e-6:
            return tu
        left = math.hypot(te - self.e, tn - self.n)
        frac = min(1.0, max(0.0, 1.0 - left / total))
        return fu + frac * (tu - fu)

    def point_along_leg(self, leg_from, de: float, dn: float, tu: float, p) -> None:
        """A copter points straight at the waypoint (``de``, ``dn`` m away) and slows down so
        that its climb or descent limit (of FlightParams ``p``) keeps it on the straight 3-D leg
        from ``leg_from``."""
        self.heading_rad = math.atan2(de, dn) if (de or dn) else self.heading_rad
        if leg_from is None:
            return
        fe, fn, fu = leg_from
        h = math.hypot(de + self.e - fe, dn + self.n - fn)
        dz = tu - fu
        if h < 1e-6 or abs(dz) < 1e-6:
            return
        rate = p.climb_rate_m_s if dz > 0 else p.sink_rate_m_s
        self.speed_m_s = min(self.speed_m_s, rate * h / abs(dz))

    def climb(self, u_target: float, dt: float) -> None:
        """Toward altitude ``u_target`` (m above home) within the climb / sink limits."""
        du = max(-self.params.sink_rate_m_s * dt, min(self.params.climb_rate_m_s * dt,
                                                      u_target - self.u))
        self.u += du
        self.vz_m_s = du / dt

    def move(self, dt: float) -> None:
        """Along the heading at the current speed, and with the drift."""
        self.e += (self.speed_m_s * math.sin(self.heading_rad) + self.drift_e_m_s) * dt
        self.n += (self.speed_m_s * math.cos(self.heading_rad) + self.drift_n_m_s) * dt

    def orbit(self, ce: float, cn: float, r: float, clockwise: bool, u_target: float,
              speed_m_s: float, dt: float) -> None:
        """Follow the circle of radius ``r`` around (ce, cn) at ``speed_m_s``; r <= 0 holds the
        point (speed 0)."""
        if r <= 0:  # copter hover: hold the point (blown off it by the drift; then back to it)
            self.speed_m_s = 0.0
            off = math.hypot(ce - self.e, cn - self.n)
            if self.drift_e_m_s or self.drift_n_m_s:
                self.move(dt)
            elif off > HOVER_HOLD_M:
                self.heading_rad = math.atan2(ce - self.e, cn - self.n)
                self.speed_m_s = min(speed_m_s, off / dt)
                self.move(dt)
            else:
                self.e, self.n = ce, cn
            self.climb(u_target, dt)
            return
        pe, pn = self.e - ce, self.n - cn
        d = math.hypot(pe, pn) or 1e-6
        te, tn = (pn / d, -pe / d) if clockwise else (-pn / d, pe / d)
        k = 2.0 * (d - r) / r
        de, dn = te - k * pe / d, tn - k * pn / d
        self.speed_m_s = speed_m_s
        self.steer_track(math.atan2(de, dn), dt)
        self.climb(u_target, dt)
        self.move(dt)
