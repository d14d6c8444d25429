"""A plan's timing in its missions: the start delay (a hold, s) and the speed (m/s), read back by
pymavlink's own .waypoints loader (mavwp), not by this project's parser."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pymavlink import mavutil

import planner
from gcs.mission.build import build_missions
from gcs.mission.geodesy import latlon_e7_to_local
from gcs.mission.waypoints import write_waypoints

from tests.support.mission_helpers import MISSIONS, mavwp_loader

M = mavutil.mavlink


@pytest.fixture(scope="module")
def scenario():
    return planner.load_scenario(MISSIONS / "paper_scenario2.toml")


@pytest.fixture(scope="module")
def plan(scenario):
    r = planner.plan(scenario)
    assert r.success, r.message
    return r


def _decoded(tmp_path, monkeypatch, mission, name):
    path = tmp_path / name
    write_waypoints(mission, path)
    wp = mavwp_loader(monkeypatch)
    wp.load(str(path))
    return [wp.wp(i) for i in range(wp.count())]


def _local(scenario, it):
    x, y = latlon_e7_to_local(round(it.x * 1e7), round(it.y * 1e7), scenario.origin)
    return float(x), float(y)


def test_delayed_uav_holds_at_the_top_of_its_takeoff_then_flies_the_plan_speed(scenario, plan, tmp_path, monkeypatch):
    delayed = [vp for vp in plan.vehicles if vp.start_delay_s > 0]
    assert delayed, "paper scenario 2 is expected to resolve its conflict with a start delay"
    missions = build_missions(plan, scenario)
    for vp in plan.vehicles:
        items = _decoded(tmp_path, monkeypatch, missions[vp.sysid], f"uav{vp.sysid}.waypoints")
        cmds = [it.command for it in items]
        speeds = [it.param2 for it in items if it.command == M.MAV_CMD_DO_CHANGE_SPEED]
        assert speeds == [pytest.approx(vp.speed_m_s, rel=1e-6)]
        holds = [i for i, c in enumerate(cmds) if c == M.MAV_CMD_NAV_LOITER_TIME]
        if vp.start_delay_s == 0:
            assert holds == []
            continue
        assert len(holds) == 1
        h = items[holds[0]]
        assert h.param1 == vp.start_delay_s  # whole seconds, as planned
        to = cmds.index(M.MAV_CMD_NAV_TAKEOFF)
        first_wp = next(i for i, c in enumerate(cmds) if c == M.MAV_CMD_NAV_WAYPOINT and i > to)
        assert to < holds[0] < first_wp  # after the climb, before the first leg
        top = vp.path_km[vp.hold_vertex]
        assert np.allclose(_local(scenario, h), top[:2], atol=1e-5)
        assert h.z == pytest.approx(items[to].z)  # at the take-off's altitude


def test_airborne_start_holds_at_its_first_waypoint(scenario, plan, tmp_path, monkeypatch):
    vp = plan.vehicles[0]
    air = vp.path_km[1:].copy()  # start 20 m above the top of the climb: airborne, hold at the start
    air[0, 2] += 0.02
    L = float(np.linalg.norm(np.diff(air, axis=0), axis=1).sum())
    v = scenario.vehicle(vp.sysid)
    sc = scenario.replace(vehicles=(dataclasses.replace(v, start_km=tuple(air[0])),))
    moved = dataclasses.replace(vp, path_km=air, length_km=L, start_delay_s=42.0, hold_vertex=0,
                                arrival_s=42.0 + 1000 * L / vp.speed_m_s)
    one = dataclasses.replace(plan, vehicles=(moved,))
    items = _decoded(tmp_path, monkeypatch, build_missions(one, sc, allow_failed=True)[vp.sysid], "air.waypoints")
    cmds = [it.command for it in items]
    i = cmds.index(M.MAV_CMD_NAV_LOITER_TIME)
    assert items[i].param1 == 42.0
    assert cmds[i - 1] == M.MAV_CMD_NAV_WAYPOINT and i - 1 > 0  # right after the first path point (item 0 is home)
    assert np.allclose(_local(scenario, items[i]), air[0, :2], atol=1e-5)
    assert math.isclose(items[i].z, items[i - 1].z)
