"""Resume missions (gcs.mission.resume): a re-planned path as the mission a flying vehicle switches
to.  Item positions are decoded with pymap3d here (the oracle), not with the module's helpers."""
from __future__ import annotations

import dataclasses

import numpy as np
import pymap3d
import pytest
from pymavlink.dialects.v20 import common as M

from gcs.mission.build import MissionError, build_mission
from gcs.mission.resume import check_resume_path, nav_vertex_index, resume_mission
from planner.replan import Hold

from tests.support.mission_helpers import hand_plan, load


@pytest.fixture(scope="module")
def setup():
    sc = load("paper_scenario2.toml")
    plan = hand_plan(sc)
    vp = plan.vehicle(1)
    old = build_mission(vp, sc.vehicle(1), sc)
    p = np.asarray(vp.path_km)
    # a re-planned path from a point on the old second leg, a detour, back to the goal, at 24 m/s
    here = p[2] + 0.5 * (p[3] - p[2])
    new = np.array([here, here + 0.4 * (p[3] - p[2]), [p[4, 0] + 1.0, p[4, 1] - 1.0, p[4, 2]], *p[5:]])
    nvp = dataclasses.replace(vp, path_km=new, speed_m_s=24.0)
    return sc, vp, old, nvp


def _local(item, sc):
    """(x, y) km of an item by the project's convention (docs: local x east / y north km ->
    ``enu2geodetic(1000 x, 1000 y, 0, origin)``), inverted here with pymap3d at that point's height."""
    # the plane point (u = 0) lies below origin.alt_m by the earth's curvature: find the height
    # that puts (lat, lon) on the plane, then read e, n there
    lat, lon = item.x / 1e7, item.y / 1e7
    alt = sc.origin.alt_m
    for _ in range(4):
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, sc.origin.lat_deg, sc.origin.lon_deg, sc.origin.alt_m)
        alt -= u
    return e / 1000.0, n / 1000.0


def test_resume_mission_keeps_home_commands_speed_and_flies_the_new_path_from_its_second_point(setup):
    sc, vp, old, nvp = setup
    m, resume = resume_mission(old, nvp, vp, sc.vehicle(1), sc)
    items = m.items
    assert items[0] == old.items[0]  # ArduPilot's home item, unchanged
    assert [it.seq for it in items] == list(range(len(items)))
    assert items[1].command == M.MAV_CMD_DO_CHANGE_SPEED and items[1].param2 == pytest.approx(24.0)
    assert items[1].param1 == next(it.param1 for it in old.items if it.command == M.MAV_CMD_DO_CHANGE_SPEED)
    assert resume == 2 and items[resume].command == M.MAV_CMD_NAV_WAYPOINT
    wps = [it for it in items if it.command == M.MAV_CMD_NAV_WAYPOINT and it.seq >= resume]
    new = np.asarray(nvp.path_km)
    assert len(wps) == len(new) - 1
    home_z = (old.items[0].z - sc.origin.alt_m) / 1000.0  # the old mission's home, AMSL
    for it, q in zip(wps, new[1:]):
        x, y = _local(it, sc)
        assert (x, y) == pytest.approx((q[0], q[1]), abs=2e-5)
        assert it.frame == M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and it.z == pytest.approx(1000 * (q[2] - home_z), abs=0.01)
    end, old_end = items[-1], old.items[-1]
    assert end.command == old_end.command == M.MAV_CMD_NAV_LOITER_UNLIM and end.param3 == old_end.param3
    assert _local(end, sc) == pytest.approx(tuple(new[-1, :2]), abs=2e-5)


def test_hold_mission_loiters_on_the_hold_circle(setup):
    sc, vp, old, nvp = setup
    p = np.asarray(nvp.path_km)
    hold = Hold(float(p[2, 0]), float(p[2, 1]), float(p[2, 2]), 0.2505, "the threat covers the goal")
    hvp = dataclasses.replace(nvp, path_km=p[:3])
    m, resume = resume_mission(old, hvp, vp, sc.vehicle(1), sc, hold=hold)
    end = m.items[-1]
    assert end.command == M.MAV_CMD_NAV_LOITER_UNLIM and end.param3 == 251.0  # a plane: the hold's radius, m
    assert _local(end, sc) == pytest.approx((hold.x_km, hold.y_km), abs=2e-5)
    assert [it.command for it in m.items[resume:-1]] == [M.MAV_CMD_NAV_WAYPOINT] * 2


def test_a_resume_leg_under_the_terrain_is_refused_naming_it(setup):
    sc, vp, old, nvp = setup
    low = np.array([[10.0, 8.0, 1.2], [11.5, 9.0, 1.2], [13.0, 10.0, 1.2]])  # over the 1.5 km peak
    with pytest.raises(MissionError, match=r"vehicle 1: resume leg 0-1 passes -\d+ m above the terrain"):
        check_resume_path(low, sc, 1)
    with pytest.raises(MissionError, match="z_max"):
        check_resume_path(np.array([[1.0, 1.0, 1.0], [2.0, 1.0, 2.5]]), sc, 1)


def test_items_map_to_the_path_vertices_they_fly_to(setup):
    sc, vp, old, nvp = setup
    idx = nav_vertex_index(old, vp.path_km, sc)
    takeoff = next(it.seq for it in old.items if it.command == M.MAV_CMD_NAV_TAKEOFF)
    assert idx[takeoff] == 1
    wps = [it.seq for it in old.items if it.command == M.MAV_CMD_NAV_WAYPOINT and it.seq > 0]
    assert [idx[s] for s in wps] == list(range(2, len(vp.path_km)))
    m, resume = resume_mission(old, nvp, vp, sc.vehicle(1), sc)
    assert nav_vertex_index(m, nvp.path_km, sc)[resume] == 1
