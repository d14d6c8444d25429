"""Local east/north/up metres around a home, to WGS84 latitude, longitude and height: on plain
floats, for the hot path (every GLOBAL_POSITION_INT and VFR_HUD a vehicle streams).

ENU -> ECEF: the home's ECEF position plus the ENU vector rotated by the tangent plane's axes
(east = (-sin lon, cos lon, 0), north = (-sin lat cos lon, -sin lat sin lon, cos lat),
up = (cos lat cos lon, cos lat sin lon, sin lat)).  ECEF -> geodetic: the textbook fixed-point
iteration on latitude (Hofmann-Wellenhof et al., GNSS, 2008, sec. 5.6.1):
phi = atan2(z, p (1 - e^2 N / (N + h))), N = a / sqrt(1 - e^2 sin^2 phi), h from p / cos(phi) - N
(or z / sin(phi) - N (1 - e^2) toward the poles), until phi moves less than 1e-14 rad.  pymap3d
(used elsewhere: item targets, tracks) does the same conversions on arrays at about 0.3 ms a
call; this agrees with it to well under a micrometre (tests/sitl_mock/test_geodesy.py).
"""
from __future__ import annotations

import math

#: WGS84 semi-major axis (m) and flattening.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
E2 = WGS84_F * (2.0 - WGS84_F)  # first eccentricity squared
MAX_ITERATIONS = 20


def geodetic_to_ecef(lat_deg: float, lon_deg: float, h_m: float) -> tuple[float, float, float]:
    """WGS84 geodetic (deg, deg, m) -> ECEF (m)."""
    phi, lam = math.radians(lat_deg), math.radians(lon_deg)
    sp = math.sin(phi)
    n = WGS84_A / math.sqrt(1.0 - E2 * sp * sp)
    return ((n + h_m) * math.cos(phi) * math.cos(lam), (n + h_m) * math.cos(phi) * math.sin(lam),
            (n * (1.0 - E2) + h_m) * sp)


def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """ECEF (m) -> WGS84 geodetic (deg, deg, m) by iterating on latitude."""
    p = math.hypot(x, y)
    lon = math.atan2(y, x)
    if p == 0.0:  # on the polar axis
        return math.copysign(90.0, z), math.degrees(lon), abs(z) - WGS84_A * math.sqrt(1.0 - E2)
    phi = math.atan2(z, p * (1.0 - E2))
    h = 0.0
    for _ in range(MAX_ITERATIONS):
        sp = math.sin(phi)
        n = WGS84_A / math.sqrt(1.0 - E2 * sp * sp)
        h = p / math.cos(phi) - n if abs(phi) < math.pi / 4 else z / sp - n * (1.0 - E2)
        nxt = math.atan2(z, p * (1.0 - E2 * n / (n + h)))
        if abs(nxt - phi) < 1e-14:
            phi = nxt
            break
        phi = nxt
    sp = math.sin(phi)
    n = WGS84_A / math.sqrt(1.0 - E2 * sp * sp)
    h = p / math.cos(phi) - n if abs(phi) < math.pi / 4 else z / sp - n * (1.0 - E2)
    return math.degrees(phi), math.degrees(lon), h


class LocalFrame:
    """The east/north/up tangent plane at ``home`` (lat_deg, lon_deg, alt_m)."""

    def __init__(self, home: tuple[float, float, float]):
        self.home = tuple(home)
        phi, lam = math.radians(home[0]), math.radians(home[1])
        self._sp, self._cp = math.sin(phi), math.cos(phi)
        self._sl, self._cl = math.sin(lam), math.cos(lam)
        self._origin = geodetic_to_ecef(*home)

    def to_geodetic(self, e: float, n: float, u: float) -> tuple[float, float, float]:
        """Local (e, n, u) metres -> (lat_deg, lon_deg, alt_m)."""
        sp, cp, sl, cl = self._sp, self._cp, self._sl, self._cl
        x0, y0, z0 = self._origin
        x = x0 - sl * e - sp * cl * n + cp * cl * u
        y = y0 + cl * e - sp * sl * n + cp * sl * u
        z = z0 + cp * n + sp * u
        return ecef_to_geodetic(x, y, z)
