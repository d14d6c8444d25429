"""Local <-> geodetic for missions (pymap3d, WGS84), the vehicle's home and item altitudes.

Local x east / y north (km) -> latitude/longitude with ``enu2geodetic(1000 x, 1000 y, 0, origin)``;
altitudes are height above the datum, as in the planner and the terrain model: ``AMSL_m =
origin.alt_m + 1000 z_km`` (see :mod:`gcs.mission.build`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pymap3d

from ..dialect import MAV
from .encoding import f32
from .items import MissionItem

if TYPE_CHECKING:  # for the annotations only: gcs upload / download need not load the planner
    from planner.result import VehiclePlan
    from planner.scenario import Scenario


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

def ground_km(scenario: Scenario, x: float, y: float) -> float:
    return float(scenario.terrain.height_km(x, y))


def starts_with_takeoff(path: np.ndarray, scenario: Scenario, tol_km: float) -> bool:
    x, y, z = path[0]
    return z <= ground_km(scenario, x, y) + scenario.constraints.clearance_km + tol_km


def home_z_km(vp: VehiclePlan, scenario: Scenario, tolerance_m: float = 0.5) -> float:
    """Local z (km) of the vehicle's home: its start if the path takes off there, else the ground under it."""
    p = np.asarray(vp.path_km, float)
    if starts_with_takeoff(p, scenario, tolerance_m / 1000.0):
        return float(p[0, 2])
    return ground_km(scenario, p[0, 0], p[0, 1])


def mission_home(vp: VehiclePlan, scenario: Scenario, tolerance_m: float = 0.5) -> tuple[int, int, float]:
    """The vehicle's home as (lat degE7, lon degE7, altitude m AMSL): ArduPilot's item 0, a .plan's
    ``plannedHomePosition``, the reference of the relative frame."""
    p = np.asarray(vp.path_km, float)
    lat, lon = local_to_latlon_e7(p[0, 0], p[0, 1], scenario.origin)
    return int(lat), int(lon), f32(scenario.origin.alt_m + 1000.0 * home_z_km(vp, scenario, tolerance_m))



def alt_in_frame(frame: int, x: float, y: float, z_km: float, home_z: float, scenario: Scenario) -> float:
    """Item altitude (m) in ``frame`` of local point (x, y, z) km."""
    if frame == MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT:
        return 1000.0 * (z_km - home_z)
    if frame == MAV.MAV_FRAME_GLOBAL_INT:
        return scenario.origin.alt_m + 1000.0 * z_km
    if frame == MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT:
        return 1000.0 * (z_km - ground_km(scenario, x, y))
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
        z = ground_km(scenario, x, y) + item.z / 1000.0
    else:
        raise ValueError(f"item {item.seq}: frame {item.frame} has no global position")
    return x, y, z
