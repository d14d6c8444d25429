"""Fences and rally points in QGroundControl ``.plan`` files: the ``geoFence`` section written from
a fence (MAV_MISSION_TYPE_FENCE items) and read back into one; ``rallyPoints`` likewise
(``"rallyPoints": {"points": [[lat, lon, alt m above home], ...], "version": 2}``, each a
NAV_RALLY_POINT in GLOBAL_RELATIVE_ALT_INT, MAV_MISSION_TYPE_RALLY).

QGroundControl's form: ``"geoFence": {"circles": [{"circle": {"center": [lat, lon], "radius": m},
"inclusion": bool, "version": 1}], "polygons": [{"polygon": [[lat, lon], ...], "inclusion": bool,
"version": 1}], "version": 2}``.  A circle is one NAV_FENCE_CIRCLE_EXCLUSION / _INCLUSION item
(param1 the radius, m); a polygon is its vertices, NAV_FENCE_POLYGON_VERTEX_EXCLUSION /
_INCLUSION each with param1 the vertex count (3 to 255, as ArduPilot takes them).
"""
from __future__ import annotations

import json
import math
from decimal import InvalidOperation

import numpy as np

from ..dialect import MAV
from .encoding import parse_e7
from .items import Mission, MissionItem
from .schema import WaypointsFileError

FENCE = MAV.MAV_MISSION_TYPE_FENCE
RALLY = MAV.MAV_MISSION_TYPE_RALLY
_CIRCLE = {False: MAV.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, True: MAV.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION}
_POLYGON = {False: MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
            True: MAV.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION}


def fence_circles(fence: Mission | None) -> list[dict]:
    """The ``geoFence.circles`` of ``fence`` (None: no fence)."""
    inclusion = {cmd: inc for inc, cmd in _CIRCLE.items()}
    items = fence.items if fence is not None else ()
    return [{"circle": {"center": [it.x / 1e7, it.y / 1e7], "radius": float(it.param1)},
             "inclusion": inclusion[it.command], "version": 1} for it in items if it.command in inclusion]


def fence_polygons(fence: Mission | None) -> list[dict]:
    """The ``geoFence.polygons`` of ``fence``: each run of vertices of one kind and count."""
    inclusion = {cmd: inc for inc, cmd in _POLYGON.items()}
    out, items = [], [it for it in (fence.items if fence is not None else ()) if it.command in inclusion]
    while items:
        n = max(1, int(items[0].param1))
        run, items = items[:n], items[n:]
        out.append({"polygon": [[it.x / 1e7, it.y / 1e7] for it in run],
                    "inclusion": inclusion[run[0].command], "version": 1})
    return out


def rally_points(rally: Mission | None) -> list[list[float]]:
    """The ``rallyPoints.points`` of ``rally`` (None: none): [lat, lon, alt m]."""
    items = rally.items if rally is not None else ()
    return [[it.x / 1e7, it.y / 1e7, float(it.z)] for it in items if it.command == MAV.MAV_CMD_NAV_RALLY_POINT]


def _section(path, name: str):
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError) as e:
        raise WaypointsFileError(path, None, f"cannot read the {name}: {e}") from None
    sec = doc.get(name) if isinstance(doc, dict) else None
    return sec if isinstance(sec, dict) else {}


def read_plan_rally(path, sysid: int = 0) -> Mission:
    """A ``.plan``'s ``rallyPoints`` as a rally list (empty when it has none); raises
    :class:`WaypointsFileError` naming the point."""
    items = []
    for k, p in enumerate(_section(path, "rallyPoints").get("points") or []):
        try:
            lat, lon, alt = p
            x, y = _e7(lat, lon)
            alt = float(alt)
        except (TypeError, ValueError, InvalidOperation):
            raise WaypointsFileError(path, None, f"rallyPoints.points[{k}]: needs [lat, lon, alt m] in range") from None
        if not (math.isfinite(alt) and -32768 <= alt <= 32767):
            raise WaypointsFileError(path, None, f"rallyPoints.points[{k}]: altitude {alt!r} m outside -32768..32767")
        items.append(MissionItem(k, MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV.MAV_CMD_NAV_RALLY_POINT, 0, 1,
                                 0.0, 0.0, 0.0, 0.0, x, y, float(np.float32(alt)), RALLY))
    return Mission(sysid, tuple(items), mission_type=RALLY)


def read_plan_fence(path, sysid: int = 0) -> Mission:
    """A ``.plan``'s ``geoFence`` as a fence (empty when it has none); raises
    :class:`WaypointsFileError` naming the entry."""
    geo = _section(path, "geoFence")
    rows = []  # (command, param1, lat degE7, lon degE7)
    for k, c in enumerate(geo.get("circles") or []):
        try:
            (lat, lon), r = c["circle"]["center"], float(c["circle"]["radius"])
            rows.append((_CIRCLE[bool(c.get("inclusion", False))], r, *_e7(lat, lon)))
        except (KeyError, TypeError, ValueError, InvalidOperation):
            raise WaypointsFileError(path, None, f"geoFence.circles[{k}]: needs circle.center [lat, lon] "
                                     "in range and circle.radius (m)") from None
        if not (math.isfinite(r) and r > 0):
            raise WaypointsFileError(path, None, f"geoFence.circles[{k}]: radius must be above 0 m, got {r!r}")
    for k, p in enumerate(geo.get("polygons") or []):
        try:
            pts = [_e7(lat, lon) for lat, lon in p["polygon"]]
            cmd = _POLYGON[bool(p.get("inclusion", True))]
        except (KeyError, TypeError, ValueError, InvalidOperation):
            raise WaypointsFileError(path, None, f"geoFence.polygons[{k}]: needs polygon [[lat, lon], ...] "
                                     "in range") from None
        if not 3 <= len(pts) <= 255:
            raise WaypointsFileError(path, None, f"geoFence.polygons[{k}]: {len(pts)} vertices (3 to 255)")
        rows += [(cmd, float(len(pts)), x, y) for x, y in pts]
    items = tuple(MissionItem(seq, MAV.MAV_FRAME_GLOBAL_INT, cmd, 0, 1, float(np.float32(p1)), 0.0, 0.0, 0.0,
                              x, y, 0.0, FENCE) for seq, (cmd, p1, x, y) in enumerate(rows))
    return Mission(sysid, items, mission_type=FENCE)


def _e7(lat, lon) -> tuple[int, int]:
    x, y = parse_e7(repr(float(lat))), parse_e7(repr(float(lon)))
    if abs(x) > 900_000_000 or abs(y) > 1_800_000_000:
        raise ValueError("out of range")
    return x, y
