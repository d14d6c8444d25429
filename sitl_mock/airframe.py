"""Where one mock vehicle is and how it moves: its kinematic state and the physics of a step.

State in local east/north/up metres around the vehicle's home (the WGS84 tangent plane: pymap3d
to local metres, :mod:`sitl_mock.geodesy` back, agreeing to under a micrometre, so converting a
waypoint to local metres and the flown position back gives the same latitude, longitude and
altitude).  Per step of ``dt`` simulated seconds:

* heading psi (rad, clockwise from north) turns toward a course at most at the coordinated-turn
  rate  omega = g tan(phi_max) / v  (g = 9.80665 m/s^2, phi_max the bank limit, v the horizontal
  speed in m/s), :meth:`Airframe.steer`;
* position  e += v sin(psi) dt,  n += v cos(psi) dt, :meth:`Airframe.move`;
* altitude  u += clip(u_target - u, -sink_rate dt, +climb_rate dt), :meth:`Airframe.climb`;
* an orbit of radius r around (ce, cn) is followed by steering along the tangent with a radial
  correction k = 2 (d - r) / r; radius 0 holds the point (a copter's hover), :meth:`Airframe.orbit`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymap3d

from .flight_params import FlightParams
from .geodesy import LocalFrame


def wrap_rad(a: float) -> float:
    """``a`` wrapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Airframe:
    """Position and motion of one vehicle.

    home: (lat_deg, lon_deg, alt_amsl_m).  e, n, u: metres east, north, up of home.
    heading_rad: clockwise from north.  speed_m_s: horizontal.  vz_m_s: up positive.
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
    _frame: LocalFrame | None = field(default=None, repr=False, compare=False)
    _geo: tuple | None = field(default=None, repr=False, compare=False)  # ((e, n, u, home), geodetic)

    # --- geodesy -------------------------------------------------------------------------
    def to_local(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> tuple[float, float, float]:
        """Geodetic (deg, deg, m AMSL) -> local (e, n, u) metres around home."""
        e, n, u = pymap3d.geodetic2enu(lat_deg, lon_deg, alt_amsl_m, *self.home)
        return float(e), float(n), float(u)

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

    def climb(self, u_target: float, dt: float) -> None:
        """Toward altitude ``u_target`` (m above home) within the climb / sink limits."""
        du = max(-self.params.sink_rate_m_s * dt, min(self.params.climb_rate_m_s * dt,
                                                      u_target - self.u))
        self.u += du
        self.vz_m_s = du / dt

    def move(self, dt: float) -> None:
        """Along the heading at the current speed."""
        self.e += self.speed_m_s * math.sin(self.heading_rad) * dt
        self.n += self.speed_m_s * math.cos(self.heading_rad) * dt

    def orbit(self, ce: float, cn: float, r: float, clockwise: bool, u_target: float,
              speed_m_s: float, dt: float) -> None:
        """Follow the circle of radius ``r`` around (ce, cn) at ``speed_m_s``; r <= 0 holds the
        point (speed 0)."""
        if r <= 0:  # copter hover: hold the point
            self.speed_m_s = 0.0
            self.e, self.n = ce, cn
            self.climb(u_target, dt)
            return
        pe, pn = self.e - ce, self.n - cn
        d = math.hypot(pe, pn) or 1e-6
        te, tn = (pn / d, -pe / d) if clockwise else (-pn / d, pe / d)
        k = 2.0 * (d - r) / r
        de, dn = te - k * pe / d, tn - k * pn / d
        self.speed_m_s = speed_m_s
        self.steer(math.atan2(de, dn), dt)
        self.climb(u_target, dt)
        self.move(dt)
