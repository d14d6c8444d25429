"""Mission files in: ``uav<sysid>.waypoints`` / ``.plan`` files or a folder of them, read and
checked into ``{sysid: Mission}`` (what ``gcs upload`` sends).  Nothing here needs the planner or
matplotlib (the item schema, ``gcs.mission.schema``, still loads the planner package for its
one-line error messages)."""
from __future__ import annotations

import os
import re
from pathlib import Path

from ..mission.items import Mission
from ..mission.schema import check_mission
from ..mission.waypoints import read_plan, read_plan_fence, read_plan_rally, read_waypoints
from .errors import InputError

_MISSION_EXT = (".waypoints", ".plan", ".txt")  # .txt: QGC WPL 110 as MAVProxy saves it
PLAN_FILE = "plan.json"


def mission_files(paths) -> list[str]:
    """Expand FILES|DIR: a folder gives its ``*.waypoints`` (else its ``*.plan``) files; a file
    named on its own may also be a ``.txt`` (QGC WPL 110, as MAVProxy's ``wp save`` writes it)."""
    out = []
    for a in paths:
        p = Path(a)
        if p.is_dir():
            wps = sorted(p.glob("*.waypoints")) or sorted(p.glob("*.plan"))
            if not wps:
                raise InputError(f"{a}: folder has no .waypoints or .plan files")
            out += [str(x) for x in wps]
        elif p.exists():
            if p.suffix.lower() not in _MISSION_EXT:
                raise InputError(f"{a}: not a mission file (expected .waypoints, .plan or a QGC WPL .txt)")
            out.append(str(p))
        else:
            raise InputError(f"{a}: no such file or folder")
    return out


def plan_file_in(paths) -> Path | None:
    """The ``plan.json`` of FILES|DIR when it is one folder that holds one (``gcs plan`` and
    ``gcs fly`` write it beside the missions), else None."""
    if len(paths) != 1:
        return None
    p = Path(paths[0]) / PLAN_FILE
    return p if p.is_file() else None


def has_mission_files(folder) -> bool:
    """Whether ``folder`` holds ``*.waypoints`` or ``*.plan`` files."""
    p = Path(folder)
    return any(p.glob("*.waypoints")) or any(p.glob("*.plan"))


def load_missions(paths) -> dict[int, Mission]:
    """{sysid: Mission} from FILES|DIR (sysid from ``uav<N>`` in the name; sorted by sysid).

    Raises :class:`InputError` for a missing file, a name without a sysid or two files for one
    sysid, and :class:`gcs.mission.waypoints.WaypointsFileError` (line number) for a malformed file
    or an item outside :class:`gcs.mission.schema.ItemSchema` (latitude, longitude, altitude, count).
    """
    out: dict[int, Mission] = {}
    for f in mission_files(paths):
        m = re.search(r"uav(\d+)", os.path.basename(f))
        if not m or not 1 <= int(m.group(1)) <= 254:
            raise InputError(f"{f}: cannot tell the vehicle: name mission files uav<sysid>.waypoints")
        sysid = int(m.group(1))
        if sysid in out:
            raise InputError(f"{f}: a second mission for vehicle {sysid}")
        if f.lower().endswith(".plan"):
            mission = read_plan(f, sysid=sysid)[0]
        else:
            mission = read_waypoints(f, sysid=sysid)
        out[sysid] = check_mission(mission, f)  # the item schema (ranges, count) whatever the format
    return dict(sorted(out.items()))


def load_fences(paths, read=read_plan_fence) -> dict[int, Mission]:
    """{sysid: fence} from the ``geoFence`` of the ``.plan`` files among FILES|DIR (only those
    that have one): what ``gcs upload`` sends as each vehicle's fence (``read=read_plan_rally``:
    their ``rallyPoints`` instead, :func:`load_rally`)."""
    out = {}
    for f in mission_files(paths):
        m = re.search(r"uav(\d+)", os.path.basename(f))
        if f.lower().endswith(".plan") and m:
            fence = read(f, sysid=int(m.group(1)))
            if fence.items:
                out[fence.sysid] = fence
    return dict(sorted(out.items()))


def load_rally(paths) -> dict[int, Mission]:
    """{sysid: rally list} from the ``rallyPoints`` of the ``.plan`` files among FILES|DIR."""
    return load_fences(paths, read_plan_rally)
