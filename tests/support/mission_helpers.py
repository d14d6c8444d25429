"""Helpers of the mission tests: scenarios and hand-built plans over their terrain (no pytest magic)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import planner
from planner import arc_lengths_km
from planner.result import PlanResult, VehiclePlan

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = ROOT / "missions"


def load(name: str) -> planner.Scenario:
    return planner.load_scenario(MISSIONS / name)


def climb_cruise_path(scenario, start, goal, cruise_km=1.3, leg_km=1.4, climb_km=0.2):
    """Take-off at ``start``, vertical climb to terrain + clearance, then straight (in x, y) to
    ``goal`` in legs of about ``leg_km``, climbing at most ``climb_km`` per leg up to ``cruise_km``
    and descending to the goal's altitude over the last legs."""
    s = np.asarray(start, float)
    g = np.asarray(goal, float)
    top = float(scenario.terrain.height_km(s[0], s[1])) + scenario.constraints.clearance_km
    n = max(2, math.ceil(math.hypot(*(g[:2] - s[:2])) / leg_km))
    t = np.linspace(0.0, 1.0, n + 1)[1:]
    xy = s[:2] + t[:, None] * (g[:2] - s[:2])
    up = np.minimum(cruise_km, top + climb_km * np.arange(1, n + 1))
    down = g[2] + climb_km * (n - np.arange(1, n + 1))
    z = np.minimum(up, down)
    pts = [s, [s[0], s[1], top]] + [[x, y, zz] for (x, y), zz in zip(xy, z)]
    return np.array(pts, float)


def make_plan(scenario, paths: dict[int, np.ndarray], speeds: dict[int, float] | None = None,
              success=True) -> PlanResult:
    """A PlanResult built by hand: equal arrival times (speed per vehicle from the longest path)."""
    lengths = {k: float(arc_lengths_km(p)[-1]) for k, p in paths.items()}
    if speeds is None:
        t_arr = max(lengths[k] * 1000.0 / scenario.vehicle(k).max_speed_m_s for k in paths)
        t_arr = max(t_arr, max(lengths.values()) * 1000.0 / 20.0)
        speeds = {k: lengths[k] * 1000.0 / t_arr for k in paths}
    vps = []
    for k, p in paths.items():
        v = scenario.vehicle(k)
        straight = float(np.linalg.norm(np.subtract(v.goal_km, v.start_km)))
        vps.append(VehiclePlan(k, np.asarray(p, float), lengths[k], straight, speeds[k],
                               lengths[k] * 1000.0 / speeds[k]))
    return PlanResult(scenario=scenario.name, algorithm="hand-built", success=success,
                      message="hand-built test plan" if success else "hand-built failure",
                      vehicles=tuple(vps), best_sysid=min(paths), min_separation_km=math.nan,
                      min_separation_margin_km=math.nan, arrival_spread_s=0.0, history={}, nit=0, seconds=0.0)


def hand_plan(scenario, **kw) -> PlanResult:
    """One climb-cruise path per vehicle of ``scenario``."""
    return make_plan(scenario, {v.sysid: climb_cruise_path(scenario, v.start_km, v.goal_km, **kw)
                                for v in scenario.vehicles})


def mavwp_loader(monkeypatch):
    """A ``mavwp.MAVWPLoader`` whose view of MAVLink 2 matches the dialect mavutil has loaded.

    pymavlink's loader reads ``MAVLINK20`` from the environment each time but its message class
    from the dialect loaded at mavutil's import; another module setting ``MAVLINK20`` afterwards
    (gcs.link.connection does, by design) makes the two disagree.  MAVProxy never sees that mix.
    """
    from pymavlink import mavutil, mavwp

    if float(mavutil.mavlink.WIRE_PROTOCOL_VERSION) >= 2:
        monkeypatch.setenv("MAVLINK20", "1")
    else:
        monkeypatch.delenv("MAVLINK20", raising=False)
    return mavwp.MAVWPLoader()
