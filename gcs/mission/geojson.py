"""GeoJSON export of a plan (RFC 7946) for GIS tools: one 3D LineString per vehicle.

Positions are ``[longitude_deg, latitude_deg, altitude_m]``; local km are turned into WGS84
with :func:`pymap3d.enu2geodetic` around the scenario's origin (lat, lon, alt_m).

Two readings of the local z are offered (``vertical=``):

* ``"datum"`` (default): z is height above the origin's level, the project's convention (the
  terrain model, ``planner.terrain.hgt_to_local_grid`` and ``gcs.mission.build``):
  ``alt = alt0 + 1000 z`` and latitude/longitude are those of the map point (x, y), i.e.
  ``enu2geodetic(1000 x, 1000 y, 0, ...)``.  So the GeoJSON shows exactly where the uploaded
  missions put the vehicles.  :func:`geodetic_to_local` inverts it (``geodetic2enu`` on the
  ENU plane, found by fixed-point steps).
* ``"enu"``: z is the *up* axis of the tangent plane at the origin, so
  ``alt = h`` of ``enu2geodetic(1000 x, 1000 y, 1000 z, lat0, lon0, alt0)`` and
  :func:`pymap3d.geodetic2enu` alone gives back x, y, z.  The tangent plane rises above the
  curved Earth by about r^2 / (2 R): 8 m at 10 km from the origin, 31 m at 20 km, so these
  altitudes are higher than what a vehicle flying the mission reaches.

The origin's ``alt_m`` is AMSL; as everywhere in this project the geoid-ellipsoid separation is
not modelled, so the altitude is "AMSL" in the same sense as the origin's.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pymap3d

from .fence import zone_ring
from .rally import rally_items

VERTICAL = ("datum", "enu")
_DEG_DIGITS = 10  # 1e-10 deg is ~0.01 mm
_ALT_DIGITS = 4  # 0.1 mm


def local_to_geodetic(points_km, origin, vertical: str = "datum") -> np.ndarray:
    """(N, 3) local x, y, z (km) -> (N, 3) longitude (deg), latitude (deg), altitude (m)."""
    if vertical not in VERTICAL:
        raise ValueError(f"vertical must be one of {VERTICAL}, got {vertical!r}")
    p = np.atleast_2d(np.asarray(points_km, dtype=float))
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must be an (N, 3) array of x, y, z in km, got shape {p.shape}")
    e, n, u = 1000.0 * p[:, 0], 1000.0 * p[:, 1], 1000.0 * p[:, 2]
    if vertical == "enu":
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, origin.lat_deg, origin.lon_deg, origin.alt_m)
    else:
        lat, lon, _ = pymap3d.enu2geodetic(e, n, np.zeros_like(u), origin.lat_deg, origin.lon_deg, origin.alt_m)
        alt = origin.alt_m + u
    return np.stack([np.asarray(lon, float), np.asarray(lat, float), np.asarray(alt, float)], axis=-1)


def geodetic_to_local(coords, origin, vertical: str = "datum") -> np.ndarray:
    """Inverse of :func:`local_to_geodetic`: (N, 3) lon (deg), lat (deg), alt (m) -> local km."""
    if vertical not in VERTICAL:
        raise ValueError(f"vertical must be one of {VERTICAL}, got {vertical!r}")
    c = np.atleast_2d(np.asarray(coords, dtype=float))
    lon, lat, alt = c[:, 0], c[:, 1], c[:, 2]
    o = origin
    if vertical == "enu":
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, o.lat_deg, o.lon_deg, o.alt_m)
        return np.stack([np.asarray(e), np.asarray(n), np.asarray(u)], axis=-1) / 1000.0
    h = np.full_like(lat, o.alt_m)
    for _ in range(3):  # the height of the ENU plane (up = 0) above this lat/lon
        e, n, u = pymap3d.geodetic2enu(lat, lon, h, o.lat_deg, o.lon_deg, o.alt_m)
        h = h - np.asarray(u)
    return np.stack([np.asarray(e) / 1000.0, np.asarray(n) / 1000.0, (alt - o.alt_m) / 1000.0], axis=-1)


def _positions(points_km, origin, vertical) -> list[list[float]]:
    g = local_to_geodetic(points_km, origin, vertical)
    return [[round(float(lo), _DEG_DIGITS), round(float(la), _DEG_DIGITS), round(float(a), _ALT_DIGITS)] for lo, la, a in g]


def _num(x):
    x = float(x)
    return x if np.isfinite(x) else None


def plan_to_geojson(plan, scenario, *, vertical: str = "datum") -> dict:
    """A GeoJSON FeatureCollection of the plan.

    Per vehicle: a ``LineString`` of its path (``role = "path"``, with ``sysid``, ``length_km``,
    ``straight_km``, ``speed_m_s``, ``arrival_s``, ``best_colony``), and two ``Point`` features
    ``role = "start"`` / ``"goal"``; per no-fly zone a ``Polygon`` (``role = "no_fly"``, 48 sides
    around the circle, with its radius and top); per rally point a ``Point`` (``role = "rally"``, at
    the degE7 position the vehicles get, ``alt_m_above_home``).  Coordinates ``[lon_deg, lat_deg, alt_m]`` (see the module
    docstring for ``vertical``).  Foreign members at the top say which scenario, algorithm and
    vertical reading produced it.
    """
    o = scenario.origin
    feats = []
    for v in plan.vehicles:
        coords = _positions(v.path_km, o, vertical)
        feats.append({
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords},
            "properties": {
                "role": "path",
                "name": f"UAV {v.sysid} path",
                "sysid": int(v.sysid),
                "length_km": _num(v.length_km),
                "straight_km": _num(v.straight_km),
                "speed_m_s": _num(v.speed_m_s),
                "arrival_s": _num(v.arrival_s),
                "waypoints": len(coords),
                "best_colony": plan.best_sysid == v.sysid,
            },
        })
        for role, c in (("start", coords[0]), ("goal", coords[-1])):
            feats.append({
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": c},
                "properties": {"role": role, "name": f"UAV {v.sysid} {role}", "sysid": int(v.sysid)},
            })
    for k, z in enumerate(scenario.no_fly):
        feats.append({
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [zone_ring(z, o)]},
            "properties": {"role": "no_fly", "name": f"no-fly zone {k + 1}", "x_km": z.x_km, "y_km": z.y_km,
                           "radius_km": z.radius_km, "top_km": z.top_km,
                           "top_m_amsl": _num(o.alt_m + 1000.0 * z.top_km)},
        })
    feats += _rally_features(scenario)
    return {
        "type": "FeatureCollection",
        "features": feats,
        "scenario": plan.scenario,
        "algorithm": plan.algorithm,
        "success": bool(plan.success),
        "origin": {"lat_deg": o.lat_deg, "lon_deg": o.lon_deg, "alt_m": o.alt_m},
        "vertical": vertical,
    }


def _rally_features(scenario) -> list[dict]:
    return [{"type": "Feature", "geometry": {"type": "Point", "coordinates": [it.y / 1e7, it.x / 1e7]},
             "properties": {"role": "rally", "name": f"rally point {k + 1}", "alt_m_above_home": it.z}}
            for k, it in enumerate(rally_items(scenario))]


def write_geojson(plan, scenario, path, *, vertical: str = "datum") -> str:
    """Write :func:`plan_to_geojson` to ``path`` (atomically: temp file, then rename); returns it."""
    path = os.fspath(path)
    d = os.path.dirname(path)
    if d:
        os.makedirs(d, exist_ok=True)
    doc = plan_to_geojson(plan, scenario, vertical=vertical)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(doc, f, indent=1, allow_nan=False)
        f.write("\n")
    os.replace(tmp, path)
    return path
