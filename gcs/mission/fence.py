"""No-fly zones as fences on board: each zone of a scenario as an exclusion circle of a vehicle's
fence (MAV_MISSION_TYPE_FENCE), and as a polygon for maps.

A scenario's no-fly zone is a vertical cylinder (centre ``x_km`` / ``y_km``, ``radius_km``, from
the ground up to ``top_km``).  A fence item is MAVLink's MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
param1 the radius in metres, x / y the centre in degE7 (the same WGS84 conversion as the
missions, :func:`gcs.mission.geodesy.local_to_latlon_e7`), frame GLOBAL_INT.  ArduPilot's
exclusion circles hold at every altitude, so a path that passes *over* a zone (above its
``top_km``) would be stopped by its fence: :func:`overflown_zones` names them, and
:func:`fence_mission` leaves such zones out only when asked, never silently.
"""
from __future__ import annotations

import math

import numpy as np

from ..dialect import MAV
from .geodesy import local_to_latlon_e7
from .items import Mission, MissionItem

FENCE = MAV.MAV_MISSION_TYPE_FENCE
_SAMPLE_KM = 0.01


class FenceError(ValueError):
    """A fence that cannot be built as asked (one line)."""


def fence_items(scenario, zones=None) -> tuple[MissionItem, ...]:
    """One exclusion circle per no-fly zone of ``scenario`` (``zones``: their indexes, default
    all), seq 0, 1, ... in the scenario's order."""
    keep = range(len(scenario.no_fly)) if zones is None else zones
    chosen = [scenario.no_fly[k] for k in keep]
    if not chosen:
        return ()
    lat, lon = local_to_latlon_e7([z.x_km for z in chosen], [z.y_km for z in chosen], scenario.origin)
    return tuple(MissionItem(seq, MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0, 1,
                             float(1000.0 * z.radius_km), 0.0, 0.0, 0.0, int(la), int(lo), 0.0, FENCE)
                 for seq, (z, la, lo) in enumerate(zip(chosen, lat, lon)))


def overflown_zones(plan, scenario) -> dict[int, list[int]]:
    """{zone index: [sysids]} of the zones some vehicle's path passes over (inside the circle,
    above the top), sampled every 10 m: an exclusion fence would stop those vehicles."""
    out: dict[int, list[int]] = {}
    for vp in plan.vehicles:
        p = np.asarray(vp.path_km, float)
        if p.ndim != 2 or len(p) < 2:
            continue
        n = np.maximum(2, np.ceil(np.linalg.norm(np.diff(p, axis=0), axis=1) / _SAMPLE_KM).astype(int) + 1)
        pts = np.concatenate([a + (b - a) * np.linspace(0.0, 1.0, k)[:, None] for a, b, k in zip(p[:-1], p[1:], n)])
        for i, z in enumerate(scenario.no_fly):
            if (np.hypot(pts[:, 0] - z.x_km, pts[:, 1] - z.y_km) < z.radius_km).any():
                out.setdefault(i, []).append(int(vp.sysid))
    return out


def fence_mission(scenario, sysid: int, plan=None, *, skip_overflown: bool = False) -> Mission:
    """The fence of vehicle ``sysid``: every no-fly zone of ``scenario`` as an exclusion circle.
    With ``plan``: a zone some path of it passes over is a :class:`FenceError` naming it (or,
    with ``skip_overflown``, left out and named in the mission's ``notes``)."""
    over = overflown_zones(plan, scenario) if plan is not None else {}
    notes = ()
    if over and not skip_overflown:
        k, who = next(iter(sorted(over.items())))
        z = scenario.no_fly[k]
        raise FenceError(f"no-fly zone {k + 1} ({z.x_km:g}, {z.y_km:g}) km, radius {z.radius_km:g} km: "
                         f"UAV {', '.join(map(str, who))} flies over it (above {z.top_km:g} km); an exclusion "
                         "fence holds at every altitude and would stop it")
    if over:
        notes = tuple(f"no-fly zone {k + 1} left out of the fence: UAV {', '.join(map(str, w))} flies over it"
                      for k, w in sorted(over.items()))
    keep = [k for k in range(len(scenario.no_fly)) if k not in over]
    return Mission(sysid, fence_items(scenario, keep), mission_type=FENCE, notes=notes)


def zone_ring(zone, origin, sides: int = 48) -> list[list[float]]:
    """A closed ring of [lon_deg, lat_deg] around ``zone`` (``sides`` vertices), circumscribed so
    that the polygon holds the whole circle (vertices at radius / cos(pi / sides))."""
    r = zone.radius_km / math.cos(math.pi / sides)
    a = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    lat, lon = local_to_latlon_e7(zone.x_km + r * np.sin(a), zone.y_km + r * np.cos(a), origin)
    ring = [[int(lo) / 1e7, int(la) / 1e7] for la, lo in zip(lat, lon)]
    return ring + [ring[0]]
