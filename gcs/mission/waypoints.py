"""Mission files: QGC WPL 110 ``.waypoints`` (write and read) and QGroundControl ``.plan`` JSON.

``.waypoints``: first line ``QGC WPL 110``, then one tab-separated line per item
``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue`` (Mission Planner, MAVProxy
``wp load`` and pymavlink's ``mavwp.MAVWPLoader`` read it; line seq 0 is ArduPilot's home).

* Latitude/longitude are written as the exact decimal of the degE7 integer (7 decimals), so a
  round trip through the file changes no degE7 integer.
* Params and altitude are float32 values (what MISSION_ITEM_INT carries) written with the
  shortest decimal that reads back to the same float32; the reader rounds every number to float32.
* Frames: the file carries the frames of MISSION_ITEM (GLOBAL 0, GLOBAL_RELATIVE_ALT 3,
  GLOBAL_TERRAIN_ALT 10), as Mission Planner writes them and ArduPilot reports them; the
  ``Mission`` carries their ``_INT`` twins (5, 6, 11).  The writer maps _INT -> plain, the reader
  plain -> _INT (MAV_FRAME_MISSION 2 and every other frame pass unchanged).

A malformed file raises :class:`WaypointsFileError` ``"<path>:<line>: <what>"`` and nothing of it is
returned: wrong header, wrong column count, a non-numeric or non-finite field, an unknown frame or
command (MAVLink's common dialect and ArduPilot's own are known), ``current``/``autocontinue`` not
0/1, a seq not greater than the one before.  Sequence numbers with gaps (0, 1, 2, 4, ...) are
renumbered in file order, as MAVProxy's ``wp load`` does, and :attr:`Mission.notes` says so.

``.plan``: QGroundControl's JSON (``fileType "Plan"``, ``version 1``, ``mission`` version 2 with
``plannedHomePosition`` [lat, lon, alt AMSL], ``cruiseSpeed``, ``firmwareType``, ``items`` of
``SimpleItem`` with ``params[7]``, ``AltitudeMode``, ``Altitude``).  The home is not an item there:
for ArduPilot the mission's seq 0 becomes ``plannedHomePosition`` and :func:`read_plan` puts it back.
"""
from __future__ import annotations

import json
import math
import os
import re
from decimal import InvalidOperation

import numpy as np

from ..dialect import MAV

from .encoding import KNOWN_COMMANDS, KNOWN_FRAMES, known_command, parse_e7  # noqa: F401  (re-exported)
from .items import Mission, MissionItem
from .plan_fence import fence_circles, fence_polygons, rally_points, read_plan_fence, read_plan_rally  # noqa: F401
from .schema import WaypointsFileError, finite_or_nan, validate_plan_doc  # noqa: F401  (re-exported)

HEADER = "QGC WPL 110"

_TO_PLAIN = {
    MAV.MAV_FRAME_GLOBAL_INT: MAV.MAV_FRAME_GLOBAL,
    MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}
_TO_INT = {v: k for k, v in _TO_PLAIN.items()}

# QGroundControl's AltMode enum (QGroundControlQmlGlobal.h): 1 relative, 2 absolute, 4 terrain frame
_QGC_ALT_MODE = {
    MAV.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: 1,
    MAV.MAV_FRAME_GLOBAL_INT: 2,
    MAV.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: 4,
}



_FIRMWARE_TYPE = {"ardupilot": MAV.MAV_AUTOPILOT_ARDUPILOTMEGA, "px4": MAV.MAV_AUTOPILOT_PX4}




def file_frame(frame: int) -> int:
    """The MISSION_ITEM frame written to files for a MISSION_ITEM_INT ``frame`` (5 -> 0, 6 -> 3, 11 -> 10)."""
    return _TO_PLAIN.get(frame, frame)


def item_frame(frame: int) -> int:
    """The MISSION_ITEM_INT frame of a frame read from a file (0 -> 5, 3 -> 6, 10 -> 11)."""
    return _TO_INT.get(frame, frame)


def format_e7(v: int) -> str:
    """degE7 integer -> exact decimal degrees with 7 decimals (``-353632610 -> "-35.3632610"``)."""
    v = int(v)
    sign = "-" if v < 0 else ""
    a = abs(v)
    return f"{sign}{a // 10_000_000}.{a % 10_000_000:07d}"


def format_f32(v: float) -> str:
    """The shortest decimal text that reads back (through float32) to ``float32(v)``."""
    return np.format_float_positional(np.float32(v), unique=True, trim="-")


