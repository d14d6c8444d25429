"""Exporting a plan: its missions built and checked (``gcs.mission.build``), then written as
``uav<sysid>.waypoints`` (QGC WPL 110), ``uav<sysid>.plan`` (QGroundControl) and/or
``plan.geojson``; nothing is written unless every vehicle's mission passes its limit checks."""
from __future__ import annotations

import os

from planner import PlanResult, Scenario

from ..mission.build import build_missions
from ..mission.geodesy import mission_home
from ..mission.fence import fence_mission
from ..mission.rally import rally_mission
from ..mission.geojson import write_geojson
from ..mission.items import Mission
from ..mission.waypoints import write_plan, write_waypoints
from .errors import InputError

FORMATS = ("waypoints", "plan", "geojson")


def parse_formats(text: str) -> list[str]:
    """``"waypoints,plan"`` -> ["waypoints", "plan"]; unknown names are :class:`InputError`."""
    out = [f.strip().lower() for f in text.split(",") if f.strip()]
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise InputError(f"--format takes a comma-separated list of {', '.join(FORMATS)}; got {text!r}")
    return list(dict.fromkeys(out))


def export(plan: PlanResult, scenario: Scenario, out_dir, formats=FORMATS) -> tuple[dict[int, Mission], list[str]]:
    """Build the checked missions and write the requested formats; returns (missions, paths).

    Raises :class:`gcs.mission.build.MissionError` (a limit) before anything is written.
    """
    missions = build_missions(plan, scenario)
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for sysid, m in missions.items():
        vp = plan.vehicle(sysid)
        if "waypoints" in formats:
            p = os.path.join(out_dir, f"uav{sysid}.waypoints")
            write_waypoints(m, p)
            written.append(p)
        if "plan" in formats:
            p = os.path.join(out_dir, f"uav{sysid}.plan")
            fence = fence_mission(scenario, sysid, plan, skip_overflown=True)  # the no-fly zones
            write_plan(m, p, firmware=scenario.mission.firmware, home=mission_home(vp, scenario),
                       cruise_speed_m_s=vp.speed_m_s, fence=fence, rally=rally_mission(scenario, sysid))
            written.append(p)
    if "geojson" in formats:
        written.append(write_geojson(plan, scenario, os.path.join(out_dir, "plan.geojson")))
    return missions, written
