"""Rally points on board: a scenario's ``[[rally]]`` points as the vehicles' rally list
(MAV_MISSION_TYPE_RALLY), where a vehicle in RTL goes instead of home when one is nearer
(ArduPilot's ``RALLY_LIMIT_KM``, ``RALLY_INCL_HOME``).

Each point is one MAV_CMD_NAV_RALLY_POINT: x / y its position in degE7 (the missions' WGS84
conversion, :func:`gcs.mission.geodesy.local_to_latlon_e7`), z its ``alt_m`` above home, frame
GLOBAL_RELATIVE_ALT_INT.  ArduPilot keeps the altitude in whole metres (``ap_mission.rally_stored``).
"""
from __future__ import annotations

from ..dialect import MAV
from .geodesy import local_to_latlon_e7
from .items import Mission, MissionItem

RALLY = MAV.MAV_MISSION_TYPE_RALLY


def rally_items(scenario) -> tuple[MissionItem, ...]:
    """One NAV_RALLY_POINT per ``[[rally]]`` point of ``scenario``, seq 0, 1, ... in its order."""
    points = list(getattr(scenario, "rally", ()))
    if not points:
        return ()
    lat, lon = local_to_latlon_e7([p.x_km for p in points], [p.y_km for p in points], scenario.origin)
    return tuple(MissionItem(seq, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_RALLY_POINT, 0, 1,
                             0.0, 0.0, 0.0, 0.0, int(la), int(lo), float(p.alt_m), RALLY)
                 for seq, (p, la, lo) in enumerate(zip(points, lat, lon)))


def rally_mission(scenario, sysid: int) -> Mission:
    """The rally list of vehicle ``sysid``: every rally point of ``scenario``."""
    return Mission(sysid, rally_items(scenario), mission_type=RALLY)