def _f32(v: float) -> float:
    return float(np.float32(v))


# --------------------------------------------------------------------------------------------
# .waypoints


def waypoints_text(mission: Mission) -> str:
    """The QGC WPL 110 text of ``mission`` (see the module docstring)."""
    lines = [HEADER]
    for it in mission.items:
        vals = (it.param1, it.param2, it.param3, it.param4, it.z)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"item {it.seq}: a param or the altitude is not finite; QGC WPL 110 cannot hold it")
        lines.append("\t".join([
            str(it.seq), str(it.current), str(file_frame(it.frame)), str(it.command),
            format_f32(it.param1), format_f32(it.param2), format_f32(it.param3), format_f32(it.param4),
            format_e7(it.x), format_e7(it.y), format_f32(it.z), str(it.autocontinue),
        ]))
    return "\n".join(lines) + "\n"


def write_waypoints(mission: Mission, path) -> None:
    """Write ``mission`` as a QGC WPL 110 file (atomically: a temp file renamed over ``path``)."""
    _atomic_write(path, waypoints_text(mission))


def _sysid_from_name(path, sysid):
    if sysid is not None:
        return int(sysid)
    m = re.search(r"uav(\d+)", os.path.basename(os.fspath(path)))
    return int(m.group(1)) if m else 0


def read_waypoints(path, sysid: int | None = None) -> Mission:
    """Read a QGC WPL 110 file into a :class:`Mission` (``sysid``: given, else from ``uav<N>`` in the
    file name, else 0).  Lines that are blank or start with ``#`` are skipped.  Raises
    :class:`WaypointsFileError` naming the line."""
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise WaypointsFileError(path, None, "no such file") from None
    except OSError as e:
        raise WaypointsFileError(path, None, f"cannot read: {e.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise WaypointsFileError(path, line, "not UTF-8 text") from None
    return parse_waypoints(text, path, sysid=_sysid_from_name(path, sysid))


def parse_waypoints(text: str, source="<waypoints>", sysid: int = 0) -> Mission:
    """Parse QGC WPL 110 ``text`` (see :func:`read_waypoints`)."""
    lines = text.splitlines()
    if not lines or lines[0].strip() != HEADER:
        got = lines[0].strip()[:40] if lines else ""
        raise WaypointsFileError(source, 1, f"header must be {HEADER!r}, got {got!r}")
    items, gaps, last_seq = [], [], -1
    for n, line in enumerate(lines[1:], start=2):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        ints, floats, e7 = _fields(s.split(), source, n)
        if not items and ints["seq"] != 0:
            raise WaypointsFileError(source, n, f"seq {ints['seq']} out of order: expected 0 (the "
                                     "first item, ArduPilot's home)")
        if ints["seq"] <= last_seq:
            raise WaypointsFileError(source, n, f"seq {ints['seq']} out of order: after seq {last_seq} "
                                     "(numbers must increase; a gap is renumbered)")
        if ints["seq"] != len(items):
            gaps.append((n, ints["seq"], len(items)))
        last_seq = ints["seq"]
        items.append(MissionItem(
            seq=len(items), frame=item_frame(ints["frame"]), command=ints["command"], current=ints["current"],
            autocontinue=ints["autocontinue"], param1=floats[0], param2=floats[1], param3=floats[2],
            param4=floats[3], x=e7[0], y=e7[1], z=floats[4]))
    return Mission(sysid, tuple(items), notes=_gap_note(source, gaps))


def _fields(f: list[str], source, n: int) -> tuple[dict, list, list]:
    """One item line's 12 fields checked: (the integers by name, param1-4 and altitude as
    float32 values, latitude and longitude in degE7); a WaypointsFileError names the first wrong."""
    if len(f) != 12:
        raise WaypointsFileError(source, n, f"{len(f)} fields, a QGC WPL 110 line has 12: "
                                 "seq current frame command p1 p2 p3 p4 lat lon alt autocontinue")
    ints = {}
    for k, name in zip((0, 1, 2, 3, 11), ("seq", "current", "frame", "command", "autocontinue")):
        try:
            ints[name] = int(f[k])
        except ValueError:
            raise WaypointsFileError(source, n, f"{name} {f[k]!r} is not an integer") from None
    floats = []
    for k, name in zip((4, 5, 6, 7, 10), ("param1", "param2", "param3", "param4", "altitude")):
        try:
            v = float(f[k])
        except ValueError:
            raise WaypointsFileError(source, n, f"{name} {f[k]!r} is not a number") from None
        with np.errstate(over="ignore"):
            v32 = np.float32(v)
        if not math.isfinite(v) or not math.isfinite(v32):
            raise WaypointsFileError(source, n, f"{name} {f[k]!r} is not finite (as float32)")
        floats.append(_f32(v))
    e7 = []
    for k, name, lim in ((8, "latitude", 90), (9, "longitude", 180)):
        try:
            v = parse_e7(f[k])
        except (InvalidOperation, ValueError):
            raise WaypointsFileError(source, n, f"{name} {f[k]!r} is not a finite number") from None
        if abs(v) > lim * 10_000_000:
            raise WaypointsFileError(source, n, f"{name} {f[k]} is outside [-{lim}, {lim}] deg")
        e7.append(v)
    if ints["frame"] not in KNOWN_FRAMES:
        raise WaypointsFileError(source, n, f"unknown frame {ints['frame']} (not a MAV_FRAME)")
    if not known_command(ints["command"]):
        raise WaypointsFileError(source, n, f"unknown command {ints['command']} (not a MAV_CMD "
                                 "of MAVLink's common dialect or of ArduPilot's)")
    for name in ("current", "autocontinue"):
        if ints[name] not in (0, 1):
            raise WaypointsFileError(source, n, f"{name} must be 0 or 1, got {ints[name]}")
    return ints, floats, e7


def _gap_note(source, gaps) -> tuple[str, ...]:
    """One line on renumbered sequence numbers (MAVProxy's ``wp load`` renumbers the same way:
    items keep their order and are numbered 0, 1, 2, ...; DO_JUMP targets are not changed)."""
    if not gaps:
        return ()
    line, seq, new = gaps[0]
    more = f" and {len(gaps) - 1} more" if len(gaps) > 1 else ""
    return (f"{os.fspath(source)}:{line}: seq {seq} read as {new}{more}: a gap in the sequence "
            "numbers, renumbered in file order as MAVProxy does (DO_JUMP targets unchanged)",)


# --------------------------------------------------------------------------------------------
# .plan (QGroundControl JSON)


def _has_position(it: MissionItem) -> bool:
    return it.frame != MAV.MAV_FRAME_MISSION


def plan_dict(mission: Mission, *, firmware: str = "ardupilot", home: tuple[int, int, float] | None = None,
              cruise_speed_m_s: float | None = None, vehicle_type: int = MAV.MAV_TYPE_FIXED_WING,
              fence: Mission | None = None, rally: Mission | None = None) -> dict:
    """The QGroundControl ``.plan`` document of ``mission``.

    ``firmware`` "ardupilot": seq 0 must be the home item and becomes ``plannedHomePosition``;
    "px4": ``home`` = (lat degE7, lon degE7, alt m AMSL) is required.  ``cruise_speed_m_s``
    defaults to the first DO_CHANGE_SPEED's speed.  ``fence``: its circles go to ``geoFence``
    (QGroundControl's ``{"circle": {"center": [lat, lon], "radius": m}, "inclusion": bool}``);
    ``rally``: its points go to ``rallyPoints`` (``[lat, lon, alt m above home]``).
    """
    items = list(mission.items)
    if firmware == "ardupilot":
        if not items or items[0].command != MAV.MAV_CMD_NAV_WAYPOINT:
            raise ValueError("an ArduPilot mission starts with its home item (seq 0, NAV_WAYPOINT)")
        h = items.pop(0)
        home = (h.x, h.y, h.z)
    elif firmware == "px4":
        if home is None:
            raise ValueError("a PX4 mission has no home item: pass home=(lat_e7, lon_e7, alt_m_amsl)")
    else:
        raise ValueError(f"firmware must be 'ardupilot' or 'px4', got {firmware!r}")
    if cruise_speed_m_s is None:
        cruise_speed_m_s = next((it.param2 for it in items if it.command == MAV.MAV_CMD_DO_CHANGE_SPEED), 15.0)
    modes = {_QGC_ALT_MODE[it.frame] for it in items if it.frame in _QGC_ALT_MODE}
    json_items = []
    for k, it in enumerate(items, start=1):
        d = {
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": k,
            "frame": file_frame(it.frame),
            "params": [_num(it.param1), _num(it.param2), _num(it.param3), _num(it.param4),
                       it.x / 1e7, it.y / 1e7, _num(it.z)],
            "type": "SimpleItem",
        }
        if _has_position(it) and it.frame in _QGC_ALT_MODE:
            d["AMSLAltAboveTerrain"] = None
            d["Altitude"] = _num(it.z)
            d["AltitudeMode"] = _QGC_ALT_MODE[it.frame]
        json_items.append(d)
    return {
        "fileType": "Plan",
        "geoFence": {"circles": fence_circles(fence), "polygons": fence_polygons(fence), "version": 2},
        "groundStation": "mmaco-gcs",
        "mission": {
            "cruiseSpeed": float(cruise_speed_m_s),
            "firmwareType": _FIRMWARE_TYPE[firmware],
            "globalPlanAltitudeMode": modes.pop() if len(modes) == 1 else 0,
            "hoverSpeed": float(cruise_speed_m_s),
            "items": json_items,
            "plannedHomePosition": [home[0] / 1e7, home[1] / 1e7, float(home[2])],
            "vehicleType": vehicle_type,
            "version": 2,
        },
        "rallyPoints": {"points": rally_points(rally), "version": 2},
        "version": 1,
    }


def write_plan(mission: Mission, path, **kw) -> None:
    """Write ``mission`` as a QGroundControl ``.plan`` file (keywords: see :func:`plan_dict`)."""
    _atomic_write(path, json.dumps(plan_dict(mission, **kw), indent=4, sort_keys=True, allow_nan=False) + "\n")


def read_plan(path, sysid: int | None = None) -> tuple[Mission, tuple[int, int, float]]:
    """Read a ``.plan`` file: (mission, home as (lat degE7, lon degE7, alt m AMSL)).

    With ``firmwareType`` 3 (ArduPilot) the home is put back as item 0 (NAV_WAYPOINT,
    GLOBAL_INT, current 1), as :mod:`gcs.mission.build` builds it.  Frames read as their ``_INT``
    twins; ``null`` params read as NaN (QGroundControl writes unset params so); the item at seq 0
    is ``current``.  Only SimpleItems are supported.  Raises :class:`WaypointsFileError`.
    """
    try:
        with open(path) as f:
            doc = json.load(f)
    except FileNotFoundError:
        raise WaypointsFileError(path, None, "no such file") from None
    except json.JSONDecodeError as e:
        raise WaypointsFileError(path, e.lineno, f"not valid JSON: {e.msg}") from None
    except UnicodeDecodeError:
        raise WaypointsFileError(path, None, "not UTF-8 text") from None
    except RecursionError:
        raise WaypointsFileError(path, None, "not a .plan: JSON nested too deeply") from None
    except OSError as e:
        raise WaypointsFileError(path, None, f"cannot read: {e.strerror or e}") from None

    m = validate_plan_doc(doc, os.fspath(path)).mission  # every key and range, one line on error
    hp = m.plannedHomePosition
    home = (parse_e7(repr(float(hp[0]))), parse_e7(repr(float(hp[1]))), _f32(hp[2]))
    items = []
    if m.firmwareType == MAV.MAV_AUTOPILOT_ARDUPILOTMEGA:
        items.append(MissionItem(0, MAV.MAV_FRAME_GLOBAL_INT, MAV.MAV_CMD_NAV_WAYPOINT, 1, 1,
                                 0.0, 0.0, 0.0, 0.0, home[0], home[1], home[2]))
    for d in m.items:
        pv = [finite_or_nan(p) for p in d.params]
        lat = 0 if d.params[4] is None else parse_e7(repr(pv[4]))
        lon = 0 if d.params[5] is None else parse_e7(repr(pv[5]))
        seq = len(items)
        items.append(MissionItem(seq, item_frame(d.frame), d.command, 1 if seq == 0 else 0, int(d.autoContinue),
                                 _f32(pv[0]), _f32(pv[1]), _f32(pv[2]), _f32(pv[3]), lat, lon, _f32(pv[6])))
    return Mission(_sysid_from_name(path, sysid), tuple(items)), home


def _num(v: float):
    """JSON has no NaN: QGroundControl writes an unset param as null."""
    return None if not math.isfinite(v) else float(v)


def _atomic_write(path, text: str) -> None:
    path = os.fspath(path)
    tmp = path + ".tmp"
    with open(tmp, "w", newline="\n") as f:
        f.write(text)
    os.replace(tmp, path)
